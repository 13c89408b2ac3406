"""The identifying estimator: recursive least squares that finds X of the box actually loaded.

The paper's estimator (:mod:`.estimator`) fits each sample alone, and at rest theta'' = 0
leaves one equation (X2 + X3 Tm = 0): it sees the holding torque, not the inertia. This one
accumulates information over time, on the model of the box on the moving robot, which is
still linear in X (the pivot is ``h`` above the robot's rotation axis; phi is the robot's
angle, alpha = theta - phi the encoder angle)::

    theta'' = X1 c1 + X2 c2 + X3 c3
    c1 = sin theta - (h/g) (phi'' cos alpha + phi'^2 sin alpha)
    c2 = cos theta + (h/g) (phi'' sin alpha - phi'^2 cos alpha)
    c3 = Tm - Dm alpha'

with phi' = theta' - alpha'. Two forms:

* direct, when the IMU gives theta'' and the robot's IMU its angular acceleration phi'':
  the equation above, sample by sample;
* filtered, otherwise: the same second-order low-pass F(s) = 1/(tau s + 1)^2 on both sides,
  F[theta''] = d/dt F[theta'] from the gyro and F[phi''] = F[theta''] - d/dt F[alpha'], so
  the equation stays linear in X and no signal is differentiated unfiltered (the slowly
  varying sin alpha, cos alpha multiply F[phi''] outside the filter).

Least squares in the normalised parameter t = (X - X_empty) / s with prior t = 0, weight 1
per component (s: the prior's spread), data weighted by 1 / noise^2, and directional
forgetting (Cao and Schwartz 2000): information is forgotten, at the rate 1 - dt/memory,
only in the direction the new sample carries, so at rest (one direction excited) the
estimator neither winds up nor forgets what it learnt while the robot moved. In
information form, with u the normalised regressor::

    R <- R - (1 - lambda) R u u^T R / (u^T R u) + u u^T,     t <- t + R^-1 u (y - u^T t)

then X1 <= x1_max and X3 >= x3_min, and every t within +-:data:`ESTIMATE_LIMIT` spreads. The
information matrix R stays symmetric positive
definite; the covariance is R^-1. Directional forgetting keeps old information in the
directions the robot's motion no longer excites, which is right until the load changes:
when the squared residual, low-passed over ``change_window``, exceeds ``change_threshold``
(the data no longer fit), R goes back to the prior's (the estimate itself is kept, unless it
lay beyond the smoothing filter's box, ``ESTIMATE_BOX`` spreads, where no box the gimbal carries
is, but an absurd sample may have thrown it: then it starts again at the prior too) and the
new load is learnt afresh. A sample with any non-finite input, or a rate (theta', alpha')
beyond :data:`RATE_FULL_SCALE`, which no gyro or encoder reads, teaches nothing (the estimate
and the information are kept) and restarts the filters, though an alpha' that is a reading
(finite, within the full scale) still advances the encoder angle integrated when no angle is
given (no other alpha' does: the angle stays finite); one whose update would not stay finite
and positive definite teaches nothing either. With the rates bounded so, and the torque as the
controllers give it (a measured torque beyond its full scale read as not measured), the filters
cannot overflow; should any value of the state still be found not finite after a sample (a
filter overflowed by a torque of 1e308 given here directly, a corrupted state), it starts again
(the estimate and its information at the prior, the filters at the next sample, learning after
their warm-up, the encoder angle at theta) and the state's ``restarted`` says so: no value that
is not finite is ever kept, and the estimator learns again.

:func:`identifier_update` is the kernel (floats or numpy arrays, ``ops``);
:class:`IdentifyingEstimator` is one estimator around it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .ops import FLOAT
from .pid import ANGLE_FULL_SCALE
from .smoothing import ESTIMATE_BOX

__all__ = ["lowpass2", "TINY", "WARMUP_TAUS", "RATE_FULL_SCALE", "ESTIMATE_LIMIT", "IdentifierSettings",
           "IdentifierConstants", "IdentifierState", "filter_constants", "identifier_constants", "identifier_start",
           "identifier_update", "identifier_estimate", "IdentifyingEstimator"]

TINY = 1e-300
"""The smallest pivot of the Cholesky solve and the smallest excitation the forgetting divides by
(the C runtime's ``TINY``)."""
WARMUP_TAUS = 5
"""The filtered form waits this many filter time constants (its filters' transient) before it learns."""
RATE_FULL_SCALE = 35.0
"""rad/s (2000 deg/s, a MEMS gyro's largest range): a rate beyond it is no reading of a gimbal on a
robot (the C runtime's ``GIMBAL_RATE_FULL_SCALE``). A sample with a theta' or alpha' beyond it
teaches the estimator nothing, and the encoder angle is integrated from an alpha' within it only
(as the pair estimator, :mod:`.pair`, learns from no rate beyond it): one gyro sample of 1e100
rad/s, learnt from, left X3 at the smoothing box's edge for seconds."""
ESTIMATE_LIMIT = 100.0
"""Each component of the normalised estimate t = (X - X_empty) / prior_std is kept within +- this
(the C runtime's ``GIMBAL_ESTIMATE_LIMIT``): ten times the smoothing filter's box
(``ESTIMATE_BOX``), never reached by a box the gimbal carries, but a bound from which the estimator
comes back in a few updates: one absurd acceleration (theta'' = 1e300, the direct form) left X2 at
1e297 spreads, which took the estimator tens of seconds to unlearn."""


class IdentifierSettings(NamedTuple):
    """The estimator's settings, as the surface document's ``estimator.identifying`` gives them.

    memory: time constant of the forgetting (s); filter: tau of the filtered form (s);
    prior_std: the prior's spread of X1, X2, X3 about X_empty; noise: the acceleration noise
    the data are weighted with (rad/s^2); x1_max, x3_min: physical bounds of X1 and X3;
    change_window (s), change_threshold: a load change is declared when the squared residual,
    in units of the noise and low-passed over the window, exceeds the threshold.
    """

    memory: float
    filter: float
    prior_std: tuple[float, float, float]
    noise: float
    x1_max: float
    x3_min: float
    change_window: float
    change_threshold: float


class IdentifierConstants(NamedTuple):
    dt: float
    forget: float          # 1 - lambda per sample
    a: float               # dt / (tau + dt) of each first-order stage of the filter
    warmup: int            # samples of the filtered form before its first update
    k: float               # h / g (s^2)
    damping: float
    x_empty: tuple[float, float, float]
    prior_std: tuple[float, float, float]
    scale: tuple[float, float, float]     # prior_std / noise: u = c * scale
    inv_noise: float
    t1_max: float
    t3_min: float
    alarm_a: float          # dt / (change_window + dt)
    alarm_threshold: float


class IdentifierState(NamedTuple):
    t: tuple            # normalised estimate (3)
    info: tuple         # information matrix, upper triangle r00 r01 r02 r11 r12 r22
    filt: tuple         # filtered form: gyro (2 stages), encoder rate (2), c1, c2, c3 bases (2 each)
    last: tuple         # the bases of the last sample (the midpoint against the differences' lag)
    count: int          # samples since the filters (re)started; 0: not started
    alpha: float        # encoder angle integrated from its rate, when no angle is given
    alpha_ready: bool
    alarm: float        # low-passed squared residual (units of the noise): a load change above the threshold
    restarted: bool     # a value of the state was found not finite at this sample and started again


def filter_constants(tau: float, dt: float) -> tuple[float, int]:
    """(a, warmup) of a filtered form whose stages have the time constant ``tau`` (s) at the sample time
    ``dt``: a = dt / (tau + dt) of each first-order stage, and the samples before its first update."""
    return dt / (tau + dt), int(math.ceil(WARMUP_TAUS * tau / dt)) + 1


def identifier_constants(settings: IdentifierSettings, x_empty, damping: float, pivot_height: float,
                         gravity: float, sample_time: float) -> IdentifierConstants:
    s = settings
    dt = float(sample_time)
    x_empty = tuple(float(v) for v in x_empty)
    scale = tuple(p / s.noise for p in s.prior_std)
    a, warmup = filter_constants(s.filter, dt)
    return IdentifierConstants(
        dt=dt, forget=dt / s.memory, a=a, warmup=warmup,
        k=pivot_height / gravity, damping=float(damping), x_empty=x_empty, prior_std=tuple(map(float, s.prior_std)),
        scale=scale, inv_noise=1.0 / s.noise,
        t1_max=(s.x1_max - x_empty[0]) / s.prior_std[0], t3_min=(s.x3_min - x_empty[2]) / s.prior_std[2],
        alarm_a=dt / (s.change_window + dt), alarm_threshold=float(s.change_threshold))


def identifier_start(zero=0.0) -> IdentifierState:
    """The state before any sample: the prior (t = 0, R = I). ``zero`` is 0.0, or a numpy
    array of zeros for as many estimators at once."""
    one = zero + 1.0
    return IdentifierState(t=(zero, zero, zero), info=(one, zero, zero, one, zero, one), filt=(zero,) * 10,
                           last=(zero, zero, zero), count=zero * 0, alpha=zero, alpha_ready=zero != zero, alarm=zero,
                           restarted=zero != zero)


def lowpass2(state_pair, x, a, started, ops):
    """Two first-order stages y1 += a (x - y1), y2 += a (y1 - y2); both start at x."""
    y1, y2 = state_pair
    y1 = ops.where(started, y1 + a * (x - y1), x)
    y2 = ops.where(started, y2 + a * (y1 - y2), x)
    return y1, y2


def _solve(info, u, ops):
    """R g = u by Cholesky (R = L L^T, 3 x 3); also whether R was positive definite."""
    r00, r01, r02, r11, r12, r22 = info
    d0 = r00
    l00 = ops.sqrt(ops.maximum(d0, TINY))
    l10, l20 = r01 / l00, r02 / l00
    d1 = r11 - l10 * l10
    l11 = ops.sqrt(ops.maximum(d1, TINY))
    l21 = (r12 - l20 * l10) / l11
    d2 = r22 - l20 * l20 - l21 * l21
    l22 = ops.sqrt(ops.maximum(d2, TINY))
    z0 = u[0] / l00
    z1 = (u[1] - l10 * z0) / l11
    z2 = (u[2] - l20 * z0 - l21 * z1) / l22
    g2 = z2 / l22
    g1 = (z1 - l21 * g2) / l11
    g0 = (z0 - l10 * g1 - l20 * g2) / l00
    return (g0, g1, g2), (d0 > 0) & (d1 > 0) & (d2 > 0)


def _learn(s: IdentifierState, f, y, c: IdentifierConstants, ops):
    """The least-squares step on one sample: regressor f = (c1, c2, c3), measurement y.
    Returns (t, R, positive definite, residual in units of the noise)."""
    xe, sc = c.x_empty, c.scale
    u = (f[0] * sc[0], f[1] * sc[1], f[2] * sc[2])
    t0, t1, t2 = s.t
    res = (y - (f[0] * xe[0] + f[1] * xe[1] + f[2] * xe[2])) * c.inv_noise - (u[0] * t0 + u[1] * t1 + u[2] * t2)
    r00, r01, r02, r11, r12, r22 = s.info
    v0 = r00 * u[0] + r01 * u[1] + r02 * u[2]  # R u
    v1 = r01 * u[0] + r11 * u[1] + r12 * u[2]
    v2 = r02 * u[0] + r12 * u[1] + r22 * u[2]
    q = u[0] * v0 + u[1] * v1 + u[2] * v2
    w = c.forget / ops.maximum(q, TINY) * (q > TINY)  # forget along the sample's direction only
    info = (r00 - w * v0 * v0 + u[0] * u[0], r01 - w * v0 * v1 + u[0] * u[1], r02 - w * v0 * v2 + u[0] * u[2],
            r11 - w * v1 * v1 + u[1] * u[1], r12 - w * v1 * v2 + u[1] * u[2], r22 - w * v2 * v2 + u[2] * u[2])
    g, definite = _solve(info, u, ops)
    t = (ops.minimum(t0 + g[0] * res, c.t1_max), t1 + g[1] * res, ops.maximum(t2 + g[2] * res, c.t3_min))
    return tuple(_limited(v, ops) for v in t), info, definite, res


def _limited(v, ops):
    """v within +-ESTIMATE_LIMIT (NaN stays NaN)."""
    return ops.minimum(ops.maximum(v, -ESTIMATE_LIMIT), ESTIMATE_LIMIT)


def identifier_update(s: IdentifierState, c: IdentifierConstants, theta, theta_dot, alpha_dot, torque,
                      theta_ddot=None, alpha=None, platform_accel=None, ops=FLOAT):
    """One sample: (new state, whether its inputs were usable). ``None`` for an input not
    measured (the same for every estimator of a batch); see the module's docstring for the
    forms. A usable sample may still teach nothing (the filters warming up, an update that
    would not stay positive definite)."""
    direct = theta_ddot is not None and platform_accel is not None
    # the rates within the full scale: readings (false for NaN and inf too)
    ok = (abs(theta) <= ANGLE_FULL_SCALE) & (abs(theta_dot) <= RATE_FULL_SCALE) & (abs(alpha_dot) <= RATE_FULL_SCALE) \
        & ops.isfinite(torque)
    for v in (theta_ddot if direct else None, platform_accel if direct else None, alpha):
        if v is not None:
            ok = ok & ops.isfinite(v)
    safe = lambda v: ops.where(ok, v, 0.0)  # noqa: E731  every branch computed: no NaN reaches min/max
    th, om, ad, tq = safe(theta), safe(theta_dot), safe(alpha_dot), safe(torque)
    rate_ok = abs(alpha_dot) <= RATE_FULL_SCALE  # a reading (false for NaN and inf too): the angle stays finite
    stored = ops.isfinite(s.alpha)  # false only in a corrupted state: the angle then starts again at theta
    s_alpha, ready = ops.where(stored, s.alpha, 0.0), s.alpha_ready & stored
    integrated = ops.where(ready, s_alpha + ops.where(rate_ok, alpha_dot, 0.0) * c.dt, th)
    al = safe(alpha) if alpha is not None else integrated
    phid = om - ad
    sa, ca = ops.sin(al), ops.cos(al)
    base = (ops.sin(th) - c.k * phid * phid * sa, ops.cos(th) - c.k * phid * phid * ca, tq - c.damping * ad)
    started = s.count > 0
    if direct:
        y, pa = safe(theta_ddot), safe(platform_accel)
        f = (base[0] - c.k * pa * ca, base[1] + c.k * pa * sa, base[2])
        filt, last, learn = s.filt, s.last, ok
    else:
        mid = tuple(ops.where(started, 0.5 * (b + p), b) for b, p in zip(base, s.last))
        pairs = [lowpass2(s.filt[2 * j:2 * j + 2], x, c.a, started, ops) for j, x in enumerate((om, ad) + mid)]
        y = ops.where(started, (pairs[0][1] - s.filt[1]) / c.dt, 0.0)                 # F[theta'']
        fpdd = y - ops.where(started, (pairs[1][1] - s.filt[3]) / c.dt, 0.0)          # F[phi'']
        f = (pairs[2][1] - c.k * ca * fpdd, pairs[3][1] + c.k * sa * fpdd, pairs[4][1])
        filt, last, learn = tuple(v for pair in pairs for v in pair), base, ok & (s.count >= c.warmup)
    t, info, definite, res = _learn(s, f, y, c, ops)
    finite = definite & ops.isfinite(res)
    for v in t + info:
        finite = finite & ops.isfinite(v)
    learn = learn & finite
    keep = lambda new, old: ops.where(learn, new, old)  # noqa: E731
    alarm = s.alarm + c.alarm_a * (res * res - s.alarm)
    changed = learn & (alarm > c.alarm_threshold)  # the data left the model: a new load; learn it afresh
    # ... from the prior itself if the estimate lay beyond the smoothing box (an absurd sample's)
    afresh = changed & ((abs(s.t[0]) > ESTIMATE_BOX) | (abs(s.t[1]) > ESTIMATE_BOX) | (abs(s.t[2]) > ESTIMATE_BOX))
    prior = identifier_start(0.0 * s.count).info
    t = tuple(ops.where(afresh, 0.0, keep(a, b)) for a, b in zip(t, s.t))
    info = tuple(ops.where(changed, p, keep(a, b)) for a, b, p in zip(info, s.info, prior))
    alarm = ops.where(changed, 0 * s.count, keep(alarm, s.alarm))  # not 0 * alarm: NaN if res^2 overflowed
    filt = tuple(ops.where(ok, a, b) for a, b in zip(filt, s.filt))
    last = tuple(ops.where(ok, a, b) for a, b in zip(last, s.last))
    # a value that is not finite is never kept (none can arise from the inputs; a corrupted state): the
    # estimate starts again at the prior, the filters at the next sample, the angle at theta
    learnt = ops.isfinite(alarm)
    for v in t + info:
        learnt = learnt & ops.isfinite(v)
    sound = learnt & stored
    for v in filt + last:
        sound = sound & ops.isfinite(v)
    new = IdentifierState(
        t=tuple(ops.where(learnt, v, 0.0) for v in t),
        info=tuple(ops.where(learnt, v, p) for v, p in zip(info, prior)),
        filt=tuple(ops.where(sound, v, 0.0) for v in filt),
        last=tuple(ops.where(sound, v, 0.0) for v in last),
        # a bad sample, a new load or a sample of the direct form (which does not run the filters)
        # restarts the filtered form's filters
        count=ops.where(sound, ops.where(ok & ~changed & (not direct), s.count + 1, 0 * s.count), 0 * s.count),
        alpha=ops.where(rate_ok, integrated, s_alpha), alpha_ready=ready | ok,
        alarm=ops.where(learnt, alarm, 0.0), restarted=ops.where(sound, False, True))
    return new, ok


def identifier_estimate(s: IdentifierState, c: IdentifierConstants):
    """X = X_empty + prior_std * t."""
    return tuple(xe + p * t for xe, p, t in zip(c.x_empty, c.prior_std, s.t))


class IdentifyingEstimator:
    """One identifying estimator (:func:`identifier_update` on floats).

    Parameters
    ----------
    settings : IdentifierSettings
    x_empty : (3,) X of the empty box, the prior.
    damping : float, Dm (N m s/rad).
    pivot_height : float, h (m): the gimbal axis above the robot's rotation axis.
    gravity : float (m/s^2).
    sample_time : float (s).
    """

    def __init__(self, settings: IdentifierSettings, x_empty, damping, pivot_height, gravity, sample_time):
        self.constants = identifier_constants(settings, x_empty, damping, pivot_height, gravity, sample_time)
        self.reset()

    def reset(self) -> None:
        self.state = identifier_start()

    def update(self, theta, theta_dot, alpha_dot, torque, theta_ddot=None, alpha=None, platform_accel=None):
        """One sample in; the estimate X (3-tuple) out."""
        self.state, _ = identifier_update(self.state, self.constants, theta, theta_dot, alpha_dot, torque,
                                          theta_ddot, alpha, platform_accel)
        return self.estimate

    @property
    def estimate(self) -> tuple[float, float, float]:
        return identifier_estimate(self.state, self.constants)

    @property
    def covariance(self):
        """R^-1 as a 3 x 3 nested list, in the normalised parameters (X - X_empty) / prior_std."""
        r00, r01, r02, r11, r12, r22 = self.state.info
        cof = [[r11 * r22 - r12 * r12, r02 * r12 - r01 * r22, r01 * r12 - r02 * r11],
               [0.0, r00 * r22 - r02 * r02, r02 * r01 - r00 * r12], [0.0, 0.0, r00 * r11 - r01 * r01]]
        det = r00 * cof[0][0] + r01 * cof[0][1] + r02 * cof[0][2]
        cof[1][0], cof[2][0], cof[2][1] = cof[0][1], cof[0][2], cof[1][2]
        return [[v / det for v in row] for row in cof]
