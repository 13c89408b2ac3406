"""What the calibration (:mod:`design.studies.calibration`) fits: the parameters with their ranges and
reasons, the discrete readings of the paper's experiment (:class:`Hypothesis`), the trapezoidal ramp, the
residuals' tolerance and the fitted vector's layout."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..runtime.contract import AXES
from .simulate import PlannedRamp

__all__ = ["RANGES", "RAMP", "REST", "BLEND", "PROFILES", "UNITS", "STARTS", "TOLERANCE", "SHARED", "NAMES",
           "Hypothesis", "trapezoid", "Trapezoids", "bounds"]

RANGES = {
    "torque_lag": (0.002, 0.040, "s: a current loop of 80 Hz bandwidth (2 ms) to a voltage-driven gimbal "
                                 "motor whose winding and driver filter lag 40 ms"),
    "delay": (0.0, 0.010, "s on top of the design's 1.5 ms: a MEMS IMU's internal low-pass (20-40 Hz: 4-8 ms "
                          "of group delay) and a bus transfer; whole samples"),
    "friction": (0.0, 0.05, "N m: the joint's Coulomb friction, bearing seals and the cable through the "
                            "joint, up to 4 % of pitch's and 8 % of roll's torque limit"),
    "damping": (0.005, 0.10, "N m s/rad: the paper's 0.02 is a model value; a voltage-driven motor adds "
                             "back-EMF damping Kt Ke / R of the same order"),
    "pivot_height": (0.0, 0.50, "m: the gimbal's axes above the platform's rotation axis, from on it to "
                                "half a metre above a tall motion platform"),
}
"""Per axis: each parameter's [low, high] and why."""
RAMP = (0.4, 2.5, "s: the platform's ramp to its tilt, not given by the paper; a brisk 0.4 s (94 deg/s at "
                  "the quintic's peak for pitch's 20 deg) to a slow 2.5 s")
REST = (0.0, 600.0, "s the box rested with its luggage before the platform moved (a rested start): at once to "
                    "ten minutes; with the paper's gains per radian the integrator's slow mode takes about a minute")
BLEND = (0.05, 0.5, "of a trapezoidal ramp spent accelerating (and as much decelerating): a point-to-point move "
                     "of a 6-DOF platform at constant acceleration, from nearly constant speed to a triangle")
PROFILES = ("quintic", "trapezoid")
"""The platform's ramp: the design's quintic (zero acceleration at both ends), or a trapezoid of speed
(constant acceleration for ``blend`` of the ramp, constant speed, constant deceleration): the paper
speaks of "two rapid angular acceleration changes in one tilting motion" (section 4)."""
UNITS = {"per_radian": 1.0, "per_degree": 180.0 / math.pi}
"""The paper's gains read per radian of the box's tilt (as printed) or per degree (every coefficient
times 180 / pi): the paper does not state the unit."""
STARTS = ("rested", "loaded")
"""rested: the luggage loaded and left ``rest`` s before the platform moves, the loop on its slow mode
(the fast modes long gone; the integrator I = h (1 - exp(-rest / tau)) of the holding torque h, tau =
(Kp + kg) / Ki with the gravity stiffness kg = -X1 / X3, the box at rest where I leaves it, the estimator
converged: :meth:`design.runtime.BatchController.settle`); loaded: the luggage loaded at t = 0 with the
integrator empty and simulated, the platform moving after ``experiment.settle`` (the design's Table 2
runs; ``rest`` unused)."""
TOLERANCE = (0.3, 0.3)
"""deg, s: the acceptance of the fit and the unit of its residuals."""
SHARED = ("ramp", "rest", "blend")
NAMES = SHARED + tuple(f"{a}.{p}" for a in AXES for p in RANGES)
"""The fitted vector: the shared ramp and rest, then each axis's parameters."""


@dataclass(frozen=True)
class Hypothesis:
    """The discrete choices: the gains' angle unit, how a run starts and the ramp's profile."""

    unit: str
    start: str
    profile: str = "quintic"

    @property
    def name(self) -> str:
        return f"{self.unit}/{self.start}/{self.profile}"

    @classmethod
    def named(cls, name: str) -> "Hypothesis":
        return cls(*name.split("/"))


def trapezoid(tau, blend):
    """A ramp at constant acceleration for ``blend`` of it, constant speed, constant deceleration: s(tau)
    on [0, 1] and its first two derivatives in tau (arrays; ``blend`` in (0, 0.5])."""
    tau = np.clip(tau, 0.0, 1.0)
    k = 1.0 / (blend * (1.0 - blend))
    up, down = tau < blend, tau > 1.0 - blend
    middle = (tau - blend / 2) / (1 - blend)
    s = np.where(up, 0.5 * k * tau**2, np.where(down, 1.0 - 0.5 * k * (1.0 - tau) ** 2, middle))
    ds = np.where(up, k * tau, np.where(down, k * (1.0 - tau), 1.0 / (1.0 - blend)))
    inside = (tau > 0.0) & (tau < 1.0)
    dds = np.where(up & inside, k, np.where(down & inside, -k, 0.0))
    return s, ds, dds


class Trapezoids(PlannedRamp):
    """The platform test of a batch on trapezoidal ramps, per box its ramp and blend."""

    def __init__(self, amplitude, start, hold, ramp, blend):
        super().__init__(amplitude, start, hold, ramp)
        self.blend = np.asarray(blend, dtype=float)

    def __call__(self, t):
        up = trapezoid((t - self.start) / self.ramp, self.blend)
        down = trapezoid((t - self.start - self.ramp - self.hold) / self.ramp, self.blend)
        a, r = self.amplitude, self.ramp
        return a * (up[0] - down[0]), a * (up[1] - down[1]) / r, a * (up[2] - down[2]) / r**2


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """The fitted vector's lower and upper bounds, :data:`NAMES` order."""
    lo = [RAMP[0], REST[0], BLEND[0]] + [RANGES[p][0] for _ in AXES for p in RANGES]
    hi = [RAMP[1], REST[1], BLEND[1]] + [RANGES[p][1] for _ in AXES for p in RANGES]
    return np.array(lo), np.array(hi)
