"""Whether a regenerated output says what the file before it said: the same bytes, or for JSON and
CSV the same structure and text with every number within :data:`TOLERANCE`.

The last bits of floating point differ between machines (another CPU or BLAS kernel); a regeneration
there must not rewrite a committed output for them (design/stages.py keeps the bytes before the run
where :func:`difference` finds none). Standard library only, as design/stages.py.
"""

from __future__ import annotations

import csv
import json
import math

__all__ = ["TOLERANCE", "SCORE_DIGITS", "difference"]

TOLERANCE = 1e-6
"""Relative agreement within which a regenerated number is the one before (IPOPT solves to 1e-8, the
optima agree across machines to about 1e-9, the simulations to 1e-15), of the largest magnitude of
its innermost list (a polynomial's coefficients, a lookup table's row, a CSV column: a number near
zero is not held to a tighter bound than its neighbours), 1e-12 absolute at least. A score may also
differ by one unit of its last digit (:data:`SCORE_DIGITS`)."""

SCORE_DIGITS, SCORES = 4, "/scores/"
"""Significant digits of the numbers that are reported, not used: design.fit.selection's scores, the
numbers under a ``scores`` key of a surface document."""


def _difference(a, b, at: str = "", scale: float = 0.0) -> str | None:
    """Where two JSON values first differ (a path such as ``/lookup/kp/3/1``), None when they do not;
    numbers count as equal within :data:`TOLERANCE` of ``scale``, a list's largest magnitude."""
    if _number(a) and _number(b):
        return None if _close(a, b, scale, at) else f"{at} ({a!r} against {b!r})"
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return f"{at}/ (keys {sorted(a.keys() ^ b.keys())})"
        parts = [(f"{at}/{k}", a[k], b[k], 0.0) for k in a]
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{at} (length {len(a)} against {len(b)})"
        largest = max((abs(v) for v in a + b if _number(v)), default=0.0)
        parts = [(f"{at}/{i}", x, y, largest) for i, (x, y) in enumerate(zip(a, b))]
    else:
        return None if type(a) is type(b) and a == b else f"{at} ({a!r} against {b!r})"
    return next((d for where, x, y, s in parts if (d := _difference(x, y, where, s)) is not None), None)


def _close(a: float, b: float, scale: float, at: str) -> bool:
    if not (math.isfinite(a) and math.isfinite(b)):
        return a == b or (math.isnan(a) and math.isnan(b))
    allowed = TOLERANCE * max(abs(a), abs(b), scale, 1e-6)
    if SCORES in at and (a or b) and all(isinstance(v, float) and v == float(f"{v:.{SCORE_DIGITS}g}") for v in (a, b)):
        # a score (design.fit.selection, written to SCORE_DIGITS): a last digit rounded the other way
        allowed = max(allowed, 1.001 * 10.0 ** (math.floor(math.log10(max(abs(a), abs(b)))) - SCORE_DIGITS + 1))
    return abs(a - b) <= allowed


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _table(text: str) -> list:
    """A CSV file as its comment lines and its columns (a column: its header, then its cells, numbers
    where a cell reads as one), so that each number is held against its column's scale."""
    lines = text.splitlines()
    rows = list(csv.reader(line for line in lines if not line.startswith("#")))
    if len({len(r) for r in rows}) > 1:
        raise ValueError("rows of different lengths")
    return [[line for line in lines if line.startswith("#")], [[_cell(c) for c in col] for col in zip(*rows)]]


def _cell(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def difference(path: str, old: bytes, new: bytes) -> str | None:
    """Where a regenerated output first says something else than the committed one, None when it
    says the same: the same bytes, or for JSON and CSV the same structure and text with every number
    within :data:`TOLERANCE` (a CSV as its comment lines, then its columns)."""
    if old == new:
        return None
    try:
        if path.endswith(".json"):
            return _difference(json.loads(old), json.loads(new))
        if path.endswith(".csv"):
            return _difference(_table(old.decode()), _table(new.decode()))
    except (ValueError, csv.Error) as e:   # UnicodeDecodeError is a ValueError
        return f"not readable: {e}"
    return "the bytes"
