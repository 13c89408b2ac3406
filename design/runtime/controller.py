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
(:func:`torque_model`); a measured torque replaces the model at its sample. The lag matters: the
command itself is ahead of the torque by tau_m, and that difference enters the regression as a
bias (with a 10 ms lag, X3 ends up tens of percent off).

In :class:`AdaptiveController` a non-finite ``theta_ddot``, ``alpha`` or ``platform_accel``
reads as None, not measured at this sample, as the C runtime reads its NaN "not given" (the
identifying estimator then runs its filtered form, or integrates ``alpha_dot``); in
:class:`BatchController` an input not measured is None for all, and a NaN in an array is a
lost sample.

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
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .estimator import MATH_OPS, estimate, estimate_batch, regressor, weights
from .identifier import (
    WARMUP_TAUS,
    IdentifierConstants,
    identifier_constants,
    identifier_estimate,
    identifier_start,
    identifier_update,
)
from .ops import ARRAY
from .pid import PidConstants, PidState, pid_constants, pid_update
from .schedule import GainSchedule
from .smoothing import ESTIMATE_BOX, SmoothingConstants, smooth, smoothing_constants

__all__ = ["ESTIMATORS", "ESTIMATE_BOX", "COUNT_MAX", "SAMPLE_TIME_TOLERANCE", "PERIOD_DIVISOR", "WARMUP_TAUS",
           "ControllerState", "ControllerConstants", "check_period", "controller_constants", "torque_model",
           "AdaptiveController", "BatchController"]

ESTIMATORS = ("identifying", "paper")
"""The estimators: "identifying" (recursive least squares on the moving robot's model, the
default) and "paper" (Sim & Jin's memoryless least squares, eq. 5-15)."""

COUNT_MAX = 2**32 - 1
"""The largest sample count kept (the C runtime's uint32_t): :attr:`ControllerState.held_samples`
stops there, and the identifying estimator's warm-up must stay below it."""

SAMPLE_TIME_TOLERANCE = 1e-6
"""A period this much (relative) longer than the design's is still the design's: a float
0.001f is 1.00000005e-3 s."""
PERIOD_DIVISOR = 1000
"""The shortest period supported is the design's divided by this."""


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
    return ControllerConstants(dt, estimator, torque_step, pid, smoothing, identifier)


def torque_model(model, last_output, torque, step: float, ops=None):
    """The torque that acted over the last period: ``torque`` where measured (finite), else the
    model ``model`` moved ``step`` of the way to the last command (module docstring). Floats
    (``torque`` None: not measured), or arrays with ``ops`` numpy."""
    lagged = model + step * (last_output - model)
    if ops is None:
        return lagged if torque is None or not math.isfinite(torque) else float(torque)
    return lagged if torque is None else ops.where(ops.isfinite(torque), torque, lagged)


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
        self.state = ControllerState(np.array(self._x_empty), np.array(self._x_empty), gains, False, False, 0.0, 0)

    def _estimate(self, theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel):
        """The estimator's X for this sample and whether the sample was good."""
        if self.estimator == "identifying":
            theta_ddot, alpha, platform_accel = (None if v is None or not math.isfinite(v) else v
                                                 for v in (theta_ddot, alpha, platform_accel))
            c = self.constants.identifier
            self._id_state, ok = identifier_update(self._id_state, c, theta, theta_dot, alpha_dot, applied,
                                                   theta_ddot, alpha, platform_accel)
            return identifier_estimate(self._id_state, c), ok
        ok = theta_ddot is not None and all(math.isfinite(v) for v in (theta, theta_dot, theta_ddot, alpha_dot))
        if not ok:
            return tuple(self.state.x_estimate), False
        n = regressor(theta, applied, alpha_dot, self.schedule.damping, ops=MATH_OPS)
        w = weights(self.schedule.weight_factors, theta, applied) if self.refine else None
        return tuple(estimate(self._x_empty, n, theta_ddot, w).tolist()), True

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None) -> float:
        """One period: sensors in (module docstring for units and signs), torque out (N m).

        A sample the estimator cannot use leaves the estimate, the filtered X and the gains
        as they are. A non-finite theta or theta_dot also leaves the PID untouched and
        returns the last torque (``state.held_samples`` counts such samples in a row); the
        identifying estimator still runs on it: it learns nothing from it, but its filtered
        form's filters restart, and with ``alpha`` not given a finite ``alpha_dot`` still
        advances the integrated encoder angle. The output is always finite and within the
        torque limit; this never raises.
        """
        applied = self._torque = torque_model(self._torque, self._pid_state.output, torque,
                                              self.constants.torque_step)
        x_est, ok = self._estimate(theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel)
        gains, clamped = self.state.gains, self.state.clamped
        self._x_f, moved = smooth(self._x_f, x_est, ok, self.constants.smoothing)
        if moved:
            gains, clamped = self.schedule.lookup(self._x_f[1], self._x_f[2])
        self._pid_state, u, used, _ = pid_update(self._pid_state, theta, theta_dot, *gains, self.constants.pid)
        held = 0 if used else min(self.state.held_samples + 1, COUNT_MAX)
        self.state = ControllerState(np.array(x_est), np.array(self._x_f), gains, clamped, self._pid_state.saturated, u,
                                     held)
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

    def _estimate(self, theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel):
        if self.mode == "identifying":
            c = self.constants.identifier
            self._id_state, ok = identifier_update(self._id_state, c, theta, theta_dot, alpha_dot, applied,
                                                   theta_ddot, alpha, platform_accel, ops=ARRAY)
            return np.array(identifier_estimate(self._id_state, c)), ok
        if theta_ddot is None:  # the paper's estimator needs the measured acceleration
            return self.x_estimate, np.zeros(self.n, dtype=bool)
        ok = np.isfinite(theta) & np.isfinite(theta_dot) & np.isfinite(theta_ddot) & np.isfinite(alpha_dot)
        n = np.column_stack(regressor(theta, applied, alpha_dot, self.schedule.damping))
        w = np.column_stack(weights(self.schedule.weight_factors, theta, applied, ops=np)) if self.refine else None
        x = estimate_batch(self.schedule.x_empty, n, theta_ddot, w).T
        return np.where(ok, x, self.x_estimate), ok

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None):
        """One period of every controller: arrays (n,) in, torques (n,) out."""
        applied = self._torque = torque_model(self._torque, self.output, torque, self.constants.torque_step, ops=np)
        x_est, ok = self._estimate(theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel)
        self.x_estimate = x_est
        x_f, moved = smooth(self.x_filtered, x_est, ok, self.constants.smoothing, ops=ARRAY)
        self.x_filtered = np.array(x_f)
        self.gains = np.where(moved, self.schedule.gains_array(self.x_filtered[1], self.x_filtered[2]), self.gains)
        self._pid_state, self.output, _, _ = pid_update(self._pid_state, theta, theta_dot, *self.gains,
                                                        self.constants.pid, ops=ARRAY)
        return self.output
