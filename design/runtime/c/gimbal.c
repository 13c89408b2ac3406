/*
 * gimbal.c: the adaptive PID controller of one gimbal axis, C99 (see gimbal.h).
 *
 * Each function names the Python function it ports (design/runtime/<module>.py); the
 * expressions keep the Python's operands and order, so double results are the same.
 * Python's min(a, b) and max(a, b) are py_min and py_max (their choice on ties and NaN
 * kept); Python's `x if ok else 0.0` on every input keeps NaN out of the arithmetic.
 */
#include "gimbal.h"

/* Every lost, non-finite or overflowing value is caught by isfinite(); these options make
 * it always true (one NaN theta then moved the command by 1.2 N m). GCC defines
 * __FINITE_MATH_ONLY__ as 0 without them. */
#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "gimbal.c: -ffast-math and -ffinite-math-only make isfinite() always true, and the runtime's handling of lost and non-finite values rests on it: compile gimbal.c without them"
#endif

/* No contraction into fused multiply-adds: the Python runtime's rounding. GCC does not
 * implement this pragma (and warns about it): there -ffp-contract=off, the default of its
 * ISO modes (-std=c99), does the same. */
#if defined(__clang__) || !defined(__GNUC__)
#pragma STDC FP_CONTRACT OFF
#endif

#ifdef GIMBAL_FLOAT32
#define SIN sinf
#define COS cosf
#define FLOOR floorf
#define FABS fabsf
#else
#define SIN sin
#define COS cos
#define FLOOR floor
#define FABS fabs
#endif

#define ZERO GIMBAL_REAL(0)
#define ONE GIMBAL_REAL(1)

static gimbal_real py_min(gimbal_real a, gimbal_real b) { return b < a ? b : a; }
static gimbal_real py_max(gimbal_real a, gimbal_real b) { return b > a ? b : a; }
static gimbal_wide wide_max(gimbal_wide a, gimbal_wide b) { return b > a ? b : a; }
/* identifier._limited: within +-GIMBAL_ESTIMATE_LIMIT */
static gimbal_real limited(gimbal_real v)
{
    return py_min(py_max(v, -GIMBAL_REAL(GIMBAL_ESTIMATE_LIMIT)), GIMBAL_REAL(GIMBAL_ESTIMATE_LIMIT));
}

/* ------------------------------------------------------------------------------------
 * Domain and surfaces (domain.py, models.py, schedule.py)
 */

/* s of X3 (models.coordinate) */
static gimbal_real coordinate(gimbal_coordinate coord, gimbal_real x3)
{
    return coord == GIMBAL_INVERSE_X3 ? ONE / x3 : x3;
}

/* k with x3[k] <= x3c <= x3[k + 1], for x3c inside the levels (bisect_right, minus one) */
static size_t level_below(const gimbal_domain *d, gimbal_real x3c)
{
    size_t k = 0;
    while (k < d->levels && d->x3[k] <= x3c)
        k++;
    return (k < d->levels - 1 ? k : d->levels - 1) - 1;
}

/* a at a clamped X3, linear between levels (Domain._halfwidth) */
static gimbal_real halfwidth(const gimbal_domain *d, size_t k, gimbal_real x3c)
{
    const gimbal_real t = (x3c - d->x3[k]) / (d->x3[k + 1] - d->x3[k]);
    return (ONE - t) * d->x2_halfwidth[k] + t * d->x2_halfwidth[k + 1];
}

/* sum c x^i y^j in term order (Poly.__call__, terms.evaluate_powers) */
static gimbal_real poly(const gimbal_gain_model *m, gimbal_real x2, gimbal_real x3)
{
    gimbal_real px[GIMBAL_MAX_DEGREE + 1], py[GIMBAL_MAX_DEGREE + 1], out = ZERO;
    const gimbal_real x = (x2 - m->x_mean) / m->x_std;
    const gimbal_real y = (coordinate(m->coordinate, x3) - m->y_mean) / m->y_std;
    unsigned k;
    size_t n;
    px[0] = py[0] = ONE;
    for (k = 1; k <= m->deg_x; k++)
        px[k] = px[k - 1] * x;
    for (k = 1; k <= m->deg_y; k++)
        py[k] = py[k - 1] * y;
    for (n = 0; n < m->n_terms; n++)
        out = out + m->terms[n].c * px[m->terms[n].i] * py[m->terms[n].j];
    return out;
}

/* bilinear in (u = X2 / a(X3), s) at a clamped point (Table.__call__) */
/* Table.at's position p along a row (0 .. n_u - 1) at X2 with half-width a, and the column i of
 * the cell it reads (between columns i and i + 1) */
static gimbal_real table_position(const gimbal_gain_model *m, gimbal_real a, gimbal_real x2)
{
    return (py_min(py_max(x2 / a, -ONE), ONE) + ONE) * GIMBAL_REAL(0.5) * (gimbal_real)(m->n_u - 1);
}

static size_t table_column(const gimbal_gain_model *m, gimbal_real p)
{
    const size_t i = (size_t)FLOOR(p);
    return i > m->n_u - 2 ? m->n_u - 2 : i;
}

static gimbal_real table(const gimbal_gain_model *m, const gimbal_domain *d, size_t k, gimbal_real a,
                         gimbal_real x2, gimbal_real x3)
{
    const gimbal_real s0 = coordinate(m->coordinate, d->x3[k]), s1 = coordinate(m->coordinate, d->x3[k + 1]);
    const gimbal_real t = (coordinate(m->coordinate, x3) - s0) / (s1 - s0);
    const gimbal_real p = table_position(m, a, x2);
    const size_t i = table_column(m, p);
    const gimbal_real w = p - (gimbal_real)i;
    const gimbal_real *lo = m->values + k * m->n_u, *hi = lo + m->n_u;
    return (ONE - t) * ((ONE - w) * lo[i] + w * lo[i + 1]) + t * ((ONE - w) * hi[i] + w * hi[i + 1]);
}

/* Domain.place: (X2, X3) clamped into the domain, the segment k below X3 and the half-width a there */
static void place(const gimbal_domain *d, gimbal_real x2, gimbal_real x3, gimbal_real *x2c, gimbal_real *x3c,
                  size_t *k, gimbal_real *a)
{
    *x3c = py_min(py_max(x3, d->x3[0]), d->x3[d->levels - 1]);
    *k = level_below(d, *x3c);
    *a = halfwidth(d, *k, *x3c);
    *x2c = py_min(py_max(x2, -*a), *a);
}

/* GainSchedule.lookup: clamp (Domain.clamp), evaluate, keep inside the gain bounds */
int gimbal_gains(const gimbal_schedule *s, gimbal_real x2, gimbal_real x3, gimbal_real gains[3])
{
    gimbal_real x3c, x2c, a;
    size_t k;
    int g;
    if (s == NULL || gains == NULL || !(isfinite(x2) && isfinite(x3)))
        return -1;
    place(&s->domain, x2, x3, &x2c, &x3c, &k, &a);
    for (g = 0; g < GIMBAL_GAINS; g++) {
        const gimbal_gain_model *m = &s->gains[g];
        const gimbal_real v = m->kind == GIMBAL_FIXED ? m->value
                              : m->kind == GIMBAL_POLY ? poly(m, x2c, x3c)
                                                       : table(m, &s->domain, k, a, x2c, x3c);
        gains[g] = py_min(py_max(v, s->gain_bounds[g][0]), s->gain_bounds[g][1]);
    }
    return (x2c != x2 || x3c != x3) ? 1 : 0;
}

/* _Limits.at: whether the cell (k, i) has one of the n infeasible points among its four corners */
static bool unsafe_cell(const gimbal_node *infeasible, size_t count, size_t k, size_t i)
{
    size_t n;
    for (n = 0; n < count; n++) {
        const gimbal_node *p = &infeasible[n];
        if ((p->level == k || p->level == k + 1) && (p->column == i || p->column == i + 1))
            return true;
    }
    return false;
}

/* _Limits.at: clamp, read the limit's table, keep it inside [lo, hi]; `never` with GIMBAL_NO_SAFE_MOTION
 * where the cell read touches one of the n infeasible points. The caller has checked its inputs. */
static int read_limit(const gimbal_schedule *s, const gimbal_gain_model *model, const gimbal_node *infeasible,
                      size_t count, gimbal_real lo, gimbal_real hi, gimbal_real never, gimbal_real x2, gimbal_real x3,
                      gimbal_real *out)
{
    gimbal_real x3c, x2c, a;
    size_t k;
    int flags;
    place(&s->domain, x2, x3, &x2c, &x3c, &k, &a);
    flags = (x2c != x2 || x3c != x3) ? GIMBAL_CLAMPED : 0;
    if (unsafe_cell(infeasible, count, k, table_column(model, table_position(model, a, x2c)))) {
        *out = never;
        return flags | GIMBAL_NO_SAFE_MOTION;
    }
    *out = py_min(py_max(table(model, &s->domain, k, a, x2c, x3c), lo), hi);
    return flags;
}

/* GainSchedule.motion_limit: kept inside [fastest, slowest]; no safe motion: INFINITY
 * (motion_limit_array's inf) */
int gimbal_motion_limit(const gimbal_schedule *s, gimbal_real x2, gimbal_real x3, gimbal_real *ramp)
{
    const gimbal_motion_limits *m;
    if (s == NULL || ramp == NULL || !s->motion_limits.present || !(isfinite(x2) && isfinite(x3)))
        return -1;
    m = &s->motion_limits;
    return read_limit(s, &m->ramp, m->infeasible, m->n_infeasible, m->fastest, m->slowest, (gimbal_real)INFINITY,
                      x2, x3, ramp);
}

/* GainSchedule.stair_limit: kept inside [0, frequency]; no safe climb: 0 (stair_limit_array's 0) */
int gimbal_stair_limit(const gimbal_schedule *s, gimbal_real x2, gimbal_real x3, gimbal_real *frequency)
{
    const gimbal_stair_limits *m;
    if (s == NULL || frequency == NULL || !s->stair_limits.present || !(isfinite(x2) && isfinite(x3)))
        return -1;
    m = &s->stair_limits;
    return read_limit(s, &m->steps, m->infeasible, m->n_infeasible, ZERO, m->frequency, ZERO, x2, x3, frequency);
}

/* ------------------------------------------------------------------------------------
 * The schedule's check (schedule.py: what the parser refuses, for every number read here)
 */

static bool positive(gimbal_real v) { return isfinite(v) && v > ZERO; }
static bool non_negative(gimbal_real v) { return isfinite(v) && v >= ZERO; }

static bool all_finite(const gimbal_real *v, size_t n)
{
    size_t k;
    for (k = 0; k < n; k++)
        if (!isfinite(v[k]))
            return false;
    return true;
}

static bool domain_ok(const gimbal_domain *d)
{
    size_t k;
    if (d->levels < 2 || d->x3 == NULL || d->x2_halfwidth == NULL)
        return false;
    for (k = 0; k < d->levels; k++)
        if (!(positive(d->x3[k]) && positive(d->x2_halfwidth[k]) && (k == 0 || d->x3[k] > d->x3[k - 1])))
            return false;
    return true;
}

/* every infeasible point a point of its limits' table (levels x n_u) */
static bool nodes_ok(const gimbal_node *infeasible, size_t count, size_t levels, size_t n_u)
{
    size_t n;
    if (count > 0 && infeasible == NULL)
        return false;
    for (n = 0; n < count; n++)
        if (infeasible[n].level >= levels || infeasible[n].column >= n_u)
            return false;
    return true;
}

/* poly() fills its power buffers up to deg_x, deg_y and reads them at each term's powers;
 * table() reads levels x n_u values */
static bool model_ok(const gimbal_gain_model *m, size_t levels)
{
    size_t n;
    if (m->kind == GIMBAL_FIXED)
        return non_negative(m->value);
    if (m->coordinate != GIMBAL_X3 && m->coordinate != GIMBAL_INVERSE_X3)
        return false;
    if (m->kind == GIMBAL_TABLE)
        return m->n_u >= 2 && m->n_u <= SIZE_MAX / levels && m->values != NULL
               && all_finite(m->values, levels * m->n_u);
    if (m->kind != GIMBAL_POLY || m->n_terms == 0 || m->terms == NULL || m->deg_x > GIMBAL_MAX_DEGREE
        || m->deg_y > GIMBAL_MAX_DEGREE || !(isfinite(m->x_mean) && positive(m->x_std) && isfinite(m->y_mean)
                                             && positive(m->y_std)))
        return false;
    for (n = 0; n < m->n_terms; n++)
        if (m->terms[n].i > m->deg_x || m->terms[n].j > m->deg_y || !isfinite(m->terms[n].c))
            return false;
    return true;
}

int gimbal_schedule_check(const gimbal_schedule *s)
{
    const gimbal_plant *p;
    const gimbal_estimator_settings *e;
    const gimbal_identifying *id;
    const gimbal_controller_settings *k;
    int g;
    if (s == NULL || !domain_ok(&s->domain))
        return -1;
    for (g = 0; g < GIMBAL_GAINS; g++)
        if (!(model_ok(&s->gains[g], s->domain.levels) && non_negative(s->gain_bounds[g][0])
              && isfinite(s->gain_bounds[g][1]) && s->gain_bounds[g][0] <= s->gain_bounds[g][1]))
            return -1;
    if (s->motion_limits.present
        && !(s->motion_limits.ramp.kind == GIMBAL_TABLE && model_ok(&s->motion_limits.ramp, s->domain.levels)
             && positive(s->motion_limits.fastest) && s->motion_limits.fastest <= s->motion_limits.slowest
             && positive(s->motion_limits.tilt_deg)
             && nodes_ok(s->motion_limits.infeasible, s->motion_limits.n_infeasible, s->domain.levels,
                         s->motion_limits.ramp.n_u)))
        return -1;
    if (s->stair_limits.present
        && !(s->stair_limits.steps.kind == GIMBAL_TABLE && model_ok(&s->stair_limits.steps, s->domain.levels)
             && positive(s->stair_limits.amplitude_deg) && non_negative(s->stair_limits.tilt_deg)
             && positive(s->stair_limits.frequency) && positive(s->stair_limits.torque_share)
             && s->stair_limits.torque_share <= ONE
             && nodes_ok(s->stair_limits.infeasible, s->stair_limits.n_infeasible, s->domain.levels,
                         s->stair_limits.steps.n_u)))
        return -1;
    p = &s->plant;
    e = &s->estimator;
    id = &e->identifying;
    k = &s->controller;
    return all_finite(p->x_empty, 3) && non_negative(p->damping) && positive(p->torque_limit)
           && non_negative(p->torque_lag)
           && isfinite(p->pivot_height) && positive(p->gravity)
           && isfinite(e->w1[0]) && positive(e->w1[1]) && isfinite(e->w2_cos_factor) && isfinite(e->w3[0])
           && positive(e->w3[1]) && positive(e->smoothing_time_constant)
           && positive(id->memory) && positive(id->filter) && positive(id->prior_std[0])
           && positive(id->prior_std[1]) && positive(id->prior_std[2]) && positive(id->noise)
           && isfinite(id->x1_max) && positive(id->x3_min) && positive(id->change_window)
           && positive(id->change_threshold)
           && positive(k->sample_time) && non_negative(k->loop_delay) && non_negative(k->d_filter)
           && positive(k->integrator_limit) ? 0 : -1;
}

/* ------------------------------------------------------------------------------------
 * The paper's estimator (estimator.py: regressor, weights, estimate)
 */

#define REFINE_THRESHOLD GIMBAL_REAL(1e-12)   /* estimator.REFINE_THRESHOLD: A of eq. 14 singular below it */

static bool paper_estimate(gimbal_controller *c, const gimbal_inputs *in, gimbal_real applied, gimbal_real x[3])
{
    const gimbal_real *xe = c->schedule->plant.x_empty;
    gimbal_real n[3], w[3], d[3], e, wn, s0, s1, s2, norm2, k = ZERO;
    bool refined = false;
    int i;
    if (!(isfinite(in->theta_ddot) && FABS(in->theta) <= GIMBAL_REAL(GIMBAL_PI) && isfinite(in->theta_dot)
          && isfinite(in->alpha_dot))) {
        for (i = 0; i < 3; i++)
            x[i] = c->x_estimate[i];
        return false;
    }
    n[0] = SIN(in->theta);
    n[1] = COS(in->theta);
    n[2] = applied - c->schedule->plant.damping * in->alpha_dot;
    w[0] = c->weight[0] * applied;
    w[1] = c->weight[1] * COS(in->theta);
    w[2] = c->weight[2] * applied;
    for (i = 0; i < 3; i++)
        x[i] = xe[i];
    if (!(isfinite(n[0]) && isfinite(n[1]) && isfinite(n[2]) && isfinite(w[0]) && isfinite(w[1]) && isfinite(w[2])))
        return true;    /* the prior: the sample carries no information */
    e = in->theta_ddot - (n[0] * xe[0] + n[1] * xe[1] + n[2] * xe[2]);
    wn = w[0] * n[0] + w[1] * n[1] + w[2] * n[2];
    s0 = w[0] + n[0];
    s1 = w[1] + n[1];
    s2 = w[2] + n[2];
    norm2 = s0 * s0 + s1 * s1 + s2 * s2 + w[0] * w[0] + w[1] * w[1] + w[2] * w[2];   /* |N*|^2 */
    if (FABS(wn) > REFINE_THRESHOLD * norm2) {   /* null-space refinement: dX = w e / (w^T N) */
        refined = true;
        k = e / wn;
    }
    if (!refined) {                                 /* least squares: dX = N e / (N^T N) */
        const gimbal_real nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
        k = nn > ZERO ? e / nn : ZERO;
    }
    for (i = 0; i < 3; i++)
        d[i] = xe[i] + (refined ? w[i] : n[i]) * k;
    if (isfinite(d[0]) && isfinite(d[1]) && isfinite(d[2]))    /* an overflow: the prior */
        for (i = 0; i < 3; i++)
            x[i] = d[i];
    return true;
}

/* ------------------------------------------------------------------------------------
 * The identifying estimator (identifier.py: _solve, _learn, identifier_update)
 */

#define TINY 1e-300   /* the smallest pivot and excitation (identifier.TINY) */

/* R g = u by Cholesky (R = L L^T); whether R was positive definite */
static bool solve(const gimbal_wide r[6], const gimbal_wide u[3], gimbal_wide g[3])
{
    const gimbal_wide d0 = r[0];
    const gimbal_wide l00 = sqrt(wide_max(d0, TINY));
    const gimbal_wide l10 = r[1] / l00, l20 = r[2] / l00;
    const gimbal_wide d1 = r[3] - l10 * l10;
    const gimbal_wide l11 = sqrt(wide_max(d1, TINY));
    const gimbal_wide l21 = (r[4] - l20 * l10) / l11;
    const gimbal_wide d2 = r[5] - l20 * l20 - l21 * l21;
    const gimbal_wide l22 = sqrt(wide_max(d2, TINY));
    const gimbal_wide z0 = u[0] / l00;
    const gimbal_wide z1 = (u[1] - l10 * z0) / l11;
    const gimbal_wide z2 = (u[2] - l20 * z0 - l21 * z1) / l22;
    g[2] = z2 / l22;
    g[1] = (z1 - l21 * g[2]) / l11;
    g[0] = (z0 - l10 * g[1] - l20 * g[2]) / l00;
    return d0 > 0.0 && d1 > 0.0 && d2 > 0.0;
}

/* One sample of the estimator; whether its inputs were usable, and in *restarted whether a
 * value of its state was found not finite and started again. The form is chosen per
 * sample by what is given: direct with theta'' and phi'', filtered without (Python: by
 * what is not None; here NaN is "not given", so a given input is always finite). */
static bool identify(gimbal_controller *c, const gimbal_inputs *in, gimbal_real torque, bool *restarted)
{
    const gimbal_real *xe = c->schedule->plant.x_empty;
    const gimbal_real damping = c->schedule->plant.damping;
    const gimbal_real threshold = c->schedule->estimator.identifying.change_threshold;
    const bool direct = isfinite(in->theta_ddot) && isfinite(in->platform_accel);
    /* the rates within the full scale: readings (false for NaN and inf too) */
    const bool ok = FABS(in->theta) <= GIMBAL_REAL(GIMBAL_PI) && FABS(in->theta_dot) <= GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE)
                    && FABS(in->alpha_dot) <= GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE) && isfinite(torque);
    /* a reading (false for NaN and inf too): the integrated angle stays finite */
    const bool rate_ok = FABS(in->alpha_dot) <= GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE);
    const gimbal_real th = ok ? in->theta : ZERO, om = ok ? in->theta_dot : ZERO;
    const gimbal_real ad = ok ? in->alpha_dot : ZERO, tq = ok ? torque : ZERO;
    /* a stored angle not finite (only in a corrupted state) starts again at theta */
    const bool stored = isfinite(c->id.alpha);
    const bool ready = c->id.alpha_ready && stored;
    const gimbal_real s_alpha = stored ? c->id.alpha : ZERO;
    const gimbal_real integrated = ready ? s_alpha + (rate_ok ? in->alpha_dot : ZERO) * c->dt : th;
    const gimbal_real al = isfinite(in->alpha) ? (ok ? in->alpha : ZERO) : integrated;
    const gimbal_real phid = om - ad;
    const gimbal_real sa = SIN(al), ca = COS(al);
    const gimbal_real k = c->id.k;
    const bool started = c->id.count > 0;
    gimbal_real base[3], f[3], y, filt[GIMBAL_FILTERED], t[3], res, alarm;
    gimbal_wide u[3], v[3], info[6], g[3], q, w;
    const gimbal_wide *r = c->id.info;
    bool learn, finite, changed, learnt, sound, far = false;
    int i;

    base[0] = SIN(th) - k * phid * phid * sa;
    base[1] = COS(th) - k * phid * phid * ca;
    base[2] = tq - damping * ad;
    if (direct) {
        const gimbal_real pa = ok ? in->platform_accel : ZERO;
        y = ok ? in->theta_ddot : ZERO;
        f[0] = base[0] - k * pa * ca;
        f[1] = base[1] + k * pa * sa;
        f[2] = base[2];
        learn = ok;
    } else {   /* the same 1/(tau s + 1)^2 on both sides; the bases at the midpoint of the differences */
        const gimbal_real x5[5] = {om, ad, started ? GIMBAL_REAL(0.5) * (base[0] + c->id.last[0]) : base[0],
                                   started ? GIMBAL_REAL(0.5) * (base[1] + c->id.last[1]) : base[1],
                                   started ? GIMBAL_REAL(0.5) * (base[2] + c->id.last[2]) : base[2]};
        gimbal_real fpdd;
        for (i = 0; i < 5; i++) {
            filt[2 * i] = started ? c->id.filt[2 * i] + c->id.a * (x5[i] - c->id.filt[2 * i]) : x5[i];
            filt[2 * i + 1] = started ? c->id.filt[2 * i + 1] + c->id.a * (filt[2 * i] - c->id.filt[2 * i + 1]) : x5[i];
        }
        y = started ? (filt[1] - c->id.filt[1]) / c->dt : ZERO;                 /* F[theta''] */
        fpdd = y - (started ? (filt[3] - c->id.filt[3]) / c->dt : ZERO);        /* F[phi''] */
        f[0] = filt[5] - k * ca * fpdd;
        f[1] = filt[7] + k * sa * fpdd;
        f[2] = filt[9];
        learn = ok && c->id.count >= c->id.warmup;
    }

    /* _learn: least squares with directional forgetting, in information form (gimbal_wide) */
    for (i = 0; i < 3; i++)
        u[i] = (gimbal_wide)f[i] * (gimbal_wide)c->id.scale[i];
    res = (y - (f[0] * xe[0] + f[1] * xe[1] + f[2] * xe[2])) * c->id.inv_noise
          - (gimbal_real)(u[0] * (gimbal_wide)c->id.t[0] + u[1] * (gimbal_wide)c->id.t[1]
                          + u[2] * (gimbal_wide)c->id.t[2]);
    v[0] = r[0] * u[0] + r[1] * u[1] + r[2] * u[2];     /* R u */
    v[1] = r[1] * u[0] + r[3] * u[1] + r[4] * u[2];
    v[2] = r[2] * u[0] + r[4] * u[1] + r[5] * u[2];
    q = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    w = (gimbal_wide)c->id.forget / wide_max(q, TINY) * (gimbal_wide)(q > TINY);   /* forget along u only */
    info[0] = r[0] - w * v[0] * v[0] + u[0] * u[0];
    info[1] = r[1] - w * v[0] * v[1] + u[0] * u[1];
    info[2] = r[2] - w * v[0] * v[2] + u[0] * u[2];
    info[3] = r[3] - w * v[1] * v[1] + u[1] * u[1];
    info[4] = r[4] - w * v[1] * v[2] + u[1] * u[2];
    info[5] = r[5] - w * v[2] * v[2] + u[2] * u[2];
    finite = solve(info, u, g);
    t[0] = limited(py_min(c->id.t[0] + (gimbal_real)(g[0] * (gimbal_wide)res), c->id.t1_max));
    t[1] = limited(c->id.t[1] + (gimbal_real)(g[1] * (gimbal_wide)res));
    t[2] = limited(py_max(c->id.t[2] + (gimbal_real)(g[2] * (gimbal_wide)res), c->id.t3_min));

    finite = finite && isfinite(res) && all_finite(t, 3);
    for (i = 0; i < 6; i++)
        finite = finite && isfinite(info[i]);
    learn = learn && finite;
    alarm = c->id.alarm + c->id.alarm_a * (res * res - c->id.alarm);
    changed = learn && alarm > threshold;   /* the data left the model: a new load, learnt afresh */
    for (i = 0; i < 3; i++)   /* ... from the prior if the estimate lay beyond the smoothing box */
        far = far || FABS(c->id.t[i]) > GIMBAL_REAL(GIMBAL_ESTIMATE_BOX);
    if (learn) {
        for (i = 0; i < 3; i++)
            c->id.t[i] = t[i];
        for (i = 0; i < 6; i++)
            c->id.info[i] = info[i];
        c->id.alarm = alarm;
    }
    if (changed) {   /* the prior's information, R = I; the estimate is kept (but beyond the box); the
                      * alarm restarts at 0 (not 0 * alarm: NaN after a residual whose square overflowed) */
        for (i = 0; i < 6; i++)
            c->id.info[i] = (i == 0 || i == 3 || i == 5) ? 1.0 : 0.0;
        c->id.alarm = ZERO;
        if (far)   /* an absurd sample's estimate, where no box is: the prior's too */
            for (i = 0; i < 3; i++)
                c->id.t[i] = ZERO;
    }
    if (ok && !direct) {
        for (i = 0; i < GIMBAL_FILTERED; i++)
            c->id.filt[i] = filt[i];
        for (i = 0; i < 3; i++)
            c->id.last[i] = base[i];
    }
    /* a bad sample or a new load restarts the filters, and so does a sample of the direct form,
     * which does not run them (as design/runtime/identifier.py); counted up to warmup only: the
     * count is compared with 0 and warmup alone */
    c->id.count = (ok && !changed && !direct) ? (c->id.count < c->id.warmup ? c->id.count + 1u : c->id.warmup) : 0u;
    c->id.alpha = rate_ok ? integrated : s_alpha;
    c->id.alpha_ready = ready || ok;
    /* a value that is not finite is never kept (none can arise from the inputs; a corrupted state):
     * the estimate starts again at the prior, the filters at the next sample (the angle: above) */
    learnt = isfinite(c->id.alarm) && all_finite(c->id.t, 3);
    for (i = 0; i < 6; i++)
        learnt = learnt && isfinite(c->id.info[i]);
    if (!learnt) {
        for (i = 0; i < 3; i++)
            c->id.t[i] = ZERO;
        for (i = 0; i < 6; i++)
            c->id.info[i] = (i == 0 || i == 3 || i == 5) ? 1.0 : 0.0;
        c->id.alarm = ZERO;
    }
    sound = learnt && stored && all_finite(c->id.filt, GIMBAL_FILTERED) && all_finite(c->id.last, 3);
    if (!sound) {
        for (i = 0; i < GIMBAL_FILTERED; i++)
            c->id.filt[i] = ZERO;
        for (i = 0; i < 3; i++)
            c->id.last[i] = ZERO;
        c->id.count = 0u;
    }
    *restarted = !sound;
    return ok;
}

/* ------------------------------------------------------------------------------------
 * PID (pid.py: pid_update): derivative on the measured rate, integrator in torque units,
 * conditional integration, output clamp; a non-finite measurement changes nothing but
 * held_samples (AdaptiveController.step)
 */

static gimbal_real pid_update(gimbal_controller *c, gimbal_real theta, gimbal_real rate)
{
    const gimbal_real limit = c->schedule->controller.integrator_limit;
    const gimbal_real out_limit = c->schedule->plant.torque_limit;
    const gimbal_real kp = c->gains[GIMBAL_KP], ki = c->gains[GIMBAL_KI], kd = c->gains[GIMBAL_KD];
    bool ok = FABS(theta) <= GIMBAL_REAL(GIMBAL_PI) && isfinite(rate);   /* an angle beyond pi is no reading */
    /* the rate within the gyro's full scale, as a gyro clips it (controller.gyro_rate) */
    const gimbal_real th = ok ? theta : ZERO;
    const gimbal_real om = ok ? py_min(py_max(rate, -GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE)),
                                       GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE)) : ZERO;
    const gimbal_real rate_f = c->pid.started ? c->pid.rate_f + c->pid.alpha * (om - c->pid.rate_f) : om;
    const gimbal_real e = ZERO - th;
    const gimbal_real p = kp * e;
    const gimbal_real d = -kd * rate_f;
    gimbal_real grown = py_min(py_max(c->pid.integral + ki * e * c->dt, -limit), limit);
    const gimbal_real unclamped = p + grown + d;
    gimbal_real u;
    ok = ok && isfinite(unclamped);
    if (FABS(unclamped) > out_limit && FABS(grown) > FABS(c->pid.integral))
        grown = c->pid.integral;   /* while saturated the integrator may shrink, not grow */
    u = p + grown + d;
    if (ok) {
        c->pid.integral = grown;
        c->pid.rate_f = rate_f;
        c->torque = py_min(py_max(u, -out_limit), out_limit);
        c->saturated = FABS(u) > out_limit;
    }
    c->pid.started = c->pid.started || ok;
    c->held_samples = ok ? 0u : c->held_samples < UINT32_MAX ? c->held_samples + 1u : UINT32_MAX;
    return c->torque;
}

/* ------------------------------------------------------------------------------------
 * The adaptive controller (controller.py: AdaptiveController)
 */

/* A refused controller: enabled false, no schedule, every readable field 0. */
static const gimbal_controller refused;

/* identifier.filter_constants: each first-order stage's a and the warm-up count of a filtered form whose
 * stages have the time constant tau (s) at the sample time dt; false (nothing set) when the count
 * overflows */
static bool filter_constants(gimbal_controller *c, double tau, gimbal_real dt)
{
    const double warmup = ceil((double)GIMBAL_WARMUP_TAUS * tau / (double)dt);
    if (!(warmup < (double)UINT32_MAX))
        return false;
    c->id.a = dt / ((gimbal_real)tau + dt);
    c->id.warmup = (uint32_t)warmup + 1u;
    return true;
}

int gimbal_controller_init_estimator(gimbal_controller *c, const gimbal_schedule *s, gimbal_real sample_time,
                                     gimbal_estimator estimator)
{
    const gimbal_identifying *id;
    const gimbal_real dt = sample_time;
    double design;
    int i;
    if (c == NULL)
        return -1;
    *c = refused;
    if (gimbal_schedule_check(s) != 0 || !(estimator == GIMBAL_ESTIMATOR_IDENTIFYING
                                           || estimator == GIMBAL_ESTIMATOR_PAPER))
        return -1;
    /* controller._check, in double in both builds: 0.001f is 1.00000005e-3 */
    design = (double)s->controller.sample_time;
    if (!((double)dt >= design / (double)GIMBAL_PERIOD_DIVISOR
          && (double)dt <= design * (1.0 + GIMBAL_SAMPLE_TIME_TOLERANCE)))   /* false for NaN */
        return -1;
    id = &s->estimator.identifying;
    if (!filter_constants(c, (double)id->filter, dt))   /* a filter so slow its warm-up count overflows */
        return -1;
    c->schedule = s;
    c->estimator = estimator;
    c->enabled = true;
    c->dt = dt;
    c->smooth = dt / (s->estimator.smoothing_time_constant + dt);
    for (i = 0; i < 3; i++) {   /* controller._estimate_box */
        c->x_low[i] = s->plant.x_empty[i] - GIMBAL_REAL(GIMBAL_ESTIMATE_BOX) * id->prior_std[i];
        c->x_high[i] = s->plant.x_empty[i] + GIMBAL_REAL(GIMBAL_ESTIMATE_BOX) * id->prior_std[i];
    }
    c->weight[0] = s->estimator.w1[0] / s->estimator.w1[1];
    c->weight[1] = s->estimator.w2_cos_factor;
    c->weight[2] = s->estimator.w3[0] / s->estimator.w3[1];
    c->pid.alpha = dt / (s->controller.d_filter + dt);
    /* controller_constants: the torque model's step, in double in both builds as Python's */
    c->torque_step = s->plant.torque_lag > ZERO ? (gimbal_real)(-expm1(-(double)dt / (double)s->plant.torque_lag))
                                                : ONE;
    /* identifier_constants */
    c->id.forget = dt / id->memory;
    c->id.k = s->plant.pivot_height / s->plant.gravity;
    for (i = 0; i < 3; i++)
        c->id.scale[i] = id->prior_std[i] / id->noise;
    c->id.inv_noise = ONE / id->noise;
    c->id.t1_max = (id->x1_max - s->plant.x_empty[0]) / id->prior_std[0];
    c->id.t3_min = (id->x3_min - s->plant.x_empty[2]) / id->prior_std[2];
    c->id.alarm_a = dt / (id->change_window + dt);
    gimbal_controller_reset(c);
    return 0;
}

int gimbal_controller_init(gimbal_controller *c, const gimbal_schedule *s, gimbal_real sample_time)
{
    return gimbal_controller_init_estimator(c, s, sample_time, GIMBAL_ESTIMATOR_IDENTIFYING);
}

void gimbal_controller_reset(gimbal_controller *c)
{
    const gimbal_real *xe;
    int i;
    if (c == NULL || !c->enabled)
        return;
    xe = c->schedule->plant.x_empty;
    for (i = 0; i < 3; i++) {
        c->x_estimate[i] = c->x_filtered[i] = xe[i];
        c->id.t[i] = c->id.last[i] = ZERO;
    }
    for (i = 0; i < 6; i++)
        c->id.info[i] = (i == 0 || i == 3 || i == 5) ? 1.0 : 0.0;
    for (i = 0; i < GIMBAL_FILTERED; i++)
        c->id.filt[i] = ZERO;
    c->id.count = 0u;
    c->id.alpha = c->id.alarm = ZERO;
    c->id.alpha_ready = false;
    c->pid.integral = c->pid.rate_f = ZERO;
    c->pid.started = false;
    c->torque = c->torque_model = ZERO;
    c->held_samples = c->nonfinite_resets = 0u;
    c->saturated = c->clamped = false;
    c->gains[0] = c->gains[1] = c->gains[2] = ZERO;
    (void)gimbal_gains(c->schedule, xe[1], xe[2], c->gains);
}

static bool schedule_step(gimbal_controller *c, const gimbal_real x[3], bool ok);

/* controller.sound_output: a PID state or torque model that is not finite (a corrupted state; the
 * kernels never leave one) starts again at 0, as at reset; whether it did */
static bool sound_output(gimbal_controller *c)
{
    if (isfinite(c->torque_model) && isfinite(c->pid.integral) && isfinite(c->pid.rate_f) && isfinite(c->torque))
        return false;
    c->pid.integral = c->pid.rate_f = ZERO;
    c->torque = c->torque_model = ZERO;
    c->saturated = c->pid.started = false;
    return true;
}

/* nonfinite_resets: one more for a sample at which a state started again, up to UINT32_MAX */
static void count_reset(gimbal_controller *c, bool restarted)
{
    if (restarted && c->nonfinite_resets < UINT32_MAX)
        c->nonfinite_resets++;
}

/* controller.torque_model: the measured torque if it is a reading (finite, within
 * GIMBAL_TORQUE_FULL_SCALE torque limits), else the commands through the motor's lag */
static gimbal_real torque_model(gimbal_controller *c, gimbal_real measured)
{
    const gimbal_real full_scale = GIMBAL_REAL(GIMBAL_TORQUE_FULL_SCALE) * c->schedule->plant.torque_limit;
    c->torque_model = isfinite(measured) && FABS(measured) <= full_scale
                      ? measured : c->torque_model + c->torque_step * (c->torque - c->torque_model);
    return c->torque_model;
}

gimbal_real gimbal_controller_step(gimbal_controller *c, const gimbal_inputs *in)
{
    gimbal_real applied, x[3];
    bool ok, restarted;
    int i;
    if (c == NULL || in == NULL || !c->enabled)
        return ZERO;
    restarted = sound_output(c);
    applied = torque_model(c, in->torque);
    if (c->estimator == GIMBAL_ESTIMATOR_IDENTIFYING) {
        bool again;
        ok = identify(c, in, applied, &again);
        restarted = restarted || again;
        for (i = 0; i < 3; i++)   /* identifier_estimate */
            x[i] = c->schedule->plant.x_empty[i] + c->schedule->estimator.identifying.prior_std[i] * c->id.t[i];
    } else {
        ok = paper_estimate(c, in, applied, x);
    }
    restarted = schedule_step(c, x, ok) || restarted;
    count_reset(c, restarted);
    return pid_update(c, in->theta, in->theta_dot);
}

/* controller.py: the smoothing filter (smooth_step) on a usable estimate and the gains at the
 * filtered X; whether the filter was found not finite and started again */
static bool schedule_step(gimbal_controller *c, const gimbal_real x[3], bool ok)
{
    bool finite = true;
    int i;
    for (i = 0; i < 3; i++)
        c->x_estimate[i] = x[i];
    ok = ok && isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]);
    if (ok)   /* the smoothing filter on the estimate kept inside the box */
        for (i = 0; i < 3; i++) {
            const gimbal_real fed = py_min(py_max(x[i], c->x_low[i]), c->x_high[i]);
            c->x_filtered[i] = c->x_filtered[i] + c->smooth * (fed - c->x_filtered[i]);
        }
    /* a filtered X that is not finite (a box too wide for the arithmetic, a corrupted state)
     * starts again at the empty box, so the gains are always looked up at a finite X */
    finite = finite && all_finite(c->x_filtered, 3);
    if (!finite)
        for (i = 0; i < 3; i++)
            c->x_filtered[i] = c->schedule->plant.x_empty[i];
    if (ok)
        c->clamped = gimbal_gains(c->schedule, c->x_filtered[1], c->x_filtered[2], c->gains) == 1;
    return !finite;
}

void gimbal_controller_step_many(gimbal_controller *c, size_t n, const gimbal_inputs *in, gimbal_real *out)
{
    size_t k;
    if (c == NULL || in == NULL || out == NULL)
        return;
    for (k = 0; k < n; k++)
        out[k] = gimbal_controller_step(&c[k], &in[k]);
}

/* ------------------------------------------------------------------------------------
 * Both axes of one gimbal (pair.py: pair_regressor, _solve, _learn, pair_update, GimbalController)
 */

#define PAIR_INFO (GIMBAL_PAIR_N * (GIMBAL_PAIR_N + 1) / 2)
#define PAIR_BASES (GIMBAL_PAIR_N - 1)
#define PAIR_INPUTS 11          /* the pair regressor's inputs */

static const gimbal_real product_spread[2] = {GIMBAL_REAL(0.0), GIMBAL_REAL(0.1)};   /* pair.PRODUCT_SPREAD */

/* pair._packed: R[i][j], i <= j, in the packed upper triangle */
static int packed(int i, int j)
{
    return i * GIMBAL_PAIR_N - i * (i - 1) / 2 + (j - i);
}

/* pair._solve: R g = u by Cholesky; whether R was positive definite */
static bool pair_solve(const gimbal_wide info[PAIR_INFO], const gimbal_wide u[GIMBAL_PAIR_N],
                       gimbal_wide g[GIMBAL_PAIR_N])
{
    gimbal_wide low[GIMBAL_PAIR_N][GIMBAL_PAIR_N], z[GIMBAL_PAIR_N], acc;
    bool definite = true;
    int i, j, m;
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        for (j = 0; j <= i; j++) {
            acc = info[packed(j, i)];
            for (m = 0; m < j; m++)
                acc = acc - low[i][m] * low[j][m];
            if (i == j) {
                definite = definite && acc > 0.0;
                low[i][i] = sqrt(wide_max(acc, TINY));
            } else {
                low[i][j] = acc / low[j][j];
            }
        }
    for (i = 0; i < GIMBAL_PAIR_N; i++) {
        acc = u[i];
        for (m = 0; m < i; m++)
            acc = acc - low[i][m] * z[m];
        z[i] = acc / low[i][i];
    }
    for (i = GIMBAL_PAIR_N - 1; i >= 0; i--) {
        acc = z[i];
        for (m = i + 1; m < GIMBAL_PAIR_N; m++)
            acc = acc - low[m][i] * g[m];
        g[i] = acc / low[i][i];
    }
    return definite;
}

/* pair.pair_regressor: each axis's bases (c1, c2, c4, c5), derivative coefficients and the rates whose
 * filtered derivatives they multiply (the axis's own first; the products of the robot's rates with the
 * encoders' sines and cosines for c1 and c2; the box's yaw rate last); in[]: theta_p, theta_r, alpha_p,
 * alpha_r, alpha_dot_p, alpha_dot_r, gyro x, gyro y, wx, wy, wz */
static void pair_regressor(const gimbal_real in[PAIR_INPUTS], gimbal_real k, gimbal_real bases[2][PAIR_BASES],
                           gimbal_real coef[2][PAIR_BASES][GIMBAL_PAIR_RATES - 1],
                           gimbal_real rates[2][GIMBAL_PAIR_RATES])
{
    const gimbal_real sp = SIN(in[0]), cp = COS(in[0]), sr = SIN(in[1]), cr = COS(in[1]);
    const gimbal_real ub[3] = {-sp, cp * sr, cp * cr};
    const gimbal_real ca = COS(in[2]), sa = SIN(in[2]), cb = COS(in[3]), sb = SIN(in[3]);
    const gimbal_real ap_ = in[4], ar = in[5];
    const gimbal_real wx = in[8], wy = in[9], wz = in[10];
    const gimbal_real ap[3] = {k * wx * wz, k * wy * wz, -k * (wx * wx + wy * wy)};
    const gimbal_real ao[3] = {ca * ap[0] - sa * ap[2], ap[1], sa * ap[0] + ca * ap[2]};
    const gimbal_real ab[3] = {ao[0], cb * ao[1] + sb * ao[2], -sb * ao[1] + cb * ao[2]};
    const gimbal_real uo[3] = {ub[0], cb * ub[1] - sb * ub[2], sb * ub[1] + cb * ub[2]};
    const gimbal_real oz = sa * wx + ca * wz;
    const gimbal_real gz = -sb * (wy + ap_) + cb * oz;
    const gimbal_real gx = in[6], gy = in[7];
    int a, i, m;
    for (a = 0; a < 2; a++) {
        for (i = 0; i < PAIR_BASES; i++)
            for (m = 0; m < GIMBAL_PAIR_RATES - 1; m++)
                coef[a][i][m] = ZERO;
        coef[a][0][0] = coef[a][1][1] = ONE;
        rates[a][3] = gx;
        rates[a][4] = gy;
        rates[a][5] = gz;
    }
    bases[0][0] = -(uo[0] + ao[0]) - k * sa * ap_ * wy;
    bases[0][1] = uo[2] + ao[2] - k * ca * ap_ * wy;
    bases[0][2] = -(cb * gz * gy - sb * (gx * gx - gy * gy));
    bases[0][3] = -(-cb * gx * gy - sb * gx * gz);
    coef[0][2][2] = -cb;
    coef[0][3][3] = sb;
    coef[0][3][4] = -cb;
    rates[0][0] = wy + ap_;
    rates[0][1] = -k * ca * wy;
    rates[0][2] = k * sa * wy;
    bases[1][0] = ub[1] + ab[1] - k * (sb * ar * wx + (cb * sa * ar + sb * ca * ap_) * wy);
    bases[1][1] = ub[2] + ab[2] - k * (cb * ar * wx + (cb * ca * ap_ - sb * sa * ar) * wy);
    bases[1][2] = gz * gx;
    bases[1][3] = -gx * gy;
    coef[1][2][3] = -ONE;
    coef[1][3][4] = -ONE;
    rates[1][0] = gx;
    rates[1][1] = k * (-cb * wx + sb * sa * wy);
    rates[1][2] = k * (sb * wx + cb * sa * wy);
}

/* pair.pair_update: one sample of one axis's pair estimator (the identifier's filtered form);
 * whether a value of its state was found not finite and started again */
static bool pair_update(gimbal_pair_estimator *s, const gimbal_controller *c, gimbal_real spread,
                        const gimbal_real rates[GIMBAL_PAIR_RATES], const gimbal_real bases[PAIR_BASES],
                        const gimbal_real coef[PAIR_BASES][GIMBAL_PAIR_RATES - 1], gimbal_real torque,
                        gimbal_real alpha_dot, bool ok)
{
    const gimbal_real *xe = c->schedule->plant.x_empty;
    const gimbal_real threshold = c->schedule->estimator.identifying.change_threshold;
    const bool started = s->count > 0, warm = s->count >= c->id.warmup;
    static const int rows[PAIR_BASES] = {0, 1, 3, 4};
    gimbal_real b[GIMBAL_PAIR_N], x[GIMBAL_PAIR_RATES + GIMBAL_PAIR_N], filt[2 * (GIMBAL_PAIR_RATES + GIMBAL_PAIR_N)];
    gimbal_real d[GIMBAL_PAIR_RATES], f[GIMBAL_PAIR_N], t[GIMBAL_PAIR_N], prior[GIMBAL_PAIR_N], sc[GIMBAL_PAIR_N];
    gimbal_real res, alarm;
    gimbal_wide u[GIMBAL_PAIR_N], v[GIMBAL_PAIR_N], info[PAIR_INFO], g[GIMBAL_PAIR_N], q, w;
    bool definite, finite, learn, changed, learnt, sound;
    int i, j, m;

    b[0] = ok ? bases[0] : ZERO;
    b[1] = ok ? bases[1] : ZERO;
    b[2] = (ok ? torque : ZERO) - c->schedule->plant.damping * (ok ? alpha_dot : ZERO);
    b[3] = ok ? bases[2] : ZERO;
    b[4] = ok ? bases[3] : ZERO;
    for (j = 0; j < GIMBAL_PAIR_RATES; j++)
        x[j] = ok ? rates[j] : ZERO;
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        x[GIMBAL_PAIR_RATES + i] = started ? GIMBAL_REAL(0.5) * (b[i] + s->last[i]) : b[i];
    for (j = 0; j < GIMBAL_PAIR_RATES + GIMBAL_PAIR_N; j++) {   /* identifier._lowpass2 */
        filt[2 * j] = started ? s->filt[2 * j] + c->id.a * (x[j] - s->filt[2 * j]) : x[j];
        filt[2 * j + 1] = started ? s->filt[2 * j + 1] + c->id.a * (filt[2 * j] - s->filt[2 * j + 1]) : x[j];
    }
    for (j = 0; j < GIMBAL_PAIR_RATES; j++)
        d[j] = started ? (filt[2 * j + 1] - s->filt[2 * j + 1]) / c->dt : ZERO;
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        f[i] = filt[2 * (GIMBAL_PAIR_RATES + i) + 1];
    for (i = 0; i < PAIR_BASES; i++)
        for (m = 0; m < GIMBAL_PAIR_RATES - 1; m++)
            f[rows[i]] = f[rows[i]] + (ok ? coef[i][m] : ZERO) * d[1 + m];

    /* pair._learn */
    for (i = 0; i < 3; i++) {
        sc[i] = c->id.scale[i];
        prior[i] = xe[i];
    }
    for (i = 3; i < GIMBAL_PAIR_N; i++) {
        sc[i] = spread * c->id.inv_noise;
        prior[i] = ZERO;
    }
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        u[i] = (gimbal_wide)f[i] * (gimbal_wide)sc[i];
    res = d[0];
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        res = res - f[i] * prior[i];
    res = res * c->id.inv_noise;
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        res = res - (gimbal_real)(u[i] * (gimbal_wide)s->t[i]);
    for (i = 0; i < GIMBAL_PAIR_N; i++) {
        v[i] = s->info[packed(0, i)] * u[0];
        for (j = 1; j < GIMBAL_PAIR_N; j++)
            v[i] = v[i] + s->info[i <= j ? packed(i, j) : packed(j, i)] * u[j];
    }
    q = u[0] * v[0];
    for (i = 1; i < GIMBAL_PAIR_N; i++)
        q = q + u[i] * v[i];
    w = (gimbal_wide)c->id.forget / wide_max(q, TINY) * (gimbal_wide)(q > TINY);
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        for (j = i; j < GIMBAL_PAIR_N; j++)
            info[packed(i, j)] = s->info[packed(i, j)] - w * v[i] * v[j] + u[i] * u[j];
    definite = pair_solve(info, u, g);
    for (i = 0; i < GIMBAL_PAIR_N; i++)
        t[i] = s->t[i] + (gimbal_real)(g[i] * (gimbal_wide)res);
    t[0] = py_min(t[0], c->id.t1_max);
    t[2] = py_max(t[2], c->id.t3_min);

    finite = definite && isfinite(res) && all_finite(t, GIMBAL_PAIR_N);
    for (i = 0; i < PAIR_INFO; i++)
        finite = finite && isfinite(info[i]);
    learn = ok && s->count >= c->id.warmup && finite;
    alarm = s->alarm + c->id.alarm_a * (res * res - s->alarm);
    changed = learn && alarm > threshold;
    if (learn) {
        for (i = 0; i < GIMBAL_PAIR_N; i++)
            s->t[i] = t[i];
        for (i = 0; i < PAIR_INFO; i++)
            s->info[i] = info[i];
        s->alarm = alarm;
    }
    if (changed) {   /* a new load, learnt afresh: the prior's information, the alarm at 0 */
        for (i = 0; i < GIMBAL_PAIR_N; i++)
            for (j = i; j < GIMBAL_PAIR_N; j++)
                s->info[packed(i, j)] = i == j ? 1.0 : 0.0;
        s->alarm = ZERO;
    }
    if (ok) {
        for (i = 0; i < 2 * (GIMBAL_PAIR_RATES + GIMBAL_PAIR_N); i++)
            s->filt[i] = filt[i];
        for (i = 0; i < GIMBAL_PAIR_N; i++)
            s->last[i] = b[i];
    }
    s->count = (ok && !changed) ? (s->count < c->id.warmup ? s->count + 1u : c->id.warmup) : 0u;
    /* nothing that is not finite is kept (a corrupted state): the estimate starts again at the
     * prior, the filters at the next sample */
    learnt = isfinite(s->alarm) && all_finite(s->t, GIMBAL_PAIR_N);
    for (i = 0; i < PAIR_INFO; i++)
        learnt = learnt && isfinite(s->info[i]);
    if (!learnt) {
        for (i = 0; i < GIMBAL_PAIR_N; i++)
            for (j = i; j < GIMBAL_PAIR_N; j++)
                s->info[packed(i, j)] = i == j ? 1.0 : 0.0;
        for (i = 0; i < GIMBAL_PAIR_N; i++)
            s->t[i] = ZERO;
        s->alarm = ZERO;
    }
    sound = learnt && all_finite(s->filt, 2 * (GIMBAL_PAIR_RATES + GIMBAL_PAIR_N))
            && all_finite(s->last, GIMBAL_PAIR_N);
    if (!sound) {
        for (i = 0; i < 2 * (GIMBAL_PAIR_RATES + GIMBAL_PAIR_N); i++)
            s->filt[i] = ZERO;
        for (i = 0; i < GIMBAL_PAIR_N; i++)
            s->last[i] = ZERO;
        s->count = 0u;
    }
    s->products = spread * s->t[3] * f[3];
    for (i = 4; i < GIMBAL_PAIR_N; i++)
        s->products = s->products + spread * s->t[i] * f[i];
    if (!(ok && warm && sound && isfinite(s->products)))
        s->products = ZERO;
    return !sound;
}

static void pair_estimator_reset(gimbal_pair_estimator *s)
{
    int i, j;
    for (i = 0; i < GIMBAL_PAIR_N; i++) {
        s->t[i] = s->last[i] = ZERO;
        for (j = i; j < GIMBAL_PAIR_N; j++)
            s->info[packed(i, j)] = i == j ? 1.0 : 0.0;
    }
    for (i = 0; i < 2 * (GIMBAL_PAIR_RATES + GIMBAL_PAIR_N); i++)
        s->filt[i] = ZERO;
    s->count = 0u;
    s->alarm = s->products = ZERO;
}

/* pair.feedforward: the torque that cancels what the products of inertia add to the joint's
 * acceleration, -products / X3, within GIMBAL_PAIR_FEEDFORWARD_SHARE of the torque limit */
static gimbal_real feedforward(gimbal_real products, gimbal_real x3, gimbal_real limit)
{
    const gimbal_real bound = GIMBAL_REAL(GIMBAL_PAIR_FEEDFORWARD_SHARE) * limit, v = -products / x3;
    return isfinite(v) ? py_min(py_max(v, -bound), bound) : ZERO;
}

static const gimbal_pair refused_pair;

/* whether the schedule is the named axis's (its "axis" string) */
static bool is_axis(const gimbal_schedule *s, const char *name)
{
    size_t i = 0;
    if (s == NULL || s->axis == NULL)
        return false;
    while (name[i] != '\0' && s->axis[i] == name[i])
        i++;
    return name[i] == '\0' && s->axis[i] == '\0';
}

int gimbal_pair_init(gimbal_pair *p, const gimbal_schedule *pitch, const gimbal_schedule *roll,
                     gimbal_real sample_time)
{
    int a;
    if (p == NULL)
        return -1;
    *p = refused_pair;
    if (!is_axis(pitch, "pitch") || !is_axis(roll, "roll")
        || gimbal_controller_init(&p->axis[0], pitch, sample_time) != 0
        || gimbal_controller_init(&p->axis[1], roll, sample_time) != 0
        || !(pitch->plant.pivot_height == roll->plant.pivot_height && pitch->plant.gravity == roll->plant.gravity)) {
        *p = refused_pair;
        return -1;
    }
    for (a = 0; a < 2; a++)   /* pair._pair_constants: the pair's filter in each axis's identifier */
        (void)filter_constants(&p->axis[a], GIMBAL_PAIR_FILTER, p->axis[a].dt);
    p->k = pitch->plant.pivot_height / pitch->plant.gravity;
    p->spread[0] = product_spread[0];
    p->spread[1] = product_spread[1];
    p->enabled = true;
    gimbal_pair_reset(p);
    return 0;
}

void gimbal_pair_reset(gimbal_pair *p)
{
    int a;
    if (p == NULL || !p->enabled)
        return;
    for (a = 0; a < 2; a++) {
        gimbal_controller_reset(&p->axis[a]);
        pair_estimator_reset(&p->est[a]);
    }
}

void gimbal_pair_step(gimbal_pair *p, const gimbal_pair_inputs *in, gimbal_real out[2])
{
    gimbal_real reg_in[PAIR_INPUTS], bases[2][PAIR_BASES], coef[2][PAIR_BASES][GIMBAL_PAIR_RATES - 1];
    gimbal_real rates[2][GIMBAL_PAIR_RATES], x[3];
    bool ok = true;
    int a, i;
    if (out == NULL)
        return;
    out[0] = out[1] = ZERO;
    if (p == NULL || in == NULL || !p->enabled)
        return;
    for (i = 0; i < 3; i++)
        ok = ok && isfinite(in->robot_rate[i]);
    for (i = 0; i < 2; i++)
        ok = ok && isfinite(in->theta[i]) && isfinite(in->theta_dot[i]) && isfinite(in->alpha[i])
             && isfinite(in->alpha_dot[i]);
    for (i = 0; i < 3; i++)   /* physically possible readings only (pair.RATE_FULL_SCALE) */
        ok = ok && FABS(in->robot_rate[i]) <= GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE);
    for (i = 0; i < 2; i++)
        ok = ok && FABS(in->theta_dot[i]) <= GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE)
             && FABS(in->alpha_dot[i]) <= GIMBAL_REAL(GIMBAL_RATE_FULL_SCALE);
    for (i = 0; i < 2; i++)
        ok = ok && FABS(in->theta[i]) <= GIMBAL_REAL(GIMBAL_PI) && FABS(in->alpha[i]) <= GIMBAL_REAL(GIMBAL_PI);
    reg_in[0] = in->theta[0];
    reg_in[1] = in->theta[1];
    reg_in[2] = in->alpha[0];
    reg_in[3] = in->alpha[1];
    reg_in[4] = in->alpha_dot[0];
    reg_in[5] = in->alpha_dot[1];
    reg_in[6] = in->theta_dot[1];   /* the box gyro's x */
    reg_in[7] = in->theta_dot[0];   /* and y */
    for (i = 0; i < 3; i++)
        reg_in[8 + i] = in->robot_rate[i];
    for (i = 0; i < PAIR_INPUTS; i++)
        reg_in[i] = ok ? reg_in[i] : ZERO;
    pair_regressor(reg_in, p->k, bases, coef, rates);
    for (a = 0; a < 2; a++) {
        gimbal_controller *c = &p->axis[a];
        bool restarted = sound_output(c), again;
        const gimbal_real applied = torque_model(c, in->torque[a]);
        again = pair_update(&p->est[a], c, p->spread[a], rates[a], bases[a],
                            (const gimbal_real (*)[GIMBAL_PAIR_RATES - 1])coef[a], applied, in->alpha_dot[a],
                            ok && isfinite(applied));
        restarted = restarted || again;
        for (i = 0; i < 3; i++)   /* pair_estimate */
            x[i] = c->schedule->plant.x_empty[i] + c->schedule->estimator.identifying.prior_std[i] * p->est[a].t[i];
        restarted = schedule_step(c, x, ok) || restarted;
        count_reset(c, restarted);
        out[a] = pid_update(c, in->theta[a], in->theta_dot[a]);
        if (c->held_samples == 0u) {   /* a sample the PID holds holds the command, feed-forward and all */
            const gimbal_real limit = c->schedule->plant.torque_limit;
            out[a] = py_min(py_max(out[a] + feedforward(p->est[a].products, x[2], limit), -limit), limit);
            c->torque = out[a];
        }
    }
}
