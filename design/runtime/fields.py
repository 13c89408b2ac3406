"""The parser's field readers, shared by every section of a surface document: each appends
``"<field>: <problem>"`` to ``problems`` and returns None on error; and the sizes a surface file
may have."""

from __future__ import annotations

import math

from .models import Table

__all__ = ["finite_number", "integral_number", "read_section", "read_number", "read_table", "MAX_LEVELS",
           "MAX_POINTS", "MAX_DEPTH"]

MAX_LEVELS = 1000
"""The most X3 levels a surface file may have (``domain.x3``, and so the rows of every table). The
design's grids have one level per luggage mass of the configuration, 6 per axis, and each level
costs ``x2_points`` solves of the tuning problem: a thousand is beyond any grid a sweep would solve,
and it keeps every per-level computation of the runtime (the bounds' proof, one cell per level)
small."""
MAX_POINTS = 1001
"""The most X2 points per level (``domain.x2_points``) and values per row of a table (a gain's
lookup table, ``motion_limits.values``). The design's grids have 41 (the paper's); 1001 resolves a
five-hundredth of the half-width, 25 times finer. With :data:`MAX_LEVELS` a table holds at most
about a million values, so what a file asks the runtime to allocate stays proportional to the file
(a grid sampled 8 times denser at the limits would already be 64 million points)."""
MAX_DEPTH = 32
"""The deepest nesting of objects and arrays a surface file may have. The runtime's fields nest 4
deep (``gains.kp.terms[k][i]``), the design's free-form sections (``provenance``, ``fit``) 7; 32
leaves room for any such record and keeps every walk of a document far from Python's recursion
limit."""


def finite_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def integral_number(value) -> bool:
    """An integer as JSON Schema reads one: 41 or 41.0."""
    return finite_number(value) and float(value).is_integer()


def read_section(doc, key, problems):
    value = doc.get(key)
    if not isinstance(value, dict):
        problems.append(f"{key}: missing (expected an object)")
        return None
    return value


def read_number(section, key, where, problems, *, minimum=None, positive=False):
    value = section.get(key)
    if not finite_number(value):
        problems.append(f"{where}.{key}: expected a finite number, got {value!r}")
        return None
    if positive and not value > 0:
        problems.append(f"{where}.{key}: must be > 0, got {value!r}")
        return None
    if minimum is not None and value < minimum:
        problems.append(f"{where}.{key}: must be >= {minimum}, got {value!r}")
        return None
    return float(value)


def read_table(where, entry, problems, coord, domain):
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
        if not all(finite_number(v) for v in row):
            problems.append(f"{where}.values[{k}]: expected finite numbers")
            return None
    return Table(domain.x3, domain.x2_halfwidth, values, coord)
