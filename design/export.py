"""Export: the surface JSON of DESIGN.md ("The JSON contract", ``surfaces/schema.json``).

Output is canonical (fixed key order, Python's shortest round-trip float repr, no
timestamps), so the same configuration gives byte-identical files, and it is written
atomically. NaN and infinity are refused: a document never carries a number the runtime
would have to guess about.
"""

from __future__ import annotations

import json
import platform as _platform
import re
from pathlib import Path

from .atomic import atomic_write_text
from .config import AxisConfig
from .plant import GRAVITY
from .runtime.contract import GAIN_NAMES, SCHEMA_ID, UNITS
from .surface import Surface

__all__ = ["SCHEMA_ID", "GAIN_UNITS", "surface_document", "dumps", "write_document", "tool_versions"]

GAIN_UNITS = {"kp": "N m/rad", "ki": "N m/(rad s)", "kd": "N m s/rad"}


def tool_versions() -> dict[str, str]:
    """Versions of the tools that shape the numbers in an exported file."""
    import casadi
    import numpy

    from . import __version__

    return {"design": __version__, "python": _platform.python_version(), "numpy": numpy.__version__,
            "casadi": casadi.__version__}


def _gain_entry(s: Surface | float) -> dict:
    if isinstance(s, Surface):
        return {
            "model": s.model,
            "x": {"mean": s.norm.x_mean, "std": s.norm.x_std},
            "y": {"mean": s.norm.y_mean, "std": s.norm.y_std},
            "terms": [[i, j, c] for i, j, c in s.terms],
        }
    return {"fixed": float(s)}


def surface_document(cfg: AxisConfig, gains: dict[str, Surface | float], *, source: str = "design",
                     provenance: dict | None = None, failed_points: list | None = None,
                     note: str | None = None) -> dict:
    """The JSON document of one axis (a plain dict, ready for :func:`dumps`)."""
    domain = cfg.grid.domain
    es, ident = cfg.estimator, cfg.identifier_settings()
    doc = {
        "schema": SCHEMA_ID,
        "axis": cfg.axis,
        "source": source,
        "units": dict(UNITS),
        "gain_units": GAIN_UNITS,
        "domain": {"x3": list(domain.x3), "x2_halfwidth": list(domain.x2_halfwidth), "x2_points": domain.x2_points},
        "gains": {g: _gain_entry(gains[g]) for g in GAIN_NAMES},
        "plant": {
            "x_empty": [float(v) for v in cfg.x_empty],
            "damping": cfg.plant.damping,
            "torque_limit": cfg.plant.torque_limit,
            "pivot_height": cfg.plant.pivot_height,
            "gravity": GRAVITY,
        },
        "estimator": {
            "weights": {"w1": list(es.w1), "w2_cos_factor": es.w2_cos_factor, "w3": list(es.w3)},
            "smoothing_time_constant": es.smoothing_time_constant,
            "identifying": ident,
        },
        "controller": {
            "sample_time": cfg.controller.sample_time,
            "loop_delay": cfg.controller.loop_delay,
            "d_filter": cfg.controller.d_filter,
            "integrator_limit": cfg.controller.integrator_limit,
            "gain_bounds": {g: [float(v) for v in cfg.gains[g].bounds] for g in GAIN_NAMES},
        },
    }
    fits = {g: {"r2": s.r2, "rmse": s.rmse, "max_error": s.max_error}
            for g, s in gains.items() if isinstance(s, Surface) and source == "design"}
    if fits:
        doc["fit"] = fits
    if failed_points is not None:
        doc["failed_points"] = failed_points
    if note:
        doc["note"] = note
    if provenance:
        doc["provenance"] = provenance
    return doc


_SCALAR_LIST = re.compile(r"\[\s*([^\[\]{}]*?)\s*\]")


def dumps(doc: dict) -> str:
    """Canonical JSON text: indented, lists of numbers on one line, insertion order kept,
    trailing newline; NaN and infinity refused (ValueError)."""
    text = json.dumps(doc, indent=2, allow_nan=False)
    return _SCALAR_LIST.sub(lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text) + "\n"


def write_document(path: str | Path, doc: dict) -> None:
    atomic_write_text(path, dumps(doc))
