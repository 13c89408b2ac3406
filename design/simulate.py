"""Closed-loop simulation of one axis on the validation plant, with any controller.

The plant is :func:`design.plant.box_acceleration` with the motor's first-order torque lag
and saturation (the same functions the optimiser integrates). The controller is sampled:
at every period it reads the IMU (theta, theta', theta'') and the encoder (alpha' =
theta' - phi'), and its torque command is held until the next sample (zero-order hold);
between samples the plant is integrated with RK4. Numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import plant
from .config import PlantConfig
from .integrate import rk4_step
from .runtime.estimator import MATH_OPS
from .runtime.pid import PID
from .scenario import PlatformProfile

__all__ = ["PlantSetup", "FixedGainController", "simulate"]


@dataclass(frozen=True)
class PlantSetup:
    """The simulated device of one axis (DESIGN.md, "The plant used for design and validation"):
    the true X and the plant's damping, torque limit and lag, and pivot height."""

    x: tuple[float, float, float]
    plant: PlantConfig

    @classmethod
    def from_config(cls, cfg, x) -> "PlantSetup":
        return cls(tuple(float(v) for v in x), cfg.plant)

    def rates(self, state, command, phi, phi_dot, phi_ddot):
        """d/dt of (theta, omega, Tm) under a held torque command (plain floats: the
        per-step path, without numpy's per-call overhead on scalars)."""
        th, om, tm = state.tolist()
        p = self.plant
        dtm = plant.torque_rate(tm, command, p.torque_limit, p.torque_lag, ops=MATH_OPS) if p.torque_lag > 0 else 0.0
        acc = plant.box_acceleration(self.x, th, om, tm, phi, phi_dot, phi_ddot, p.damping, p.pivot_height,
                                     ops=MATH_OPS)
        return np.array([om, acc, dtm])


class FixedGainController:
    """A fixed-gain PID with the adaptive controller's step signature (``fixed``, ``oracle``)."""

    def __init__(self, kp, ki, kd, sample_time, d_filter, torque_limit, integrator_limit=None):
        self.pid = PID(kp, ki, kd, sample_time, d_filter, torque_limit, integrator_limit)
        self.gains = (kp, ki, kd)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None):
        return self.pid.step(theta, theta_dot)


@dataclass
class Faults:
    """Sensor faults injected into the simulation: time windows [t0, t1) in seconds."""

    imu_nan: list = field(default_factory=list)
    encoder_stuck: list = field(default_factory=list)

    @staticmethod
    def _inside(t, windows):
        return any(t0 <= t < t1 for t0, t1 in windows)


class _Sensors:
    """What the controller reads at a sample: IMU (angle, rate, acceleration) with optional
    Gaussian noise and NaN windows, encoder rate alpha' = theta' - phi' (stuck in its windows)."""

    def __init__(self, noise, faults: Faults | None, seed: int):
        self.noise, self.faults = noise, faults or Faults()
        self.rng = np.random.default_rng(seed)
        self._stuck_alpha = 0.0

    def read(self, t, th, om, acc, dphi):
        m_th, m_om, m_acc = th, om, acc
        if self.noise is not None:
            m_th += self.rng.normal(0, self.noise[0])
            m_om += self.rng.normal(0, self.noise[1])
        alpha_dot = om - dphi
        if Faults._inside(t, self.faults.imu_nan):
            m_th = m_om = m_acc = math.nan
        if Faults._inside(t, self.faults.encoder_stuck):
            alpha_dot = self._stuck_alpha
        else:
            self._stuck_alpha = alpha_dot
        return m_th, m_om, m_acc, alpha_dot


_COLUMNS = ("time", "theta", "theta_dot", "platform", "alpha_dot", "torque", "command", "theta_ddot",
            "theta_ddot_model", "x1_est", "x2_est", "x3_est", "x1_f", "x2_f", "x3_f", "kp", "ki", "kd")


class _Log:
    """One row per controller sample (columns :data:`_COLUMNS`)."""

    def __init__(self, n: int, controller, damping: float):
        self.cols = {k: np.empty(n) for k in _COLUMNS}
        self.controller, self.damping = controller, damping
        self.has_state = hasattr(controller, "state")

    def record(self, k, t, th, om, tm, phi, dphi, acc, command, alpha_seen):
        c = self.cols
        c["time"][k], c["theta"][k], c["theta_dot"][k], c["platform"][k] = t, th, om, phi
        c["alpha_dot"][k] = om - dphi  # true encoder rate (the controller may have seen it stuck)
        c["torque"][k], c["command"][k], c["theta_ddot"][k] = tm, command, acc
        if self.has_state:
            s = self.controller.state
            xe, xf = s.x_estimate, s.x_filtered
            c["theta_ddot_model"][k] = float(plant.model_acceleration(xe, th, tm, alpha_seen, self.damping))
            c["x1_est"][k], c["x2_est"][k], c["x3_est"][k] = xe
            c["x1_f"][k], c["x2_f"][k], c["x3_f"][k] = xf
            c["kp"][k], c["ki"][k], c["kd"][k] = s.gains
        else:
            for name in ("theta_ddot_model", "x1_est", "x2_est", "x3_est", "x1_f", "x2_f", "x3_f"):
                c[name][k] = math.nan
            c["kp"][k], c["ki"][k], c["kd"][k] = getattr(self.controller, "gains", (math.nan,) * 3)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.cols)


def simulate(setup: PlantSetup, controller, profile: PlatformProfile, duration: float, sample_time: float,
             *, theta0: float = 0.0, torque0: float = 0.0, noise: tuple[float, float] | None = None,
             faults: Faults | None = None, seed: int = 0) -> pd.DataFrame:
    """Simulate ``duration`` s; one row per controller sample.

    Parameters
    ----------
    setup : PlantSetup
        The true plant.
    controller
        Anything with ``step(theta, theta_dot, theta_ddot, alpha_dot, torque=None) -> torque``;
        if it has a ``state`` (the adaptive controller) its X estimates and gains are logged.
    profile : PlatformProfile
        The platform (robot) tilt over time.
    noise : (s_theta, s_omega), optional
        Gaussian IMU noise on angle and rate (rad, rad/s).
    faults : Faults, optional
        IMU samples replaced by NaN, encoder rate stuck at its last value.

    Returns
    -------
    pandas.DataFrame
        time, theta, theta_dot, platform, alpha_dot (true), torque (applied), command, theta_ddot (real),
        theta_ddot_model (N^T X_estimate), x1_est..x3_est, x1_f..x3_f, kp, ki, kd.
    """
    n, dt = int(round(duration / sample_time)), sample_time
    p = setup.plant
    sensors, log = _Sensors(noise, faults, seed), _Log(n, controller, p.damping)
    state = np.array([theta0, 0.0, torque0])
    platform = np.column_stack(profile(np.arange(2 * n + 1) * (dt / 2))).tolist()  # samples and midpoints
    for k in range(n):
        t = k * dt
        phi, dphi, ddphi = platform[2 * k]
        th, om, tm = state.tolist()
        acc = plant.box_acceleration(setup.x, th, om, tm, phi, dphi, ddphi, p.damping, p.pivot_height, ops=MATH_OPS)
        m_th, m_om, m_acc, alpha_dot = sensors.read(t, th, om, acc, dphi)
        command = controller.step(m_th, m_om, m_acc, alpha_dot, torque=tm)
        log.record(k, t, th, om, tm, phi, dphi, acc, command, alpha_dot)
        # RK4 over one period, command held (zero-order hold)
        state = rk4_step(lambda z, pl: setup.rates(z, command, *pl), state, dt,
                         platform[2 * k], platform[2 * k + 1], platform[2 * k + 2])
        if p.torque_lag <= 0:
            state[2] = plant.saturate(command, p.torque_limit)
    return log.frame()
