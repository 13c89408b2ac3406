"""The adaptive controller of one axis (paper §3.2, Figure 6).

estimator -> smoothing filter -> gain scheduler -> anti-windup PID -> motor.

Sign convention: theta is the box tilt (rad, positive as the IMU reports it), the set point
is 0 (level), and a positive torque drives theta positive. alpha' is the encoder rate of the
motor shaft, the box's rate relative to the robot (rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .estimator import MATH_OPS, SmoothingFilter, estimate, regressor, weight_factors, weights
from .pid import PID
from .schedule import GainSchedule

__all__ = ["ControllerState", "AdaptiveController"]


@dataclass
class ControllerState:
    """What the adaptive controller did at its last step."""

    x_estimate: np.ndarray
    x_filtered: np.ndarray
    gains: tuple[float, float, float]
    clamped: bool
    saturated: bool
    torque: float


class AdaptiveController:
    """The paper's adaptive controller for one axis (Figure 6).

    estimator (null-space form with signed-torque weights, or least squares with
    ``refine=False``) -> smoothing filter -> scheduler (clamped into the domain) ->
    anti-windup PID. The estimator's regressor uses the torque applied during the last
    period: the measured ``torque`` when given and finite, else the previous output.

    Parameters
    ----------
    schedule : GainSchedule
        The axis's surfaces and settings (``surfaces/<axis>.json``).
    sample_time : float
        Controller period (s), at most the one the surfaces were designed for
        (``schedule.sample_time``).
    d_filter, integrator_limit : float, optional
        Override the document's ``controller`` values.
    refine : bool
        Null-space refinement (paper eq. 9-15) on top of least squares (eq. 8).
    """

    def __init__(self, schedule: GainSchedule, sample_time: float, d_filter: float | None = None,
                 integrator_limit: float | None = None, refine: bool = True):
        if not (math.isfinite(sample_time) and 0 < sample_time <= schedule.sample_time * (1 + 1e-9)):
            raise ValueError(f"AdaptiveController: sample_time {sample_time!r} s; the surfaces are designed for a "
                             f"controller period of at most {schedule.sample_time:g} s (loop delay "
                             f"{schedule.loop_delay:g} s): a slower loop has less margin than they promise")
        self.schedule = schedule
        self.refine = refine
        self._weight_factors = weight_factors(schedule.estimator)
        self._x_empty = tuple(float(v) for v in schedule.x_empty)
        self.dt = float(sample_time)
        self.filter = SmoothingFilter(schedule.x_empty, schedule.estimator["smoothing_time_constant"], self.dt)
        gains = schedule.gains(schedule.x_empty[1], schedule.x_empty[2])
        self.pid = PID(*gains, sample_time=self.dt,
                       d_filter=schedule.d_filter if d_filter is None else float(d_filter),
                       output_limit=schedule.torque_limit,
                       integrator_limit=schedule.integrator_limit if integrator_limit is None else integrator_limit)
        self.reset()

    @classmethod
    def from_json(cls, path, sample_time: float, **kwargs) -> "AdaptiveController":
        return cls(GainSchedule.load(path), sample_time, **kwargs)

    def reset(self) -> None:
        """Back to the empty box: filter, PID state and gains as at construction."""
        self.filter.reset()
        gains = self.schedule.gains(self._x_empty[1], self._x_empty[2])
        self.pid.set_gains(*gains)
        self.pid.reset()
        self.state = ControllerState(self.schedule.x_empty.copy(), self.filter.value.copy(), gains, False, False, 0.0)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None) -> float:
        """One period: IMU angle, rate and acceleration and encoder rate in, torque out (N m).

        theta (rad), theta_dot (rad/s), theta_ddot (rad/s^2), alpha_dot (rad/s); ``torque``
        the measured motor torque of the last period (N m), optional. A non-finite value of
        any of the four leaves the estimate and the gains as they are; a non-finite theta or
        theta_dot also leaves the PID untouched and returns the last torque (with a good
        IMU angle and rate the PID keeps controlling on the last gains). The output is always
        finite and within the torque limit.
        """
        applied = self.pid.output if torque is None or not math.isfinite(torque) else float(torque)
        sensors_ok = all(math.isfinite(v) for v in (theta, theta_dot, theta_ddot, alpha_dot))
        s = self.state
        x_est, x_f, gains, clamped = s.x_estimate, self.filter.value, s.gains, s.clamped
        if sensors_ok:
            n = regressor(theta, applied, alpha_dot, self.schedule.damping, ops=MATH_OPS)
            w = weights(self._weight_factors, theta, applied) if self.refine else None
            x_est = estimate(self._x_empty, n, theta_ddot, w)
            x_f = self.filter.update(x_est)
            gains, clamped = self.schedule.lookup(x_f[1], x_f[2])
            self.pid.set_gains(*gains)
        u = self.pid.step(theta, theta_dot)
        self.state = ControllerState(np.array(x_est), np.array(x_f), gains, clamped, self.pid.saturated, u)
        return u
