"""PID with anti-windup for one gimbal axis (PX4 / ArduPilot style).

Sign convention: theta is the box tilt (rad, positive as the IMU reports it), the set point
is 0 (level), the error is ``e = setpoint - theta``, and a positive torque drives theta
positive.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PID"]


class PID:
    """PID on the box tilt with derivative on measurement and anti-windup.

    u = Kp e + I - Kd rate_f,  e = setpoint - theta,  rate_f = low-passed theta' (gyro)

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
        if not (math.isfinite(sample_time) and sample_time > 0):
            raise ValueError(f"PID: sample_time must be > 0, got {sample_time!r}")
        if not (math.isfinite(output_limit) and output_limit > 0):
            raise ValueError(f"PID: output_limit must be > 0, got {output_limit!r}")
        if not (math.isfinite(d_filter) and d_filter >= 0):
            raise ValueError(f"PID: d_filter must be >= 0, got {d_filter!r}")
        self.dt = float(sample_time)
        self.alpha = self.dt / (d_filter + self.dt)
        self.output_limit = float(output_limit)
        self.integrator_limit = float(output_limit if integrator_limit is None else integrator_limit)
        if not (math.isfinite(self.integrator_limit) and self.integrator_limit > 0):
            raise ValueError(f"PID: integrator_limit must be > 0, got {integrator_limit!r}")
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
        self.integral = float(np.clip(integral, -self.integrator_limit, self.integrator_limit))
        self._rate_f = None
        self._last_theta = None
        self.output = 0.0
        self.saturated = False
        self._components = (0.0, self.integral, 0.0)

    @property
    def components(self) -> tuple[float, float, float]:
        """(P, I, D) terms of the last output (N m), for logging and plots."""
        return self._components

    def step(self, theta, theta_dot=None, setpoint: float = 0.0) -> float:
        """One control period: measurement in, torque out.

        A non-finite measurement (or one so large that the terms overflow) leaves the state
        untouched and returns the last output."""
        if not math.isfinite(theta) or (theta_dot is not None and not math.isfinite(theta_dot)):
            return self.output
        if theta_dot is None:
            rate = 0.0 if self._last_theta is None else (theta - self._last_theta) / self.dt
        else:
            rate = theta_dot
        rate_f = rate if self._rate_f is None else self._rate_f + self.alpha * (rate - self._rate_f)
        e = setpoint - theta
        p = self.kp * e
        d = -self.kd * rate_f
        limit = self.integrator_limit
        grown = min(max(self.integral + self.ki * e * self.dt, -limit), limit)
        unclamped = p + grown + d
        if not math.isfinite(unclamped):
            return self.output
        if abs(unclamped) > self.output_limit and abs(grown) > abs(self.integral):
            grown = self.integral  # conditional integration: may shrink, not grow, while saturated
        if theta_dot is None:
            self._last_theta = theta
        self._rate_f, self.integral = rate_f, grown
        u = p + self.integral + d
        self.saturated = abs(u) > self.output_limit
        self.output = min(max(u, -self.output_limit), self.output_limit)
        self._components = (p, self.integral, d)
        return self.output
