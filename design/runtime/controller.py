"""The adaptive controller of one axis (paper §3.2, Figure 6), for one gimbal or for many at once.

estimator -> smoothing filter -> gain scheduler -> anti-windup PID -> motor.

Sensor inputs, all in SI and with these signs (the paper's and the simulator's):

============== ========== =====================================================================
theta          rad        box tilt in the world, from the IMU; positive as a positive torque drives it
theta_dot      rad/s      the IMU's rate (gyro)
theta_ddot     rad/s^2    the IMU's angular acceleration, None where it is not measured
alpha_dot      rad/s      encoder rate: the box against the robot, theta' - phi'
torque         N m        the motor torque that acted over the last period, where measured (None:
                          the commands through the motor's lag, ``plant.torque_lag``: see below)
alpha          rad        encoder angle, theta - phi (None: integrated from alpha_dot, 0 at start
                          relative to theta, i.e. the robot level when the controller starts)
platform_accel rad/s^2    the robot's angular acceleration phi'' about this axis from its own IMU
                          (None: not measured)
============== ========== =====================================================================

A gimbal seldom measures its motor's torque: it knows the command. Without ``torque`` the
estimators are given the torque the commands produce through the current loop's first-order lag
tau_m (the surface document's ``plant.torque_lag``), exactly discretised for the held command,
``T_k = T_(k-1) + (1 - exp(-dt / tau_m)) (u_(k-1) - T_(k-1))`` from ``T_0 = 0``
(:func:`torque_model`); a measured torque replaces the model at its sample, if it is a reading (finite
and within :data:`TORQUE_FULL_SCALE` torque limits: the motor never exceeds its limit, and one
torque of 1e100 taken for a reading left X3 far off for seconds). The lag matters: the
command itself is ahead of the torque by tau_m, and that difference enters the regression as a
bias (with a 10 ms lag, X3 ends up tens of percent off).

In :class:`AdaptiveController` every input goes through :func:`reading`: anything that is not a
finite number (None, NaN, +-inf, an int beyond the doubles, a bool, a string) reads as not given,
as the C runtime reads its NaN "not given". A ``theta_ddot``, ``alpha`` or ``platform_accel`` not
given is not measured at this sample (the identifying estimator then runs its filtered form, or
integrates ``alpha_dot``), a ``torque`` not given (or beyond :data:`TORQUE_FULL_SCALE` torque
limits) is modelled, a ``theta`` or ``theta_dot`` not given holds the torque and an ``alpha_dot``
not given makes the sample one the estimators cannot use. A rate beyond the gyro's full scale
(``RATE_FULL_SCALE``) teaches the estimator nothing, and the PID damps it clipped there
(:func:`gyro_rate`). In :class:`BatchController` an input not measured is None for all, and a NaN
in an array is a lost sample.

:class:`AdaptiveController` is one controller on Python floats; :class:`BatchController`
steps many on numpy arrays with the same kernels (:mod:`.pid`, :mod:`.identifier`), so a
Monte Carlo over many boxes costs one numpy operation per operation, not one per box.

Both controllers share their constants (:func:`controller_constants`) and kernels: the
estimators', the smoothing filter's (:mod:`.smoothing`: the estimate kept inside x_empty +-
``ESTIMATE_BOX`` spreads, so the filtered X and the gains stay finite whatever the sensors say)
and the PID's; the C runtime (``design/runtime/c``) does the same arithmetic.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .estimator import MATH_OPS, estimate, estimate_batch, regressor, weights
from .identifier import (
    RATE_FULL_SCALE,
    WARMUP_TAUS,
    IdentifierConstants,
    identifier_constants,
    identifier_estimate,
    identifier_start,
    identifier_update,
)
from .ops import ARRAY, FLOAT
from .pid import ANGLE_FULL_SCALE, PidConstants, PidState, pid_constants, pid_update
from .schedule import GainSchedule
from .smoothing import ESTIMATE_BOX, SmoothingConstants, smooth, smooth_step, smoothing_constants

__all__ = ["ESTIMATORS", "ESTIMATE_BOX", "COUNT_MAX", "SAMPLE_TIME_TOLERANCE", "PERIOD_DIVISOR", "WARMUP_TAUS",
           "TORQUE_FULL_SCALE",
           "ControllerState", "ControllerConstants", "check_period", "controller_constants", "reading",
           "torque_model", "gyro_rate", "sound_output", "AdaptiveController", "BatchController"]

ESTIMATORS = ("identifying", "paper")
"""The estimators: "identifying" (recursive least squares on the moving robot's model, the
default) and "paper" (Sim & Jin's memoryless least squares, eq. 5-15)."""

COUNT_MAX = 2**32 - 1
"""The largest count kept (the C runtime's uint32_t): :attr:`ControllerState.held_samples` and
:attr:`~ControllerState.nonfinite_resets` stop there, and the identifying estimator's warm-up must
stay below it."""

SAMPLE_TIME_TOLERANCE = 1e-6
"""A period this much (relative) longer than the design's is still the design's: a float
0.001f is 1.00000005e-3 s."""
PERIOD_DIVISOR = 1000
"""The shortest period supported is the design's divided by this."""
TORQUE_FULL_SCALE = 10.0
"""A measured torque beyond this many torque limits (``plant.torque_limit``) is no reading of the
motor, whose commands never exceed the limit (ten leave room for any sensor's error): it reads as not
measured, and the torque is modelled (the C runtime's ``GIMBAL_TORQUE_FULL_SCALE``)."""


@dataclass
class ControllerState:
    """What the adaptive controller did at its last step."""

    x_estimate: np.ndarray
    x_filtered: np.ndarray
    gains: tuple[float, float, float]
    clamped: bool
    saturated: bool
    torque: float
    held_samples: int
    """Samples in a row whose theta or theta_dot could not be used (not finite, or the PID's
    terms overflowed): the torque was held at the last one; 0 after a sample used, at most
    :data:`COUNT_MAX`. The hook for an IMU timeout: past its budget (held_samples * dt), fail safe."""
    nonfinite_resets: int = 0
    """Samples since construction or :meth:`~AdaptiveController.reset` at which a value of the state
    was found not finite and started again: the identifying estimator's estimate, information, alarm,
    filters or integrated encoder angle (:mod:`.identifier`: the estimate at the prior, the filters
    after their warm-up, the angle at theta), the smoothing filter (at x_empty, :mod:`.smoothing`),
    the PID's state or the torque model (at 0, :func:`sound_output`). With the readings bounded as
    the step reads them no input leads there (a corrupted memory does, or a schedule whose box is
    wider than the doubles): 0 on a sane run. Counted once per sample, at most :data:`COUNT_MAX`, back
    to 0 by a reset only: a hook for logging; no value that is not finite is ever kept."""


def reading(value) -> float:
    """A sensor input as a float, never raising: a float as it is (NaN and +-inf included); any
    other real number (an int, a numpy integer or float, a Fraction) as the nearest double, NaN
    where it is beyond the doubles (an int of 400 digits); NaN for anything else (None, a bool or
    numpy bool, a string, a complex, an array, a Decimal). NaN, like +-inf, reads as not given."""
    if type(value) is float:
        return value
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        try:
            return float(value)
        except (ArithmeticError, TypeError, ValueError):  # beyond the doubles, or a number that is none
            return math.nan
    return math.nan


def check_period(schedule: GainSchedule, sample_time: float) -> float:
    """The controller period, checked against the one the surfaces were designed for (ValueError)."""
    dt, design = float(sample_time), schedule.sample_time
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"sample_time {sample_time!r} s: expected a finite period > 0")
    if dt > design * (1 + SAMPLE_TIME_TOLERANCE):
        raise ValueError(f"sample_time {sample_time!r} s: the surfaces are designed for a controller period of "
                         f"at most {design:g} s (loop delay {schedule.loop_delay:g} s); a slower "
                         "loop has less margin than they promise")
    if dt < design / PERIOD_DIVISOR:
        raise ValueError(f"sample_time {sample_time!r} s: shorter than {design / PERIOD_DIVISOR:g} s, a thousandth "
                         f"of the design's period ({design:g} s), the shortest supported (the filters' per-sample "
                         "steps would drown in rounding in float)")
    return dt


class ControllerConstants(NamedTuple):
    """Everything a controller derives from its schedule and period: the PID's, the smoothing
    filter's and (identifying estimator) the estimator's constants."""

    dt: float
    estimator: str
    torque_step: float
    """1 - exp(-dt / tau_m): the share of the command's change the motor's torque follows in one
    period (1 without a lag)."""
    torque_full_scale: float
    """N m, :data:`TORQUE_FULL_SCALE` torque limits: the largest measured torque read as one."""
    pid: PidConstants
    smoothing: SmoothingConstants
    identifier: IdentifierConstants | None


def controller_constants(schedule: GainSchedule, sample_time: float, estimator: str = "identifying",
                         d_filter: float | None = None, integrator_limit: float | None = None) -> ControllerConstants:
    """The constants of a controller of ``schedule`` at ``sample_time`` (ValueError for a period or
    estimator the schedule does not support)."""
    dt = check_period(schedule, sample_time)
    ident = schedule.identifying
    if ident is not None and not WARMUP_TAUS * ident.filter / dt <= COUNT_MAX - 1:  # ceil of it: the warm-up
        raise ValueError(f"{schedule.source}: estimator.identifying.filter {ident.filter:g} s: its warm-up, "
                         f"{WARMUP_TAUS} filter / sample_time samples, does not fit the runtime's sample count "
                         f"({COUNT_MAX})")
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator: expected one of {ESTIMATORS}, got {estimator!r}")
    if estimator == "identifying" and ident is None:
        raise ValueError(f"{schedule.source}: a version-{schedule.version} document has no settings of the "
                         "identifying estimator; export it again, or use estimator='paper'")
    pid = pid_constants(dt, schedule.d_filter if d_filter is None else d_filter, schedule.torque_limit,
                        schedule.integrator_limit if integrator_limit is None else integrator_limit)
    smoothing = smoothing_constants(schedule.x_empty, None if ident is None else ident.prior_std,
                                    schedule.smoothing_time_constant, dt)
    identifier = identifier_constants(ident, schedule.x_empty, schedule.damping, schedule.pivot_height,
                                      schedule.gravity, dt) if estimator == "identifying" else None
    lag = schedule.torque_lag
    torque_step = -math.expm1(-dt / lag) if lag > 0 else 1.0
    return ControllerConstants(dt, estimator, torque_step, TORQUE_FULL_SCALE * schedule.torque_limit, pid, smoothing,
                               identifier)


def torque_model(model, last_output, torque, step: float, ops=None, *, full_scale: float = math.inf):
    """The torque that acted over the last period: ``torque`` where measured (finite, and within
    ``full_scale``: ``ControllerConstants.torque_full_scale``), else the model ``model`` moved
    ``step`` of the way to the last command (module docstring). Floats (``torque`` None: not
    measured), or arrays with ``ops`` numpy."""
    lagged = model + step * (last_output - model)
    if ops is None:
        return lagged if torque is None or not (math.isfinite(torque) and abs(torque) <= full_scale) else float(torque)
    return lagged if torque is None else ops.where(ops.isfinite(torque) & (abs(torque) <= full_scale), torque, lagged)


def gyro_rate(rate, ops=FLOAT):
    """The rate the PID damps: a finite ``rate`` within the gyro's full scale (``RATE_FULL_SCALE``,
    as a gyro clips it: a filtered rate of 1e307 from one absurd sample held the motor at its torque
    limit for 8 s), NaN and +-inf as they are (not given)."""
    return ops.where(ops.isfinite(rate), ops.minimum(ops.maximum(rate, -RATE_FULL_SCALE), RATE_FULL_SCALE), rate)


def sound_output(pid: PidState, torque, ops=FLOAT):
    """(PID state, torque model, whether they started again): a PID state (integrator, filtered rate,
    last output) or a torque model that is not finite, which the kernels never leave (a corrupted
    state), starts again at 0 as at reset. Floats, or arrays with ``ops`` :data:`.ops.ARRAY`."""
    sound = ops.isfinite(torque) & ops.isfinite(pid.integral) & ops.isfinite(pid.rate_f) & ops.isfinite(pid.output)
    start = (0.0, 0.0, 0.0, False, False)
    return (PidState(*(ops.where(sound, v, z) for v, z in zip(pid, start))), ops.where(sound, torque, 0.0),
            ops.where(sound, False, True))


class AdaptiveController:
    """The adaptive controller for one axis (paper Figure 6).

    Parameters
    ----------
    schedule : GainSchedule
        The axis's surfaces and settings (``surfaces/<axis>.json``).
    sample_time : float
        Controller period (s), at most the one the surfaces were designed for
        (``schedule.sample_time``).
    d_filter, integrator_limit : float, optional
        Override the document's ``controller`` values.
    estimator : str
        "identifying" (default) or "paper" (:data:`ESTIMATORS`).
    refine : bool
        The paper estimator: null-space refinement (eq. 9-15) on top of least squares (eq. 8).
    """

    def __init__(self, schedule: GainSchedule, sample_time: float, d_filter: float | None = None,
                 integrator_limit: float | None = None, estimator: str = "identifying", refine: bool = True):
        self.constants = controller_constants(schedule, sample_time, estimator, d_filter, integrator_limit)
        self.schedule, self.estimator, self.refine, self.dt = schedule, estimator, refine, self.constants.dt
        self._x_empty = self.constants.smoothing.x_empty
        self.reset()

    @classmethod
    def from_json(cls, path, sample_time: float, **kwargs) -> "AdaptiveController":
        return cls(GainSchedule.load(path), sample_time, **kwargs)

    def reset(self) -> None:
        """Back to the empty box: estimator, filter, PID state and gains as at construction."""
        self._id_state = identifier_start() if self.estimator == "identifying" else None
        self._x_f = self._x_empty
        self._pid_state = PidState(0.0, 0.0, 0.0, False, False)
        self._torque = 0.0  # the torque model (module docstring)
        gains = self.schedule.gains(self._x_empty[1], self._x_empty[2])
        self.state = ControllerState(np.array(self._x_empty), np.array(self._x_empty), gains, False, False, 0.0, 0, 0)

    def _estimate(self, theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel):
        """The estimator's X for this sample, whether the sample was good and whether the
        estimator's state started again (floats in, NaN: not given)."""
        if self.estimator == "identifying":
            theta_ddot, alpha, platform_accel = (None if not math.isfinite(v) else v
                                                 for v in (theta_ddot, alpha, platform_accel))
            c = self.constants.identifier
            self._id_state, ok = identifier_update(self._id_state, c, theta, theta_dot, alpha_dot, applied,
                                                   theta_ddot, alpha, platform_accel)
            return identifier_estimate(self._id_state, c), ok, self._id_state.restarted
        ok = all(math.isfinite(v) for v in (theta, theta_dot, theta_ddot, alpha_dot)) and abs(theta) <= ANGLE_FULL_SCALE
        if not ok:
            return tuple(self.state.x_estimate), False, False
        n = regressor(theta, applied, alpha_dot, self.schedule.damping, ops=MATH_OPS)
        w = weights(self.schedule.weight_factors, theta, applied) if self.refine else None
        return tuple(estimate(self._x_empty, n, theta_ddot, w).tolist()), True, False

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None) -> float:
        """One period: sensors in (module docstring for units and signs), torque out (N m).

        Every input is read by :func:`reading`: anything that is not a finite number (None,
        NaN, +-inf, an int beyond the doubles, a bool, a string) reads as not given, as NaN in
        the C runtime. A sample the estimator cannot use leaves the estimate, the filtered X
        and the gains as they are. A theta or theta_dot not given (or a theta beyond +-pi,
        :data:`.pid.ANGLE_FULL_SCALE`, which no IMU reports) also leaves the PID
        untouched and returns the last torque (``state.held_samples`` counts such samples in
        a row); the identifying estimator still runs on it: it learns nothing from it, but its
        filtered form's filters restart, and with ``alpha`` not given an ``alpha_dot`` that is a
        reading (finite, within ``RATE_FULL_SCALE``) still advances the integrated encoder
        angle. A rate beyond that full scale teaches the estimator nothing and reaches the PID
        clipped there; a measured torque beyond :data:`TORQUE_FULL_SCALE` torque limits reads as
        not measured. A value of the state found not finite starts again
        (``state.nonfinite_resets`` counts such samples). The output is always finite and within
        the torque limit; this never raises.
        """
        theta, theta_dot, theta_ddot, alpha_dot, torque, alpha, platform_accel = (
            reading(v) for v in (theta, theta_dot, theta_ddot, alpha_dot, torque, alpha, platform_accel))
        self._pid_state, self._torque, restarted_pid = sound_output(self._pid_state, self._torque)
        applied = self._torque = torque_model(self._torque, self._pid_state.output, torque,
                                              self.constants.torque_step, full_scale=self.constants.torque_full_scale)
        x_est, ok, restarted = self._estimate(theta, theta_dot, theta_ddot, alpha_dot, applied, alpha,
                                              platform_accel)
        gains, clamped = self.state.gains, self.state.clamped
        self._x_f, moved, again = smooth_step(self._x_f, x_est, ok, self.constants.smoothing)
        if moved:
            gains, clamped = self.schedule.lookup(self._x_f[1], self._x_f[2])
        self._pid_state, u, used, _ = pid_update(self._pid_state, theta, gyro_rate(theta_dot), *gains,
                                                 self.constants.pid)
        held = 0 if used else min(self.state.held_samples + 1, COUNT_MAX)
        resets = self.state.nonfinite_resets
        if restarted_pid or restarted or again:
            resets = min(resets + 1, COUNT_MAX)
        self.state = ControllerState(np.array(x_est), np.array(self._x_f), gains, clamped, self._pid_state.saturated, u,
                                     held, resets)
        return u


class BatchController:
    """``n`` adaptive controllers of one axis, stepped at once on numpy arrays of shape (n,).

    The same constants, kernels and arithmetic as :class:`AdaptiveController` (their outputs
    agree to the last bit with the identifying estimator, to rounding, 1e-16, with the paper's,
    whose batch form sums N^T X_empty as a matrix product), for simulations of many boxes.
    Inputs that are not measured are None for all.
    """

    def __init__(self, schedule: GainSchedule, n: int, sample_time: float, estimator: str = "identifying", *,
                 refine: bool = True):
        self.constants = controller_constants(schedule, sample_time, estimator)
        self.schedule, self.n, self.refine, self.dt, self.mode = schedule, int(n), refine, self.constants.dt, estimator
        self._x_empty = np.asarray(schedule.x_empty, dtype=float)[:, None] * np.ones(self.n)
        self.reset()

    def reset(self) -> None:
        zero = np.zeros(self.n)
        self._id_state = identifier_start(zero) if self.mode == "identifying" else None
        self.x_estimate = self._x_empty.copy()
        self.x_filtered = self.x_estimate.copy()
        self.gains = self.schedule.gains_array(*self.x_filtered[1:])
        self._pid_state = PidState(zero, zero, zero, zero != zero, zero != zero)
        self.output = self._torque = zero

    def settle(self, x, integral=None):
        """Start every box at rest with its load, on the loop's slow mode: the estimate and its filter at
        ``x`` (3, n), the gains read there, the integrator at ``integral`` (N m, (n,); default the holding
        torque -X2 / X3: the box settled level) within the integrator limit, and the last output and the
        modelled torque at the torque that holds the box at rest at the angle where the integrator leaves
        it: X1 theta + X2 + X3 (I - Kp theta) = 0 (small angles, no rate). Returns (theta, torque) of that
        rest, (n,) each, the plant's start. The identifying estimator's own state still starts empty (it
        learns from the data); the paper's re-estimates at every sample."""
        x = np.broadcast_to(np.asarray(x, dtype=float), (3, self.n)).copy()
        limit = self.constants.pid.integrator_limit
        hold = -x[1] / x[2]
        i0 = np.clip(hold if integral is None else np.broadcast_to(np.asarray(integral, float), (self.n,)),
                     -limit, limit)
        self.x_estimate, self.x_filtered = x, x.copy()
        self.gains = self.schedule.gains_array(x[1], x[2])
        theta = (i0 - hold) / (self.gains[0] - x[0] / x[2])
        torque = i0 - self.gains[0] * theta
        zero = np.zeros(self.n)
        self._pid_state = PidState(i0, zero, torque, zero != zero, zero != zero)
        self.output = self._torque = torque
        return theta, torque

    def _estimate(self, theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel):
        if self.mode == "identifying":
            c = self.constants.identifier
            self._id_state, ok = identifier_update(self._id_state, c, theta, theta_dot, alpha_dot, applied,
                                                   theta_ddot, alpha, platform_accel, ops=ARRAY)
            return np.array(identifier_estimate(self._id_state, c)), ok
        if theta_ddot is None:  # the paper's estimator needs the measured acceleration
            return self.x_estimate, np.zeros(self.n, dtype=bool)
        ok = (abs(theta) <= ANGLE_FULL_SCALE) & np.isfinite(theta_dot) & np.isfinite(theta_ddot) \
            & np.isfinite(alpha_dot)
        n = np.column_stack(regressor(theta, applied, alpha_dot, self.schedule.damping))
        w = np.column_stack(weights(self.schedule.weight_factors, theta, applied, ops=np)) if self.refine else None
        x = estimate_batch(self.schedule.x_empty, n, theta_ddot, w).T
        return np.where(ok, x, self.x_estimate), ok

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None):
        """One period of every controller: arrays (n,) in, torques (n,) out."""
        applied = self._torque = torque_model(self._torque, self.output, torque, self.constants.torque_step, ops=np,
                                              full_scale=self.constants.torque_full_scale)
        x_est, ok = self._estimate(theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel)
        self.x_estimate = x_est
        x_f, moved = smooth(self.x_filtered, x_est, ok, self.constants.smoothing, ops=ARRAY)
        self.x_filtered = np.array(x_f)
        self.gains = np.where(moved, self.schedule.gains_array(self.x_filtered[1], self.x_filtered[2]), self.gains)
        rate = gyro_rate(theta_dot, ARRAY)
        self._pid_state, self.output, _, _ = pid_update(self._pid_state, theta, rate, *self.gains, self.constants.pid,
                                                        ops=ARRAY)
        return self.output
