"""One fixed-step RK4 step, the integrator of the design NLP and of the closed-loop simulation.

Written once for numpy arrays and CasADi symbols: ``f(z, u)`` returns dz/dt for the state
``z`` and the inputs ``u`` held or sampled over the step.
"""

from __future__ import annotations

__all__ = ["rk4_step"]


def rk4_step(f, z, h, u0, u_half, u1):
    """z(t + h) by the classical Runge-Kutta step, inputs ``u0`` at t, ``u_half`` at t + h/2
    and ``u1`` at t + h."""
    k1 = f(z, u0)
    k2 = f(z + h / 2 * k1, u_half)
    k3 = f(z + h / 2 * k2, u_half)
    k4 = f(z + h * k3, u1)
    return z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
