"""The review stage: compute what the reports show, then render them (:mod:`design.report`).

``python -m design report`` runs it; ``make reports`` calls it per report.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .config import load_axis
from .experiments import table2
from .report import axis_report, reproduction_report
from .reproduce import table1
from .runtime.schedule import GainSchedule
from .tuning import TuningProblem
from .validation import validate_between, x1_sensitivity

__all__ = ["review_axis", "review_reproduction"]


def review_axis(axis: str, surfaces: Path, out: Path, density: int = 2, n_jobs: int = -1) -> Path:
    """reports/<axis>.pdf: validation between grid points, X1 study, the Monte Carlo
    (``<out>/montecarlo.json``, made by ``python -m design montecarlo``), the pages."""
    cfg = load_axis(axis)
    schedule = GainSchedule.load(surfaces / f"{cfg.axis}.json")
    problem = TuningProblem(cfg)  # the validation costs' NLP
    validation = validate_between(cfg, schedule, density, n_jobs=n_jobs, progress=True, problem=problem)
    mc_path, coupled_path = out / "montecarlo.json", out / "coupled.json"
    montecarlo = json.loads(mc_path.read_text())["axes"].get(cfg.axis) if mc_path.exists() else None
    coupled = json.loads(coupled_path.read_text()) if coupled_path.exists() else None
    path = out / f"{cfg.axis}.pdf"
    pages = axis_report(cfg, path, surfaces, validation, x1_sensitivity(cfg, n_jobs=n_jobs), montecarlo,
                        table2(axes=(cfg.axis,), surfaces=surfaces), coupled)
    print(f"wrote {path} ({pages} pages)", file=sys.stderr)
    return path


def review_reproduction(surfaces: Path, out: Path) -> Path:
    """reports/reproduction.pdf: Table 1 with Figure 3, Table 2 with the adaptive runs, and the
    coupled gimbal's page (``<out>/coupled.json``, made by ``python -m design coupled``)."""
    t1, series = table1(series=True)
    logs: dict = {}
    t2 = table2(surfaces=surfaces, logs=logs)
    coupled_path = out / "coupled.json"
    coupled = json.loads(coupled_path.read_text()) if coupled_path.exists() else None
    path = out / "reproduction.pdf"
    pages = reproduction_report(path, t1, series, t2, logs, coupled)
    print(f"wrote {path} ({pages} pages)", file=sys.stderr)
    return path
