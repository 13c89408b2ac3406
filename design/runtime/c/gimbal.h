/*
 * gimbal.h: the adaptive PID controller of one gimbal axis (Sim & Jin 2022), C99.
 *
 * The C port of the Python runtime design/runtime/: estimator -> smoothing filter -> gain
 * scheduler -> anti-windup PID, with the same arithmetic in the same order, so that in
 * double precision it gives the Python runtime's numbers (tests/test_c_runtime.py proves
 * it). The surfaces and settings of an axis are compiled in from a generated header,
 * surfaces/<axis>.h (`python -m design export-c`, run by `make surfaces`), which holds one
 * `static const gimbal_schedule gimbal_schedule_<axis>` and its tables: include each such
 * header in one .c file only (every file that includes it gets its own copy of the
 * tables, some 2 KB each in double).
 *
 *     #include "gimbal.h"
 *     #include "pitch.h"
 *
 *     static gimbal_controller pitch;                  // the caller owns the state
 *     if (gimbal_controller_init(&pitch, &gimbal_schedule_pitch, GIMBAL_REAL(0.001)) != 0)
 *         ...refused (a bad sample time or schedule): it would command 0 N m
 *     ...every 1 ms:
 *     gimbal_inputs in = {theta, theta_dot, GIMBAL_NOT_GIVEN, alpha_dot,
 *                         torque, alpha, GIMBAL_NOT_GIVEN};
 *     gimbal_real command = gimbal_controller_step(&pitch, &in);   // N m
 *     if (pitch.held_samples > 50)
 *         ...no usable IMU sample for 50 ms: fail safe
 *
 * Units are SI, angles in radians. Signs (the paper's and the simulator's): theta is the
 * box's tilt in the world, positive in the direction a positive motor torque drives it;
 * the set point is level (theta = 0), the error is 0 - theta; phi is the robot's (the
 * platform's) angle about the same axis and alpha = theta - phi the encoder's angle.
 *
 * Assumptions: IEEE 754 binary64 (double) or binary32 (float, GIMBAL_FLOAT32) arithmetic
 * evaluated in the type itself (FLT_EVAL_METHOD 0: SSE, ARM VFP, not the x87), the step
 * called at a fixed period, the one given to gimbal_controller_init. For results equal
 * to the Python runtime's to the last bit compile without contraction into fused
 * multiply-adds (gcc/clang -ffp-contract=off); with it they differ in the last bits only.
 * Never with -ffast-math or -ffinite-math-only: they make isfinite() always true, and the
 * handling of lost, non-finite and overflowing values rests on it (gimbal.c refuses them).
 *
 * Pointers: every pointer given to these functions must point to a valid object (a
 * schedule gimbal_schedule_check accepts, as every generated one is; a controller that
 * gimbal_controller_init* has initialised). This is a precondition, not checked, but for
 * NULL: init returns -1, gimbal_gains -1, gimbal_controller_step 0 N m, and reset and
 * step_many do nothing.
 *
 * No allocation, no global or static mutable state, nothing beyond <math.h>,
 * <stdint.h>, <stddef.h>, <stdbool.h>: every controller is a struct the caller owns, and
 * any number of them may run side by side (several axes, or gimbal_controller_step_many).
 */
#ifndef GIMBAL_H
#define GIMBAL_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#ifdef GIMBAL_FLOAT32
typedef float gimbal_real;
#else
typedef double gimbal_real;
#endif

/* The identifying estimator's information matrix and its Cholesky solve are double in both
 * builds. Its entries reach 1e7 along the direction the box's motion excites, and in float
 * the directions of little information drown in rounding: all in float, the command
 * strayed up to 8e-3 of the torque limit from the double runtime's (roll, gyro only, 3 kg
 * offset, Table 2), against 8e-6 with these in double (tests/test_c_runtime.py). Without
 * a double FPU this costs some 100 software double operations per step. */
typedef double gimbal_wide;

/* A constant in the runtime's precision (the generated headers write every number so). */
#define GIMBAL_REAL(x) ((gimbal_real)(x))
/* An input that is not measured (gimbal_inputs): NaN. */
#define GIMBAL_NOT_GIVEN ((gimbal_real)NAN)

/* The highest power of x or y in a polyIJ model (I, J <= 9). */
#define GIMBAL_MAX_DEGREE 9u

/* The estimate fed to the smoothing filter is kept inside x_empty +- GIMBAL_ESTIMATE_BOX
 * spreads (the identifying settings' prior_std), far beyond any box the gimbal can carry
 * (Table 2's estimates stay within 1.4 spreads) but finite: an absurd acceleration
 * (+-1e308) cannot drive the filtered X, and the gains, to infinity or NaN. */
#define GIMBAL_ESTIMATE_BOX 10

/* The controller period: at most the schedule's controller.sample_time (1 + this), so that a float
 * 0.001f (1.00000005e-3 s) is the design's 1 ms, ... */
#define GIMBAL_SAMPLE_TIME_TOLERANCE 1e-6
/* ... and at least the schedule's controller.sample_time / this. */
#define GIMBAL_PERIOD_DIVISOR 1000
/* A measured torque beyond this many torque limits is no reading of the motor (its commands never
 * exceed the limit; ten leave room for any sensor's error): it reads as not measured, the torque
 * modelled (controller.TORQUE_FULL_SCALE). */
#define GIMBAL_TORQUE_FULL_SCALE 10
/* The identifying estimator's filtered form learns after this many filter time constants. */
#define GIMBAL_WARMUP_TAUS 5
/* rad/s (2000 deg/s, a MEMS gyro's largest range): a rate beyond it is no reading. A sample with a
 * theta_dot or alpha_dot beyond it teaches the estimators nothing, and the encoder angle is
 * integrated from an alpha_dot within it only (identifier.RATE_FULL_SCALE). */
#define GIMBAL_RATE_FULL_SCALE 35.0
/* The identifying estimator's normalised estimate (X - x_empty) / prior_std is kept within +- this
 * many spreads: ten times GIMBAL_ESTIMATE_BOX, never reached by a box, but a bound it comes back
 * from in a few updates after an absurd acceleration (identifier.ESTIMATE_LIMIT). */
#define GIMBAL_ESTIMATE_LIMIT 100
/* The one-axis identifying estimator's filtered form: 5 signals (gyro, encoder rate, three regressor
 * bases), each through 2 filter stages. */
#define GIMBAL_FILTERED 10

/* ------------------------------------------------------------------------------------
 * The schedule of one axis: every number of surfaces/<axis>.json that the runtime reads
 * (schema gimbal-gain-surface/6, surfaces/schema.json). Generated; never written by hand.
 */

enum { GIMBAL_KP, GIMBAL_KI, GIMBAL_KD, GIMBAL_GAINS };

typedef enum {
    GIMBAL_FIXED,   /* one value */
    GIMBAL_POLY,    /* MATLAB polyIJ: sum c x^i y^j */
    GIMBAL_TABLE    /* lookup table, bilinear in (u = X2 / a(X3), s) */
} gimbal_model_kind;

typedef enum {
    GIMBAL_X3,          /* s = X3 (the paper's) */
    GIMBAL_INVERSE_X3   /* s = 1 / X3, the box's inertia J */
} gimbal_coordinate;

typedef struct {
    uint8_t i, j;       /* powers of x and y */
    gimbal_real c;      /* coefficient */
} gimbal_term;

/* One gain as a function of the clamped (X2, X3). */
typedef struct {
    gimbal_model_kind kind;
    gimbal_real value;              /* GIMBAL_FIXED, >= 0 */
    gimbal_coordinate coordinate;   /* GIMBAL_POLY, GIMBAL_TABLE: the scheduling coordinate s */
    /* GIMBAL_POLY: x = (X2 - x_mean) / x_std, y = (s - y_mean) / y_std; the terms are summed
     * in their order (MATLAB's), powers built by repeated multiplication up to deg_x, deg_y */
    gimbal_real x_mean, x_std, y_mean, y_std;
    unsigned deg_x, deg_y;          /* I and J of polyIJ, at most GIMBAL_MAX_DEGREE */
    size_t n_terms;
    const gimbal_term *terms;       /* i <= deg_x, j <= deg_y */
    /* GIMBAL_TABLE: one row of n_u values per level of the domain (row-major), at
     * u = -1 + 2 k / (n_u - 1); linear in s between levels */
    size_t n_u;                     /* >= 2 */
    const gimbal_real *values;
} gimbal_gain_model;

/* The design grid's trapezoid: X2 in [-a, a] at each level of X3, a linear in X3 between
 * levels. Gains are evaluated only inside it; a point outside is clamped into it. */
typedef struct {
    size_t levels;                      /* >= 2 */
    const gimbal_real *x3;              /* strictly ascending, 1/(kg m^2) */
    const gimbal_real *x2_halfwidth;    /* a at each level, 1/s^2 */
} gimbal_domain;

typedef struct {
    gimbal_real x_empty[3];     /* X1 (1/s^2), X2 (1/s^2), X3 (1/(kg m^2)) of the empty box */
    gimbal_real damping;        /* Dm, N m s/rad */
    gimbal_real torque_limit;   /* N m */
    gimbal_real torque_lag;     /* s, the current loop's first-order lag from command to torque (0: none) */
    gimbal_real pivot_height;   /* h, m: the gimbal axis above the robot's rotation axis */
    gimbal_real gravity;        /* m/s^2 */
} gimbal_plant;

/* The identifying estimator (design/runtime/identifier.py). */
typedef struct {
    gimbal_real memory;             /* s, time constant of the directional forgetting */
    gimbal_real filter;             /* s, tau of the filtered form's 1/(tau s + 1)^2 */
    gimbal_real prior_std[3];       /* the prior's spread of X1, X2, X3 about x_empty */
    gimbal_real noise;              /* rad/s^2, the acceleration noise the data are weighted with */
    gimbal_real x1_max, x3_min;     /* physical bounds of the estimate */
    gimbal_real change_window;      /* s, low-pass of the squared residual */
    gimbal_real change_threshold;   /* a load change above it (units of the noise, squared) */
} gimbal_identifying;

typedef struct {
    /* the paper's null-space weights (eq. 25-26): w = [w1[0] Tm / w1[1], w2_cos_factor cos(theta),
     * w3[0] Tm / w3[1]] */
    gimbal_real w1[2], w2_cos_factor, w3[2];
    gimbal_real smoothing_time_constant;    /* s, first-order filter on the estimate */
    gimbal_identifying identifying;
} gimbal_estimator_settings;

typedef struct {
    gimbal_real sample_time;        /* s, the controller period the surfaces were designed for */
    gimbal_real loop_delay;         /* s, the loop's dead time they were designed for */
    gimbal_real d_filter;           /* s, low-pass on the rate of the D term */
    gimbal_real integrator_limit;   /* N m */
} gimbal_controller_settings;

/* A point of a table: its level (row, domain.x3) and column (u from -1 to 1) */
typedef struct {
    size_t level, column;
} gimbal_node;

/* The safe motion limits (motion_limits, schema version 4): the shortest platform ramp time (s)
 * to tilt_deg that keeps the envelope over the uncertainty box, per box; a table like a gain's
 * (GIMBAL_TABLE in X3), kept inside [fastest, slowest]. present = 0: the document has none.
 * infeasible: the table's points where even the slowest ramp leaves the envelope; a box whose
 * cell touches one has no safe motion (gimbal_motion_limit). */
typedef struct {
    int present;
    gimbal_real tilt_deg;           /* deg, the platform tilt the ramp goes to */
    gimbal_real fastest, slowest;   /* s, the ramps the design considered */
    gimbal_gain_model ramp;         /* GIMBAL_TABLE, GIMBAL_X3 */
    size_t n_infeasible;
    const gimbal_node *infeasible;  /* n_infeasible points (NULL when none) */
} gimbal_motion_limits;

/* The stair limits (stair_limits, schema version 6): the highest step frequency (Hz) of the stairs'
 * rocking (amplitude_deg, onto a flight of tilt_deg) at which the motor holds the box level with
 * torque_share of its torque, per box; a table like a gain's (GIMBAL_TABLE in X3), kept inside
 * [0, frequency] (frequency: the climb the design assumes). infeasible: the points where no climb
 * fits (their value 0); a box whose cell touches one has no safe climb (gimbal_stair_limit).
 * present = 0: the document has none. */
typedef struct {
    int present;
    gimbal_real amplitude_deg;      /* deg, the stairs' rocking */
    gimbal_real tilt_deg;           /* deg, the flight's tilt about this axis (0: it only sways) */
    gimbal_real frequency;          /* Hz, the climb the design assumes: the highest limit */
    gimbal_real torque_share;       /* of plant.torque_limit, at the table's points */
    gimbal_gain_model steps;        /* GIMBAL_TABLE, GIMBAL_X3 */
    size_t n_infeasible;
    const gimbal_node *infeasible;  /* n_infeasible points (NULL when none) */
} gimbal_stair_limits;

typedef struct {
    const char *schema;         /* "gimbal-gain-surface/6" */
    const char *json_sha256;    /* SHA-256 of the JSON file the header was generated from */
    const char *axis;           /* "pitch" or "roll" */
    const char *source;         /* "design" or "paper" */
    gimbal_domain domain;
    gimbal_gain_model gains[GIMBAL_GAINS];          /* Kp, Ki, Kd */
    gimbal_real gain_bounds[GIMBAL_GAINS][2];       /* [lower, upper]; every gain is kept inside */
    gimbal_plant plant;
    gimbal_estimator_settings estimator;
    gimbal_controller_settings controller;
    gimbal_motion_limits motion_limits;
    gimbal_stair_limits stair_limits;
} gimbal_schedule;

/* ------------------------------------------------------------------------------------
 * Gains
 */

/* 0 if the runtime can use `s`, -1 if not: what the Python parser checks of every number
 * the runtime reads (at least two strictly ascending finite positive levels and positive
 * half-widths; each model of a known kind and coordinate with finite numbers, a
 * polynomial's degrees within GIMBAL_MAX_DEGREE, its terms' powers within them and
 * positive spreads, a table's n_u >= 2; gain bounds 0 <= lower <= upper; positive time
 * constants, limits, spreads and noise). gimbal_controller_init* runs it; a firmware that
 * calls gimbal_gains alone may run it once. Every generated schedule passes. */
int gimbal_schedule_check(const gimbal_schedule *s);

/* Kp (N m/rad), Ki (N m/(rad s)), Kd (N m s/rad) at (X2 (1/s^2), X3 (1/(kg m^2))) after
 * clamping into the domain, each kept inside its gain bounds. Returns 1 if it clamped, 0
 * if (X2, X3) was inside, and -1 with `gains` untouched for a non-finite input or a NULL
 * pointer. */
int gimbal_gains(const gimbal_schedule *s, gimbal_real x2, gimbal_real x3, gimbal_real gains[3]);

/* gimbal_motion_limit's flags (a non-negative return is a combination of them) */
#define GIMBAL_CLAMPED 1            /* (X2, X3) lay outside the domain and was clamped into it */
#define GIMBAL_NO_SAFE_MOTION 2     /* no ramp keeps this box inside: the planner must refuse it */

/* The shortest platform ramp time (s) to motion_limits.tilt_deg that keeps the envelope for the
 * box at (X2 (1/s^2), X3 (1/(kg m^2))), read off after clamping into the domain as the gains
 * are (GainSchedule.motion_limit), kept inside [fastest, slowest]. Returns the flags: 0 (inside
 * the domain, a safe ramp), GIMBAL_CLAMPED, and GIMBAL_NO_SAFE_MOTION where the table's cell
 * there touches an infeasible point (then `ramp` is INFINITY, never a ramp time); -1 with `ramp`
 * untouched for a non-finite input, a NULL pointer or a schedule without motion limits. */
int gimbal_motion_limit(const gimbal_schedule *s, gimbal_real x2, gimbal_real x3, gimbal_real *ramp);

/* The highest step frequency (Hz) on the stairs (stair_limits.amplitude_deg) at which the motor holds
 * the box at (X2 (1/s^2), X3 (1/(kg m^2))) level, read off after clamping into the domain as the
 * gains are (GainSchedule.stair_limit), kept inside [0, stair_limits.frequency]. Returns the flags
 * as gimbal_motion_limit does: GIMBAL_NO_SAFE_MOTION where the table's cell touches an infeasible
 * point (then `frequency` is 0: the robot must not climb with this box); -1 with `frequency`
 * untouched for a non-finite input, a NULL pointer or a schedule without stair limits. */
int gimbal_stair_limit(const gimbal_schedule *s, gimbal_real x2, gimbal_real x3, gimbal_real *frequency);

/* ------------------------------------------------------------------------------------
 * The adaptive controller
 */

typedef enum {
    GIMBAL_ESTIMATOR_IDENTIFYING,   /* recursive least squares on the moving robot's model (default) */
    GIMBAL_ESTIMATOR_PAPER          /* the paper's memoryless least squares with null-space refinement */
} gimbal_estimator;

/* The sensors at one sample. An input that is not measured is GIMBAL_NOT_GIVEN (NaN; any
 * non-finite value reads as not given). theta and theta_dot are needed: without them the
 * step returns the last torque and leaves the PID, the estimate and the gains as they are
 * (held_samples counts such samples). The identifying estimator still runs on such a
 * sample: it learns nothing from it, but its filtered form's filters restart, and with
 * alpha not given an alpha_dot that is a reading (finite, within GIMBAL_RATE_FULL_SCALE)
 * still advances the integrated encoder angle (no other does: the angle stays finite). */
typedef struct {
    gimbal_real theta;          /* rad, box tilt in the world (IMU) */
    gimbal_real theta_dot;      /* rad/s, the IMU's rate (gyro) */
    gimbal_real theta_ddot;     /* rad/s^2, the IMU's angular acceleration; NaN: not measured */
    gimbal_real alpha_dot;      /* rad/s, encoder rate: the box against the robot, theta' - phi' */
    gimbal_real torque;         /* N m, motor torque that acted over the last period, where measured;
                                 * NaN (or beyond GIMBAL_TORQUE_FULL_SCALE torque limits): the
                                 * commands through plant.torque_lag (T += (1 - exp(-dt/lag))
                                 * (last command - T) per period, from 0 at init or from the last
                                 * measured torque), what a gimbal that knows only its commanded
                                 * current has */
    gimbal_real alpha;          /* rad, encoder angle theta - phi; NaN: integrated from alpha_dot,
                                 * 0 relative to theta at start (the robot level then) */
    gimbal_real platform_accel; /* rad/s^2, the robot's angular acceleration phi'' from its own IMU;
                                 * NaN: not measured */
} gimbal_inputs;

/* One controller. The caller owns it; the fields under "after each step" may be read
 * (logging, telemetry), the rest is the runtime's. */
typedef struct {
    /* after each step (and after init: the empty box's) */
    gimbal_real x_estimate[3];      /* X from the estimator at this sample */
    gimbal_real x_filtered[3];      /* X after the smoothing filter: what the gains are scheduled on */
    gimbal_real gains[3];           /* Kp, Ki, Kd in use */
    bool clamped;                   /* the gains' (X2, X3) lay outside the domain and was clamped */
    bool saturated;                 /* the command reached the torque limit (in gimbal_pair: the PID's
                                     * own torque, before the products' feed-forward) */
    gimbal_real torque;             /* N m, the last command, within +-torque_limit */
    uint32_t held_samples;          /* samples in a row whose theta or theta_dot could not be used
                                     * (not finite, or the PID's terms overflowed): the command was
                                     * held at the last one; 0 after a sample used, at most
                                     * UINT32_MAX. The firmware's hook for an IMU timeout: past its
                                     * budget (held_samples * dt), fail safe */
    uint32_t nonfinite_resets;      /* samples since init or reset at which a value of the state was
                                     * found not finite and started again: the identifying
                                     * estimator's estimate, information, alarm, filters or
                                     * integrated encoder angle (the estimate at the prior, the
                                     * filters after their warm-up, the angle at theta), the
                                     * smoothing filter (at x_empty), the PID's state or the torque
                                     * model (at 0). No input leads there (a corrupted memory does):
                                     * 0 on a sane run; once per sample, at most UINT32_MAX; the
                                     * Python's state.nonfinite_resets. No value that is not finite
                                     * is ever kept */

    /* configuration */
    const gimbal_schedule *schedule;
    gimbal_estimator estimator;
    bool enabled;                   /* false after an init that returned -1: commands 0 N m */
    gimbal_real dt;                 /* s */
    gimbal_real smooth;             /* dt / (smoothing time constant + dt) */
    gimbal_real x_low[3], x_high[3];    /* x_empty -+ GIMBAL_ESTIMATE_BOX prior_std: the box of the
                                         * estimate fed to the smoothing filter */
    gimbal_real weight[3];          /* the paper's weight factors w1[0]/w1[1], w2_cos_factor, w3[0]/w3[1] */
    gimbal_real torque_step;        /* 1 - exp(-dt / torque_lag), 1 without a lag */
    gimbal_real torque_model;       /* N m, the torque that acted over the last period (measured or modelled) */

    /* PID: constants and state */
    struct {
        gimbal_real alpha;              /* dt / (d_filter + dt) of the rate filter */
        gimbal_real integral;           /* N m: sum of Ki e dt */
        gimbal_real rate_f;             /* rad/s, filtered rate */
        bool started;                   /* the rate filter holds a sample */
    } pid;

    /* identifying estimator: constants (from the settings and dt) and state */
    struct {
        gimbal_real forget;             /* 1 - lambda per sample: dt / memory */
        gimbal_real a;                  /* dt / (filter + dt) of each stage of the filtered form */
        uint32_t warmup;                /* samples of the filtered form before its first update */
        gimbal_real k;                  /* h / g, s^2 */
        gimbal_real scale[3];           /* prior_std / noise */
        gimbal_real inv_noise;
        gimbal_real t1_max, t3_min;     /* the bounds of X1 and X3 in the normalised estimate */
        gimbal_real alarm_a;            /* dt / (change_window + dt) */
        gimbal_real t[3];               /* normalised estimate (X - x_empty) / prior_std */
        gimbal_wide info[6];            /* information matrix, upper triangle r00 r01 r02 r11 r12 r22 */
        gimbal_real filt[GIMBAL_FILTERED];  /* filtered form: gyro, encoder rate, three regressor bases (2 stages each) */
        gimbal_real last[3];            /* the bases of the last sample */
        uint32_t count;                 /* samples since the filters (re)started, counted up to warmup */
        gimbal_real alpha;              /* rad, encoder angle integrated from its rate */
        bool alpha_ready;
        gimbal_real alarm;              /* low-passed squared residual */
    } id;
} gimbal_controller;

/* A controller with the identifying estimator for `s`, at the empty box, for a period of
 * `sample_time` s. Returns 0, or -1 (the controller then commands 0 N m at every step) for
 * a schedule gimbal_schedule_check refuses or a sample time outside [the schedule's
 * controller.sample_time / 1000, controller.sample_time (1 + 1e-6)] (compared in double,
 * so a float 0.001f passes for 1 ms; a slower loop has less margin than the surfaces
 * promise, a much faster one is not supported: in float the filters' per-sample steps
 * would drown in rounding, and as dt -> 0 the identifying estimator's warm-up count,
 * 5 filter / dt samples, overflows), or a filter so slow that count does not fit 32 bits. */
int gimbal_controller_init(gimbal_controller *c, const gimbal_schedule *s, gimbal_real sample_time);

/* gimbal_controller_init with the estimator chosen; 0, or -1 as gimbal_controller_init
 * and for an unknown estimator. */
int gimbal_controller_init_estimator(gimbal_controller *c, const gimbal_schedule *s, gimbal_real sample_time,
                                     gimbal_estimator estimator);

/* Back to the empty box: estimator, filter, PID, gains, held_samples and nonfinite_resets as
 * after init (a refused controller stays refused). */
void gimbal_controller_reset(gimbal_controller *c);

/* One period: the sensors in, the torque command out (N m, finite, within +-torque_limit).
 * A sample the estimator cannot use leaves the estimate, the filtered X and the gains as
 * they are; a non-finite theta or theta_dot also leaves the PID as it is and returns the
 * last command (gimbal_inputs: what the identifying estimator still does). A theta_dot
 * beyond GIMBAL_RATE_FULL_SCALE reaches the PID clipped there, as a gyro clips it. A value
 * of the state found not finite starts again, counted in nonfinite_resets. */
gimbal_real gimbal_controller_step(gimbal_controller *c, const gimbal_inputs *in);

/* gimbal_controller_step of c[k] with in[k] into out[k], for k < n. */
void gimbal_controller_step_many(gimbal_controller *c, size_t n, const gimbal_inputs *in, gimbal_real *out);

/* ------------------------------------------------------------------------------------
 * Both axes of one gimbal (design/runtime/pair.py: GimbalController)
 */

#define GIMBAL_PAIR_N 5         /* unknowns per axis: X1, X2, X3 and two products of inertia / J */
#define GIMBAL_PI 3.141592653589793   /* an angle beyond it is no reading */
#define GIMBAL_PAIR_RATES 6     /* rates whose filtered derivatives the pair form takes */
#define GIMBAL_PAIR_FILTER 0.05 /* s, each filter stage's time constant of the pair estimators (pair.PAIR_FILTER) */
#define GIMBAL_PAIR_FEEDFORWARD_SHARE 0.05   /* the products' feed-forward within this share of the torque
                                              * limit (pair.FEEDFORWARD_SHARE) */

/* The sensors of both axes at one sample, SI; any non-finite value reads as not given. */
typedef struct {
    gimbal_real theta[2];       /* rad, the box's (pitch, roll): the box IMU's Euler angles (ZYX) */
    gimbal_real theta_dot[2];   /* rad/s, the box IMU's gyro about its y (pitch) and x (roll) */
    gimbal_real alpha[2];       /* rad, encoder angles: the outer frame on the robot, the box in it */
    gimbal_real alpha_dot[2];   /* rad/s, encoder rates */
    gimbal_real robot_rate[3];  /* rad/s, the robot IMU's gyro (x, y, z) in the robot's frame */
    gimbal_real torque[2];      /* N m, the torques that acted, where measured; NaN (or beyond
                                 * GIMBAL_TORQUE_FULL_SCALE torque limits): the commands through
                                 * plant.torque_lag */
} gimbal_pair_inputs;

/* One axis's pair estimator: its state (the runtime's). */
typedef struct {
    gimbal_real t[GIMBAL_PAIR_N];       /* normalised estimate */
    gimbal_wide info[GIMBAL_PAIR_N * (GIMBAL_PAIR_N + 1) / 2];   /* information matrix, packed upper triangle */
    gimbal_real filt[2 * (GIMBAL_PAIR_RATES + GIMBAL_PAIR_N)];   /* two stages per filtered signal */
    gimbal_real last[GIMBAL_PAIR_N];    /* the bases of the last sample */
    uint32_t count;                     /* samples since the filters (re)started, up to warmup */
    gimbal_real alarm;                  /* low-passed squared residual */
    gimbal_real products;               /* rad/s^2, what the products of inertia add to the joint's
                                         * acceleration, q . (c4, c5) (0 until warm): the feed-forward's */
} gimbal_pair_estimator;

/* The controller of both axes: each axis's gimbal_controller (its schedule, constants, smoothing,
 * gains, PID and torque model; read axis[0] (pitch) and axis[1] (roll) as after
 * gimbal_controller_step, but never step or reset them directly: their one-axis estimator is not
 * the pair's) with the pair estimator in place of the one-axis one. Some 2.1 KB of stack per
 * gimbal_pair_step (x86-64 gcc -O2, double; 1.5 KB in float) and some 530 double operations with
 * 10 square roots (the information matrices are double in both builds). */
typedef struct {
    gimbal_controller axis[2];
    gimbal_pair_estimator est[2];
    gimbal_real k;                      /* h / g, s^2 */
    gimbal_real spread[2];              /* the products' prior spread per axis (pair.PRODUCT_SPREAD) */
    bool enabled;                       /* false after an init that returned -1: commands 0 N m */
} gimbal_pair;

/* The pair for the pitch and roll schedules (in this order: their axis strings are checked; the same
 * pivot_height and gravity) at `sample_time`; 0, or -1 (the pair then commands 0 N m) for a NULL
 * pointer, schedules swapped or of one axis, one gimbal_controller_init refuses, or two that do not
 * turn about one gimbal centre. */
int gimbal_pair_init(gimbal_pair *p, const gimbal_schedule *pitch, const gimbal_schedule *roll,
                     gimbal_real sample_time);

/* Both axes back to the empty box. */
void gimbal_pair_reset(gimbal_pair *p);

/* One period of both axes: the sensors in, the torque commands (pitch, roll) out (N m, finite,
 * each the PID's torque plus the products of inertia's feed-forward, -q . (c4, c5) / X3 of the pair
 * estimator (its products; 0 for pitch, whose q is 0), within its own torque limit; 0 and 0 for a
 * NULL pointer or a refused pair; nothing written for out NULL). A sample with any of theta, theta_dot, alpha, alpha_dot or robot_rate not finite
 * or beyond what a sensor reads (a rate beyond GIMBAL_RATE_FULL_SCALE, an angle beyond pi) teaches
 * both estimators nothing and restarts their filters: they learn again after the warm-up (5
 * filter time constants), so one dead sensor stops both from learning while the gains hold; a
 * non-finite theta or theta_dot of an axis holds that axis's command (its held_samples). An axis's
 * pair estimator's filters or smoothing filter found not finite start again, counted in that
 * axis's nonfinite_resets (axis[a]), as gimbal_controller_step does. */
void gimbal_pair_step(gimbal_pair *p, const gimbal_pair_inputs *in, gimbal_real out[2]);

#ifdef __cplusplus
}
#endif

#endif /* GIMBAL_H */
