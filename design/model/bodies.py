"""The coupled gimbal's bodies, built so that locking one joint gives the other axis's one-axis plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import AxisConfig, ConfigError
from ..config.coupled import CoupledConfig
from .coupled import N_PARAMS
from .luggage import draw_luggage
from .plant import GRAVITY, PendulumParams, x_from_physical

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
    # the ratios hold about the frame's own CG (a flat ring: I_zz = I_xx + I_yy there, not about the centre
    # the CG hangs below): moved to the gimbal centre by parallel axes, so the frame is a real rigid body
    cz = -first_o / m_o
    c_yy = i_yy - m_o * cz**2
    if not c_yy > 0:
        raise ConfigError(f"coupled: the outer frame's pitch moment about its own CG, {c_yy:.4g} kg m^2, must be > 0 "
                          "(1/X3 of pitch's empty box minus coupled.inner.pitch_moment, less m d^2 of its CG)")
    outer = np.array([m_o, 0.0, 0.0, cz, cc.outer_roll_ratio * c_yy + m_o * cz**2, i_yy, cc.outer_yaw_ratio * c_yy,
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


