"""The gimbal that ships: a plant within the configured uncertainty, and the corners of that box.

The design's plant (``[plant]``, ``[controller]``) is one point of the uncertainty box
(``[uncertainty]``): :class:`PlantVariant` is any point, one value per parameter or one per box of
a batch (arrays (n,)); :func:`corners` lists the box's corners, the plants the worst cases are
searched among.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields

import numpy as np

from ..config import AxisConfig

__all__ = ["PlantVariant", "PARAMETERS", "corners", "nominal", "ranges", "loop_corners", "design_corners"]

PARAMETERS = ("torque_lag", "torque_constant", "damping", "friction", "pivot_height", "delay", "imu_bias",
              "gyro_bias")
"""A variant's parameters, in this order (``[uncertainty]`` names them; delay in samples, biases in rad)."""


@dataclass(frozen=True)
class PlantVariant:
    """One plant of the uncertainty box (floats) or one per box of a batch (arrays (n,)).

    torque_lag (s), torque_constant (x), damping (N m s/rad, absolute), friction (N m, Coulomb),
    pivot_height (m), delay (whole controller samples of measurement delay), imu_bias (rad) and
    gyro_bias (rad/s) of the box IMU."""

    torque_lag: float
    torque_constant: float
    damping: float
    friction: float
    pivot_height: float
    delay: int
    imu_bias: float
    gyro_bias: float

    def select(self, idx) -> "PlantVariant":
        """The variants of boxes ``idx`` of a batch."""
        return PlantVariant(**{f.name: np.asarray(getattr(self, f.name))[idx] for f in fields(self)})

    def as_rows(self) -> np.ndarray:
        """(8, n): the parameters in :data:`PARAMETERS` order."""
        return np.vstack([np.atleast_1d(np.asarray(getattr(self, name), dtype=float)) for name in PARAMETERS])

    def to_dict(self) -> dict:
        return {name: np.asarray(getattr(self, name)).tolist() for name in PARAMETERS}

    @classmethod
    def from_rows(cls, rows) -> "PlantVariant":
        rows = np.asarray(rows, dtype=float).reshape(len(PARAMETERS), -1)
        values = dict(zip(PARAMETERS, rows))
        values["delay"] = np.rint(values["delay"]).astype(int)
        return cls(**values)


def nominal(cfg: AxisConfig) -> PlantVariant:
    """The design's own plant: no extra delay, no bias, no friction."""
    p = cfg.plant
    return PlantVariant(p.torque_lag, 1.0, p.damping, 0.0, p.pivot_height, 0, 0.0, 0.0)


def ranges(cfg: AxisConfig) -> dict:
    """Each parameter's [low, high] in the variant's units."""
    un, dt = cfg.uncertainty, cfg.controller.sample_time
    bias = math.radians(un.imu_bias)
    rate = math.radians(un.gyro_bias)
    return {"torque_lag": un.torque_lag, "torque_constant": un.torque_constant,
            "damping": tuple(f * cfg.plant.damping for f in un.damping), "friction": un.friction,
            "pivot_height": un.pivot_height,
            "delay": tuple(int(round(d / dt)) for d in un.loop_delay), "imu_bias": (-bias, bias),
            "gyro_bias": (-rate, rate)}


def corners(cfg: AxisConfig, names=PARAMETERS, base: PlantVariant | None = None) -> PlantVariant:
    """Every corner of the uncertainty box in the parameters ``names`` (2^len(names) of them), the
    others at ``base`` (default: the design's nominal plant), as one batch."""
    ends = ranges(cfg)
    base = base or nominal(cfg)
    combos = list(itertools.product(*[ends[n] for n in names]))
    values = {name: np.full(len(combos), getattr(base, name), dtype=float) for name in PARAMETERS}
    for j, name in enumerate(names):
        values[name] = np.array([c[j] for c in combos], dtype=float)
    values["delay"] = np.rint(values["delay"]).astype(int)
    return PlantVariant(**values)


def loop_corners(cfg: AxisConfig) -> list[tuple]:
    """The corners of the uncertainty box the linearised loop sees, as (LoopConstants, torque
    constant): torque lag, delay (on top of the design's), damping and torque constant at their ends
    (16 loops)."""
    from .loop import LoopConstants

    un, c = cfg.uncertainty, cfg.loop_constants
    return [(LoopConstants(c.damping * dm, lag, c.d_filter, c.delay + delay), kt)
            for lag, delay, dm, kt in itertools.product(un.torque_lag, un.loop_delay, un.damping,
                                                         un.torque_constant)]


def design_corners(cfg: AxisConfig) -> np.ndarray:
    """(5, 32): every corner of the box in the variant channels' plant (design.model.closedloop.VARIANT:
    torque lag, torque constant, damping, friction, pivot height), the worst-case search's candidates."""
    un = cfg.uncertainty
    ends = (un.torque_lag, un.torque_constant, tuple(f * cfg.plant.damping for f in un.damping), un.friction,
              un.pivot_height)
    return np.array(list(itertools.product(*ends)), dtype=float).T
