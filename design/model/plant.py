"""Plant model of one gimbal axis, written once for numpy and CasADi.

One axis of the gimbal is a pendulum (docs/method.md §1, paper eq. 1-4)::

    theta'' = X1 sin(theta) + X2 cos(theta) + X3 (Tm - Dm alpha')
    X1 = -M g CP / J,   X2 = -M g CH / J,   X3 = 1 / J

The simulated device adds what the motion platform does to the box (docs/method.md §9): the
pivot sits at height ``h`` above the platform's
rotation axis and accelerates with the platform angle ``phi(t)``, the motor torque lags the
command through a first-order current loop and saturates at the torque limit.

Every function here takes an ``ops`` namespace (:data:`NUMPY_OPS` here, or ``CASADI_OPS`` of
:mod:`design.model.closedloop`) so that the optimiser and the simulator integrate the same
equations. The estimator's regressor N is the runtime's (:func:`design.runtime.regressor`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..runtime.estimator import regressor

__all__ = [
    "GRAVITY",
    "NUMPY_OPS",
    "PendulumParams",
    "x_from_physical",
    "physical_from_x",
    "regressor",
    "model_acceleration",
    "box_acceleration",
    "torque_rate",
    "saturate",
    "holding_torque",
]

GRAVITY = 9.81
"""Gravitational acceleration used throughout (m/s^2), as in the paper's simulation."""

NUMPY_OPS = SimpleNamespace(sin=np.sin, cos=np.cos, tanh=np.tanh, fmin=np.minimum, fmax=np.maximum)
"""Elementary operations for plain floats and numpy arrays."""


@dataclass(frozen=True)
class PendulumParams:
    """Physical properties of the moving part of one axis.

    Parameters
    ----------
    mass : float
        M, mass of the moving part with luggage (kg), > 0.
    cp : float
        CP, vertical distance of the centre of gravity below the axis (m).
    ch : float
        CH, horizontal offset of the centre of gravity (m).
    inertia : float
        J, moment of inertia about the axis (kg m^2), > 0.
    """

    mass: float
    cp: float
    ch: float
    inertia: float

    def __post_init__(self):
        for name in ("mass", "inertia"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        for name in ("cp", "ch"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")


def x_from_physical(p: PendulumParams, g: float = GRAVITY) -> np.ndarray:
    """X = [X1, X2, X3] of paper eq. 4 from the physical properties."""
    return np.array([-p.mass * g * p.cp / p.inertia, -p.mass * g * p.ch / p.inertia, 1.0 / p.inertia])


def physical_from_x(x, mass: float, g: float = GRAVITY) -> PendulumParams:
    """Invert paper eq. 4 for a known mass: X carries J, M CP and M CH, not M itself."""
    x1, x2, x3 = (float(v) for v in x)
    if not x3 > 0:
        raise ValueError(f"X3 = 1/J must be positive, got {x3!r}")
    inertia = 1.0 / x3
    return PendulumParams(mass=mass, cp=-x1 * inertia / (mass * g), ch=-x2 * inertia / (mass * g), inertia=inertia)


def holding_torque(x2, x3):
    """Motor torque that holds the box level, M g CH = -X2 / X3 (N m)."""
    return -x2 / x3


def model_acceleration(x, theta, torque, alpha_dot, damping, ops=NUMPY_OPS):
    """theta'' = N^T X, the estimator's model (paper eq. 4)."""
    n1, n2, n3 = regressor(theta, torque, alpha_dot, damping, ops)
    return x[0] * n1 + x[1] * n2 + x[2] * n3


FRICTION_SPEED = 1e-3
"""rad/s: the joint's Coulomb friction -Fc tanh(alpha' / this), a smooth sign (the integrators of the
simulator and the optimiser step over it; 1 mrad/s is far below any speed the motion gives)."""


def joint_torque(torque, alpha_dot, damping, torque_constant=1.0, friction=0.0, ops=NUMPY_OPS):
    """The torque about the joint: the motor's (``torque_constant`` times the torque the current loop
    delivers, ``torque``), the damping Dm alpha' and the Coulomb friction Fc (N m) on the joint's rate."""
    out = torque_constant * torque - damping * alpha_dot
    if not (isinstance(friction, (int, float)) and friction == 0):
        out = out - friction * ops.tanh(alpha_dot / FRICTION_SPEED)
    return out


def box_acceleration(x, theta, omega, torque, phi, phi_dot, phi_ddot, damping, pivot_height,
                     g=GRAVITY, ops=NUMPY_OPS, torque_constant=1.0, friction=0.0):
    """theta'' of the box on the tilting platform (docs/method.md §9).

    The pivot is ``pivot_height`` above the platform's rotation axis, so the platform angle
    ``phi`` accelerates it with (a_x, a_z) and gravity appears scaled and rotated::

        theta'' = (X1 sin th + X2 cos th)(1 + a_z/g) + (X1 cos th - X2 sin th)(a_x/g)
                  + X3 (Kt Tm - Dm (theta' - phi') - Fc tanh((theta' - phi') / v0))

    (:func:`joint_torque`; the design's plant has Kt = 1 and Fc = 0). With ``pivot_height = 0``
    and a still platform this is exactly :func:`model_acceleration`.
    """
    s_phi, c_phi = ops.sin(phi), ops.cos(phi)
    a_x = pivot_height * (-phi_ddot * c_phi + phi_dot**2 * s_phi)
    a_z = pivot_height * (-phi_ddot * s_phi - phi_dot**2 * c_phi)
    s_th, c_th = ops.sin(theta), ops.cos(theta)
    gravity_term = (x[0] * s_th + x[1] * c_th) * (1 + a_z / g) + (x[0] * c_th - x[1] * s_th) * (a_x / g)
    return gravity_term + x[2] * joint_torque(torque, omega - phi_dot, damping, torque_constant, friction, ops)


def saturate(command, limit, ops=NUMPY_OPS):
    """Clamp a torque command to +-limit."""
    return ops.fmin(ops.fmax(command, -limit), limit)


def torque_rate(torque, command, limit, lag, ops=NUMPY_OPS):
    """d(Tm)/dt of the current loop: first-order lag towards the saturated command."""
    return (saturate(command, limit, ops) - torque) / lag
