"""The torque that holds a box level through a platform motion (docs/method.md §14, Capacity).

For a box X on the platform motion phi(t), the torque that keeps it exactly level (theta = theta' =
theta'' = 0 at every instant) follows from the plant's own equation
(:func:`design.model.plant.box_acceleration`, affine in the torque)::

    0 = (X2 (1 + a_z/g) + X1 a_x/g) + X3 (Kt Tm + Dm phi' + Fc tanh(phi' / v0))

the holding torque, the pivot's acceleration (a_x, a_z: the pivot ``h`` above the platform's axis)
and the joint's damping and friction dragged by the platform's rate. Its peak over the motion is what
the motor must deliver for the box to stay level; a loop that lets the box tilt by up to 2 deg is helped
by the pendulum's restoring torque |X1| sin 2 deg / X3 (up to 0.15 N m on pitch, 0.13 on roll), so the
peak is the safe side of what it needs. The stairs' rocking
(amplitude A at f Hz) needs h A (2 pi f)^2 of pivot acceleration, so a slower climb (a lower step
frequency) needs less.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..config import AxisConfig
from .plant import box_acceleration

__all__ = ["Gimbal", "gimbals", "estimated_gimbals", "levelling_torque", "peak_torque", "stair_speed_share", "SAMPLE",
           "BISECTION"]

SAMPLE = 1e-3
"""s: the time step the peak is taken on (the controller's period)."""
BISECTION = 20
"""Halvings of the step-frequency search (2^-20 of the configured frequency)."""


@dataclasses.dataclass(frozen=True)
class Gimbal:
    """The gimbal a box is carried in: pivot height (m), torque constant (x), joint damping (N m s/rad),
    Coulomb friction (N m)."""

    name: str
    pivot_height: float
    torque_constant: float
    damping: float
    friction: float


def gimbals(cfg: AxisConfig) -> tuple[Gimbal, ...]:
    """The nominal gimbal and the two of ``[uncertainty]`` that need the most torque (the weakest motor,
    the most damping and friction, the pivot at either end of its range: its acceleration adds to the
    holding torque or takes from it depending on the box's side)."""
    un, pl = cfg.uncertainty, cfg.plant
    weak = dict(torque_constant=un.torque_constant[0], damping=un.damping[1] * pl.damping, friction=un.friction[1])
    return (Gimbal("nominal", pl.pivot_height, 1.0, pl.damping, 0.0),
            Gimbal(f"pivot {un.pivot_height[0]:g} m, weakest", un.pivot_height[0], **weak),
            Gimbal(f"pivot {un.pivot_height[1]:g} m, weakest", un.pivot_height[1], **weak))


def estimated_gimbals(cfg: AxisConfig) -> tuple[Gimbal, ...]:
    """The gimbals of ``[uncertainty]`` that need the most torque as a limit read at the controller's
    estimate sees them: the estimate's X3 is the box's times the torque constant (the motor's torque is
    what the identifier measures the box by), so the holding torque and the pivot's acceleration need
    what they need in the commanded torque already; the joint's damping and friction, which it does
    not identify, at their upper ends over the weakest torque constant; the pivot at either end."""
    un, pl = cfg.uncertainty, cfg.plant
    kt = un.torque_constant[0]
    drag = dict(torque_constant=1.0, damping=un.damping[1] * pl.damping / kt, friction=un.friction[1] / kt)
    return tuple(Gimbal(f"pivot {h:g} m, most drag", h, **drag) for h in un.pivot_height)


def levelling_torque(x, platform, gimbal: Gimbal) -> np.ndarray:
    """The motor torque (N m, as the current loop delivers it) that holds each box level: (len(t), n)
    for boxes ``x`` (3, n) and ``platform`` (phi, phi', phi'') each (len(t),) or (len(t), n)."""
    x = [np.asarray(v, dtype=float)[None, :] for v in x]
    phi, phi_dot, phi_ddot = (v[:, None] if v.ndim == 1 else v for v in (np.asarray(u, dtype=float) for u in platform))

    def acc(torque):
        return box_acceleration(x, 0.0, 0.0, torque, phi, phi_dot, phi_ddot, gimbal.damping, gimbal.pivot_height,
                                torque_constant=gimbal.torque_constant, friction=gimbal.friction)

    a0 = acc(0.0)
    return -a0 / (acc(1.0) - a0)          # affine in the torque: the one torque that gives theta'' = 0


def peak_torque(x, profile, duration: float, gimbal: Gimbal) -> np.ndarray:
    """Per box the largest |levelling torque| (N m) over ``profile`` from 0 to ``duration`` s."""
    t = np.arange(0.0, duration + SAMPLE / 2, SAMPLE)
    return np.abs(levelling_torque(x, profile(t), gimbal)).max(axis=0)


def stair_speed_share(prof, x, gimbals_, limit: float) -> np.ndarray:
    """Per box the largest share s in [0, 1] of the stair profile ``prof``'s step frequency at which the
    levelling torque stays within ``limit`` (N m) in every one of ``gimbals_`` (1: the profile's climb;
    0: not even the tilt onto the flight and the holding torque fit, whatever the speed), to
    2^-BISECTION."""
    t = np.arange(prof.start, prof.end + SAMPLE / 2, SAMPLE)[:, None]    # before it, the holding torque alone
    x = np.asarray(x, dtype=float)

    def fits(share):
        p = prof(t, prof.frequency * share[None, :])
        return np.all([np.abs(levelling_torque(x, p, g)).max(axis=0) <= limit for g in gimbals_], axis=0)

    n = x.shape[1]
    full, still = fits(np.ones(n)), fits(np.zeros(n))
    lo, hi = np.zeros(n), np.ones(n)
    for _ in range(BISECTION):
        mid = (lo + hi) / 2
        ok = fits(mid)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return np.where(full, 1.0, np.where(still, lo, 0.0))
