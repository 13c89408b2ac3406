"""PID with anti-windup for one gimbal axis (PX4 / ArduPilot style).

Sign convention: theta is the box tilt (rad, positive as the IMU reports it), the set point
is 0 (level), the error is ``e = setpoint - theta``, and a positive torque drives theta
positive.

:func:`pid_update` is the kernel: one period of one PID (Python floats, ``ops.FLOAT``) or of
many (numpy arrays, ``ops.ARRAY``), the same arithmetic. :class:`PID` is one controller
around it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .ops import FLOAT

__all__ = ["PID", "PidConstants", "PidState", "pid_update", "ANGLE_FULL_SCALE"]

ANGLE_FULL_SCALE = math.pi
"""rad: an IMU reports its angles within +-pi; a tilt beyond it is no reading (the C runtime's
``GIMBAL_PI``). Like a value that is not finite it leaves the PID as it was (the command held) and
teaches the estimators nothing: a tilt of 4 rad no longer commands the full torque that 1e308 never did."""


class PidConstants(NamedTuple):
    """dt (s), alpha = dt / (d_filter + dt) of the rate filter, output and integrator limits (N m)."""

    dt: float
    alpha: float
    output_limit: float
    integrator_limit: float


class PidState(NamedTuple):
    """Integrator (N m), filtered rate (rad/s), last output (N m), whether the output was
    saturated, whether the rate filter holds a sample."""

    integral: float
    rate_f: float
    output: float
    saturated: bool
    started: bool


def pid_update(s: PidState, theta, rate, kp, ki, kd, c: PidConstants, ops=FLOAT, setpoint=0.0):
    """One period: (new state, output, whether the sample was used, (P, I, D) terms).

    u = Kp e + I - Kd rate_f with e = setpoint - theta; I += Ki e dt within +-integrator
    limit, and while the output saturates I may shrink but not grow; the output is clamped
    to +-output limit. A non-finite theta or rate, or terms that overflow, leave the state
    as it was and return the last output; so does a theta beyond :data:`ANGLE_FULL_SCALE`.
    """
    ok = ops.both(abs(theta) <= ANGLE_FULL_SCALE, ops.isfinite(rate))   # false for NaN too
    theta, rate = ops.where(ok, theta, 0.0), ops.where(ok, rate, 0.0)
    rate_f = ops.where(s.started, s.rate_f + c.alpha * (rate - s.rate_f), rate)
    e = setpoint - theta
    p = kp * e
    d = -kd * rate_f
    limit = c.integrator_limit
    grown = ops.minimum(ops.maximum(s.integral + ki * e * c.dt, -limit), limit)
    unclamped = p + grown + d
    ok = ops.both(ok, ops.isfinite(unclamped))
    # conditional integration: may shrink, not grow, while saturated
    grown = ops.where(ops.both(abs(unclamped) > c.output_limit, abs(grown) > abs(s.integral)), s.integral, grown)
    u = p + grown + d
    out = ops.minimum(ops.maximum(u, -c.output_limit), c.output_limit)
    new = PidState(ops.where(ok, grown, s.integral), ops.where(ok, rate_f, s.rate_f), ops.where(ok, out, s.output),
                   ops.where(ok, abs(u) > c.output_limit, s.saturated), ops.either(s.started, ok))
    return new, new.output, ok, (p, grown, d)


class PID:
    """PID on the box tilt with derivative on measurement and anti-windup (:func:`pid_update`).

    * The integrator I holds sum(Ki e dt) in torque units, so a change of Ki is bumpless.
    * Conditional integration: while the output is saturated the integrator may shrink but
      not grow; it is also limited to +-``integrator_limit``.
    * The derivative acts on the measured rate (no set-point kick); without a gyro it is
      the filtered difference of theta, zero on the first sample (no derivative kick).
    * A non-finite measurement leaves the state untouched and returns the last safe output.

    Parameters
    ----------
    kp, ki, kd : float
        Gains (N m/rad, N m/(rad s), N m s/rad).
    sample_time : float
        Controller period dt (s).
    d_filter : float
        Time constant of the first-order low-pass on the rate (s); 0 disables it.
    output_limit : float
        Torque limit (N m).
    integrator_limit : float, optional
        Bound of |I| (N m); defaults to ``output_limit``.
    """

    def __init__(self, kp, ki, kd, sample_time, d_filter, output_limit, integrator_limit=None):
        self.constants = pid_constants(sample_time, d_filter, output_limit, integrator_limit)
        self.dt = self.constants.dt
        self.output_limit, self.integrator_limit = self.constants.output_limit, self.constants.integrator_limit
        self.kp = self.ki = self.kd = 0.0
        self.set_gains(kp, ki, kd)
        self.reset()

    def set_gains(self, kp, ki, kd) -> None:
        """Change the gains; non-finite or negative gains are refused (ValueError)."""
        for name, v in (("kp", kp), ("ki", ki), ("kd", kd)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PID: {name} must be finite and >= 0, got {v!r}")
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)

    def reset(self, integral: float = 0.0) -> None:
        """Forget the past: integrator (optionally preset, N m), rate filter, last output."""
        integral = min(max(float(integral), -self.integrator_limit), self.integrator_limit)
        self.state = PidState(integral, 0.0, 0.0, False, False)
        self._last_theta = None
        self._components = (0.0, integral, 0.0)

    @property
    def integral(self) -> float:
        return self.state.integral

    @property
    def output(self) -> float:
        return self.state.output

    @property
    def saturated(self) -> bool:
        return self.state.saturated

    @property
    def components(self) -> tuple[float, float, float]:
        """(P, I, D) terms of the last output (N m), for logging and plots."""
        return self._components

    def step(self, theta, theta_dot=None, setpoint: float = 0.0) -> float:
        """One control period: measurement in, torque out."""
        if theta_dot is None:  # no gyro: the difference of theta, none on the first sample
            rate = 0.0 if self._last_theta is None else (theta - self._last_theta) / self.dt
        else:
            rate = theta_dot
        self.state, u, ok, terms = pid_update(self.state, theta, rate, self.kp, self.ki, self.kd, self.constants,
                                              setpoint=setpoint)
        if ok:
            self._components = terms
            if theta_dot is None:
                self._last_theta = theta
        return u


def pid_constants(sample_time, d_filter, output_limit, integrator_limit=None) -> PidConstants:
    """Checked :class:`PidConstants` (ValueError naming the bad value)."""
    if not (math.isfinite(sample_time) and sample_time > 0):
        raise ValueError(f"PID: sample_time must be > 0, got {sample_time!r}")
    if not (math.isfinite(output_limit) and output_limit > 0):
        raise ValueError(f"PID: output_limit must be > 0, got {output_limit!r}")
    if not (math.isfinite(d_filter) and d_filter >= 0):
        raise ValueError(f"PID: d_filter must be >= 0, got {d_filter!r}")
    limit = float(output_limit if integrator_limit is None else integrator_limit)
    if not (math.isfinite(limit) and limit > 0):
        raise ValueError(f"PID: integrator_limit must be > 0, got {integrator_limit!r}")
    dt = float(sample_time)
    return PidConstants(dt, dt / (d_filter + dt), float(output_limit), limit)
