"""Export: the surface JSON (docs/contract.md, ``surfaces/schema.json``).

Output is canonical (fixed key order, Python's shortest round-trip float repr, no
timestamps), so the same configuration gives byte-identical files, and it is written
atomically. Fitted numbers are rounded to :data:`DIGITS` significant digits relative to the
largest of their surface (a coefficient that is zero by symmetry is written 0, not the
least-squares solver's +-1e-16), so that a regeneration on another machine gives the same
bytes. NaN and infinity are refused: a document never carries a number the runtime would have
to guess about.
"""

from __future__ import annotations

import json
import math
import platform as _platform
import re
from pathlib import Path

from ..atomic import atomic_write_text
from ..config import AxisConfig
from ..model.plant import GRAVITY
from ..runtime.contract import GAIN_NAMES, GAIN_UNITS, SCHEMA_ID, UNITS
from .surface import Surface, TableSurface

__all__ = ["SCHEMA_ID", "GAIN_UNITS", "DIGITS", "rounded", "surface_document", "dumps", "write_document",
           "tool_versions"]


def tool_versions() -> dict[str, str]:
    """Versions of the tools that shape the numbers in an exported file."""
    import casadi
    import numpy

    from .. import __version__

    return {"design": __version__, "python": _platform.python_version(), "numpy": numpy.__version__,
            "casadi": casadi.__version__}


DIGITS = 12
"""Significant digits of exported fitted numbers, relative to the largest of their group."""


def rounded(values, digits: int = DIGITS, scale: float | None = None) -> list[float]:
    """``values`` rounded to ``digits`` significant digits of ``scale`` (default: the largest
    magnitude among them): the same quantum for every value of one surface."""
    values = [float(v) for v in values]
    scale = max((abs(v) for v in values), default=0.0) if scale is None else abs(scale)
    if scale == 0 or not math.isfinite(scale):
        return values
    decimals = digits - 1 - math.floor(math.log10(scale))
    return [round(v, decimals) + 0.0 for v in values]  # + 0.0: no -0.0


def _short(v: float, digits: int = DIGITS) -> float:
    """One number to ``digits`` significant digits (the shortest repr that has them)."""
    return float(f"{float(v):.{digits}g}")


def _gain_entry(s: Surface | TableSurface | float) -> dict:
    if isinstance(s, Surface):
        coefs = rounded([c for _, _, c in s.terms])
        return {
            "model": s.model,
            "coordinate": s.coordinate,
            # a mean to 12 digits of its std: the mean of a symmetric X2 grid is 0, not +-1e-16
            "x": {"mean": rounded([s.norm.x_mean], scale=max(abs(s.norm.x_mean), s.norm.x_std))[0],
                  "std": _short(s.norm.x_std)},
            "y": {"mean": rounded([s.norm.y_mean], scale=max(abs(s.norm.y_mean), s.norm.y_std))[0],
                  "std": _short(s.norm.y_std)},
            "terms": [[i, j, c] for (i, j, _), c in zip(s.terms, coefs)],
        }
    if isinstance(s, TableSurface):
        return {"model": "lut", "coordinate": s.coordinate,
                "values": [list(row) for row in s.values]}  # already to the points table's digits
    return {"fixed": float(s)}


def surface_document(cfg: AxisConfig, gains: dict[str, Surface | TableSurface | float], *, source: str = "design",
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
            "torque_lag": cfg.plant.torque_lag,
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
            # the paper's surfaces were not designed to this project's lower bounds (its roll Ki reaches 0.05)
            "gain_bounds": {g: [0.0 if source == "paper" else float(cfg.gains[g].bounds[0]),
                                float(cfg.gains[g].bounds[1])] for g in GAIN_NAMES},
        },
    }
    fits = {g: {"r2": _short(s.r2, 10), "rmse": _short(s.rmse, 10), "max_error": _short(s.max_error, 10)}
            for g, s in gains.items() if isinstance(s, (Surface, TableSurface)) and source == "design"}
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
