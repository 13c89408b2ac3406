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
from .runtime import PID
from .scenario import PlatformProfile

__all__ = ["PlantSetup", "FixedGainController", "simulate"]


@dataclass(frozen=True)
class PlantSetup:
    """The simulated device of one axis (DESIGN.md, "The plant used for design and validation")."""

    x: tuple[float, float, float]
    damping: float
    torque_limit: float
    torque_lag: float
    pivot_height: float

    @classmethod
    def from_config(cls, cfg, x) -> "PlantSetup":
        p = cfg.plant
        return cls(tuple(float(v) for v in x), p.damping, p.torque_limit, p.torque_lag, p.pivot_height)

    def rates(self, state, command, phi, phi_dot, phi_ddot):
        th, om, tm = state
        if self.torque_lag > 0:
            dtm = plant.torque_rate(tm, command, self.torque_limit, self.torque_lag)
        else:
            dtm = 0.0
        acc = plant.box_acceleration(self.x, th, om, tm, phi, phi_dot, phi_ddot, self.damping, self.pivot_height)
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
    n = int(round(duration / sample_time))
    dt = sample_time
    rng = np.random.default_rng(seed)
    faults = faults or Faults()
    state = np.array([theta0, 0.0, torque0])
    command = torque0
    stuck_alpha = 0.0
    cols = {k: np.empty(n) for k in ("time", "theta", "theta_dot", "platform", "alpha_dot", "torque", "command",
                                     "theta_ddot", "theta_ddot_model", "x1_est", "x2_est", "x3_est",
                                     "x1_f", "x2_f", "x3_f", "kp", "ki", "kd")}
    has_state = hasattr(controller, "state")
    grid = np.arange(2 * n + 1) * (dt / 2)  # sample times and midpoints
    platform = np.column_stack(profile(grid)).tolist()
    for k in range(n):
        t = k * dt
        phi, dphi, ddphi = platform[2 * k]
        th, om, tm = state
        acc = float(plant.box_acceleration(setup.x, th, om, tm, phi, dphi, ddphi, setup.damping, setup.pivot_height))
        m_th, m_om, m_acc = th, om, acc
        if noise is not None:
            m_th += rng.normal(0, noise[0])
            m_om += rng.normal(0, noise[1])
        alpha_dot = om - dphi
        if Faults._inside(t, faults.imu_nan):
            m_th = m_om = m_acc = math.nan
        if Faults._inside(t, faults.encoder_stuck):
            alpha_dot = stuck_alpha
        else:
            stuck_alpha = alpha_dot
        command = controller.step(m_th, m_om, m_acc, alpha_dot, torque=tm)
        cols["time"][k], cols["theta"][k], cols["theta_dot"][k], cols["platform"][k] = t, th, om, phi
        cols["alpha_dot"][k] = om - dphi  # true encoder rate (the controller may have seen it stuck)
        cols["torque"][k], cols["command"][k], cols["theta_ddot"][k] = tm, command, acc
        if has_state:
            s = controller.state
            xe, xf = s.x_estimate, s.x_filtered
            cols["theta_ddot_model"][k] = float(plant.model_acceleration(xe, th, tm, alpha_dot, setup.damping))
            cols["x1_est"][k], cols["x2_est"][k], cols["x3_est"][k] = xe
            cols["x1_f"][k], cols["x2_f"][k], cols["x3_f"][k] = xf
            cols["kp"][k], cols["ki"][k], cols["kd"][k] = s.gains
        else:
            for c in ("theta_ddot_model", "x1_est", "x2_est", "x3_est", "x1_f", "x2_f", "x3_f"):
                cols[c][k] = math.nan
            cols["kp"][k], cols["ki"][k], cols["kd"][k] = getattr(controller, "gains", (math.nan,) * 3)
        # RK4 over one period, command held (zero-order hold)
        p0, ph, p1 = platform[2 * k], platform[2 * k + 1], platform[2 * k + 2]
        k1 = setup.rates(state, command, *p0)
        k2 = setup.rates(state + dt / 2 * k1, command, *ph)
        k3 = setup.rates(state + dt / 2 * k2, command, *ph)
        k4 = setup.rates(state + dt * k3, command, *p1)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if setup.torque_lag <= 0:
            state[2] = plant.saturate(command, setup.torque_limit)
    return pd.DataFrame(cols)
