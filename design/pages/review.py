"""The review stage: compute what the reports show, then render them (:mod:`design.pages.axis`,
:mod:`design.pages.reproduction`).

``python -m design report`` runs it, ``make reports`` once for every PDF. Everything runs in
one process on one pool of workers, each result computed once for every report that shows it:

1. the validation sweeps of every axis in one pool (:func:`design.tuning.sweep.sweep_axes`), the
   design grid's points taken as solved (:func:`design.studies.validation.design_points_in`);
2. Table 1, the validation statistics per axis (the scheduled gains against the dense optima),
   Table 2 case by case (both axis reports and the reproduction show it) and the X1 study's
   points (their nominal optima the design grid's), as tasks of one pool, the longest first;
3. the PDFs, rendered side by side on the pool.

The Monte Carlo, the coupled study and the calibration are stages of their own (reports/montecarlo.json,
reports/coupled.json, reports/calibration.json); the reports read them.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pandas as pd

from ..artefacts import REPORTS, SURFACES, Artefacts
from ..config import load_axis
from ..parallel import workers
from ..runtime.contract import AXES
from ..runtime.schedule import GainSchedule
from ..studies.calibration_result import CalibrationResult
from ..studies.coupled_result import CoupledResult
from ..studies.montecarlo import MonteCarloResult
from ..studies.table1 import table1
from ..studies.table2 import table2, table2_case, table2_cases
from ..studies.validation import dense_config, design_points_in, validate_between
from ..studies.x1 import X1_FRACTIONS, X1_LEVELS, study_factors, x1_point
from ..tuning.sweep import DEFAULT_CACHE, sweep_axes
from .axis import axis_report
from .overview import overview_figure
from .reproduction import reproduction_report

__all__ = ["review"]


def _json(path: Path):
    return json.loads(path.read_text()) if path.exists() else None


def _render(kind: str, *args) -> tuple[str, int]:
    """One PDF (a pool task): ``kind`` "axis" (:func:`axis_report`'s arguments) or "reproduction"."""
    pages = axis_report(*args) if kind == "axis" else reproduction_report(*args)
    return str(args[1] if kind == "axis" else args[0]), pages


def review(axes=AXES, surfaces: Path = SURFACES, out: Path = REPORTS,
           reproduction: bool = False, density: int = 2, n_jobs: int = -1,
               cache: Path | None = DEFAULT_CACHE) -> list[Path]:
    """reports/<axis>.pdf for every axis in ``axes`` (validation between grid points, X1 study,
    Table 2, the Monte Carlo and coupled study read from ``out``) and, with ``reproduction``,
    reports/reproduction.pdf (Table 1 with Figure 3, Table 2 with the adaptive runs, the coupled
    page). Returns the paths written."""
    from joblib import delayed

    surfaces, out = Path(surfaces), Path(out)
    cfgs = [load_axis(a) for a in axes]
    if not cfgs and not reproduction:
        return []
    # 1. the validation sweeps
    files = Artefacts(surfaces, out)
    designs = {c.axis: pd.read_csv(files.points(c.axis), keep_default_na=False) for c in cfgs}
    dense = sweep_axes([dense_config(c, density) for c in cfgs], n_jobs=n_jobs, cache=cache, label="validation",
                       known={c.axis: design_points_in(c, designs[c.axis], density) for c in cfgs}) if cfgs else {}
    # 2. Table 1, the validation statistics, Table 2 and the X1 study on one pool (longest tasks first, so both
    # cores finish together)
    t2_axes = AXES if reproduction else tuple(axes)
    t2_cases = table2_cases(t2_axes)
    x1_tasks = [(c, level, frac) for c in cfgs for level in X1_LEVELS for frac in X1_FRACTIONS]
    tasks = ([delayed(table1)(series=True)] if reproduction else []) \
        + [delayed(validate_between)(c, GainSchedule.load(files.surface(c.axis)), density, table=dense[c.axis])
           for c in cfgs] \
        + [delayed(table2_case)(axis, name, surfaces, reproduction) for axis, name in t2_cases] \
        + [delayed(x1_point)(c, level, frac, study_factors(c), design=designs[c.axis]) for c, level, frac in x1_tasks]
    t0 = time.perf_counter()
    results = workers.parallel(tasks, n_jobs=n_jobs)
    print(f"[review] validation statistics, X1 study, Table 2{' and Table 1' if reproduction else ''}: "
          f"{len(tasks)} tasks in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    t1 = results.pop(0) if reproduction else None
    validations = dict(zip((c.axis for c in cfgs), results[:len(cfgs)]))
    results = results[len(cfgs):]
    t2_parts, x1_parts = results[:len(t2_cases)], results[len(t2_cases):]
    logs: dict = {}
    t2 = table2(t2_axes, surfaces, logs=logs, parts=t2_parts)
    mc, coupled, calibrated = _json(files.montecarlo), _json(files.coupled), _json(files.calibration)
    front = _json(files.reports / "front.json") or {"axes": {}}   # design.studies.front, its own stage
    calibrated = CalibrationResult.from_dict({**calibrated, "seconds": None}) if calibrated is not None else None
    mc = MonteCarloResult.from_dict(mc) if mc is not None else None
    coupled = CoupledResult.from_dict(coupled) if coupled is not None else None
    # 3. every PDF
    jobs = []
    for cfg in cfgs:
        x1 = pd.DataFrame([row for (c, _, _), part in zip(x1_tasks, x1_parts) if c is cfg for row in part])
        jobs.append(delayed(_render)("axis", cfg, files.report(cfg.axis), surfaces, validations[cfg.axis], x1,
                                     mc.axes.get(cfg.axis) if mc else None, t2, coupled,
                                     front["axes"].get(cfg.axis)))
    if reproduction:
        jobs.append(delayed(_render)("reproduction", files.reproduction, *t1, t2, logs, coupled, surfaces, calibrated))
        overview_figure(files.overview, GainSchedule.load(files.surface("pitch")),
                        pd.read_csv(files.points("pitch"), keep_default_na=False), logs.get("pitch", {}))
    written, t0 = [], time.perf_counter()
    for path, pages in workers.parallel(jobs, n_jobs=n_jobs):
        print(f"wrote {path} ({pages} pages)", file=sys.stderr)
        written.append(Path(path))
    print(f"[review] {len(written)} reports rendered in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return written
