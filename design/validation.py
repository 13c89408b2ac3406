"""Validation of a gain schedule between grid points, and sensitivity of the optima to X1.

MATLAB's advice for gain schedules: check the scheduled gains between the design points,
not only at them. Here the closed-loop cost of the surface's gains is compared with gains
optimised at the same point, on a grid ``density`` times denser in X2 and in X3 than the
design grid (``density = 2``: four times as many grid cells), with the linearised loop's Ms
and phase margin. Points are solved through :func:`design.sweep.sweep`, so they are cached.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from .config import GAIN_NAMES, AxisConfig
from .loop import phase_margin_deg, sensitivity_peak
from .runtime.domain import refine_levels
from .runtime.schedule import GainSchedule
from .sweep import DEFAULT_CACHE, sweep
from .tuning import SolveFailure, TuningProblem

__all__ = ["dense_config", "validate_between", "x1_sensitivity"]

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


def validate_between(cfg: AxisConfig, schedule: GainSchedule, density: int = 2, *, n_jobs: int = -1,
                     cache=DEFAULT_CACHE, progress: bool = False, problem: TuningProblem | None = None) -> pd.DataFrame:
    """Cost of the scheduled gains against the point optimum on the denser grid.

    Returns one row per point: x1, x2, x3, the optimised and scheduled gains, ``cost_increase_pct``
    = 100 (J(K_schedule) / J(K_opt) - 1), and the Ms and phase margin of the scheduled gains.

    The problem has more than one local optimum, and the dense sweep's warm-start chain can
    follow a worse branch than the design grid's did. Where the scheduled gains cost less than
    the dense optimum (by more than :data:`RESOLVE_MARGIN`), the point is solved again from the
    scheduled gains and the lower of the two optima is kept (``resolved`` is True there), so that a cost increase is measured
    against the best optimum found, never against a worse branch. ``attrs["resolved"]`` counts them.
    A cost increase can still be negative where the scheduled gains break the point's Ms
    constraint (``meets_ms`` False): they buy cost with robustness the optimum may not spend.
    """
    dense = dense_config(cfg, density)
    table = sweep(dense, n_jobs=n_jobs, cache=cache, progress=progress, label=f"{cfg.axis} validation")
    problem = problem or TuningProblem(cfg)
    c = cfg.loop_constants
    gains = schedule.gains_array(table["x2"], table["x3"])
    rows = []
    for k, r in enumerate(table.itertuples()):
        x = np.array([r.x1, r.x2, r.x3])
        ks = gains[:, k]
        k_opt, j_opt, j_s = np.array([r.kp, r.ki, r.kd]), r.objective, problem.objective(ks, x)
        resolved = False
        if j_s < j_opt * (1 - RESOLVE_MARGIN):  # the schedule beats the dense optimum: a better one from it?
            try:
                again = problem.solve_point(x, ks)
            except SolveFailure:
                again = None
            if again is not None and again.objective < j_opt:
                k_opt, j_opt, resolved = again.gains, again.objective, True
        rows.append({"x1": r.x1, "x2": r.x2, "x3": r.x3, "kp_opt": k_opt[0], "ki_opt": k_opt[1], "kd_opt": k_opt[2],
                     "kp": ks[0], "ki": ks[1], "kd": ks[2], "objective_opt": j_opt, "objective": j_s,
                     "cost_increase_pct": 100.0 * (j_s / j_opt - 1.0), "resolved": resolved,
                     "meets_ms": problem.meets_constraint(ks, x),
                     "ms": sensitivity_peak(*ks, r.x1, r.x3, c), "phase_margin_deg": phase_margin_deg(*ks, r.x1, r.x3, c)})
    out = pd.DataFrame(rows)
    out.attrs.update(density=density, resolved=int(out["resolved"].sum()))
    return out


def _x1_point(cfg: AxisConfig, level: int, frac: float, factors, problem: TuningProblem | None = None) -> list[dict]:
    """The X1 study's rows of one grid point (a joblib task)."""
    problem = problem or TuningProblem(cfg)
    x_nom = cfg.point(level, frac * cfg.grid.x2_halfwidth[level])
    nominal = problem.solve_point(x_nom, explore=True)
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


def x1_sensitivity(cfg: AxisConfig, factors=(0.5, 1.0, 1.5), levels=(0, 2, 5), fractions=(0.0, 0.5, 1.0),
                   problem: TuningProblem | None = None, n_jobs: int = 1) -> pd.DataFrame:
    """Optimised gains with X1 scaled by ``factors`` at a few grid points.

    The paper does not schedule on X1 (its regressor sin(theta) ~ 0 makes it unobservable);
    that is safe only if the optima move little when X1 changes. Also reports the cost of
    keeping the nominal gains on the perturbed plant (``cost_increase_pct``). ``n_jobs`` > 1:
    the points on as many joblib workers (``problem`` is then built in each).
    """
    points = [(level, frac) for level in levels for frac in fractions]
    if n_jobs == 1:
        parts = [_x1_point(cfg, level, frac, factors, problem) for level, frac in points]
    else:
        from joblib import Parallel, delayed

        parts = Parallel(n_jobs=n_jobs)(delayed(_x1_point)(cfg, level, frac, factors) for level, frac in points)
    return pd.DataFrame([row for part in parts for row in part])
