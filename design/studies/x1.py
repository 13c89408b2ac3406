"""Sensitivity of the optimised gains to X1, the parameter the schedule does not follow.

The paper does not schedule on X1 (its regressor sin(theta) ~ 0 makes it unobservable at rest);
that is safe only if the optima move little when X1 changes. The study solves a few grid points
with X1 scaled by each factor, from the design optimum and from every start, and prices keeping the
nominal gains on the perturbed plant.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..config import GAIN_NAMES, AxisConfig
from ..model.luggage import x1_range
from ..parallel import workers
from ..tuning.problem import PointResult, TuningProblem
from .validation import POINT_FIELDS

__all__ = ["x1_point", "x1_sensitivity", "x1_range", "study_factors", "in_range", "X1_FACTORS", "X1_LEVELS",
           "X1_FRACTIONS"]


X1_FACTORS, X1_LEVELS, X1_FRACTIONS = (0.5, 1.0, 1.5), (0, 2, 5), (0.0, 0.5, 1.0)
"""The X1 study's defaults: X1 scaled by each factor, at these levels and X2 = fraction x half-width."""


def study_factors(cfg: AxisConfig) -> tuple[float, ...]:
    """The report's X1 factors: the ends of the X1 range the luggage's CG depth gives (:func:`x1_range`, widened
    to two decimals), the X1 the product meets, and 1. (:data:`X1_FACTORS`, x0.5 and x1.5, is the wider test
    :func:`x1_sensitivity` runs by default.)"""
    lo, hi = x1_range(cfg)
    return math.floor(100 * lo) / 100, 1.0, math.ceil(100 * hi) / 100


def in_range(cfg: AxisConfig, study: pd.DataFrame) -> pd.DataFrame | None:
    """The perturbed rows of an X1 study (:func:`x1_sensitivity`) within the X1 range the CG depth gives (as
    :func:`study_factors` widens it), or None when the study does not reach both of the range's ends."""
    lo, hi = x1_range(cfg)
    pert = study[study.x1_factor != 1.0]
    rows = pert[(pert.x1_factor >= math.floor(100 * lo) / 100 - 1e-12)
                & (pert.x1_factor <= math.ceil(100 * hi) / 100 + 1e-12)]
    return rows if len(rows) and rows.x1_factor.min() <= lo + 0.01 and rows.x1_factor.max() >= hi - 0.01 else None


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
        r = nominal if f == 1.0 else problem.solve_point(x, nominal.gains, explore=True, variant=nominal.variant)
        j_nominal_gains = problem.objective(nominal.gains, x, r.variant)
        rows.append({"level": level, "x1": x[0], "x2": x[1], "x3": x[2], "x1_factor": f,
                     "kp": r.kp, "ki": r.ki, "kd": r.kd,
                     **{f"d{g}_pct": 100 * (getattr(r, g) / getattr(nominal, g) - 1) if getattr(nominal, g) else 0.0
                        for g in GAIN_NAMES},
                     "cost_increase_pct": 100 * (j_nominal_gains / r.objective - 1)})
    return rows


def x1_sensitivity(cfg: AxisConfig, factors=X1_FACTORS, levels=X1_LEVELS, fractions=X1_FRACTIONS,
                   problem: TuningProblem | None = None, n_jobs: int = 1,
                       design: pd.DataFrame | None = None) -> pd.DataFrame:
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
        from joblib import delayed

        parts = workers.parallel((delayed(x1_point)(cfg, level, frac, factors, design=design)
                                  for level, frac in points), n_jobs=n_jobs)
    return pd.DataFrame([row for part in parts for row in part])
