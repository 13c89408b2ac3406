"""Both axes of the 2-axis gimbal as one controller: an identifying estimator whose model has both of
the robot's rotations, and the pair stepped from one sample of sensors.

The one-axis identifying estimator (:mod:`.identifier`) models the gimbal centre's acceleration
under one rotation of the robot. On the robot that pitches and rolls at once the centre, ``h``
above the robot's rotation centre, accelerates under both rotations, and each joint's plane is
tilted by the other joint; the one-axis regressor then identifies another X. The equation of each
joint about the moving gimbal centre O (the rigid body's Euler equation about a moving point: the
box's first moment m c meets gravity less the centre's acceleration, in the joint's frame) is still
linear in that axis's X::

    y_a = X1 c1_a + X2 c2_a + X3 (Tm_a - Dm_a alpha_a') + q1_a c4_a + q2_a c5_a

    s = R_a^T (a_O + g z_world) / g    what an accelerometer at the centre reads, per g, in the joint's frame
    roll  (the box frame B):   c1 = s_y, c2 = s_z,  y = d/dt omega_B,x   (the box gyro's x)
    pitch (the outer frame O): c1 = -s_x, c2 = s_z, y = d/dt omega_O,y = d/dt (omega_P,y + alpha_p')
    c4, c5: minus the coefficients of the box's products of inertia (K_xy, K_xz for roll; K_xy, K_yz
    for pitch) in the joint's Euler equation, q = K / J: the unknowns :data:`PRODUCT_SPREAD` admits

with the centre's acceleration in the robot's frame P from the robot's body rates omega_P (its
IMU) and their rates, a_O = omega_P' x (0, 0, h) + omega_P x (omega_P x (0, 0, h)), turned into the
joint's frame by the encoders (R_PO = Ry(alpha_p), R_PB = Ry(alpha_p) Rx(alpha_r)), and gravity's
direction in the box frame from the box IMU's pitch and roll. With the other rotation still it is
the one-axis model exactly. What it leaves out is the inertia neither the X nor q carry: the box's
other moments and the frames' (omega x I omega). ``tests/test_pair.py`` proves every column equal
to the coupled model's Lagrangian coefficients (:mod:`design.model.coupled`, derived with CasADi)
of the joint's first moments, moment and products, to 1e-12.

The estimator runs the identifying estimator's filtered form (:mod:`.identifier`): the same
second-order low-pass on both sides (its time constant :data:`PAIR_FILTER`), the measured y from the
filtered rate's difference, the robot's angular accelerations likewise from filtered rates: of the
products of the robot's rates with the encoders' sines and cosines, so that nothing turning with the
joints multiplies a filtered signal (:func:`pair_regressor`); least squares with the prior,
directional forgetting and the load-change alarm of the one-axis estimator (its kernels).

The products of inertia are the one part of the joint's equation that the one-axis plant, on which
the gains were designed, does not have: an offset luggage's K_xy and K_xz turn the robot's rotations
into a torque about roll. Each axis cancels what it identifies of them: the PID's torque plus the
feed-forward - q . (c4, c5) / X3 (:func:`feedforward`: the filtered form's c4 and c5, the estimate's
q and X3; 0 until the filters are warm, held within :data:`FEEDFORWARD_SHARE` of the torque limit),
the sum within the torque limit. The filtered columns lag the disturbance (two stages of
:data:`PAIR_FILTER` and the half-sample midpoint, about 0.1 s): it cancels some 70 % of a 0.5 Hz
products' torque and 40 % of a 1 Hz one, and beyond about 2.2 Hz it would add to it. Pitch's q is 0
(:data:`PRODUCT_SPREAD`), so is its feed-forward. The motor's torque, where not measured, is modelled
from this command (the PID's and the feed-forward); a sample the PID holds holds the whole command.

Sensor inputs of :meth:`GimbalController.step`, SI, per axis in :data:`.contract.AXES` order:

============== ========== =====================================================================
theta          rad        (pitch, roll) of the box in the world: the box IMU's Euler angles (ZYX)
theta_dot      rad/s      (y, x) of the box IMU's gyro: the rates each axis's PID damps
alpha          rad        (pitch, roll) encoder angles: the outer frame on the robot, the box in it
alpha_dot      rad/s      (pitch, roll) encoder rates
robot_rate     rad/s      (x, y, z) of the robot's own IMU gyro, in the robot's frame
torque         N m        (pitch, roll) motor torques that acted, where measured (None, or beyond
                          ``TORQUE_FULL_SCALE`` torque limits: modelled from the commands through
                          ``plant.torque_lag``, as the one-axis runtime)
============== ========== =====================================================================

On floats every value is read by :func:`.controller.reading` (anything that is not a finite number,
None, NaN, +-inf, an int beyond the doubles, a bool, a string, reads as not given, as NaN in the C
runtime; None for a whole quantity: none of it given). A sample with any of theta, theta_dot, alpha,
alpha_dot or robot_rate not given, or beyond what a sensor can read (a rate beyond
:data:`RATE_FULL_SCALE`, an angle beyond pi), teaches both axes' estimators nothing and restarts
their filters (they learn again after the warm-up, 5 filter time constants: so one dead sensor of
either axis stops both from learning, the gains held as they are); a theta or theta_dot of an axis
not given holds that axis's torque, as the one-axis controller does. With every reading bounded so
(and a measured torque beyond ``TORQUE_FULL_SCALE`` torque limits read as not measured) no value of
the state can overflow; one still found not finite (a corrupted state) starts again, as in the
one-axis controller, and the axis's ``nonfinite_resets`` counts it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .contract import AXES
from .controller import COUNT_MAX, controller_constants, gyro_rate, reading, sound_output, torque_model
from .identifier import RATE_FULL_SCALE, TINY, filter_constants, lowpass2
from .ops import ARRAY, FLOAT
from .pid import ANGLE_FULL_SCALE, PidState, pid_update
from .schedule import GainSchedule
from .smoothing import smooth_step

__all__ = ["N_PAIR", "PRODUCT_SPREAD", "PAIR_RATES", "PAIR_FILTER", "FEEDFORWARD_SHARE", "RATE_FULL_SCALE",
           "pair_regressor", "PairState", "pair_start", "pair_update", "pair_estimate", "feedforward",
           "GimbalController"]

N_PAIR = 5
"""Unknowns of each axis's pair estimator: X1, X2, X3 and two products of inertia of the box about
the gimbal centre over the joint's moment, q = (K_xy, K_xz) / J for roll, (K_xy, K_yz) / J for
pitch (module docstring)."""
PRODUCT_SPREAD = {"pitch": 0.0, "roll": 0.1}
"""The prior's spread of each product over the moment about 0 (a symmetric empty box), per axis.
Roll's row sees the products of an offset luggage (K_xz = -m c_x c_z reaches half of J_roll on
the Monte Carlo's lightest offset boxes), pitch's barely: 0 leaves pitch's products out (their
columns then carry no weight), which the coupled runs measured better than estimating them; roll's 0.1 against
a wider 0.3, which resolves more of an offset light luggage's K_xy and costs the noisy X3 more (docs/results.md)."""
# RATE_FULL_SCALE is the identifier's, exported here too: a sample with a rate beyond it (or an angle
# beyond pi) teaches the pair estimators nothing; without it one finite spike (a gyro's 1e6 rad/s) left
# roll's X3 at 40 times the box's for good.
PAIR_RATES = 6
"""Rates whose filtered derivatives the pair form takes: the axis's own (y), the robot's x and y,
the box gyro's x and y, the box's yaw rate (from the robot's rates and the encoders)."""


PAIR_FILTER = 0.05
"""The time constant (s) of each stage of the pair estimators' filtered form, both axes (the one-axis
estimator's is each schedule's ``estimator.identifying.filter``: 0.02 s pitch, 0.04 s roll). The pair's
regressor carries the robot's angular accelerations, differentiated from the robot gyro's rates, whose
noise needs the slower filter. Measured on the coupled Monte Carlo's 200 boxes and on 200 others
(docs/results.md): roll's X3 error at the end of the run, P95 over the real rigid bodies with noisy
sensors, is 8.2 % (the study's boxes) and 8.9 % (the others) at 0.05 s; on the others 10.8 % at
0.04 s and 11.9 % at 0.06 s. Pitch's barely moves."""

FEEDFORWARD_SHARE = 0.05
"""The products' feed-forward (:func:`feedforward`) is held within this share of the axis's torque limit: a
bound against an estimate gone astray, never reached by a box (at most 5.3 mN m, 0.9 % of roll's limit, over
every fifth of the coupled Monte Carlo's boxes). The PID's anti-windup sees its own torque, not the sum: the
bound also bounds what the feed-forward can hide from it."""


def pair_regressor(theta_p, theta_r, alpha_p, alpha_r, alpha_dot_p, alpha_dot_r, gyro_x, gyro_y, wx, wy, wz, k,
                   ops=FLOAT):
    """Each axis's regressor pieces at one sample (module docstring), ``k`` = h / g:
    ``{axis: (bases (c1, c2, c4, c5), derivative coefficients ((c1, c2, c4, c5) x PAIR_RATES[1:]), rates
    (PAIR_RATES signals, the axis's own first)), "yaw_rate": the box's yaw rate}``: c_i = base_i +
    sum_m coefficient_im d/dt r_m with r = rates[1:].

    The robot's angular accelerations enter c1 and c2 multiplied by the encoders' sines and cosines.
    The filtered form filters the signals whose derivatives it takes, and a coefficient that turns with
    the encoders does not commute with the filter; so each axis's rates are the products themselves,
    s = coefficient x robot rate, with coefficient x rate' = s' - coefficient' x rate: s' enters with
    coefficient 1 and - coefficient' x rate (from the encoder rates) goes into the base, exact before any
    filter. Rates 1 and 2 are these two signals of c1 and c2; then the box gyro's x and y and its yaw rate
    (c4, c5: pitch's coefficients turn with the roll encoder, but pitch's products carry no weight,
    :data:`PRODUCT_SPREAD`)."""
    sp, cp, sr, cr = ops.sin(theta_p), ops.cos(theta_p), ops.sin(theta_r), ops.cos(theta_r)
    u_b = (-sp, cp * sr, cp * cr)                      # the world's up in the box frame
    ca, sa, cb, sb = ops.cos(alpha_p), ops.sin(alpha_p), ops.cos(alpha_r), ops.sin(alpha_r)
    # the centre's centripetal acceleration per g in the robot's frame: omega x (omega x (0, 0, h)) / g
    a_p = (k * wx * wz, k * wy * wz, -k * (wx * wx + wy * wy))
    a_o = (ca * a_p[0] - sa * a_p[2], a_p[1], sa * a_p[0] + ca * a_p[2])       # Ry(alpha_p)^T
    a_b = (a_o[0], cb * a_o[1] + sb * a_o[2], -sb * a_o[1] + cb * a_o[2])     # Rx(alpha_r)^T
    u_o = (u_b[0], cb * u_b[1] - sb * u_b[2], sb * u_b[1] + cb * u_b[2])     # Rx(alpha_r) u_B
    # the box's yaw rate from the robot's rates and the encoders (Rx(alpha_r)^T of omega_O, whose y is wy + alpha_p')
    o_z = sa * wx + ca * wz
    w_bz = -sb * (wy + alpha_dot_p) + cb * o_z
    gx, gy, gz = gyro_x, gyro_y, w_bz
    ap, ar = alpha_dot_p, alpha_dot_r
    # s = up + a / g; the tangential part omega_P' x (0, 0, h) / g = k (wy', -wx', 0) enters linearly,
    # as the derivative of the signals s_1, s_2 (docstring); the products' columns: minus their coefficients in
    # the joint's row (Euler: K w' + w x K w; pitch's the box's equation turned into the outer frame, cos
    # alpha_r of its y less sin alpha_r of its z)
    unit = ((1.0, 0.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0, 0.0))
    # pitch: s_1 = -k ca wy, s_2 = k sa wy
    pitch = ((-(u_o[0] + a_o[0]) - k * sa * ap * wy, u_o[2] + a_o[2] - k * ca * ap * wy,
              -(cb * gz * gy - sb * (gx * gx - gy * gy)), -(-cb * gx * gy - sb * gx * gz)),
             unit + ((0.0, 0.0, -cb, 0.0, 0.0), (0.0, 0.0, 0.0, sb, -cb)),
             (wy + ap, -k * ca * wy, k * sa * wy, gx, gy, gz))
    # roll: s_1 = k (-cb wx + sb sa wy), s_2 = k (sb wx + cb sa wy)
    roll = ((u_b[1] + a_b[1] - k * (sb * ar * wx + (cb * sa * ar + sb * ca * ap) * wy),
             u_b[2] + a_b[2] - k * (cb * ar * wx + (cb * ca * ap - sb * sa * ar) * wy), gz * gx, -gx * gy),
            unit + ((0.0, 0.0, 0.0, -1.0, 0.0), (0.0, 0.0, 0.0, 0.0, -1.0)),
            (gx, k * (-cb * wx + sb * sa * wy), k * (sb * wx + cb * sa * wy), gx, gy, gz))
    return {"pitch": pitch, "roll": roll, "yaw_rate": w_bz}


def _packed(i, j, n=N_PAIR):
    """The index of R[i][j] (i <= j) in the packed upper triangle, row by row."""
    return i * n - i * (i - 1) // 2 + (j - i)


class PairState(NamedTuple):
    t: tuple            # normalised estimate (N_PAIR): (X - X_empty) / s, q / PRODUCT_SPREAD
    info: tuple         # information matrix, packed upper triangle
    filt: tuple         # 2 stages per filtered signal: PAIR_RATES rates, then the N_PAIR bases
    last: tuple         # the N_PAIR bases of the last sample (the midpoint)
    count: int          # samples since the filters (re)started
    alarm: float        # low-passed squared residual (units of the noise)
    restarted: bool     # a value of the state was found not finite at this sample and started again
    products: float = 0.0  # rad/s^2, q . (c4, c5): what the products of inertia add to y (0 until warm)


def pair_start(zero=0.0) -> PairState:
    """The prior: t = 0, R = I."""
    one = zero + 1.0
    info = tuple(one if i == j else zero for i in range(N_PAIR) for j in range(i, N_PAIR))
    return PairState((zero,) * N_PAIR, info, (zero,) * (2 * (PAIR_RATES + N_PAIR)), (zero,) * N_PAIR, zero * 0, zero,
                     zero != zero)


def _scales(c, spread: float):
    return c.scale + (spread * c.inv_noise,) * (N_PAIR - 3)


def _solve(info, u, ops):
    """R g = u by Cholesky (the identifier's, for N_PAIR unknowns); also whether R was positive definite."""
    n = N_PAIR
    low = [[0.0] * n for _ in range(n)]
    definite = True
    for i in range(n):
        for j in range(i + 1):
            acc = info[_packed(j, i)]
            for m in range(j):
                acc = acc - low[i][m] * low[j][m]
            if i == j:
                definite = definite & (acc > 0)
                low[i][i] = ops.sqrt(ops.maximum(acc, TINY))
            else:
                low[i][j] = acc / low[j][j]
    z = []
    for i in range(n):
        acc = u[i]
        for m in range(i):
            acc = acc - low[i][m] * z[m]
        z.append(acc / low[i][i])
    g = [0.0] * n
    for i in reversed(range(n)):
        acc = z[i]
        for m in range(i + 1, n):
            acc = acc - low[m][i] * g[m]
        g[i] = acc / low[i][i]
    return tuple(g), definite


def _learn(s: PairState, f, y, c, spread, ops):
    """The identifier's least-squares step (directional forgetting, the bounds on X1 and X3) for
    N_PAIR unknowns: regressor f = (c1, c2, c3, c4), measurement y."""
    n, sc = N_PAIR, _scales(c, spread)
    prior = c.x_empty + (0.0,) * (N_PAIR - 3)
    u = tuple(f[i] * sc[i] for i in range(n))
    res = y
    for i in range(n):
        res = res - f[i] * prior[i]
    res = res * c.inv_noise
    for i in range(n):
        res = res - u[i] * s.t[i]
    r = lambda i, j: s.info[_packed(min(i, j), max(i, j))]  # noqa: E731
    v = []
    for i in range(n):
        acc = r(i, 0) * u[0]
        for j in range(1, n):
            acc = acc + r(i, j) * u[j]
        v.append(acc)
    q = u[0] * v[0]
    for i in range(1, n):
        q = q + u[i] * v[i]
    w = c.forget / ops.maximum(q, TINY) * (q > TINY)  # forget along the sample's direction only
    info = tuple(r(i, j) - w * v[i] * v[j] + u[i] * u[j] for i in range(n) for j in range(i, n))
    g, definite = _solve(info, u, ops)
    t = [s.t[i] + g[i] * res for i in range(n)]
    t[0], t[2] = ops.minimum(t[0], c.t1_max), ops.maximum(t[2], c.t3_min)
    return tuple(t), info, definite, res


def pair_update(s: PairState, c, spread, rates, bases, coefficients, torque, alpha_dot, ok, ops=FLOAT) -> PairState:
    """One sample of one axis's pair estimator (the identifier's filtered form): ``rates`` the
    PAIR_RATES rates (the axis's own first), ``bases`` and ``coefficients`` its :func:`pair_regressor`
    pieces, ``torque`` the torque that acted, ``alpha_dot`` its encoder rate (c3 = torque - Dm
    alpha'), ``spread`` the axis's :data:`PRODUCT_SPREAD`, ``ok`` whether the sample's inputs are usable."""
    safe = lambda v: ops.where(ok, v, 0.0)  # noqa: E731  every branch computed: no NaN reaches min/max
    b = (safe(bases[0]), safe(bases[1]), safe(torque) - c.damping * safe(alpha_dot)) + tuple(safe(v) for v in bases[2:])
    started = s.count > 0
    mid = tuple(ops.where(started, 0.5 * (v + o), v) for v, o in zip(b, s.last))
    pairs = [lowpass2(s.filt[2 * j:2 * j + 2], x, c.a, started, ops)
             for j, x in enumerate(tuple(safe(r) for r in rates) + mid)]
    d = [ops.where(started, (pairs[j][1] - s.filt[2 * j + 1]) / c.dt, 0.0) for j in range(PAIR_RATES)]
    f = [pairs[PAIR_RATES + i][1] for i in range(N_PAIR)]
    for i, row in zip((0, 1) + tuple(range(3, N_PAIR)), coefficients):
        for m, coef in enumerate(row):
            f[i] = f[i] + safe(coef) * d[1 + m]
    t, info, definite, res = _learn(s, f, d[0], c, spread, ops)
    finite = definite & ops.isfinite(res)
    for v in t + info:
        finite = finite & ops.isfinite(v)
    learn = ok & (s.count >= c.warmup) & finite
    keep = lambda new, old: ops.where(learn, new, old)  # noqa: E731
    alarm = s.alarm + c.alarm_a * (res * res - s.alarm)
    changed = learn & (alarm > c.alarm_threshold)  # a new load: learnt afresh
    prior = pair_start(0.0 * s.count).info
    t = tuple(keep(a, o) for a, o in zip(t, s.t))
    info = tuple(ops.where(changed, p, keep(a, o)) for a, o, p in zip(info, s.info, prior))
    alarm = ops.where(changed, 0 * s.count, keep(alarm, s.alarm))
    filt = tuple(ops.where(ok, v, o) for v, o in zip((v for pair in pairs for v in pair), s.filt))
    last = tuple(ops.where(ok, v, o) for v, o in zip(b, s.last))
    # a value that is not finite is never kept (none can arise from the inputs; a corrupted state): the
    # estimate starts again at the prior, the filters at the next sample
    learnt = ops.isfinite(alarm)
    for v in t + info:
        learnt = learnt & ops.isfinite(v)
    sound = learnt
    for v in filt + last:
        sound = sound & ops.isfinite(v)
    warm = ok & (s.count >= c.warmup) & sound
    products = spread * t[3] * f[3]
    for i in range(4, N_PAIR):
        products = products + spread * t[i] * f[i]
    return PairState(
        t=tuple(ops.where(learnt, v, 0.0) for v in t),
        info=tuple(ops.where(learnt, v, p) for v, p in zip(info, prior)),
        filt=tuple(ops.where(sound, v, 0.0) for v in filt),
        last=tuple(ops.where(sound, v, 0.0) for v in last),
        count=ops.where(sound, ops.where(ok & ~changed, s.count + 1, 0 * s.count), 0 * s.count),
        alarm=ops.where(learnt, alarm, 0.0), restarted=ops.where(sound, False, True),
        products=ops.where(warm & ops.isfinite(products), products, 0.0))


def pair_estimate(s: PairState, c):
    """X = X_empty + prior_std * t (the first three unknowns)."""
    return tuple(xe + p * t for xe, p, t in zip(c.x_empty, c.prior_std, s.t[:3]))


class GimbalController:
    """The adaptive controllers of both axes of one gimbal (or of ``n`` gimbals at once), stepped
    from one sample of sensors: per axis the pair estimator (module docstring) -> smoothing
    filter -> its own schedule -> anti-windup PID, plus the products' feed-forward
    (:func:`feedforward`), with the one-axis controller's constants and kernels (:mod:`.controller`).

    Parameters
    ----------
    schedules : dict or sequence
        The pitch and roll :class:`GainSchedule` (``surfaces/pitch.json``, ``surfaces/roll.json``);
        both axes turn about one gimbal centre (the same ``pivot_height`` and ``gravity``).
    sample_time : float
        The controller period (s), at most the schedules' design period.
    n : int, optional
        Step ``n`` gimbals at once on numpy arrays of shape (n,) (None: one, on floats).
    feedforward : bool
        Add the products' feed-forward (the default, as the C runtime); False: the PIDs' torques
        alone, to measure what the feed-forward does.

    After each step: ``x_estimate`` and ``x_filtered`` (per axis: 3 values, or (3, n)), ``gains``
    (per axis), ``torque`` (per axis), ``clamped``, ``held_samples`` and ``nonfinite_resets`` (per
    axis, as the one-axis :class:`.controller.ControllerState`: a value of the axis's state, its pair
    estimator's, smoothing filter's, PID's or torque model's, found not finite and started again).
    """

    def __init__(self, schedules, sample_time: float, n: int | None = None, feedforward: bool = True):
        if isinstance(schedules, dict):
            schedules = [schedules[a] for a in AXES]
        self.schedules = dict(zip(AXES, schedules))
        p, r = self.schedules["pitch"], self.schedules["roll"]
        if (p.axis, r.axis) != AXES:
            raise ValueError(f"GimbalController: expected the pitch and the roll schedule, got {p.axis!r} and "
                             f"{r.axis!r}")
        if not (p.pivot_height == r.pivot_height and p.gravity == r.gravity):
            raise ValueError("GimbalController: both axes turn about one gimbal centre: plant.pivot_height and "
                             f"plant.gravity must agree ({p.pivot_height}, {p.gravity} against {r.pivot_height}, "
                             f"{r.gravity})")
        self.constants = {a: _pair_constants(controller_constants(s, sample_time)) for a, s in self.schedules.items()}
        self.k = p.pivot_height / p.gravity
        self.n, self.dt, self.feedforward = n, self.constants["pitch"].dt, bool(feedforward)
        self.ops = FLOAT if n is None else ARRAY
        self.reset()

    @classmethod
    def from_json(cls, pitch_path, roll_path, sample_time: float, n: int | None = None) -> "GimbalController":
        return cls([GainSchedule.load(pitch_path), GainSchedule.load(roll_path)], sample_time, n)

    def reset(self) -> None:
        """Both axes back to the empty box."""
        zero = 0.0 if self.n is None else np.zeros(self.n)
        self._id = {a: pair_start(zero) for a in AXES}
        self._pid = {a: PidState(zero, zero, zero, zero != zero, zero != zero) for a in AXES}
        self._torque = {a: zero for a in AXES}
        self.torque = {a: zero for a in AXES}
        self.held_samples = {a: 0 if self.n is None else np.zeros(self.n, dtype=np.int64) for a in AXES}
        self.nonfinite_resets = {a: 0 if self.n is None else np.zeros(self.n, dtype=np.int64) for a in AXES}
        self.x_estimate, self.x_filtered, self.gains, self.clamped = {}, {}, {}, {}
        for a, s in self.schedules.items():
            xe = self.constants[a].smoothing.x_empty
            self.x_estimate[a] = self.x_filtered[a] = xe if self.n is None else tuple(v + zero for v in xe)
            self.gains[a], self.clamped[a] = self._lookup(a, self.x_filtered[a])

    def _lookup(self, axis, x_f):
        s = self.schedules[axis]
        if self.n is None:
            return s.lookup(x_f[1], x_f[2])
        return tuple(s.gains_array(x_f[1], x_f[2])), s.domain.clamp_array(x_f[1], x_f[2])[2]

    def step(self, theta, theta_dot, alpha, alpha_dot, robot_rate, torque=(None, None)):
        """One period of both axes: the sensors (module docstring) in, the torques (pitch, roll)
        (N m, finite, each within its torque limit) out. On floats each quantity is a sequence of
        its values (2 per axis quantity, 3 robot rates) or None (none given), every value read by
        :func:`.controller.reading`, and this never raises for any value; a sequence of another
        length, or anything but a list, a tuple or an array of them, is refused (ValueError, :func:`quantity`).
        On arrays (``n``) the values are float arrays (NaN: not given)."""
        ops = self.ops
        given = ((theta, 2, "theta"), (theta_dot, 2, "theta_dot"), (alpha, 2, "alpha"), (alpha_dot, 2, "alpha_dot"),
                 (robot_rate, 3, "robot_rate"), (torque, 2, "torque"))
        if self.n is None:
            theta, theta_dot, alpha, alpha_dot, robot_rate, torque = (_readings(v, k, name) for v, k, name in given)
        else:
            theta, theta_dot, alpha, alpha_dot, robot_rate, torque = (quantity(v, k, name) for v, k, name in given)
            torque = (None, None) if torque is None else torque
        th, om, al, ad = (tuple(v) for v in (theta, theta_dot, alpha, alpha_dot))
        wx, wy, wz = robot_rate
        fin = ops.isfinite
        ok = fin(wx) & fin(wy) & fin(wz)
        for v in th + om + al + ad:
            ok = ok & fin(v)
        for v in (wx, wy, wz) + om + ad:  # physically possible readings only (RATE_FULL_SCALE)
            ok = ok & (abs(v) <= RATE_FULL_SCALE)
        for v in th + al:
            ok = ok & (abs(v) <= ANGLE_FULL_SCALE)
        safe = lambda v: ops.where(ok, v, 0.0)  # noqa: E731
        reg = pair_regressor(*(safe(v) for v in th + al), safe(ad[0]), safe(ad[1]), safe(om[1]), safe(om[0]),
                             safe(wx), safe(wy), safe(wz), self.k, ops)
        out = []
        for j, a in enumerate(AXES):
            c = self.constants[a]
            # the last command (the PID's and the feed-forward), checked with the PID's state as the C checks its
            # torque: 0 after a restart
            self._pid[a], self._torque[a], restarted = sound_output(self._pid[a]._replace(output=self.torque[a]),
                                                                    self._torque[a], ops)
            last = self._pid[a].output
            self._torque[a] = applied = torque_model(self._torque[a], last, torque[j], c.torque_step,
                                                     None if self.n is None else np, full_scale=c.torque_full_scale)
            bases, coefficients, rates = reg[a]
            self._id[a] = pair_update(self._id[a], c.identifier, PRODUCT_SPREAD[a], rates, bases, coefficients,
                                      applied, ad[j], ok & fin(applied), ops)
            x_est = pair_estimate(self._id[a], c.identifier)
            x_f, moved, again = smooth_step(self.x_filtered[a], x_est, ok, c.smoothing, ops)
            restarted, resets = restarted | self._id[a].restarted | again, self.nonfinite_resets[a]
            self.nonfinite_resets[a] = (min(resets + 1, COUNT_MAX) if restarted else resets) if self.n is None else \
                np.where(restarted, np.minimum(resets + 1, COUNT_MAX), resets)
            if self.n is None:
                if moved:
                    self.gains[a], self.clamped[a] = self._lookup(a, x_f)
            else:
                gains, clamped = self._lookup(a, x_f)
                self.gains[a] = tuple(np.where(moved, g, o) for g, o in zip(gains, self.gains[a]))
                self.clamped[a] = np.where(moved, clamped, self.clamped[a])
            self.x_estimate[a], self.x_filtered[a] = x_est, x_f
            self._pid[a], u, used, _ = pid_update(self._pid[a], th[j], gyro_rate(om[j], ops), *self.gains[a], c.pid,
                                                  ops)
            limit = c.pid.output_limit  # a sample the PID holds holds the command, feed-forward and all
            ff = feedforward(self._id[a].products, x_est[2], limit, ops) if self.feedforward else 0.0
            u = ops.where(used, ops.minimum(ops.maximum(u + ff, -limit), limit), last)
            held = self.held_samples[a]
            self.held_samples[a] = (0 if used else min(held + 1, COUNT_MAX)) if self.n is None else \
                np.where(used, 0, np.minimum(held + 1, COUNT_MAX))
            self.torque[a] = u
            out.append(u)
        return tuple(out)

    def state_of(self, axis: str) -> dict:
        """One axis's figures after the last step (floats or arrays)."""
        return {"x_estimate": self.x_estimate[axis], "x_filtered": self.x_filtered[axis], "gains": self.gains[axis],
                "clamped": self.clamped[axis], "torque": self.torque[axis], "held_samples": self.held_samples[axis],
                "nonfinite_resets": self.nonfinite_resets[axis]}


def feedforward(products, x3, limit: float, ops=FLOAT):
    """The torque (N m) that cancels what the box's products of inertia add to the joint's
    acceleration: - products / X3 (``products`` :attr:`PairState.products`, ``x3`` the pair
    estimate's X3, > 0 by its bound), within +-:data:`FEEDFORWARD_SHARE` of the torque ``limit``."""
    bound, v = FEEDFORWARD_SHARE * limit, -products / x3
    return ops.where(ops.isfinite(v), ops.minimum(ops.maximum(v, -bound), bound), 0.0)


def _pair_constants(c):
    """An axis's controller constants with the pair's filter (:data:`PAIR_FILTER`) in its identifier's."""
    a, warmup = filter_constants(PAIR_FILTER, c.identifier.dt)
    return c._replace(identifier=c.identifier._replace(a=a, warmup=warmup))


def quantity(values, width: int, name: str):
    """One quantity of :meth:`GimbalController.step` as given, checked: None (none given), or a list, a
    tuple or an array whose first axis has ``width`` entries. ValueError naming the quantity for
    anything else (a number, a string, a dict, a set, an iterator: what no two readers read alike), so
    that the Python runtime and the C driver read the same values."""
    if values is None:
        return None
    if isinstance(values, (list, tuple)) or (isinstance(values, np.ndarray) and values.ndim >= 1):
        if len(values) != width:
            raise ValueError(f"GimbalController.step: {name}: expected {width} values, got {len(values)}")
        return values
    raise ValueError(f"GimbalController.step: {name}: expected {width} values (a list, a tuple or an array) or "
                     f"None, got {type(values).__name__}")


def _readings(values, width: int, name: str) -> tuple:
    """One quantity of :meth:`GimbalController.step` on floats: ``width`` floats (NaN: not given)."""
    values = quantity(values, width, name)
    if values is None:
        return (math.nan,) * width
    return tuple(reading(v) for v in values)

