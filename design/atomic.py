"""Atomic file output: write a temporary file beside the target, then rename it over.

A reader (or a sweep killed at any moment) sees either the old file or the new one, never
a partial one.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text", "study_json", "STUDY_DIGITS"]


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; outputs are ordinary shared files
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


STUDY_DIGITS = 9
"""Significant digits of the studies' committed figures (reports/montecarlo.json, coupled.json).
A study rerun on another machine or with another number of workers differs in the last bits
(vectorised sums over batches of other sizes); 9 digits keep every figure a page prints and
put that noise (1e-15 relative) below the rounding, so a regeneration rewrites the same bytes."""


def _canonical(value, digits: int):
    if isinstance(value, float):
        return float(f"{value:.{digits}g}") + 0.0 if math.isfinite(value) else value  # + 0.0: no -0.0
    if isinstance(value, dict):
        return {k: _canonical(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v, digits) for v in value]
    return value


def study_json(data: dict, digits: int = STUDY_DIGITS) -> str:
    """A study's result as committed: every float to ``digits`` significant digits, no NaN
    (refused), one line and a newline. Timings are not in ``data``: they differ run to run."""
    return json.dumps(_canonical(data, digits), allow_nan=False) + "\n"
