"""The parser's field readers, shared by every section of a surface document: each appends
``"<field>: <problem>"`` to ``problems`` and returns None on error."""

from __future__ import annotations

import math

from .contract import MAX_POINTS
from .models import Table

__all__ = ["_finite", "_integral", "_section", "_number", "_parse_table"]


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _integral(value) -> bool:
    """An integer as JSON Schema reads one: 41 or 41.0."""
    return _finite(value) and float(value).is_integer()


def _section(doc, key, problems):
    value = doc.get(key)
    if not isinstance(value, dict):
        problems.append(f"{key}: missing (expected an object)")
        return None
    return value


def _number(section, key, where, problems, *, minimum=None, positive=False):
    value = section.get(key)
    if not _finite(value):
        problems.append(f"{where}.{key}: expected a finite number, got {value!r}")
        return None
    if positive and not value > 0:
        problems.append(f"{where}.{key}: must be > 0, got {value!r}")
        return None
    if minimum is not None and value < minimum:
        problems.append(f"{where}.{key}: must be >= {minimum}, got {value!r}")
        return None
    return float(value)


def _parse_table(where, entry, problems, coord, domain):
    """A lookup table: one row of values per level of the domain, at u = linspace(-1, 1, n)."""
    values = entry.get("values")
    if domain is None:
        return None
    if not (isinstance(values, list) and len(values) == len(domain.x3)
            and all(isinstance(r, list) for r in values)):
        problems.append(f"{where}.values: expected one row per level of domain.x3 ({len(domain.x3)})")
        return None
    n = len(values[0])
    if n < 2 or any(len(r) != n for r in values):
        problems.append(f"{where}.values: every row needs the same number (>= 2) of values")
        return None
    if n > MAX_POINTS:
        problems.append(f"{where}.values: rows of {n} values, more than the {MAX_POINTS} a row may have")
        return None
    for k, row in enumerate(values):
        if not all(_finite(v) for v in row):
            problems.append(f"{where}.values[{k}]: expected finite numbers")
            return None
    return Table(domain.x3, domain.x2_halfwidth, values, coord)
