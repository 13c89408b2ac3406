"""The adaptive controller of one axis (paper §3.2, Figure 6), for one gimbal or for many at once.

estimator -> smoothing filter -> gain scheduler -> anti-windup PID -> motor.

Sensor inputs, all in SI and with these signs (the paper's and the simulator's):

============== ========== =====================================================================
theta          rad        box tilt in the world, from the IMU; positive as a positive torque drives it
theta_dot      rad/s      the IMU's rate (gyro)
theta_ddot     rad/s^2    the IMU's angular acceleration, None where it is not measured
alpha_dot      rad/s      encoder rate: the box against the robot, theta' - phi'
torque         N m        the motor torque applied during the last period (None: the last output)
alpha          rad        encoder angle, theta - phi (None: integrated from alpha_dot, 0 at start
                          relative to theta, i.e. the robot level when the controller starts)
platform_accel rad/s^2    the robot's angular acceleration phi'' about this axis from its own IMU
                          (None: not measured)
============== ========== =====================================================================

:class:`AdaptiveController` is one controller on Python floats; :class:`BatchController`
steps many on numpy arrays with the same kernels (:mod:`.pid`, :mod:`.identifier`), so a
Monte Carlo over many boxes costs one numpy operation per operation, not one per box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .estimator import MATH_OPS, estimate, estimate_batch, regressor, weights
from .identifier import identifier_constants, identifier_estimate, identifier_start, identifier_update
from .ops import ARRAY, FLOAT
from .pid import PidState, pid_constants, pid_update
from .schedule import GainSchedule

__all__ = ["ESTIMATORS", "ControllerState", "AdaptiveController", "BatchController"]

ESTIMATORS = ("identifying", "paper")
"""The estimators: "identifying" (recursive least squares on the moving robot's model, the
default) and "paper" (Sim & Jin's memoryless least squares, eq. 5-15)."""


@dataclass
class ControllerState:
    """What the adaptive controller did at its last step."""

    x_estimate: np.ndarray
    x_filtered: np.ndarray
    gains: tuple[float, float, float]
    clamped: bool
    saturated: bool
    torque: float


def _check(schedule: GainSchedule, sample_time: float, estimator: str) -> None:
    if not (math.isfinite(sample_time) and 0 < sample_time <= schedule.sample_time * (1 + 1e-9)):
        raise ValueError(f"sample_time {sample_time!r} s: the surfaces are designed for a controller period of "
                         f"at most {schedule.sample_time:g} s (loop delay {schedule.loop_delay:g} s); a slower "
                         "loop has less margin than they promise")
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator: expected one of {ESTIMATORS}, got {estimator!r}")
    if estimator == "identifying" and schedule.identifying is None:
        raise ValueError(f"{schedule.source}: a version-{schedule.version} document has no settings of the "
                         "identifying estimator; export it again, or use estimator='paper'")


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
        _check(schedule, sample_time, estimator)
        self.schedule, self.estimator, self.refine = schedule, estimator, refine
        self.dt = float(sample_time)
        self._x_empty = tuple(float(v) for v in schedule.x_empty)
        self._smooth = self.dt / (schedule.smoothing_time_constant + self.dt)
        self._pid = pid_constants(self.dt, schedule.d_filter if d_filter is None else d_filter,
                                  schedule.torque_limit,
                                  schedule.integrator_limit if integrator_limit is None else integrator_limit)
        if estimator == "identifying":
            self._ident = identifier_constants(schedule.identifying, schedule.x_empty, schedule.damping,
                                               schedule.pivot_height, schedule.gravity, self.dt)
        self.reset()

    @classmethod
    def from_json(cls, path, sample_time: float, **kwargs) -> "AdaptiveController":
        return cls(GainSchedule.load(path), sample_time, **kwargs)

    def reset(self) -> None:
        """Back to the empty box: estimator, filter, PID state and gains as at construction."""
        self._id_state = identifier_start() if self.estimator == "identifying" else None
        self._x_f = self._x_empty
        self._pid_state = PidState(0.0, 0.0, 0.0, False, False)
        gains = self.schedule.gains(self._x_empty[1], self._x_empty[2])
        self.state = ControllerState(np.array(self._x_empty), np.array(self._x_empty), gains, False, False, 0.0)

    @property
    def pid_state(self) -> PidState:
        return self._pid_state

    def _estimate(self, theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel):
        """The estimator's X for this sample and whether the sample was good."""
        if self.estimator == "identifying":
            self._id_state, ok = identifier_update(self._id_state, self._ident, theta, theta_dot, alpha_dot, applied,
                                                   theta_ddot, alpha, platform_accel)
            return identifier_estimate(self._id_state, self._ident), ok
        ok = theta_ddot is not None and all(math.isfinite(v) for v in (theta, theta_dot, theta_ddot, alpha_dot))
        if not ok:
            return tuple(self.state.x_estimate), False
        n = regressor(theta, applied, alpha_dot, self.schedule.damping, ops=MATH_OPS)
        w = weights(self.schedule.weight_factors, theta, applied) if self.refine else None
        return tuple(estimate(self._x_empty, n, theta_ddot, w).tolist()), True

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None) -> float:
        """One period: sensors in (module docstring for units and signs), torque out (N m).

        A non-finite sensor value leaves the estimate and the gains as they are; a
        non-finite theta or theta_dot also leaves the PID untouched and returns the last
        torque. The output is always finite and within the torque limit.
        """
        applied = self._pid_state.output if torque is None or not math.isfinite(torque) else float(torque)
        x_est, ok = self._estimate(theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel)
        gains, clamped = self.state.gains, self.state.clamped
        if ok:
            a = self._smooth
            self._x_f = tuple(f + a * (x - f) for f, x in zip(self._x_f, x_est))
            gains, clamped = self.schedule.lookup(self._x_f[1], self._x_f[2])
        self._pid_state, u, _, _ = pid_update(self._pid_state, theta, theta_dot, *gains, self._pid)
        self.state = ControllerState(np.array(x_est), np.array(self._x_f), gains, clamped, self._pid_state.saturated, u)
        return u


class BatchController:
    """``n`` adaptive controllers of one axis, stepped at once on numpy arrays of shape (n,).

    The same kernels and arithmetic as :class:`AdaptiveController` (their outputs agree to
    the last bit), for simulations of many boxes. Besides the estimators, the gains may be
    ``given`` per controller (``gains``, shape (3, n): a fixed PID each) or read off the
    schedule at a ``given`` X (``x``, shape (3, n): the schedule with a perfect estimator).
    Inputs that are not measured are None for all.
    """

    def __init__(self, schedule: GainSchedule, n: int, sample_time: float, estimator: str = "identifying", *,
                 gains=None, x=None, refine: bool = True):
        self.schedule, self.n, self.refine, self.dt = schedule, int(n), refine, float(sample_time)
        self.mode = "gains" if gains is not None else "x" if x is not None else estimator
        _check(schedule, sample_time, estimator if self.mode in ESTIMATORS else "paper")
        self._x_empty = np.asarray(schedule.x_empty, dtype=float)[:, None] * np.ones(self.n)
        self._smooth = self.dt / (schedule.smoothing_time_constant + self.dt)
        self._pid = pid_constants(self.dt, schedule.d_filter, schedule.torque_limit, schedule.integrator_limit)
        self._given_gains = None if gains is None else np.broadcast_to(np.asarray(gains, float), (3, self.n)).copy()
        self._given_x = None if x is None else np.broadcast_to(np.asarray(x, float), (3, self.n)).copy()
        if self.mode == "identifying":
            self._ident = identifier_constants(schedule.identifying, schedule.x_empty, schedule.damping,
                                               schedule.pivot_height, schedule.gravity, self.dt)
        self.reset()

    def reset(self) -> None:
        zero = np.zeros(self.n)
        self._id_state = identifier_start(zero) if self.mode == "identifying" else None
        self.x_estimate = self._given_x.copy() if self.mode == "x" else self._x_empty.copy()
        self.x_filtered = self.x_estimate.copy()
        self.gains = self._given_gains if self.mode == "gains" else self.schedule.gains_array(*self.x_filtered[1:])
        self._pid_state = PidState(zero, zero, zero, zero != zero, zero != zero)
        self.output = zero

    def _estimate(self, theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel):
        if self.mode == "identifying":
            self._id_state, ok = identifier_update(self._id_state, self._ident, theta, theta_dot, alpha_dot, applied,
                                                   theta_ddot, alpha, platform_accel, ops=ARRAY)
            return np.array(identifier_estimate(self._id_state, self._ident)), ok
        if theta_ddot is None:  # the paper's estimator needs the measured acceleration
            return self.x_estimate, np.zeros(self.n, dtype=bool)
        ok = np.isfinite(theta) & np.isfinite(theta_dot) & np.isfinite(theta_ddot) & np.isfinite(alpha_dot)
        n = np.column_stack(regressor(theta, applied, alpha_dot, self.schedule.damping))
        w = np.column_stack(weights(self.schedule.weight_factors, theta, applied, ops=np)) if self.refine else None
        x = estimate_batch(self.schedule.x_empty, n, theta_ddot, w).T
        return np.where(ok, x, self.x_estimate), ok

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None):
        """One period of every controller: arrays (n,) in, torques (n,) out."""
        applied = self.output if torque is None else np.where(np.isfinite(torque), torque, self.output)
        if self.mode in ESTIMATORS:
            x_est, ok = self._estimate(theta, theta_dot, theta_ddot, alpha_dot, applied, alpha, platform_accel)
            a = self._smooth
            self.x_estimate = x_est
            self.x_filtered = np.where(ok, self.x_filtered + a * (x_est - self.x_filtered), self.x_filtered)
            self.gains = np.where(ok, self.schedule.gains_array(self.x_filtered[1], self.x_filtered[2]), self.gains)
        self._pid_state, self.output, _, _ = pid_update(self._pid_state, theta, theta_dot, *self.gains, self._pid,
                                                        ops=ARRAY)
        return self.output
