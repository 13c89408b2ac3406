"""Validation of a gain schedule between grid points, and sensitivity of the optima to X1.

MATLAB's advice for gain schedules: check the scheduled gains between the design points,
not only at them. Here the closed-loop cost of the surface's gains is compared with gains
optimised at the same point, on a grid ``density`` times denser in X2 and in X3 than the
design grid (``density = 2``: four times as many grid cells), with the linearised loop's Ms
and phase margin. Points are solved through :func:`design.tuning.sweep.sweep`, so they are cached;
the design grid's own points, given, are taken as solved (:func:`design_points_in`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from ..config import GAIN_NAMES, AxisConfig
from ..model.loop import margins, sensitivity_peak
from ..runtime.domain import refine_levels
from ..runtime.schedule import GainSchedule
from ..tuning.sweep import DEFAULT_CACHE, sweep
from ..tuning.problem import PointResult, SolveFailure, TuningProblem

POINT_FIELDS = [f.name for f in dataclasses.fields(PointResult)]

__all__ = ["dense_config", "design_points_in", "validate_between", "x1_point", "x1_sensitivity", "X1_FACTORS",
           "X1_LEVELS", "X1_FRACTIONS"]

RESOLVE_MARGIN = 1e-5
"""A point is solved again from the scheduled gains only where they beat the dense optimum by
more than this share of its cost: below it the two are the same optimum to IPOPT's tolerance."""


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
                     design: pd.DataFrame | None = None, table: pd.DataFrame | None = None) -> pd.DataFrame:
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
    c = cfg.loop_constants
    gains = schedule.gains_array(table["x2"], table["x3"])
    rows = []
    for k, r in enumerate(table.itertuples()):
        x = np.array([r.x1, r.x2, r.x3])
        ks = gains[:, k]
        k_opt, j_opt, j_s = np.array([r.kp, r.ki, r.kd]), r.objective, problem.objective(ks, x)
        resolved, meets = False, problem.meets_constraint(ks, x)
        # the schedule beats the dense optimum while meeting its constraint: a better optimum from it? (if it
        # breaks the constraint it buys cost with robustness, and IPOPT from it only returns to the bound)
        if meets and j_s < j_opt * (1 - RESOLVE_MARGIN):
            try:
                again = problem.solve_point(x, ks)
            except SolveFailure:
                again = None
            if again is not None and again.objective < j_opt:
                k_opt, j_opt, resolved = again.gains, again.objective, True
        rows.append({"x1": r.x1, "x2": r.x2, "x3": r.x3, "kp_opt": k_opt[0], "ki_opt": k_opt[1], "kd_opt": k_opt[2],
                     "kp": ks[0], "ki": ks[1], "kd": ks[2], "objective_opt": j_opt, "objective": j_s,
                     "cost_increase_pct": 100.0 * (j_s / j_opt - 1.0), "resolved": resolved,
                     "meets_ms": meets,
                     "ms": sensitivity_peak(*ks, r.x1, r.x3, c), "phase_margin_deg": abs(margins(*ks, r.x1, r.x3, c).phase_margin_deg)})
    out = pd.DataFrame(rows)
    out.attrs.update(density=density, resolved=int(out["resolved"].sum()))
    return out


X1_FACTORS, X1_LEVELS, X1_FRACTIONS = (0.5, 1.0, 1.5), (0, 2, 5), (0.0, 0.5, 1.0)
"""The X1 study's defaults: X1 scaled by each factor, at these levels and X2 = fraction x half-width."""


def _design_optimum(cfg: AxisConfig, design: pd.DataFrame, x) -> PointResult:
    """The design grid's optimum at X (a row of surfaces/<axis>_points.csv)."""
    at = design[np.isclose(design["x3"], x[2], rtol=1e-9) & np.isclose(design["x2"], x[1], rtol=1e-9, atol=1e-9)]
    if len(at) != 1 or not np.isclose(at["x1"].iloc[0], x[0], rtol=1e-9) or not at["success"].iloc[0]:
        raise ValueError(f"{cfg.axis}: no solved design point at X = {list(map(float, x))} in the points table "
                         "(surfaces and configuration differ: make surfaces)")
    row = at.iloc[0].to_dict()
    return PointResult(**{f: row.get(f, math.nan) for f in POINT_FIELDS})


def x1_point(cfg: AxisConfig, level: int, frac: float, factors=X1_FACTORS,
             problem: TuningProblem | None = None, design: pd.DataFrame | None = None) -> list[dict]:
    """The X1 study's rows of one grid point (a joblib task). The nominal optimum is the design
    grid's (``design``, its points table: the point is one of its points) or solved here from
    every start; the perturbed plants are solved from it and from every start."""
    problem = problem or TuningProblem(cfg)
    x_nom = cfg.point(level, frac * cfg.grid.x2_halfwidth[level])
    nominal = _design_optimum(cfg, design, x_nom) if design is not None else problem.solve_point(x_nom, explore=True)
    rows = []
    for f in factors:
        x = x_nom * [f, 1, 1]
        r = nominal if f == 1.0 else problem.solve_point(x, nominal.gains, explore=True)
        j_nominal_gains = problem.objective(nominal.gains, x)
        rows.append({"level": level, "x1": x[0], "x2": x[1], "x3": x[2], "x1_factor": f,
                     "kp": r.kp, "ki": r.ki, "kd": r.kd,
                     **{f"d{g}_pct": 100 * (getattr(r, g) / getattr(nominal, g) - 1) if getattr(nominal, g) else 0.0
                        for g in GAIN_NAMES},
                     "cost_increase_pct": 100 * (j_nominal_gains / r.objective - 1)})
    return rows


def x1_sensitivity(cfg: AxisConfig, factors=X1_FACTORS, levels=X1_LEVELS, fractions=X1_FRACTIONS,
                   problem: TuningProblem | None = None, n_jobs: int = 1, design: pd.DataFrame | None = None) -> pd.DataFrame:
    """Optimised gains with X1 scaled by ``factors`` at a few grid points.

    The paper does not schedule on X1 (its regressor sin(theta) ~ 0 makes it unobservable);
    that is safe only if the optima move little when X1 changes. Also reports the cost of
    keeping the nominal gains on the perturbed plant (``cost_increase_pct``). ``n_jobs`` > 1:
    the points on as many joblib workers (``problem`` is then built in each). ``design``: the
    design grid's points table, whose optima are the nominal ones (:func:`x1_point`).
    """
    points = [(level, frac) for level in levels for frac in fractions]
    if n_jobs == 1:
        parts = [x1_point(cfg, level, frac, factors, problem, design) for level, frac in points]
    else:
        from joblib import Parallel, delayed

        parts = Parallel(n_jobs=n_jobs)(delayed(x1_point)(cfg, level, frac, factors, design=design)
                                        for level, frac in points)
    return pd.DataFrame([row for part in parts for row in part])
