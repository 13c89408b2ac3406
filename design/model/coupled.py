"""The coupled 2-DOF gimbal's equations of motion, derived once from the Lagrangian with CasADi.

The outer (pitch) frame turns on the robot about the robot's y axis, the inner (roll) frame turns in it
about the outer frame's x axis, the box with its luggage sits in the inner frame; both joint axes pass
through the gimbal centre, ``pivot_height`` above the platform's rotation centre::

    platform  R_P = Ry(phi_p) Rx(phi_r)      outer  R_O = R_P Ry(alpha_p)      box  R_B = R_O Rx(alpha_r)

Every (2, ...) array of the coupled gimbal is in :data:`AXES` order: the outer (pitch) joint, then
the inner (roll).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..runtime.contract import AXES
from ..tuning.jit import compiled
from .plant import GRAVITY

__all__ = ["rot_x", "rot_y", "AXES", "N_PARAMS", "PIVOT_ROW", "PRODUCT_ROWS", "CoupledPlant", "coupled_plant"]


N_PARAMS = 23
"""Parameter vector of one box: outer frame [m, cg (3), inertia (6)], inner body [the same],
pivot height, damping pitch, damping roll. Inertias about the gimbal centre in the body's axes,
as tensor entries xx, yy, zz, xy, xz, yz (xy = -sum m x y)."""
PIVOT_ROW = 20
"""The row of :data:`N_PARAMS` that holds the pivot height."""
PRODUCT_ROWS = (7, 8, 9, 17, 18, 19)
"""The rows of :data:`N_PARAMS` that hold the products of inertia xy, xz, yz of the outer frame and of the
inner body."""


def rot_x(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_y(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _tensor(k):
    return ca.vertcat(ca.horzcat(k[0], k[3], k[4]), ca.horzcat(k[3], k[1], k[5]), ca.horzcat(k[4], k[5], k[2]))


class CoupledPlant:
    """The coupled gimbal's equations of motion as CasADi functions, with numpy wrappers.

    Arrays: state ``z`` (6, n) = alpha_p, alpha_r, alpha_p', alpha_r', Tm_p, Tm_r; platform
    sample ``pl`` (6,) = phi_p, phi_r, phi_p', phi_r', phi_p'', phi_r''; ``params`` (23, n) or
    (23,) for every box (:data:`N_PARAMS`, :func:`gimbal_boxes`).
    """

    def __init__(self, jit: bool = True):
        q, qd, qdd = ca.SX.sym("q", 4), ca.SX.sym("qd", 4), ca.SX.sym("qdd", 4)   # phi_p, phi_r, alpha_p, alpha_r
        p, tm = ca.SX.sym("p", N_PARAMS), ca.SX.sym("tm", 2)
        r_p = rot_y(q[0]) @ rot_x(q[1])
        r_o = r_p @ rot_y(q[2])
        r_b = r_o @ rot_x(q[3])

        def rate(r):  # body angular velocity, vee(R^T dR/dt)
            w = r.T @ ca.reshape(ca.jtimes(ca.vec(r), q, qd), 3, 3)
            return ca.vertcat(w[2, 1], w[0, 2], w[1, 0])

        centre = r_p @ ca.vertcat(0, 0, p[PIVOT_ROW])
        v = ca.jtimes(centre, q, qd)
        kinetic = potential = 0
        for r, k in ((r_o, 0), (r_b, 10)):
            m, cg, inertia, w = p[k], p[k + 1:k + 4], _tensor(p[k + 4:k + 10]), rate(r)
            kinetic += 0.5 * m * ca.dot(v, v) + m * ca.dot(v, r @ ca.cross(w, cg)) + 0.5 * w.T @ inertia @ w
            potential += m * GRAVITY * (centre[2] + (r @ cg)[2])
        # Lagrange for the joints: M q'' + d(dT/dq')/dq q' - dT/dq + dV/dq = Q, platform rows prescribed
        mass = ca.hessian(kinetic, qd)[0]
        bias = ca.jtimes(ca.gradient(kinetic, qd), q, qd) - ca.gradient(kinetic, q) + ca.gradient(potential, q)
        forces = tm - p[21:23] * qd[2:]
        rhs = forces - mass[2:, :2] @ qdd[:2] - bias[2:]
        z = ca.vertcat(q[2:], qd[2:], tm)
        pl = ca.vertcat(q[:2], qd[:2], qdd[:2])
        joint = ca.vertcat(pl, qdd[2:])
        w_b, w_p, w_o = rate(r_b), rate(r_p), rate(r_o)
        dt_ = lambda e: ca.jtimes(e, ca.vertcat(q, qd), ca.vertcat(qd, qdd))  # noqa: E731  d/dt along the motion
        sensed = ca.vertcat(ca.asin(ca.fmin(ca.fmax(-r_b[2, 0], -1), 1)), ca.atan2(r_b[2, 1], r_b[2, 2]),
                            w_b[1], w_b[0], dt_(w_b[1]), dt_(w_b[0]), dt_(w_p[1]), dt_(w_o[0]))
        energy = kinetic + potential
        outs = ca.cse(ca.vertcat(mass[2, 2], mass[2, 3], mass[3, 3], rhs))
        self._dynamics = compiled(lambda o: ca.Function("coupled_dynamics", [z, pl, p], [outs], o), jit,
                                  "coupled_dynamics")
        self._sense = compiled(lambda o: ca.Function("coupled_sense", [z, joint], [ca.cse(sensed)], o), jit,
                               "coupled_sense")
        self.energy_function = ca.Function("coupled_energy", [z, joint, p], [energy, dt_(energy)])
        """(z, pl + joint accelerations (8), params) -> total energy T + V (J) and its rate (W)."""
        self.mass_function = ca.Function("coupled_mass", [z, pl, p], [mass])
        """(z, pl, params) -> the 4x4 mass matrix of the extended coordinates."""
        self.rows_function = ca.Function("coupled_rows", [q, qd, qdd, p], [mass[2:, :] @ qdd + bias[2:]])
        """(q, q', q'' of phi_p, phi_r, alpha_p, alpha_r; params) -> the joints' generalised forces
        M q'' + bias (2,): what the motor and the damping supply. Linear in each body's mass, first
        moment m cg and inertia: its derivatives by them are the identifying regressors' coefficients."""
        self.bias_function = ca.Function("coupled_bias", [z, pl, p], [bias])
        """(z, pl, params) -> the bias forces (4,) of the extended coordinates: Coriolis, centrifugal
        and gravity (M q'' + bias = the joint forces)."""
        self._maps: dict = {}

    def _evaluator(self, name: str, n: int) -> "_Evaluator":
        key = (name, n)
        if key not in self._maps:
            self._maps[key] = _Evaluator(getattr(self, name), n)
        return self._maps[key]

    def accelerations(self, z, pl, params, lock: str | None = None) -> np.ndarray:
        """alpha_p'', alpha_r'' (2, n); ``lock`` "pitch" or "roll" holds that joint (its
        acceleration 0: the caller keeps its angle and rate fixed)."""
        z = np.asarray(z, dtype=float).reshape(6, -1)
        m_pp, m_pr, m_rr, r_p, r_r = self._evaluator("_dynamics", z.shape[1])(z, pl, params)
        if lock == "roll":
            return np.vstack([r_p / m_pp, 0.0 * r_r])
        if lock == "pitch":
            return np.vstack([0.0 * r_p, r_r / m_rr])
        det = m_pp * m_rr - m_pr * m_pr
        return np.vstack([(m_rr * r_p - m_pr * r_r) / det, (m_pp * r_r - m_pr * r_p) / det])

    def sense(self, z, pl, acc) -> np.ndarray:
        """(8, n): box pitch, roll (Euler ZYX), gyro y, x, their rates, the robot's angular
        acceleration about y and the outer frame's about x (module docstring)."""
        z = np.asarray(z, dtype=float).reshape(6, -1)
        n = z.shape[1]
        return self._evaluator("_sense", n)(z, np.vstack([np.broadcast_to(np.reshape(pl, (6, 1)), (6, n)),
                                                           np.reshape(acc, (2, n))])).copy()

    def energy(self, z, pl, acc, params) -> tuple[float, float]:
        """Total energy of one box (J) and its rate (W) at the joint accelerations ``acc``."""
        e, de = self.energy_function(np.ravel(z), np.r_[np.ravel(pl), np.ravel(acc)], np.ravel(params))
        return float(e), float(de)


class _Evaluator:
    """A CasADi function mapped over n columns, evaluated on numpy buffers without conversion
    (``Function.buffer``): inputs broadcast to (rows, n) into bound arrays, outputs read from one."""

    def __init__(self, f: ca.Function, n: int):
        mapped = f if n == 1 else f.map(n)
        self._buffer, self._evaluate = mapped.buffer()
        self._flat_in = [np.zeros(f.size1_in(i) * n) for i in range(f.n_in())]
        self._in = [a.reshape((f.size1_in(i), n), order="F") for i, a in enumerate(self._flat_in)]
        self._flat_out = np.zeros(f.size1_out(0) * n)
        self._out = self._flat_out.reshape((f.size1_out(0), n), order="F")
        for i, a in enumerate(self._flat_in):
            self._buffer.set_arg(i, memoryview(a))
        self._buffer.set_res(0, memoryview(self._flat_out))

    def __call__(self, *args) -> np.ndarray:
        """The outputs (rows, n), a view valid until the next call."""
        for view, a in zip(self._in, args):
            a = np.asarray(a, dtype=float)
            view[...] = a.reshape(view.shape[0], -1) if a.ndim == 1 else a
        self._evaluate()
        return self._out


@functools.cache
def coupled_plant(jit: bool = True) -> CoupledPlant:
    """The process's :class:`CoupledPlant` (derived and compiled once)."""
    return CoupledPlant(jit)


