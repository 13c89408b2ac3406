"""The `surfaces` stage: sweep -> fit -> check -> export, for one or both axes.

Writes ``<out>/<axis>_points.csv`` (one row per grid point) and ``<out>/<axis>.json`` (our
surfaces), each atomically (the paper's surfaces are the `paper` stage,
:func:`design.fit.paper.write_paper_surfaces`). Nothing is written for an axis whose sweep has
a failed point (unless ``allow_failures``), whose surfaces are not positive over the domain, or
that the runtime would refuse (a gain outside the design's bounds anywhere in the domain).
"""

from __future__ import annotations

import sys
from pathlib import Path

import joblib
import numpy as np
import pandas as pd

from ..artefacts import SURFACES, Artefacts
from ..atomic import atomic_write_text
from ..config import GAIN_NAMES, AxisConfig
from ..runtime.schedule import GainSchedule, SurfaceFileError
from ..tuning.sweep import DEFAULT_CACHE, sweep_axes
from .export import surface_document, tool_versions, write_document
from .limits import axis_limits
from .selection import gate_failures, select_models
from .stairs import stair_limits
from .surface import Surface, TableSurface, fit_model

__all__ = ["PipelineError", "fit_axis", "check_positive", "check_gates", "VOLATILE", "write_points", "run_surfaces"]


class PipelineError(RuntimeError):
    """A stage refused to produce an output; the message says which and why."""


def fit_axis(cfg: AxisConfig, table: pd.DataFrame, selection: dict | None = None) -> dict[str, Surface | float]:
    """Fit each gain's model to the solved points of ``table``: ``selection``'s choice
    (:func:`design.fit.selection.select_models`, run here when not given and a gain is "auto"), or
    the configured one."""
    ok = table[table["success"].astype(bool)]
    if selection is None and "auto" in cfg.surfaces.values():
        selection = select_models(cfg, table)
    out: dict[str, Surface | float] = {}
    for gain in GAIN_NAMES:
        bounds = cfg.gains[gain]
        if bounds.fixed is not None:
            out[gain] = float(bounds.fixed)
            continue
        model = selection[gain]["model"] if selection else cfg.surfaces[gain]
        out[gain] = fit_model(ok["x2"], ok["x3"], ok[gain], model, cfg.grid.domain, cfg.coordinate)
    return out


def check_gates(cfg: AxisConfig, table: pd.DataFrame, surfaces: dict[str, Surface | float], label: str) -> None:
    """Raises :class:`PipelineError` naming gain, point and figure when a fitted surface fails a
    gate (:func:`design.fit.selection.gate_failures`)."""
    ok = table[table["success"].astype(bool)].reset_index(drop=True)
    problems = [p for g, s in surfaces.items() if isinstance(s, (Surface, TableSurface))
                for p in gate_failures(g, s, ok, cfg.grid.domain)]
    if problems:
        raise PipelineError(f"{label}: {problems[0]}; not exported"
                            + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))


def check_positive(cfg: AxisConfig, surfaces: dict[str, Surface | float], label: str) -> dict[str, float]:
    """Smallest value of each gain over the domain; raises :class:`PipelineError` if one is <= 0
    (a surface that changes sign would schedule a destabilising gain)."""
    x2, x3 = cfg.grid.domain.samples(4)
    lows = {}
    for gain, s in surfaces.items():
        fitted = isinstance(s, (Surface, TableSurface))
        values = s(x2, x3) if fitted else np.full(x2.shape, s)
        k = int(np.argmin(values))
        lows[gain] = float(values[k])
        if not values[k] > 0 and not (gain == "ki" and values[k] == 0 and not fitted):
            raise PipelineError(f"{label}: surface {gain} is {values[k]:.4g} <= 0 at X2 = {x2[k]:.4g}, "
                                f"X3 = {x3[k]:.4g}; not exported")
    return lows


def _provenance(cfg: AxisConfig, table: pd.DataFrame, selection: dict) -> dict:
    ok = table["success"].astype(bool)
    return {
        "selection": selection,
        "config_sha256": cfg.digest(),
        "tools": tool_versions(),
        "points_csv": Artefacts().points(cfg.axis).name,
        "solver": {
            "points": int(len(table)),
            "solved": int(ok.sum()),
            "failed": int((~ok).sum()),
            "retried": int((table.loc[ok, "retries"] > 0).sum()),
            "at_bound": int((table.loc[ok, "at_bound"].fillna("") != "").sum()),
            "iterations": int(table.loc[ok, "iterations"].sum()),
        },
    }


VOLATILE = ("seconds",)
"""Columns that vary from run to run (solve times): kept out of the committed points table
(``make bench`` measures the solver's speed)."""


def write_points(table: pd.DataFrame, path: Path) -> None:
    """The points table, 10 significant digits, without :data:`VOLATILE` columns."""
    table = table.drop(columns=[c for c in VOLATILE if c in table.columns])
    atomic_write_text(path, table.to_csv(index=False, float_format="%.10g", lineterminator="\n"))


def _export_axis(cfg: AxisConfig, table: pd.DataFrame, out_dir: Path, progress: bool) -> dict:
    try:
        selection = select_models(cfg, table)
    except ValueError as exc:
        raise PipelineError(f"{exc}; not exported") from None
    surfaces = fit_axis(cfg, table, selection)
    lows = check_positive(cfg, surfaces, f"{cfg.axis} (design)")
    check_gates(cfg, table, surfaces, f"{cfg.axis} (design)")
    failed = table.loc[~table["success"].astype(bool), ["level", "x2", "x3"]]
    doc = surface_document(cfg, surfaces, provenance=_provenance(cfg, table, selection),
                           failed_points=[[int(r.level), float(r.x2), float(r.x3)] for r in failed.itertuples()])
    try:  # what is exported is what the runtime loads: within the gain bounds everywhere in the domain
        schedule = GainSchedule(doc, source=f"{cfg.axis} (design)")
        limits, doc["motion_limits"] = axis_limits(cfg, schedule)   # with the gains the runtime applies
        doc["stair_limits"] = stair_limits(cfg)                      # the motor's, whatever the gains
        GainSchedule(doc, source=f"{cfg.axis} (design)")
    except (SurfaceFileError, ValueError) as exc:
        raise PipelineError(f"{exc}; not exported") from None
    points_path, json_path = Artefacts(out_dir).points(cfg.axis), Artefacts(out_dir).surface(cfg.axis)
    write_points(table, points_path)
    write_document(json_path, doc)
    if progress:
        fits = ", ".join(f"{g} {selection[g]['model']} ({selection[g]['coordinate']})" for g in selection)
        print(f"[{cfg.axis}] {len(table)} points ({table.attrs['solved']} solved now); {fits}; wrote {json_path}",
              file=sys.stderr)
    return {"table": table, "surfaces": surfaces, "min_gain": lows, "limits": limits,
            "paths": [points_path, json_path]}


def run_surfaces(cfgs: list[AxisConfig], out_dir: Path = SURFACES, *, n_jobs: int = -1,
                 backend: str = "loky", cache: Path | None = DEFAULT_CACHE, allow_failures: bool = False,
                 progress: bool = True) -> dict[str, dict]:
    """Run the whole `surfaces` stage; returns per axis the table, surfaces and output paths."""
    # all axes in one pool of workers; a failed point (without allow_failures) raises here,
    # before anything is written
    tables = sweep_axes(cfgs, n_jobs=n_jobs, backend=backend, cache=cache, allow_failures=allow_failures,
                        progress=progress)
    # the axes' selection and motion limits side by side (each single-threaded)
    jobs = min(len(cfgs), joblib.effective_n_jobs(n_jobs)) if backend == "loky" else 1
    done = joblib.Parallel(n_jobs=jobs)(joblib.delayed(_export_axis)(cfg, tables[cfg.axis], Path(out_dir), progress)
                                        for cfg in cfgs)
    results = {cfg.axis: r for cfg, r in zip(cfgs, done)}
    if progress:
        seconds = next(iter(tables.values())).attrs["seconds"] if tables else 0.0
        print(f"sweep of {sum(len(t) for t in tables.values())} points in {seconds:.1f} s", file=sys.stderr)
    return results
