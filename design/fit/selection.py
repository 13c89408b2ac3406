"""Which model each gain surface gets: cross-validation over the luggage levels, closed-loop
scoring, and the gates a surface passes before it is exported.

A schedule is used between the grid's luggage levels, where no optimum was computed. Its
error there is estimated by leaving one level out: fit the other levels, predict the left-out
one (the interior levels only; an end level would test extrapolation, which the runtime never
does). Every candidate (polyIJ with I, J <= 5 and the lookup table, in both scheduling
coordinates) gets

* ``grid_max``, ``grid_median``: relative error at the grid points, fitted to all of them;
* ``lolo_max``, ``lolo_rms``: relative error at the left-out levels' points;

relative to max(|optimum|, ``FLOOR`` x the gain's largest optimum), so a gain whose optimum
is near zero is judged by an absolute floor. The best ``SHORTLIST`` candidates of the axis's
coordinate by ``lolo_rms`` that pass the gates, and the lookup table, are then scored in
closed loop: the cost of the
predicted gain (the other gains at their optima) against the point optimum at the left-out
levels' points (``cost_mean_pct``, ``cost_max_pct``, ``cost_mean_abs_pct``), the same fitted to
every level at the grid points (``grid_cost_mean_abs_pct``, ``grid_cost_max_pct``), and the
number of all those points where it breaks the service Ms bound
(``objective.service_max_sensitivity``: ``ms_violations``). The choice: fewest Ms violations,
then the smallest mean |cost change|, the average of between and at the grid points: a gain
that costs less than the optimum does so by breaking the point's tighter design Ms bound, so
following the optima is the goal, not undercutting them. A model whose y degree the remaining
levels cannot determine has no leave-one-out score and is never chosen.

Gates (:func:`gate_failures`): relative error at every grid point <= ``GRID_LIMITS``; on a
sampling 4 times denser than the grid, no value below 70 % of the smallest or above 130 % of
the largest optimum of the two neighbouring levels (``BAND``).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..config import FIT_MAX_DEGREE, AxisConfig
from ..runtime.domain import Domain
from ..runtime.models import COORDINATES
from ..runtime.terms import poly_terms
from ..tuning.problem import TuningProblem, variant_of
from .paper import PAPER_MODELS
from .surface import fit_model

__all__ = ["CANDIDATES", "FLOOR", "GRID_LIMITS", "BAND", "SCORE_COLUMNS", "relative_error", "gate_failures",
           "select_models", "score_rows"]

CANDIDATES = tuple(f"poly{i}{j}" for i in range(FIT_MAX_DEGREE + 1) for j in range(FIT_MAX_DEGREE + 1)) + ("lut",)
FLOOR = 0.05
GRID_LIMITS = {"kp": 0.10, "ki": 0.25, "kd": 0.10}
BAND = (0.7, 1.3)
BAND_DENSITY = 4
SHORTLIST = 4


def relative_error(pred, opt, scale: float) -> np.ndarray:
    """|pred - opt| / max(|opt|, FLOOR scale), scale: the gain's largest optimum."""
    opt = np.asarray(opt, dtype=float)
    return np.abs(np.asarray(pred, dtype=float) - opt) / np.maximum(np.abs(opt), FLOOR * scale)


def _y_degree(model: str) -> int:
    return 0 if model == "lut" else int(model[5])


def _levels(table: pd.DataFrame, domain: Domain) -> list[np.ndarray]:
    """Row masks of the points at each level of ``domain`` (ascending X3)."""
    return [np.isclose(table["x3"].to_numpy(), v, rtol=1e-12, atol=0) for v in domain.x3]


def _without(domain: Domain, k: int) -> Domain:
    keep = [j for j in range(len(domain.x3)) if j != k]
    return Domain([domain.x3[j] for j in keep], [domain.x2_halfwidth[j] for j in keep], domain.x2_points)


def _band_failure(gain: str, surface, table: pd.DataFrame, domain: Domain) -> str | None:
    """The first dense sample outside BAND of its neighbouring levels' optima, or None."""
    masks = _levels(table, domain)
    vals = table[gain].to_numpy()
    lo_opt = [vals[m].min() for m in masks]
    hi_opt = [vals[m].max() for m in masks]
    x2, x3 = domain.samples(BAND_DENSITY)
    v = np.asarray(surface(x2, x3), dtype=float)
    k = domain.segments(x3)
    lo = BAND[0] * np.minimum(np.take(lo_opt, k), np.take(lo_opt, k + 1))
    hi = BAND[1] * np.maximum(np.take(hi_opt, k), np.take(hi_opt, k + 1))
    bad = (v < lo) | (v > hi) | ~np.isfinite(v)
    if not bad.any():
        return None
    j = int(np.argmax(bad))
    return (f"gains.{gain}: {v[j]:.4g} at X2 = {x2[j]:.4g}, X3 = {x3[j]:.4g} is outside [{lo[j]:.4g}, {hi[j]:.4g}] "
            f"({BAND[0]:.0%}-{BAND[1]:.0%} of the optima of the neighbouring levels X3 = {domain.x3[k[j]]:g} and "
            f"{domain.x3[k[j] + 1]:g})")


def _worst(values: np.ndarray) -> int:
    """The first of the largest values, those within :data:`RANK_TOLERANCE` of the largest counting
    as equal: of two points mirrored in X2 the same one on any machine."""
    return int(np.argmax(values >= values.max() * (1 - RANK_TOLERANCE)))


def gate_failures(gain: str, surface, table: pd.DataFrame, domain: Domain) -> list[str]:
    """What keeps ``surface`` of ``gain`` from export: grid error and dense band, one line each."""
    opt = table[gain].to_numpy()
    err = relative_error(surface(table["x2"].to_numpy(), table["x3"].to_numpy()), opt, np.abs(opt).max())
    out = []
    if err.max() > GRID_LIMITS[gain]:
        j = _worst(err)
        r = table.iloc[j]
        out.append(f"gains.{gain}: relative error {err[j]:.1%} at the grid point X2 = {r.x2:.4g}, X3 = {r.x3:.4g} "
                   f"(optimum {opt[j]:.4g}) exceeds {GRID_LIMITS[gain]:.0%}")
    band = _band_failure(gain, surface, table, domain)
    if band:
        out.append(band)
    return out


def _cv_scores(gain: str, model: str, coord: str, table: pd.DataFrame, domain: Domain) -> dict:
    opt = table[gain].to_numpy()
    scale = float(np.abs(opt).max())
    x2, x3 = table["x2"].to_numpy(), table["x3"].to_numpy()
    row = {"model": model, "coordinate": coord}
    try:
        full = fit_model(x2, x3, opt, model, domain, coord)
    except ValueError:
        return {**row, "grid_max": None, "grid_median": None, "lolo_max": None, "lolo_rms": None,
                "gates": ["not fitted"]}
    err = relative_error(full(x2, x3), opt, scale)
    row.update(grid_max=float(err.max()), grid_median=float(np.median(err)))
    masks = _levels(table, domain)
    row.update(lolo_max=None, lolo_rms=None)
    if _y_degree(model) <= len(domain.x3) - 2:  # else the remaining levels cannot determine it
        try:
            errs = []
            for k in range(1, len(domain.x3) - 1):
                train = ~masks[k]
                part = fit_model(x2[train], x3[train], opt[train], model, _without(domain, k), coord)
                errs.append(relative_error(part(x2[masks[k]], x3[masks[k]]), opt[masks[k]], scale))
        except ValueError:  # too few points for the model
            errs = []
        if errs:
            e = np.concatenate(errs)
            row.update(lolo_max=float(e.max()), lolo_rms=float(np.sqrt(np.mean(e ** 2))))
    row["gates"] = gate_failures(gain, full, table, domain)
    return row


def _costs(gain: str, predicted, rows: pd.DataFrame, problem: TuningProblem) -> tuple[list, int]:
    """Cost increase (%) of ``predicted`` values of ``gain`` at ``rows`` (the other gains at their
    optima), and the number of rows where they break the service Ms bound."""
    bound = problem.cfg.objective.service_max_sensitivity
    costs, violations = [], 0
    for r, p in zip(rows.itertuples(), predicted):
        gains = np.array([float(p) if g == gain else getattr(r, g) for g in ("kp", "ki", "kd")])
        x = np.array([r.x1, r.x2, r.x3])
        costs.append(100.0 * (problem.objective(gains, x, variant_of(r)) / r.objective - 1.0))
        violations += problem.service_sensitivity(gains, x) > bound
    return costs, violations


def _closed_loop(gain: str, model: str, coord: str, table: pd.DataFrame, domain: Domain,
                 problem: TuningProblem) -> dict:
    """Closed-loop figures of one candidate: at the left-out levels' points (fitted without each
    interior level) and at every grid point (fitted to all)."""
    opt = table[gain].to_numpy()
    x2, x3 = table["x2"].to_numpy(), table["x3"].to_numpy()
    masks = _levels(table, domain)
    costs, violations = [], 0
    for k in range(1, len(domain.x3) - 1):
        train = ~masks[k]
        part = fit_model(x2[train], x3[train], opt[train], model, _without(domain, k), coord)
        c, v = _costs(gain, part(x2[masks[k]], x3[masks[k]]), table[masks[k]], problem)
        costs += c
        violations += v
    at_grid, v_grid = _costs(gain, fit_model(x2, x3, opt, model, domain, coord)(x2, x3), table, problem)
    costs, at_grid = np.array(costs), np.array(at_grid)
    return {"cost_mean_pct": float(costs.mean()), "cost_max_pct": float(costs.max()),
            "cost_mean_abs_pct": float(np.abs(costs).mean()), "grid_cost_mean_abs_pct": float(np.abs(at_grid).mean()),
            "grid_cost_max_pct": float(at_grid.max()), "ms_violations": violations + v_grid}


RANK_TOLERANCE = 1e-6
"""Scores this close (relative) are equal: two candidates that fit the same surface (poly24 and poly34
of a gain even in X2, whose odd terms are 0) score the same up to rounding noise, which must not decide.
Rounding to a number of digits would not do: noise across a rounding boundary still decides."""


def _simpler(row: dict) -> tuple:
    """The tie-break of equal scores: fewer coefficients first (the lookup table has one per grid point, the
    most), then the name."""
    terms = np.inf if row["model"] == "lut" else len(poly_terms(row["model"]))
    return (terms, row["model"], row["coordinate"])


def _ranked(rows: list[dict], score) -> list[dict]:
    """``rows`` best first by ``score(row)`` (a tuple compared element by element), a run of rows
    whose scores are equal to :data:`RANK_TOLERANCE` of the run's best ordered by :func:`_simpler`:
    the order depends on the values, never on the order the rows came in."""
    def close(a: tuple, b: tuple) -> bool:
        return all(x == y or (math.isfinite(x - y) and abs(x - y) <= RANK_TOLERANCE * max(abs(x), abs(y)))
                   for x, y in zip(a, b))

    runs: list[list[dict]] = []
    for r in sorted(rows, key=lambda r: (score(r), *_simpler(r))):
        if runs and close(score(runs[-1][0]), score(r)):
            runs[-1].append(r)
        else:
            runs.append([r])
    return [r for run in runs for r in sorted(run, key=_simpler)]


def _score(row: dict) -> tuple:
    """The ranking of the shortlist: Ms violations, then the mean |cost change| between and at
    the grid points, averaged (then the simpler model, :func:`_ranked`)."""
    if "cost_mean_abs_pct" not in row:
        return (np.inf, np.inf)
    return (row["ms_violations"], 0.5 * (row["cost_mean_abs_pct"] + row["grid_cost_mean_abs_pct"]))


NOISE = 1e-9
"""Relative errors below this are rounding noise, reported as 0."""

COST_NOISE = 1e-6
"""Costs (% of the optimum's objective) below this are the solver's, reported as 0: each optimum's
objective is known to about 1e-9 relative (IPOPT stops there, the axes' TOML), 1e-7 %, so a surface
that gives the optimum's gains back scores 0 on any machine, not 3e-8 on one and 0 on another."""


def _rounded_row(row: dict) -> dict:
    """Scores to 4 significant digits, noise as 0 (they are reported, not used to evaluate a gain)."""
    def rounded(k, v):
        return 0.0 if abs(v) < (COST_NOISE if k.endswith("_pct") else NOISE) else float(f"{v:.4g}")
    return {k: rounded(k, v) if isinstance(v, float) else v for k, v in row.items()}


def select_models(cfg: AxisConfig, table: pd.DataFrame, problem: TuningProblem | None = None) -> dict:
    """Per gain that is not fixed: ``{"model", "coordinate", "scores": [...]}``.

    ``scores`` holds every candidate in both coordinates (and the paper's model), with the
    closed-loop figures for the shortlist; the chosen model is the configured one when the
    TOML names one, else the best of the shortlist (see the module's docstring)."""
    ok = table[table["success"].astype(bool)].reset_index(drop=True)
    domain = cfg.grid.domain
    out = {}
    for gain, model in cfg.surfaces.items():
        if model == "fixed":
            continue
        rows = [_cv_scores(gain, m, c, ok, domain) for c in COORDINATES for m in CANDIDATES]
        paper = PAPER_MODELS[cfg.axis].get(gain)
        for r in rows:
            r["paper"] = r["model"] == paper and r["coordinate"] == "x3"
        if model == "auto":
            eligible = _ranked([r for r in rows if r["coordinate"] == cfg.coordinate and r["lolo_rms"] is not None
                                and not r["gates"]], lambda r: (r["lolo_rms"],))
            pool = eligible[:SHORTLIST] + [r for r in eligible[SHORTLIST:] if r["model"] == "lut"]
        else:
            pool = [r for r in rows if r["model"] == model and r["coordinate"] == cfg.coordinate]
        if not pool:  # nothing passes: the lookup table, for the gates to refuse by name
            pool = [r for r in rows if r["model"] == "lut" and r["coordinate"] == cfg.coordinate]
        if not pool or pool[0]["grid_max"] is None:
            raise ValueError(f"{cfg.axis}: no model of gains.{gain} in coordinate {cfg.coordinate} can be fitted")
        problem = problem or TuningProblem(cfg)
        for r in pool:
            if r["lolo_rms"] is not None:
                r.update(_closed_loop(gain, r["model"], r["coordinate"], ok, domain, problem))
        best = _ranked(pool, _score)[0] if model == "auto" else pool[0]
        out[gain] = {"model": best["model"], "coordinate": best["coordinate"], "scores": _score_table(rows)}
    return out


SCORE_COLUMNS = ("model", "coordinate", "paper", "grid_max", "grid_median", "lolo_max", "lolo_rms", "gates",
                 "cost_mean_pct", "cost_max_pct", "cost_mean_abs_pct", "grid_cost_mean_abs_pct", "grid_cost_max_pct",
                 "ms_violations")


def _score_table(rows: list[dict]) -> dict:
    """The scores as columns and one line per candidate (None where not computed; ``gates``:
    the number of gate failures, the first of each in ``gate_failures``)."""
    table = [[len(r["gates"]) if c == "gates" else r.get(c) for c in SCORE_COLUMNS] for r in map(_rounded_row, rows)]
    failures = {f"{r['model']} {r['coordinate']}": r["gates"][0] for r in rows if r["gates"]}
    return {"columns": list(SCORE_COLUMNS), "rows": table, "gate_failures": failures}


def score_rows(entry: dict) -> list[dict]:
    """The scores of one gain's selection (a JSON ``provenance.selection`` entry) as dicts."""
    cols = entry["scores"]["columns"]
    return [dict(zip(cols, row)) for row in entry["scores"]["rows"]]
