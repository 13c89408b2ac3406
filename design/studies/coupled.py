"""The coupled gimbal: both axes on one 2-DOF rigid-body model, to test the decoupling assumption.

The paper designs each axis as an independent pendulum (PAPER.md §1) and tests both at once
(§4). Here the outer (pitch) frame turns on the robot about the robot's y axis, the inner
(roll) frame turns in it about the outer frame's x axis, the box with its luggage sits in the
inner frame; both joint axes pass through the gimbal centre, ``pivot_height`` above the
platform's rotation centre. Attitudes (rotation matrices, body axes x fore-aft, y lateral, z up)::

    platform  R_P = Ry(phi_p) Rx(phi_r)      outer  R_O = R_P Ry(alpha_p)      box  R_B = R_O Rx(alpha_r)

The equations of motion are derived once from the Lagrangian of the two rigid bodies (outer
frame; inner frame + box + luggage), with CasADi: angular velocities from R^T dR/dt, the mass
matrix as the Hessian of the kinetic energy in the rates, Coriolis, centrifugal, platform and
gravity terms by differentiation, for the extended coordinates (phi_p, phi_r, alpha_p, alpha_r)
whose platform part is prescribed. Each joint has its motor (first-order torque lag, limit:
:func:`design.model.plant.torque_rate`) and damping Dm on its rate: generalised forces Tm - Dm alpha'.

Locking one joint (held at 0, its platform axis still) leaves the one-axis plant of
:func:`design.model.plant.box_acceleration`, whose X = [X1, X2, X3] (paper eq. 4) the bodies are
built to reproduce for every luggage level, Table 2 case and Monte Carlo draw
(:func:`gimbal_boxes`; design/axes/coupled.toml). Each axis keeps its own adaptive controller
(:class:`design.runtime.BatchController`, its own surfaces and estimator) and the sensors it
has in service (:data:`design.studies.simulate.EXACT`, ``NOISY``):

============== =================================================================================
theta          the box's attitude from its IMU: pitch = asin(-R_B[2, 0]), roll = atan2(R_B[2, 1],
               R_B[2, 2]) (ZYX Euler angles), plus that axis's angle noise
theta_dot      the box's gyro about its own y (pitch) and x (roll) axis, plus the rate noise
theta_ddot     d/dt of that gyro component (exact sensors only)
alpha, alpha'  the joint's encoder: alpha_p, alpha_r and their rates, exact
platform_accel the angular acceleration of the body the joint sits on, about the joint's axis:
               the robot about its y (pitch), the outer frame about its x (roll); exact sensors only
torque         the joint's motor torque, exact
============== =================================================================================

Each axis's noise is the one its one-axis run draws (seed, run), so that coupled and one-axis
runs differ by the plant only. :func:`run` compares Table 2 (both platform motions at once)
and the Monte Carlo of :mod:`design.studies.montecarlo` on both plants; ``python -m design coupled``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..model import plant
from ..atomic import atomic_write_text
from ..config import CONFIG_DIR, AxisConfig, ConfigError, load_axis
from ..model.integrate import rk4_step
from ..tuning.jit import compiled
from .montecarlo import draw_luggage
from ..fit.paper import TABLE2_ENVELOPE
from ..model.plant import GRAVITY, PendulumParams, x_from_physical
from ..runtime.controller import BatchController
from ..runtime.schedule import GainSchedule
from ..model.scenario import PlatformProfile, band_status, response_metrics
from .simulate import EXACT, NOISY, PlantSetup, simulate_batch

__all__ = ["AXES", "CoupledConfig", "load_coupled", "CoupledPlant", "coupled_plant", "GimbalBoxes", "gimbal_boxes",
           "locked_x", "table2_boxes", "montecarlo_boxes", "CoupledLog", "simulate_coupled", "JointTilt", "PARTS",
           "CoupledResult", "run", "main"]

AXES = ("pitch", "roll")
"""The joints in the order of every (2, ...) array here: outer (pitch), inner (roll)."""
SENSORS = {"exact": EXACT, "noisy": NOISY}
COUPLED_TOML = CONFIG_DIR / "coupled.toml"
N_PARAMS = 23
"""Parameter vector of one box: outer frame [m, cg (3), inertia (6)], inner body [the same],
pivot height, damping pitch, damping roll. Inertias about the gimbal centre in the body's axes,
as tensor entries xx, yy, zz, xy, xz, yz (xy = -sum m x y)."""


# --------------------------------------------------------------------------------------
# Configuration (design/axes/coupled.toml)

@dataclass(frozen=True)
class CoupledConfig:
    """What the one-axis configurations leave open (design/axes/coupled.toml): the empty inner
    body's moments about pitch and yaw (kg m^2, about the gimbal centre), the outer frame's
    roll and yaw moments as multiples of its pitch moment, the luggage's height (m), the ISE
    tolerance of the comparison and the Monte Carlo's batch width."""

    inner_pitch_moment: float
    inner_yaw_moment: float
    outer_roll_ratio: float
    outer_yaw_ratio: float
    luggage_height: float
    ise_tolerance: float
    chunk: int


_KEYS = {"inner": {"pitch_moment": "inner_pitch_moment", "yaw_moment": "inner_yaw_moment"},
         "outer": {"roll_ratio": "outer_roll_ratio", "yaw_ratio": "outer_yaw_ratio"},
         "luggage": {"height": "luggage_height"},
         "comparison": {"ise_tolerance": "ise_tolerance", "chunk": "chunk"}}


def load_coupled(path: Path = COUPLED_TOML) -> CoupledConfig:
    """Read and check design/axes/coupled.toml; a problem raises ConfigError naming its key."""
    data = tomllib.loads(Path(path).read_text())
    values = {}
    unknown = sorted(set(data) - set(_KEYS))
    if unknown:
        raise ConfigError(f"coupled.{unknown[0]}: unknown section")
    for section, keys in _KEYS.items():
        table = data.get(section)
        if not isinstance(table, dict):
            raise ConfigError(f"coupled.{section}: missing")
        unknown = sorted(set(table) - set(keys))
        if unknown:
            raise ConfigError(f"coupled.{section}.{unknown[0]}: unknown key")
        for key, field in keys.items():
            where, v = f"coupled.{section}.{key}", table.get(key)
            if v is None:
                raise ConfigError(f"{where}: missing")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
                raise ConfigError(f"{where}: must be a positive finite number, got {v!r}")
            if key == "chunk" and not isinstance(v, int):
                raise ConfigError(f"{where}: must be an integer, got {v!r}")
            values[field] = v
    return CoupledConfig(**values)


# --------------------------------------------------------------------------------------
# The model, derived once

def _rx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def _ry(a):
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
        r_p = _ry(q[0]) @ _rx(q[1])
        r_o = r_p @ _ry(q[2])
        r_b = r_o @ _rx(q[3])

        def rate(r):  # body angular velocity, vee(R^T dR/dt)
            w = r.T @ ca.reshape(ca.jtimes(ca.vec(r), q, qd), 3, 3)
            return ca.vertcat(w[2, 1], w[0, 2], w[1, 0])

        centre = r_p @ ca.vertcat(0, 0, p[20])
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


# --------------------------------------------------------------------------------------
# Bodies consistent with each axis's X

_TOLERANCE = 1e-6
"""kg m^2: a moment this far below 0 still counts as 0 (the cases' inertias are rounded to 6 digits)."""


@dataclass(frozen=True)
class GimbalBoxes:
    """n boxes on the coupled gimbal: ``params`` (23, n) (:data:`N_PARAMS`); the luggage's
    mass (kg); the loaded inner body's central moments (3, n; xx, yy, zz about its own CG,
    kg m^2) and whether its height spread had to be cut to keep them a real body's; the
    luggage's own moments about x and y (2, n) if it were a rigid parcel on the empty box (a
    diagnostic of the one-axis data); the one-axis X of each axis (3, n) the boxes were built from."""

    names: tuple
    params: np.ndarray
    luggage_mass: np.ndarray
    central: np.ndarray
    height_cut: np.ndarray
    luggage_moments: np.ndarray
    x_pitch: np.ndarray
    x_roll: np.ndarray

    @property
    def n(self) -> int:
        return self.params.shape[1]

    @property
    def physical(self) -> np.ndarray:
        """Whether the loaded inner body is a real rigid body (central moments >= 0)."""
        return np.all(self.central >= -_TOLERANCE, axis=0)

    @property
    def luggage_realizable(self) -> np.ndarray:
        """Whether a rigid parcel of the luggage's mass and CG on the empty box gives these X
        (its own moments about x and y >= 0): the one-axis data's J against its CG depth and offset."""
        return np.all(self.luggage_moments >= -_TOLERANCE, axis=0)

    def select(self, idx) -> "GimbalBoxes":
        idx = list(idx)
        return GimbalBoxes(tuple(self.names[i] for i in idx), self.params[:, idx], self.luggage_mass[idx],
                           self.central[:, idx], self.height_cut[idx], self.luggage_moments[:, idx],
                           self.x_pitch[:, idx], self.x_roll[:, idx])


def _empty_bodies(cc: CoupledConfig, pitch: AxisConfig, roll: AxisConfig):
    """(outer frame params (10,), inner body's mass, CG depth, moments xx, yy, zz about the
    gimbal centre) of the empty gimbal."""
    m_b, cp_b = roll.physical.empty_mass, roll.physical.empty_cp
    m_o = pitch.physical.empty_mass - m_b
    first_o = pitch.physical.empty_mass * pitch.physical.empty_cp - m_b * cp_b   # M CP of the outer frame
    i_yy = 1.0 / pitch.x_empty[2] - cc.inner_pitch_moment
    if not (m_o > 0 and i_yy > 0):
        raise ConfigError(f"coupled: the outer frame needs a positive mass and pitch moment; got {m_o:.4g} kg "
                          f"(pitch minus roll [physical] empty_mass), {i_yy:.4g} kg m^2 (1/X3 of pitch's empty box "
                          "minus coupled.inner.pitch_moment)")
    outer = np.array([m_o, 0.0, 0.0, -first_o / m_o, cc.outer_roll_ratio * i_yy, i_yy, cc.outer_yaw_ratio * i_yy,
                      0.0, 0.0, 0.0])
    return outer, (m_b, cp_b, 1.0 / roll.x_empty[2], cc.inner_pitch_moment, cc.inner_yaw_moment)


def gimbal_boxes(cc: CoupledConfig, pitch: AxisConfig, roll: AxisConfig, x_pitch, x_roll, luggage_mass,
                 names=None) -> GimbalBoxes:
    """Boxes whose locked axes are the one-axis plants ``x_pitch``, ``x_roll`` (3, n), with
    ``luggage_mass`` (n,) kg of luggage.

    Roll's X (J = 1/X3, M CH, M CP with M the inner body's mass) fixes the inner body's roll
    moment, sideways first moment and depth; pitch's X its pitch moment (less the outer
    frame's) and fore-aft first moment (x = -CH: design.model.plant's sign). Pitch's M CP follows
    from roll's and the outer frame's; where the axis configurations disagree there, the locked
    pitch X1 differs (:func:`locked_x` gives the plants the boxes really have). The loaded
    inner body's principal axes about its CG are the box's (its products of inertia are its
    CG's); its yaw moment follows from its height spread: the empty box's, the luggage's CG
    against the body's, and the parcel's own height ``coupled.luggage.height``."""
    x_p, x_r = (np.asarray(v, dtype=float).reshape(3, -1) for v in (x_pitch, x_roll))
    m_l = np.atleast_1d(np.asarray(luggage_mass, dtype=float))
    n = m_l.size
    outer, (m_b, cp_b, b_xx, b_yy, b_zz) = _empty_bodies(cc, pitch, roll)
    m_in = m_b + m_l
    j_r, j_p = 1.0 / x_r[2], 1.0 / x_p[2]
    first = np.vstack([x_p[1] * j_p / GRAVITY,          # sum m x = -M_p CH_p = X2 J / g
                       -x_r[1] * j_r / GRAVITY,         # sum m y = M_r CH_r
                       x_r[0] * j_r / GRAVITY])         # sum m z = -M_r CP_r = X1 J / g
    c = first / m_in                                    # the inner body's CG
    k_xx, k_yy = j_r, j_p - outer[5]
    c_xx, c_yy = k_xx - m_in * (c[1] ** 2 + c[2] ** 2), k_yy - m_in * (c[0] ** 2 + c[2] ** 2)
    # height spread sum m (z - c_z)^2: empty box (from its moments), its CG and the luggage's against the body's
    spread_b = 0.5 * ((b_xx - m_b * cp_b**2) + (b_yy - m_b * cp_b**2) - b_zz)
    lug_z = (first[2] + m_b * cp_b) / np.where(m_l > 0, m_l, 1.0)
    spread = (spread_b + m_b * (-cp_b - c[2]) ** 2 + m_l * (lug_z - c[2]) ** 2 + m_l * cc.luggage_height**2 / 12)
    cut = spread > np.minimum(c_xx, c_yy)
    spread = np.where(cut, np.clip(np.minimum(c_xx, c_yy), 0.0, None), spread)
    c_zz = c_xx + c_yy - 2 * spread
    inertia = np.vstack([k_xx, k_yy, c_zz + m_in * (c[0] ** 2 + c[1] ** 2),
                         -m_in * c[0] * c[1], -m_in * c[0] * c[2], -m_in * c[1] * c[2]])
    # the luggage alone as a rigid parcel on the empty box: its own moments about its CG
    lug = (first - np.array([[0.0], [0.0], [-m_b * cp_b]])) / np.where(m_l > 0, m_l, 1.0)
    par = lambda a, b: m_l * (lug[a] ** 2 + lug[b] ** 2)  # noqa: E731  parallel axes
    own = np.vstack([k_xx - b_xx - par(1, 2), k_yy - b_yy - par(0, 2)])
    if np.any((m_l <= 0) & (np.abs(first[:2]).max(axis=0) > 1e-12)):
        raise ConfigError("coupled: a box without luggage has an offset centre of gravity (X2 off the empty box)")
    inner = np.vstack([m_in, c, inertia])
    shared = np.array([pitch.plant.pivot_height, pitch.plant.damping, roll.plant.damping])
    params = np.vstack([np.broadcast_to(outer[:, None], (10, n)), inner, np.broadcast_to(shared[:, None], (3, n))])
    return GimbalBoxes(tuple(names) if names is not None else tuple(range(n)), params, m_l,
                       np.vstack([c_xx, c_yy, c_zz]), cut, own, x_p, x_r)


def locked_x(params) -> tuple[np.ndarray, np.ndarray]:
    """X (3, n) of the one-axis plant of pitch (roll locked at 0) and of roll (pitch locked at 0,
    the platform's pitch still), from the bodies (paper eq. 4, :func:`design.model.plant.x_from_physical`)."""
    p = np.asarray(params, dtype=float).reshape(N_PARAMS, -1)
    out_p, out_r = [], []
    for col in p.T:
        m_o, c_o, m_i, c_i, k_i = col[0], col[1:4], col[10], col[11:14], col[14:20]
        m = m_o + m_i
        out_p.append(x_from_physical(PendulumParams(m, -(m_o * c_o[2] + m_i * c_i[2]) / m,
                                                    -(m_o * c_o[0] + m_i * c_i[0]) / m, col[5] + k_i[1])))
        out_r.append(x_from_physical(PendulumParams(m_i, -c_i[2], c_i[1], k_i[0])))
    return np.array(out_p).T, np.array(out_r).T


def _check_axes(pitch: AxisConfig, roll: AxisConfig) -> None:
    if pitch.plant.pivot_height != roll.plant.pivot_height:
        raise ConfigError(f"coupled: both axes turn about one gimbal centre: pitch plant.pivot_height "
                          f"{pitch.plant.pivot_height} and roll's {roll.plant.pivot_height} must agree")
    if pitch.controller.sample_time != roll.controller.sample_time:
        raise ConfigError("coupled: one controller period for both axes: pitch and roll controller.sample_time "
                          "must agree")


def table2_boxes(cc: CoupledConfig, pitch: AxisConfig, roll: AxisConfig) -> GimbalBoxes:
    """Table 2's cases (paper §4) on the coupled gimbal: each axis's [cases] of the same name,
    the luggage's mass from roll's case (pitch's must agree)."""
    _check_axes(pitch, roll)
    cases_p, cases_r = {c.name: c for c in pitch.cases}, {c.name: c for c in roll.cases}
    if set(cases_p) != set(cases_r):
        raise ConfigError(f"coupled: pitch and roll need the same [cases], got {sorted(cases_p)} and {sorted(cases_r)}")
    names = [c.name for c in roll.cases]
    mass = np.array([cases_r[k].mass - roll.physical.empty_mass for k in names])
    other = np.array([cases_p[k].mass - pitch.physical.empty_mass for k in names])
    if np.max(np.abs(mass - other)) > 1e-6:
        raise ConfigError(f"coupled: the cases' luggage differs between the axes: {mass} against {other} kg")
    return gimbal_boxes(cc, pitch, roll, np.column_stack([cases_p[k].x for k in names]),
                        np.column_stack([cases_r[k].x for k in names]), mass, names)


def montecarlo_boxes(cc: CoupledConfig, pitch: AxisConfig, roll: AxisConfig, runs: int | None = None,
                     seed: int | None = None) -> GimbalBoxes:
    """The Monte Carlo's random luggage (:func:`design.studies.montecarlo.draw_luggage`) on the
    coupled gimbal: both axes' draws must be the same luggage (mass, CG depth, offset share)."""
    _check_axes(pitch, roll)
    dp, dr = draw_luggage(pitch, runs, seed), draw_luggage(roll, runs, seed)
    for key in ("mass", "cg_depth", "offset"):
        if not np.array_equal(getattr(dp, key), getattr(dr, key)):
            raise ConfigError(f"coupled: pitch and roll [montecarlo] draw different luggage ({key}): the coupled "
                              "Monte Carlo needs the same seed and ranges on both axes")
    return gimbal_boxes(cc, pitch, roll, dp.x, dr.x, dp.mass, range(dp.mass.size))


# --------------------------------------------------------------------------------------
# Closed-loop simulation of both axes

@dataclass
class CoupledLog:
    """What :func:`simulate_coupled` keeps: ``time`` (steps,); the box's attitude ``theta``, the
    joints ``alpha`` and the motor torques ``torque``, (steps, 2, n) in :data:`AXES` order; every
    ``every``-th sample of each controller's filtered estimate ``x_filtered`` (coarse, 2, 3, n)."""

    time: np.ndarray
    theta: np.ndarray
    alpha: np.ndarray
    torque: np.ndarray
    time_coarse: np.ndarray
    x_filtered: np.ndarray


def _platform(profiles: dict, n: int, dt: float) -> np.ndarray:
    """(2n + 1, 6) samples phi_p, phi_r, phi_p', phi_r', phi_p'', phi_r'' at every half period."""
    t = np.arange(2 * n + 1) * (dt / 2)
    (pp, dp, ddp), (pr, dr, ddr) = (profiles[a](t) for a in AXES)
    return np.column_stack([pp, pr, dp, dr, ddp, ddr])


def simulate_coupled(model: CoupledPlant, boxes: GimbalBoxes, cfgs: dict, controllers: dict, profiles: dict,
                     duration: float, *, sensors=EXACT, seed: int = 0, runs=None, lock: str | None = None,
                     every: int = 10) -> CoupledLog:
    """Simulate ``boxes`` on the coupled gimbal for ``duration`` s, both axes at once.

    Parameters
    ----------
    model : CoupledPlant
    boxes : GimbalBoxes
    cfgs, controllers, profiles : dict
        Per axis name: its :class:`AxisConfig` (torque limit and lag, controller period), its
        batch controller (``step`` on arrays (n,)), its platform motion ``profile(t) -> (phi,
        phi', phi'')``.
    sensors : design.studies.simulate.Sensors
        What each controller is given; axis ``a``'s noise of run ``runs[j]`` is the one its
        one-axis run draws (``sensors.noise(steps, seed, runs)``).
    lock : str, optional
        Hold that joint at its start (0) throughout: the other axis alone.

    Like :func:`design.studies.simulate.simulate_batch`: the box starts level and at rest with the
    motors off, the command is held over each period (zero-order hold), RK4 in between.
    """
    n_box = boxes.n
    runs = list(range(n_box)) if runs is None else list(runs)
    dt = cfgs["pitch"].controller.sample_time
    steps = int(round(duration / dt))
    noise = {a: sensors.noise(steps, seed, runs) for a in AXES}
    pl = _platform(profiles, steps, dt)
    limit = np.array([[cfgs[a].plant.torque_limit] for a in AXES])
    lag = np.array([[cfgs[a].plant.torque_lag] for a in AXES])
    lagged = bool(np.all(lag > 0))
    params = boxes.params
    state = np.zeros((6, n_box))
    coarse = range(0, steps, every)
    log = CoupledLog(np.arange(steps) * dt, np.empty((steps, 2, n_box)), np.empty((steps, 2, n_box)),
                     np.empty((steps, 2, n_box)), np.arange(0, steps, every) * dt,
                     np.empty((len(coarse), 2, 3, n_box)))
    for k in range(steps):
        acc = model.accelerations(state, pl[2 * k], params, lock)
        s = model.sense(state, pl[2 * k], acc)
        command = np.empty((2, n_box))
        for j, a in enumerate(AXES):
            nt, no = noise[a][0][k], noise[a][1][k]
            command[j] = controllers[a].step(
                s[j] + nt, s[2 + j] + no, s[4 + j] if sensors.theta_ddot else None, state[2 + j], torque=state[4 + j],
                alpha=state[j] if sensors.alpha else None, platform_accel=s[6 + j] if sensors.platform_accel else None)
        log.theta[k], log.alpha[k], log.torque[k] = s[:2], state[:2], state[4:]
        if k % every == 0:
            for j, a in enumerate(AXES):
                log.x_filtered[k // every, j] = controllers[a].x_filtered

        def rates(z, sample, first=state, first_acc=acc):
            # RK4's first stage is the sample just evaluated: its accelerations are reused
            dd = first_acc if z is first else model.accelerations(z, sample, params, lock)
            dtm = plant.torque_rate(z[4:], command, limit, lag, ops=plant.NUMPY_OPS) if lagged else 0.0 * z[4:]
            return np.vstack([z[2:4], dd, dtm])

        state = rk4_step(rates, state, dt, pl[2 * k], pl[2 * k + 1], pl[2 * k + 2])
        if not lagged:
            state[4:] = plant.saturate(command, limit, ops=plant.NUMPY_OPS)
        if lock is not None:
            j = AXES.index(lock)
            state[[j, 2 + j]] = 0.0
    return log


# --------------------------------------------------------------------------------------
# The comparison

@functools.cache
def _tilt_function(axis: str) -> ca.Function:
    """(phi_p, phi_r) -> the tilt the joint cancels, its gradient and Hessian (:class:`JointTilt`)."""
    uv = ca.SX.sym("uv", 2)
    u, v = uv[0], uv[1]
    f = ca.atan2(ca.sin(u), ca.cos(v) * ca.cos(u)) if axis == "pitch" else ca.asin(ca.sin(v) * ca.cos(u))
    g, h = ca.gradient(f, uv), ca.hessian(f, uv)[0]
    return ca.Function(f"tilt_{axis}", [uv], [ca.vertcat(f, g, h[0, 0], h[0, 1], h[1, 1])])


@dataclass(frozen=True)
class JointTilt:
    """The platform angle a joint must cancel to keep the box level while the platform pitches
    and rolls at once (R_P = Ry(phi_p) Rx(phi_r)): pitch atan2(sin phi_p, cos phi_r cos phi_p),
    roll asin(sin phi_r cos phi_p), with its rate and acceleration by the chain rule. The one-axis
    plant under it has the coupled gimbal's geometry without its dynamics. A profile like
    :class:`design.model.scenario.PlatformProfile`: ``tilt(t) -> (phi, phi', phi'')``."""

    axis: str
    pitch: PlatformProfile
    roll: PlatformProfile

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        (u, du, ddu), (v, dv, ddv) = self.pitch(t), self.roll(t)
        f, fu, fv, fuu, fuv, fvv = _tilt_function(self.axis).map(t.size)(np.vstack([u, v])).full()
        return f, fu * du + fv * dv, fuu * du**2 + 2 * fuv * du * dv + fvv * dv**2 + fu * ddu + fv * ddv

    def held(self) -> float:
        """The tilt (rad) while the platform holds its motion."""
        return float(self(self.pitch.start + self.pitch.ramp + 0.5 * self.pitch.hold)[0][0])


def _metrics(cfg: AxisConfig, t, theta, profile) -> dict:
    """Per run (columns of ``theta``): Table 2's overshoot (deg), settling (s), ISE (rad^2 s)
    (:func:`design.model.scenario.response_metrics`, as :func:`design.studies.table2.run_case`)."""
    band, dt = cfg.experiment.band_fraction, cfg.controller.sample_time
    after = t >= profile.start
    cols = [response_metrics(t, theta[:, j], profile, band) for j in range(theta.shape[1])]
    status = [band_status(t, theta[:, j], profile, band) for j in range(theta.shape[1])]
    return {"overshoot_deg": [c[0] for c in cols], "settling_s": [c[1] for c in cols],
            "ise": (np.sum(theta[after] ** 2, axis=0) * dt).tolist(),
            "left_band": [s[0] for s in status], "settled": [s[1] for s in status]}


def _x3_errors(time_coarse, x3_filtered, x3_true, start: float) -> dict:
    """The filtered X3 estimate's relative error (coarse, n): at the end of the run and its largest
    magnitude (signed) from the platform's start on."""
    e = np.asarray(x3_filtered) / np.asarray(x3_true) - 1
    moving = e[np.asarray(time_coarse) >= start]
    worst = moving[np.argmax(np.abs(moving), axis=0), np.arange(e.shape[1])]
    return {"x3_error_end": e[-1].tolist(), "x3_error_max": worst.tolist()}


def _profiles(cfgs: dict, platform: str) -> dict:
    """Each axis's Table 2 platform motion; ``platform`` "both" (the paper's experiment) or one
    axis name (the other still)."""
    out = {}
    for a, cfg in cfgs.items():
        prof = cfg.experiment_profile()
        out[a] = prof if platform in ("both", a) else PlatformProfile(0.0, prof.start, prof.ramp, prof.hold)
    return out


def _duration(cfgs: dict) -> float:
    return max(c.experiment_profile().end + c.experiment.after for c in cfgs.values())


def _one_axis_task(cfg: AxisConfig, doc: dict, x, sensors: str, seed: int, runs, variant: str = "adaptive",
                   tilt: JointTilt | None = None, pivot: float | None = None, series: int | None = None) -> dict:
    """The one-axis plant of ``x`` (3, n) under Table 2's platform motion (or ``tilt``; the pivot
    at ``pivot`` m if given), the batch controller (``variant`` "true-x": the schedule at the true
    X); the per-run figures (and run ``series``'s theta every 10 ms)."""
    if pivot is not None:
        cfg = cfg.replace(plant=dataclasses.replace(cfg.plant, pivot_height=pivot))
    dt = cfg.controller.sample_time
    ctrl = BatchController(GainSchedule(doc), x.shape[1], dt, **({"x": x} if variant == "true-x" else {}))
    prof = cfg.experiment_profile()
    log = simulate_batch(PlantSetup.from_config(cfg, x), ctrl, tilt or prof, prof.end + cfg.experiment.after, dt,
                         sensors=SENSORS[sensors], seed=seed, runs=runs)
    out = {**_metrics(cfg, log.time, log.theta, prof), **_x3_errors(log.time_coarse, log.x_filtered[:, 2], x[2], prof.start)}
    if series is not None:
        out["series"] = {"time": log.time[::10].tolist(), "theta": log.theta[::10, series].tolist()}
    return out


def _coupled_task(boxes: GimbalBoxes, cfgs: dict, docs: dict, sensors: str, seed: int, runs, platform: str = "both",
                  variant: str = "adaptive", pivot: float | None = None, estimator_pivot: bool = False,
                  series: int | None = None) -> dict:
    """Both axes on the coupled plant (the pivot at ``pivot`` m if given, and in the estimators'
    model too if ``estimator_pivot``); per axis the per-run figures (and run ``series``'s time
    series every 10 ms)."""
    if pivot is not None:
        params = boxes.params.copy()
        params[20] = pivot
        boxes = dataclasses.replace(boxes, params=params)
        if estimator_pivot:
            docs = {a: {**d, "plant": {**d["plant"], "pivot_height": pivot}} for a, d in docs.items()}
    model = coupled_plant(cfgs["pitch"].solver.jit)
    dt = cfgs["pitch"].controller.sample_time
    truth = dict(zip(AXES, locked_x(boxes.params)))
    ctrls = {a: BatchController(GainSchedule(docs[a]), boxes.n, dt, **({"x": truth[a]} if variant == "true-x" else {}))
             for a in AXES}
    profiles = _profiles(cfgs, platform)
    log = simulate_coupled(model, boxes, cfgs, ctrls, profiles, _duration(cfgs), sensors=SENSORS[sensors], seed=seed,
                           runs=runs)
    out = {a: {**_metrics(cfgs[a], log.time, log.theta[:, j], profiles[a]),
               **_x3_errors(log.time_coarse, log.x_filtered[:, j, 2], truth[a][2], profiles[a].start)}
           for j, a in enumerate(AXES)}
    if series is not None:
        out["series"] = {"time": log.time[::10].tolist(), "theta": log.theta[::10, :, series].T.tolist(),
                         "alpha": log.alpha[::10, :, series].T.tolist()}
    return out


def _pct(v, q) -> float:
    return float(np.percentile(np.asarray(v, dtype=float), q))


PARTS = ("geometry", "estimation", "pivot", "rest")
"""The coupled ISE's excess over the one-axis one, split by runs that remove one cause after the other."""
_CAUSE = {
    "geometry": "the joint cancels another tilt than the platform's: through the other joint it is {tilt:.2f} deg, "
                "not {own:g}",
    "estimation": "the identifying estimator, whose regressor is the one-axis model, identifies another X on the "
                  "coupled gimbal and the schedule gives other gains",
    "pivot": "the gimbal centre's acceleration under both rotations: the one-axis base excitation "
             "h (-phi'' cos phi + phi'^2 sin phi) of one angle lacks the terms of both rates and the tilt of this "
             "joint's plane by the other motion",
    "rest": "gravity about a joint axis tilted by the other motion, the IMU's Euler-angle kinematics, the inertial "
            "coupling of the frames",
}
_REMEDY = {
    ("geometry", -1): "nothing: the one-axis design is conservative here (a smaller tilt to cancel)",
    ("geometry", 1): "the design scenario with the tilt the joint really cancels ({tilt:.2f} deg), or accept the "
                     "excess",
    ("estimation", -1): "nothing for the envelope (the error goes to the safe side); for the one-axis figures and a "
                        "right X, a coupling term in the estimator's regressor (the estimator note below)",
    ("estimation", 1): "a coupling term in the estimator's regressor (the estimator note below), or a schedule that "
                       "tolerates the error",
    ("pivot", -1): "nothing for the envelope; the pivot's acceleration from both of the robot's rates in the "
                   "regressor for the one-axis figures",
    ("pivot", 1): "the pivot's acceleration from both of the robot's rates (its IMU's other axis) in the identifying "
                  "estimator's regressor and in the design scenario's plant, or a gain margin for it",
    ("rest", -1): "nothing for the envelope",
    ("rest", 1): "the other axis's tilt in the regressor's gravity columns (cos of the other joint angle)",
}


@dataclass
class CoupledResult:
    """The comparison of coupled and one-axis plants (:func:`run`); :meth:`table` prints it,
    :meth:`to_dict` / :meth:`from_dict` are its JSON (reports/coupled.json)."""

    table2: list            # one row per (sensors, case, axis): one-axis and coupled figures
    decomposition: list     # per (case, axis), exact sensors: the excess ISE split into PARTS, cause, remedy
    montecarlo: dict        # per sensors and axis: share inside the envelope, P95 overshoot, ISE ratios
    boxes: dict             # the bodies of the cases (and of the Monte Carlo's draws)
    settings: dict
    series: dict            # one case's time series, coupled and one-axis (the report's figure)
    seconds: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "CoupledResult":
        return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls)})

    def outside(self) -> list:
        """The decompositions of the (case, axis) pairs whose ISE is outside the tolerance with any sensors."""
        bad = {(r["case"], r["axis"]) for r in self.table2 if not r["ise_ok"]}
        return [d for d in self.decomposition if (d["case"], d["axis"]) in bad]

    def estimator_note(self) -> str:
        """What the identifying estimator makes of the coupled gimbal (exact sensors, Table 2)."""
        parts = []
        for a in AXES:
            rows = [d for d in self.decomposition if d["axis"] == a]
            worst = lambda k: max(rows, key=lambda d: abs(d["x3_error_end"][k]))  # noqa: E731
            w, wo, wn = worst("coupled"), worst("one_axis"), worst("coupled_without_pivot")
            pivot = abs(wn["x3_error_end"]["coupled_without_pivot"])
            why = ("the regressor's one-axis pivot terms" if pivot <= 0.05 else
                   f"the regressor's one-axis pivot terms and its gravity about an untilted axis (without the pivot "
                   f"still {100 * pivot:.0f} %, {wn['case']})")
            parts.append(f"{a}: X3 estimate at the end of the run off by up to {100 * w['x3_error_end']['coupled']:+.0f} % "
                         f"({w['case']}) on the coupled plant against {100 * wo['x3_error_end']['one_axis']:+.1f} % on the "
                         f"one-axis one; with no pivot height in plant and estimator {100 * wn['x3_error_end']['coupled_without_pivot']:+.0f} %: "
                         f"{why}")
        return ("Estimator (exact sensors): " + "; ".join(parts) + ". The estimate stays off at rest (directional "
                "forgetting keeps what the motion taught) and schedules the next motion's gains. The design would need "
                "a coupling term in the identifier's regressor: the gimbal centre's acceleration from both of the "
                "robot's rotations (its IMU's other axis, the other joint's encoder) and gravity about the joint axis "
                "the other joint tilts.")

    def table(self) -> str:
        """The printed comparison."""
        env, tol, st = TABLE2_ENVELOPE, self.settings["ise_tolerance"], self.settings
        lines = [f"Coupled 2-DOF gimbal against the one-axis plants ({self.seconds:.0f} s). Table 2 with pitch "
                 f"{st['tilt_deg']['pitch']:g} deg and roll {st['tilt_deg']['roll']:g} deg at once; envelope "
                 f"overshoot <= {env['overshoot_deg']:g} deg, settling <= {env['settling_s']:g} s; ISE tolerance "
                 f"{100 * tol:g} %",
                 f"{'case':11s} {'axis':5s} {'sensors':7s} {'overshoot deg':>15s} {'settling s':>13s} "
                 f"{'ISE rad^2 s':>21s} {'ratio':>6s}  inside  ISE ok  {'X3 error end %':>15s}",
                 f"{'':25s} {'1-axis coupled':>15s} {'1-axis coupled':>13s} {'1-axis   coupled':>21s} {'':22s} "
                 f"{'1-axis coupled':>15s}"]
        for r in self.table2:
            o, c = r["one_axis"], r["coupled"]
            lines.append(f"{r['case']:11s} {r['axis']:5s} {r['sensors']:7s} {o['overshoot_deg']:7.2f} "
                         f"{c['overshoot_deg']:7.2f} {o['settling_s']:6.2f} {c['settling_s']:6.2f} {o['ise']:10.3e} "
                         f"{c['ise']:10.3e} {r['ise_ratio']:6.3f}  {'yes' if r['inside'] else 'NO':6s}  "
                         f"{'yes' if r['ise_ok'] else 'NO':6s}  {100 * o['x3_error_end']:7.1f} {100 * c['x3_error_end']:7.1f}")
        lines.append(f"\nThe excess ISE (coupled - one-axis, / one-axis, exact sensors), split: {', '.join(PARTS)}; "
                     "other platform axis still: coupled / one-axis with only this axis's platform motion")
        for d in self.decomposition:
            parts = "  ".join(f"{k} {100 * d['parts'][k]:+6.1f}%" for k in PARTS)
            lines.append(f"  {d['case']:11s} {d['axis']:5s} {100 * (d['ise_ratio'] - 1):+6.1f}% =  {parts}   "
                         f"other platform axis still {d['own_platform_ratio']:.3f}")
        for d in self.outside():
            lines.append(f"  {d['case']} {d['axis']} (outside the tolerance): cause {d['cause']}: "
                         f"{d['cause_text']}; the design would need: {d['remedy']}")
        lines.append("\n" + self.estimator_note())
        mc = self.montecarlo
        if mc:
            lines.append(f"\nMonte Carlo, Table 2 on {mc['runs']} random boxes (seed {mc['seed']}, the same luggage "
                         f"and noise as the one-axis runs); {mc['non_physical']} of them not a real rigid body (the "
                         f"draws' J against their CG), {mc['luggage_not_realizable']} not a rigid parcel on the empty box")
            lines.append(f"  {'sensors':7s} {'axis':5s} {'inside 1-axis':>14s} {'coupled':>8s} {'P95 ovs 1-axis':>15s}"
                         f" {'coupled':>8s} {'ISE ratio med':>14s} {'P95':>6s} {'max':>6s} {'within tol':>11s}"
                         f" {'P95 |X3 err| 1-axis':>20s} {'coupled':>8s}")
            for key, s in mc["summary"].items():
                sensors, axis = key.split("/")
                if axis == "both":
                    lines.append(f"  {sensors:7s} both  {100 * s['inside_both_one_axis']:13.1f}% "
                                 f"{100 * s['inside_both_coupled']:7.1f}%   (both axes of a box inside)")
                    continue
                lines.append(f"  {sensors:7s} {axis:5s} {100 * s['inside_one_axis']:13.1f}% {100 * s['inside_coupled']:7.1f}%"
                             f" {s['overshoot_p95_one_axis_deg']:15.2f} {s['overshoot_p95_coupled_deg']:8.2f}"
                             f" {s['ise_ratio_median']:14.3f} {s['ise_ratio_p95']:6.3f} {s['ise_ratio_max']:6.3f}"
                             f" {100 * s['ise_ratio_within_tolerance']:10.1f}% {100 * s['x3_error_end_p95_one_axis']:19.1f}%"
                             f" {100 * s['x3_error_end_p95_coupled']:7.1f}%")
            for key, s in mc["summary"].items():
                if key.endswith("/both"):
                    continue
                side = s["ise_ratio_median_by_offset_side"]
                fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
                lines.append(f"  {key:13s} overshoot coupled - one-axis: P95 {s['overshoot_increase_p95_deg']:+.2f}, max "
                             f"{s['overshoot_increase_max_deg']:+.2f} deg; ISE ratio median by the luggage's side: X2 > 0 "
                             f"{fmt(side['positive_x2'])}, X2 < 0 {fmt(side['negative_x2'])}")
            for a in AXES:
                g, e = mc["split"][a]["after_geometry"], mc["split"][a]["after_geometry_and_estimation"]
                lines.append(f"  exact {a:5s} coupled / one-axis ISE at the tilt the joint cancels: median {g['median']:.3f}, "
                             f"P95 {g['p95']:.3f}; and both with the true X: median {e['median']:.3f}, P95 {e['p95']:.3f}, "
                             f"max {e['max']:.3f}")
        return "\n".join(lines)


def _row(case, axis, sensors, one, coupled, j, tol) -> dict:
    pick = lambda d: {k: d[k][j] for k in ("overshoot_deg", "settling_s", "ise", "left_band", "settled",  # noqa: E731
                                           "x3_error_end", "x3_error_max")}
    o, c = pick(one), pick(coupled)
    env = TABLE2_ENVELOPE
    ratio = c["ise"] / o["ise"]
    return {"case": case, "axis": axis, "sensors": sensors, "one_axis": o, "coupled": c, "ise_ratio": ratio,
            "inside": bool(c["overshoot_deg"] <= env["overshoot_deg"] and c["settling_s"] <= env["settling_s"]),
            "ise_ok": bool(abs(ratio - 1) <= tol)}


_VARIANTS = {
    # name: (plant, keyword arguments of its task, sensor sets, boxes: "all" = cases and draws, "cases")
    "coupled": ("coupled", {}, ("exact", "noisy"), "all"),
    "one": ("one", {}, ("exact", "noisy"), "all"),
    "coupled-own-pitch": ("coupled", {"platform": "pitch"}, ("exact",), "cases"),
    "coupled-own-roll": ("coupled", {"platform": "roll"}, ("exact",), "cases"),
    "one-tilt": ("one", {"tilt": True}, ("exact",), "all"),
    "one-tilt-true-x": ("one", {"tilt": True, "variant": "true-x"}, ("exact",), "all"),
    "coupled-true-x": ("coupled", {"variant": "true-x"}, ("exact",), "all"),
    "one-tilt-true-x-h0": ("one", {"tilt": True, "variant": "true-x", "pivot": 0.0}, ("exact",), "cases"),
    "coupled-true-x-h0": ("coupled", {"variant": "true-x", "pivot": 0.0}, ("exact",), "cases"),
    "coupled-h0": ("coupled", {"pivot": 0.0, "estimator_pivot": True}, ("exact",), "cases"),
}
"""Every simulation of the comparison: Table 2 and the Monte Carlo on both plants, and the runs
that split the coupled plant's excess ISE (:data:`PARTS`): the one-axis plant under the tilt the
joint cancels (geometry), both with the true X (estimation), without the pivot height."""


def _concat(a: GimbalBoxes, b: GimbalBoxes) -> GimbalBoxes:
    cat = lambda u, v: np.concatenate([u, v], axis=-1)  # noqa: E731
    return GimbalBoxes(a.names + b.names, cat(a.params, b.params), cat(a.luggage_mass, b.luggage_mass),
                       cat(a.central, b.central), cat(a.height_cut, b.height_cut),
                       cat(a.luggage_moments, b.luggage_moments), cat(a.x_pitch, b.x_pitch), cat(a.x_roll, b.x_roll))


def _batches(cases: GimbalBoxes, mc: GimbalBoxes | None, which: str, sensors: str, mc_seed: int, chunk: int):
    """(boxes, seed, runs) of each batch. The cases carry run_case's noise (seed 0, run 0), the
    draws the Monte Carlo's (its seed, run = draw); with exact sensors there is no noise, so cases
    and draws share batches."""
    if which == "cases" or mc is None:
        return [(cases, 0, [0] * cases.n)]
    if sensors == "exact":
        both = _concat(cases, mc)
        runs = [0] * cases.n + list(range(mc.n))
        return [(both.select(range(lo, min(lo + chunk, both.n))), 0, runs[lo:lo + chunk]) for lo in range(0, both.n, chunk)]
    return [(cases, 0, [0] * cases.n)] + [(mc.select(range(lo, min(lo + chunk, mc.n))), mc_seed,
                                           list(range(lo, min(lo + chunk, mc.n)))) for lo in range(0, mc.n, chunk)]


def _tasks(cc, cfgs, docs, cases: GimbalBoxes, mc: GimbalBoxes | None, mc_seed: int, series: int) -> list:
    """(key, delayed call) of every simulation of :data:`_VARIANTS`; key (variant, sensors, axis or
    None, batch number); the first batch records case ``series``'s time series."""
    from joblib import delayed

    tilts = {a: JointTilt(a, cfgs["pitch"].experiment_profile(), cfgs["roll"].experiment_profile()) for a in AXES}
    tasks = []
    for name, (kind, kwargs, sensor_sets, which) in _VARIANTS.items():
        for sensors in sensor_sets:
            for k, (boxes, seed, runs) in enumerate(_batches(cases, mc, which, sensors, mc_seed, cc.chunk)):
                extra = {"series": series} if k == 0 and sensors == "exact" and name in ("coupled", "one") else {}
                if kind == "coupled":
                    tasks.append(((name, sensors, None, k), delayed(_coupled_task)(boxes, cfgs, docs, sensors, seed, runs,
                                                                                    **kwargs, **extra)))
                    continue
                x = dict(zip(AXES, locked_x(boxes.params)))
                for a in AXES:
                    kw = {**kwargs, "tilt": tilts[a] if kwargs.get("tilt") else None}
                    tasks.append(((name, sensors, a, k), delayed(_one_axis_task)(cfgs[a], docs[a], x[a], sensors, seed,
                                                                                 runs, **kw, **extra)))
    return tasks


def _execute(tasks, n_jobs: int) -> dict:
    from joblib import Parallel

    results = Parallel(n_jobs=n_jobs, return_as="generator", batch_size=1)(t for _, t in tasks)
    return {key: r for (key, _), r in zip(tasks, results)}


def _gather(res: dict, name: str, sensors: str, axis: str, n_cases: int) -> tuple[dict, dict]:
    """The per-run figures of one variant, sensors and axis over its batches: (cases, draws)."""
    parts = sorted(((k, r) for (v, s, a, k), r in res.items() if v == name and s == sensors and a in (None, axis)),
                   key=lambda kr: kr[0])
    out = {}
    for _, r in parts:
        for key, v in (r[axis] if _VARIANTS[name][0] == "coupled" else r).items():
            if key != "series":
                out.setdefault(key, []).extend(v)
    return {k: v[:n_cases] for k, v in out.items()}, {k: v[n_cases:] for k, v in out.items()}


def _decompose(fig: dict, names, tilts: dict, cfgs: dict) -> list:
    """Per (case, axis): the excess ISE of the coupled plant (exact sensors) split into PARTS,
    each / the one-axis ISE (``fig[variant, axis]``: the cases' figures of :data:`_VARIANTS`)."""
    out = []
    for j, case in enumerate(names):
        for a in AXES:
            ise = {v: fig[v, a]["ise"][j] for v in _VARIANTS if v not in ("coupled-own-pitch", "coupled-own-roll")}
            one, cpl = ise["one"], ise["coupled"]
            parts = {"geometry": ise["one-tilt"] - one,
                     "estimation": (cpl - ise["one-tilt"]) - (ise["coupled-true-x"] - ise["one-tilt-true-x"]),
                     "pivot": (ise["coupled-true-x"] - ise["one-tilt-true-x"])
                     - (ise["coupled-true-x-h0"] - ise["one-tilt-true-x-h0"]),
                     "rest": ise["coupled-true-x-h0"] - ise["one-tilt-true-x-h0"]}
            sign = 1 if cpl >= one else -1
            main_part = max(PARTS, key=lambda k: sign * parts[k])
            fmt = {"tilt": math.degrees(tilts[a].held()), "own": cfgs[a].scenario.tilt_deg}
            x3 = {"one_axis": fig["one", a]["x3_error_end"][j], "coupled": fig["coupled", a]["x3_error_end"][j],
                  "coupled_without_pivot": fig["coupled-h0", a]["x3_error_end"][j]}
            out.append({"case": case, "axis": a, "ise_ratio": cpl / one, "parts": {k: v / one for k, v in parts.items()},
                        "x3_error_end": x3, "own_platform_ratio": fig[f"coupled-own-{a}", a]["ise"][j] / one,
                        "joint_tilt_deg": fmt["tilt"], "cause": main_part, "cause_text": _CAUSE[main_part].format(**fmt),
                        "remedy": _REMEDY[main_part, sign].format(**fmt)})
    return out


def _mc_summary(draws: dict, mc: GimbalBoxes, tol: float) -> dict:
    """Per sensors and axis the Monte Carlo's figures on both plants (``draws[variant, sensors,
    axis]``: the per-run figures), the coupled ISE against the one-axis one at the tilt the joint
    cancels and with both estimators replaced by the true X (exact sensors)."""
    env = TABLE2_ENVELOPE
    inside = lambda d: (np.asarray(d["overshoot_deg"]) <= env["overshoot_deg"]) & \
        (np.asarray(d["settling_s"]) <= env["settling_s"])  # noqa: E731
    arr = lambda d, k: np.asarray(d[k], dtype=float)  # noqa: E731
    summary, per_run, split = {}, {}, {}
    phys = mc.physical
    for sensors in SENSORS:
        both = {"one": True, "coupled": True}
        for a in AXES:
            one, cpl = draws["one", sensors, a], draws["coupled", sensors, a]
            ins = {"one": inside(one), "coupled": inside(cpl)}
            both = {w: both[w] & ins[w] for w in both}
            ratio = arr(cpl, "ise") / arr(one, "ise")
            rise = arr(cpl, "overshoot_deg") - arr(one, "overshoot_deg")
            side = np.sign(getattr(mc, f"x_{a}")[1])
            summary[f"{sensors}/{a}"] = {
                "inside_one_axis": float(ins["one"].mean()), "inside_coupled": float(ins["coupled"].mean()),
                "overshoot_p95_one_axis_deg": _pct(one["overshoot_deg"], 95),
                "overshoot_p95_coupled_deg": _pct(cpl["overshoot_deg"], 95),
                "overshoot_max_one_axis_deg": float(np.max(one["overshoot_deg"])),
                "overshoot_max_coupled_deg": float(np.max(cpl["overshoot_deg"])),
                "overshoot_increase_p95_deg": _pct(rise, 95), "overshoot_increase_max_deg": float(rise.max()),
                "settling_p95_one_axis_s": _pct(one["settling_s"], 95), "settling_p95_coupled_s": _pct(cpl["settling_s"], 95),
                "ise_ratio_median": _pct(ratio, 50), "ise_ratio_p95": _pct(ratio, 95), "ise_ratio_max": float(ratio.max()),
                "ise_ratio_min": float(ratio.min()), "ise_ratio_within_tolerance": float(np.mean(np.abs(ratio - 1) <= tol)),
                "ise_ratio_median_by_offset_side": {"positive_x2": _pct(ratio[side > 0], 50) if np.any(side > 0) else None,
                                                    "negative_x2": _pct(ratio[side < 0], 50) if np.any(side < 0) else None},
                "x3_error_end_p95_one_axis": _pct(np.abs(one["x3_error_end"]), 95),
                "x3_error_end_p95_coupled": _pct(np.abs(cpl["x3_error_end"]), 95),
                "physical_only": {"runs": int(phys.sum()), "inside_one_axis": float(ins["one"][phys].mean()),
                                  "inside_coupled": float(ins["coupled"][phys].mean()),
                                  "overshoot_p95_one_axis_deg": _pct(arr(one, "overshoot_deg")[phys], 95),
                                  "overshoot_p95_coupled_deg": _pct(arr(cpl, "overshoot_deg")[phys], 95),
                                  "ise_ratio_median": _pct(ratio[phys], 50), "ise_ratio_p95": _pct(ratio[phys], 95)}}
            per_run[f"{sensors}/{a}"] = {"one_axis": one, "coupled": cpl}
            if sensors == "exact":
                ratios = {"after_geometry": ratio * arr(one, "ise") / arr(draws["one-tilt", sensors, a], "ise"),
                          "after_geometry_and_estimation": arr(draws["coupled-true-x", sensors, a], "ise")
                          / arr(draws["one-tilt-true-x", sensors, a], "ise")}
                split[a] = {k: {"median": _pct(r, 50), "p95": _pct(r, 95), "max": float(r.max()), "min": float(r.min()),
                                "within_tolerance": float(np.mean(np.abs(r - 1) <= tol))} for k, r in ratios.items()}
        summary[f"{sensors}/both"] = {"inside_both_one_axis": float(np.mean(both["one"])),
                                      "inside_both_coupled": float(np.mean(both["coupled"]))}
    return {"summary": summary, "split": split, "per_run": per_run}


def _bodies(b: GimbalBoxes) -> dict:
    xp, xr = locked_x(b.params)
    return {"params": b.params.T.tolist(), "luggage_mass": b.luggage_mass.tolist(), "central_moments": b.central.T.tolist(),
            "height_cut": b.height_cut.tolist(), "luggage_moments": b.luggage_moments.T.tolist(),
            "physical": b.physical.tolist(), "x_pitch_axis": b.x_pitch.T.tolist(), "x_roll_axis": b.x_roll.T.tolist(),
            "x_pitch_locked": xp.T.tolist(), "x_roll_locked": xr.T.tolist()}


def run(runs: int | None = None, seed: int | None = None, n_jobs: int = -1, montecarlo: bool = True,
        surfaces: Path = Path("surfaces"), progress: bool = True) -> CoupledResult:
    """Table 2 and (if ``montecarlo``) the Monte Carlo on the coupled and the one-axis plants,
    the same controllers, luggage and noise on both; the excess ISE decomposed."""
    t0 = time.perf_counter()
    cc = load_coupled()
    cfgs = {a: load_axis(a) for a in AXES}
    docs = {a: GainSchedule.load(Path(surfaces) / f"{a}.json").document for a in AXES}
    cases = table2_boxes(cc, cfgs["pitch"], cfgs["roll"])
    mc = montecarlo_boxes(cc, cfgs["pitch"], cfgs["roll"], runs, seed) if montecarlo else None
    mc_seed = cfgs["pitch"].montecarlo.seed if seed is None else seed
    j = cases.names.index("3kg-offset") if "3kg-offset" in cases.names else 0
    res = _execute(_tasks(cc, cfgs, docs, cases, mc, mc_seed, j), n_jobs)
    fig, draws = {}, {}
    for name, (_, _, sensor_sets, which) in _VARIANTS.items():
        for s in sensor_sets:
            for a in AXES:
                fig[name, s, a], draws[name, s, a] = _gather(res, name, s, a, cases.n)
    rows = [_row(case, a, s, fig["one", s, a], fig["coupled", s, a], k, cc.ise_tolerance)
            for s in SENSORS for k, case in enumerate(cases.names) for a in AXES]
    for r in rows:
        for side in ("one_axis", "coupled"):
            r[side] = {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v)) for k, v in r[side].items()}
    tilts = {a: JointTilt(a, cfgs["pitch"].experiment_profile(), cfgs["roll"].experiment_profile()) for a in AXES}
    decomposition = _decompose({(v, a): fig[v, "exact", a] for v in _VARIANTS for a in AXES}, cases.names, tilts, cfgs)
    mc_out = {}
    if mc is not None:
        mc_out = {"runs": mc.n, "seed": mc_seed, "non_physical": int(np.sum(~mc.physical)),
                  "luggage_not_realizable": int(np.sum(~mc.luggage_realizable)), "height_cut": int(np.sum(mc.height_cut)),
                  **_mc_summary({k: v for k, v in draws.items() if _VARIANTS[k[0]][3] == "all"}, mc, cc.ise_tolerance),
                  "bodies": _bodies(mc)}
    cs = res["coupled", "exact", None, 0]["series"]
    series = {"case": cases.names[j], "time": cs["time"], "coupled": dict(zip(AXES, cs["theta"])),
              "coupled_alpha": dict(zip(AXES, cs["alpha"])),
              "one_axis": {a: res["one", "exact", a, 0]["series"]["theta"] for a in AXES}}
    settings = {"ise_tolerance": cc.ise_tolerance, "envelope": dict(TABLE2_ENVELOPE),
                "tilt_deg": {a: cfgs[a].scenario.tilt_deg for a in AXES},
                "joint_tilt_deg": {a: math.degrees(tilts[a].held()) for a in AXES},
                "motion_s": [min(c.experiment_profile().start for c in cfgs.values()),
                             max(c.experiment_profile().end for c in cfgs.values())],
                "coupled": dataclasses.asdict(cc), "sensors": {k: dataclasses.asdict(v) for k, v in SENSORS.items()},
                "surfaces_sha256": {a: hashlib.sha256((Path(surfaces) / f"{a}.json").read_bytes()).hexdigest()
                                    for a in AXES}}
    result = CoupledResult(rows, decomposition, mc_out, {"cases": dict(zip(cases.names, _case_bodies(cases)))},
                           settings, series, time.perf_counter() - t0)
    if progress:
        print(f"coupled: {len(rows)} Table 2 rows, {mc.n if mc is not None else 0} Monte Carlo boxes in "
              f"{result.seconds:.1f} s", file=sys.stderr)
    return result


def _case_bodies(b: GimbalBoxes) -> list:
    d = _bodies(b)
    return [{k: v[j] for k, v in d.items()} for j in range(b.n)]


def main(out: Path | None = Path("reports") / "coupled.json", runs: int | None = None, seed: int | None = None,
         n_jobs: int = -1, montecarlo: bool = True) -> int:
    result = run(runs, seed, n_jobs, montecarlo)
    print(result.table())
    if out is not None:
        atomic_write_text(Path(out), json.dumps(result.to_dict(), allow_nan=False) + "\n")
        print(f"wrote {out}", file=sys.stderr)
    return 0
