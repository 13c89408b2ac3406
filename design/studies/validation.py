"""Validation of a gain schedule between grid points.

MATLAB's advice for gain schedules: check the scheduled gains between the design points,
not only at them. Here the closed-loop cost of the surface's gains is compared with gains
optimised at the same point, on a grid ``density`` times denser in X2 and in X3 than the
design grid (``density = 2``: four times as many grid cells), with the linearised loop's Ms
and phase margin. Points are solved through :func:`design.tuning.sweep.sweep`, so they are cached;
the design grid's own points, given, are taken as solved (:func:`design_points_in`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..config import AxisConfig
from ..model.loop import dense_grid, loop_response, margins, sensitivity_peak, stacked
from ..model.variant import loop_corners
from ..runtime.domain import refine_levels
from ..runtime.schedule import GainSchedule
from ..tuning.problem import PointResult, SolveFailure, TuningProblem, variant_of
from ..tuning.sweep import DEFAULT_CACHE, sweep

POINT_FIELDS = [f.name for f in dataclasses.fields(PointResult)]

__all__ = ["dense_config", "design_points_in", "validate_between", "corner_robustness", "ValidationResult"]

RESOLVE_MARGIN = 1e-5
"""A point is solved again from the scheduled gains only where they beat the dense optimum by
more than this share of its cost: below it the two are the same optimum to IPOPT's tolerance."""


def corner_robustness(gains, x, stack) -> tuple[float, float]:
    """(the largest Ms, the smallest balanced disk margin alpha) over the uncertainty box's corners
    (``stack``: :func:`design.model.loop.stacked` of :func:`design.model.variant.loop_corners`) from one
    loop response of all corners: what :meth:`TuningProblem.corner_sensitivity` and
    :meth:`TuningProblem.corner_disk_margin` give, to the bit, at half the work."""
    c, kt = stack
    re, im = loop_response(kt * gains[0], kt * gains[1], kt * gains[2], x[0], x[2], dense_grid()[None, :], c)
    den = (1 + re) ** 2 + im ** 2
    s_re, s_im = (1 + re) / den - 0.5, -im / den            # S - 1/2 = (S - T) / 2
    return float(np.max(1 / np.sqrt(np.min(den, axis=1)))), float(np.min(1 / np.sqrt(np.max(s_re ** 2 + s_im ** 2,
                                                                                          axis=1))))


def dense_config(cfg: AxisConfig, density: int = 2) -> AxisConfig:
    """The axis configuration on a grid ``density`` times denser in X2 and in X3.

    New luggage levels interpolate X3, the X2 half-width and the luggage mass linearly
    between the design levels (X1 follows from the physical assumptions); a per-level Ms
    bound is taken at each new level's X3 (:meth:`AxisConfig.max_sensitivity_at`)."""
    g, ph = cfg.grid, cfg.physical
    interp = lambda seq: tuple(float(v) for v in refine_levels(seq, density))  # noqa: E731
    grid = dataclasses.replace(g, x3=interp(g.x3), x2_halfwidth=interp(g.x2_halfwidth),
                               x2_points=(g.x2_points - 1) * density + 1)
    depth = ph.luggage_cg_depth
    physical = dataclasses.replace(ph, luggage_mass=interp(ph.luggage_mass),
                                   luggage_cg_depth=interp(depth) if isinstance(depth, tuple) else depth)
    objective = cfg.objective
    if isinstance(objective.max_sensitivity, tuple):  # per level: the bound at each new level's X3
        objective = dataclasses.replace(objective, max_sensitivity=tuple(cfg.max_sensitivity_at(x) for x in grid.x3))
    return cfg.replace(grid=grid, physical=physical, objective=objective)


def design_points_in(cfg: AxisConfig, points: pd.DataFrame, density: int = 2) -> dict:
    """The design grid's solved points (surfaces/<axis>_points.csv) as the points of the
    denser grid they coincide with, {(level, index): row} for :func:`design.tuning.sweep.sweep`'s
    ``known``: design level L is dense level ``density * L``, X2 index j dense index
    ``density * j``. They are the optima the surfaces were made from; solving them again on
    the dense grid's warm-start chain would only repeat them (28 % of the dense points at
    density 2). Raises ValueError if the table is not this configuration's grid."""
    dense, g = dense_config(cfg, density), cfg.grid
    if len(points) != len(g.x3) * g.x2_points:
        raise ValueError(f"{cfg.axis}: the design points table has {len(points)} rows, the grid "
                         f"{len(g.x3)} x {g.x2_points}: surfaces and configuration differ (make surfaces)")
    known = {}
    for level in range(len(g.x3)):
        row = points[points["level"] == level].sort_values("x2")
        for j, r in enumerate(row.to_dict("records")):
            dl, di = density * level, density * j
            x = dense.point(dl, dense.grid.row(dl)[di])
            if not np.allclose([r["x1"], r["x2"], r["x3"]], x, rtol=1e-9, atol=1e-9):
                raise ValueError(f"{cfg.axis}: design point level {level}, X2 = {r['x2']:.6g} is not at the "
                                 f"configuration's X = {x.tolist()}: surfaces and configuration differ (make surfaces)")
            known[dl, di] = {**r, "level": dl, "x1": x[0], "x2": x[1], "x3": x[2]}
    return known


def validate_between(cfg: AxisConfig, schedule: GainSchedule, density: int = 2, *, n_jobs: int = -1,
                     cache=DEFAULT_CACHE, progress: bool = False, problem: TuningProblem | None = None,
                     design: pd.DataFrame | None = None, table: pd.DataFrame | None = None) -> "ValidationResult":
    """Cost of the scheduled gains against the point optimum on the denser grid.

    Returns one row per point: x1, x2, x3, the optimised and scheduled gains, ``cost_increase_pct``
    = 100 (J(K_schedule) / J(K_opt) - 1), and the Ms and phase margin of the scheduled gains.

    The problem has more than one local optimum, and the dense sweep's warm-start chain can
    follow a worse branch than the design grid's did. Where the scheduled gains meet the point's
    Ms constraint and cost less than the dense optimum (by more than :data:`RESOLVE_MARGIN`), the
    point is solved again from the scheduled gains and the lower of the two optima is kept
    (``resolved`` is True there), so that a cost increase is measured against the best optimum
    found, never against a worse branch. ``attrs["resolved"]`` counts them. A cost increase is
    negative where the scheduled gains break the point's Ms constraint (``meets_ms`` False): they
    buy cost with robustness the optimum may not spend (no solve from them: it would return to
    the constraint's bound).

    ``design``: the design grid's points table; its points are taken as solved
    (:func:`design_points_in`), the others are warm-started from them. ``table``: the dense
    grid's points table already swept (:func:`design.tuning.sweep.sweep_axes` of several axes at once).
    """
    if table is None:
        known = design_points_in(cfg, design, density) if design is not None else None
        table = sweep(dense_config(cfg, density), n_jobs=n_jobs, cache=cache, progress=progress,
                      label=f"{cfg.axis} validation", known=known)
    problem = problem or TuningProblem(cfg)
    c, stack = cfg.loop_constants, stacked(loop_corners(cfg))
    gains = schedule.gains_array(table["x2"], table["x3"])
    rows = []
    for k, r in enumerate(table.itertuples()):
        x = np.array([r.x1, r.x2, r.x3])
        ks = gains[:, k]
        variant = variant_of(r)
        k_opt, j_opt, j_s = np.array([r.kp, r.ki, r.kd]), r.objective, problem.objective(ks, x, variant)
        resolved, meets = False, problem.meets_constraint(ks, x)
        robust = corner_robustness(ks, x, stack)
        # the schedule beats the dense optimum while meeting its constraint: a better optimum from it? (if it
        # breaks the constraint it buys cost with robustness, and IPOPT from it only returns to the bound)
        if meets and j_s < j_opt * (1 - RESOLVE_MARGIN):
            try:
                again = problem.solve_point(x, ks, variant=variant)
            except SolveFailure:
                again = None
            if again is not None and again.objective < j_opt:
                k_opt, j_opt, resolved = again.gains, again.objective, True
        rows.append({"x1": r.x1, "x2": r.x2, "x3": r.x3, "kp_opt": k_opt[0], "ki_opt": k_opt[1], "kd_opt": k_opt[2],
                     "kp": ks[0], "ki": ks[1], "kd": ks[2], "objective_opt": j_opt, "objective": j_s,
                     "cost_increase_pct": 100.0 * (j_s / j_opt - 1.0), "resolved": resolved, "meets_ms": meets,
                     "ms": sensitivity_peak(*ks, r.x1, r.x3, c), "ms_corners": robust[0], "disk_corners": robust[1],
                     "phase_margin_deg": abs(margins(*ks, r.x1, r.x3, c).phase_margin_deg)})
    out = pd.DataFrame(rows)
    return ValidationResult(out, density, int(out["resolved"].sum()))


@dataclass
class ValidationResult:
    """The schedule between grid points (:func:`validate_between`): ``table`` one row per point of
    the grid ``density`` times denser (x1, x2, x3, scheduled and optimised gains, objective of both,
    ``cost_increase_pct``, ``meets_ms``, ``ms``, ``ms_corners`` and ``disk_corners`` (the largest Ms
    and the smallest disk margin alpha over the uncertainty box's corners), ``phase_margin_deg``),
    ``resolved`` the points solved again from the scheduled gains."""

    table: pd.DataFrame
    density: int
    resolved: int

    def __len__(self) -> int:
        return len(self.table)

    def to_frame(self) -> pd.DataFrame:
        return self.table

    def worst(self, n: int = 8) -> pd.DataFrame:
        """The ``n`` points where the schedule costs most against the point optimum."""
        return self.table.nlargest(n, "cost_increase_pct")
