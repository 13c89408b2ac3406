"""Random luggage: the boxes a courier loads, as X of each axis (the Monte Carlo's draws).

The luggage's mass (kg) and the depth of its centre of gravity below the axis (m) are drawn
uniformly in their ranges (``[montecarlo]`` of the axis configuration), its holding torque as a
share of the largest the domain covers at that load; X1 follows from the physical table, X3 from
the grid's levels (J linear in the luggage mass between them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import AxisConfig
from .plant import GRAVITY, PendulumParams, x_from_physical

__all__ = ["Draws", "boxes", "draw_luggage", "changed_luggage", "outside_luggage", "x1_ratios", "x1_range"]


@dataclass(frozen=True)
class Draws:
    """The random boxes of one axis: luggage mass (kg), CG depth (m), offset share, X (3, n)."""

    mass: np.ndarray
    cg_depth: np.ndarray
    offset: np.ndarray
    x: np.ndarray


def _inertia(cfg: AxisConfig, mass):
    """J of the box with ``mass`` kg of luggage: linear in the mass between the grid's levels,
    and beyond the heaviest level on along its last segment (a box heavier than the design's)."""
    order = np.argsort(cfg.physical.luggage_mass)
    masses = np.asarray(cfg.physical.luggage_mass, dtype=float)[order]
    inertias = 1.0 / np.asarray(cfg.grid.x3, dtype=float)[order]
    slope = (inertias[-1] - inertias[-2]) / (masses[-1] - masses[-2])
    mass = np.asarray(mass, dtype=float)
    return np.where(mass > masses[-1], inertias[-1] + slope * (mass - masses[-1]), np.interp(mass, masses, inertias))


def boxes(cfg: AxisConfig, mass, cg_depth, offset) -> np.ndarray:
    """X (3, n) of boxes with this luggage (see :class:`design.config.MonteCarloConfig`)."""
    mass, cg_depth, offset = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (mass, cg_depth, offset))
    ph, domain = cfg.physical, cfg.grid.domain
    inertia = _inertia(cfg, mass)
    total = ph.empty_mass + mass
    cp = (ph.empty_mass * ph.empty_cp + mass * cg_depth) / total
    hold = offset * np.array([domain.halfwidth(1.0 / j) for j in inertia]) * inertia  # a / X3 at that X3
    ch = hold / (total * GRAVITY)
    return np.column_stack([x_from_physical(PendulumParams(m, c, h, j)) for m, c, h, j in zip(total, cp, ch, inertia)])


def draw_luggage(cfg: AxisConfig, runs: int | None = None, seed: int | None = None) -> Draws:
    """``runs`` random boxes from ``seed`` (the configuration's by default)."""
    mc = cfg.montecarlo
    rng = np.random.default_rng(mc.seed if seed is None else seed)
    n = mc.runs if runs is None else runs
    mass, depth, offset = (rng.uniform(*r, n) for r in (mc.mass, mc.cg_depth, mc.offset))
    return Draws(mass, depth, offset, boxes(cfg, mass, depth, offset))


OUTSIDE_MASS = 2.0
"""kg beyond the heaviest level the boxes outside the design domain carry at most."""
OUTSIDE_OFFSET = 1.2
"""Their offset share of the domain's holding torque, at most (beyond its edge from 1)."""
HOLD_SHARE = 0.9
"""Their holding torque at most this share of the torque limit: the motor holds each of them."""


def outside_luggage(cfg: AxisConfig, runs: int, seed: int) -> Draws:
    """``runs`` boxes that leave the design domain: 0 to :data:`OUTSIDE_MASS` kg more luggage
    than the heaviest level (X3 below the lowest level), an offset share up to
    :data:`OUTSIDE_OFFSET` either way (X2 beyond the domain's edge for most), the CG depth of
    the Monte Carlo's range. The scheduler clamps their estimate into the domain: these runs
    show what the clamp does in closed loop."""
    mc = cfg.montecarlo
    rng = np.random.default_rng([seed, 1])  # apart from the in-domain draws
    heaviest = max(cfg.physical.luggage_mass)
    mass = rng.uniform(heaviest, heaviest + OUTSIDE_MASS, runs)
    depth = rng.uniform(*mc.cg_depth, runs)
    offset = rng.uniform(-OUTSIDE_OFFSET, OUTSIDE_OFFSET, runs)
    x = boxes(cfg, mass, depth, offset)
    hold = np.abs(x[1] / x[2])  # N m to hold the box level; a motor that cannot is not a gimbal for it
    offset = offset * np.minimum(1.0, HOLD_SHARE * cfg.plant.torque_limit / np.maximum(hold, 1e-300))
    return Draws(mass, depth, offset, boxes(cfg, mass, depth, offset))


def changed_luggage(cfg: AxisConfig, d: Draws) -> np.ndarray:
    """X after the load change: ``change_mass`` kg more, or less where the box carries more
    than the largest mass minus it; same depth and offset share."""
    hi = cfg.montecarlo.mass[1]
    delta = cfg.montecarlo.change_mass
    mass = np.where(d.mass + delta <= hi, d.mass + delta, d.mass - delta)
    return boxes(cfg, np.clip(mass, 0.0, hi), d.cg_depth, d.offset)


def x1_ratios(cfg: AxisConfig) -> np.ndarray:
    """X1 over its nominal value at each of the grid's levels when the luggage's CG sits at either end of
    the Monte Carlo's ``cg_depth`` range instead of ``physical.luggage_cg_depth`` (J as the level's):
    (2, levels), 1 at a level without luggage."""
    ph, mass = cfg.physical, np.asarray(cfg.physical.luggage_mass, dtype=float)
    nominal = ph.empty_mass * ph.empty_cp + mass * np.asarray(ph.luggage_cg_depth, dtype=float)
    return np.array([(ph.empty_mass * ph.empty_cp + mass * d) / nominal for d in cfg.montecarlo.cg_depth])


def x1_range(cfg: AxisConfig) -> tuple[float, float]:
    """The smallest and largest of :func:`x1_ratios` over the levels."""
    ratios = x1_ratios(cfg)
    return float(ratios.min()), float(ratios.max())
