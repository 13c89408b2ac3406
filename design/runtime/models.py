"""Gain models: what one gain of a surface document evaluates to at a clamped (X2, X3).

Three forms (``surfaces/schema.json``):

* fixed: one value;
* polyIJ: sum c x^i y^j (MATLAB term order, :mod:`.terms`) with x = (X2 - x.mean) / x.std and
  y = (s - y.mean) / y.std, where s is the scheduling coordinate of X3;
* lut: the optima on the design grid, interpolated bilinearly in (u, s) with u = X2 / a(X3)
  (a: the domain's half-width, linear in X3 between levels; the grid's u = linspace(-1, 1, n)
  at every level) and s the scheduling coordinate. Exact at every grid point; the form of a
  2-D lookup-table block.

The scheduling coordinate s is X3 itself (the paper's) or 1/X3 (the box's inertia about the
axis, evenly spaced where the luggage levels are evenly spaced in mass). Every model takes
floats (a float out) or numpy arrays (an array out); callers clamp into the domain first.
"""

from __future__ import annotations

import math

import numpy as np

from .domain import Domain
from .terms import evaluate_powers

__all__ = ["COORDINATES", "coordinate", "Fixed", "Poly", "Table"]

COORDINATES = ("x3", "inverse_x3")
"""The scheduling coordinates: s = X3, or s = 1/X3."""


def coordinate(name: str, x3):
    """The scheduling coordinate ``name`` of X3 (float or array)."""
    if name == "x3":
        return x3
    if name == "inverse_x3":
        return 1.0 / x3
    raise ValueError(f"unknown scheduling coordinate {name!r}, expected one of {COORDINATES}")


class Fixed:
    """A gain that does not depend on (X2, X3)."""

    def __init__(self, value: float):
        self.value = float(value)

    def __call__(self, x2, x3):
        if isinstance(x2, np.ndarray) or isinstance(x3, np.ndarray):
            return np.full(np.broadcast(x2, x3).shape, self.value)
        return self.value

    def at(self, x2, x3, k, a) -> float:
        """The value at a point inside the domain, its segment and half-width given (:meth:`Domain.place`)."""
        return self.value


class Poly:
    """sum c x^i y^j with x = (X2 - x_mean) / x_std, y = (s(X3) - y_mean) / y_std."""

    def __init__(self, norm: tuple[float, float, float, float], terms: tuple, coord: str = "x3"):
        coordinate(coord, 1.0)  # refuses an unknown name
        self.norm, self.terms, self.coordinate = tuple(map(float, norm)), tuple(terms), coord
        self._degrees = (max(i for i, _, _ in terms), max(j for _, j, _ in terms))

    def __call__(self, x2, x3):
        xm, xs, ym, ys = self.norm
        return evaluate_powers(self.terms, *self._degrees, (x2 - xm) / xs, (coordinate(self.coordinate, x3) - ym) / ys)

    def at(self, x2, x3, k, a) -> float:
        """The value at a point inside the domain (the segment and half-width are not needed)."""
        return self(x2, x3)


class Table:
    """Bilinear interpolation of ``values[level][i]`` in (u = X2 / a(X3), s(X3)).

    Parameters
    ----------
    x3 : levels, strictly ascending (the domain's).
    x2_halfwidth : a at each level.
    values : one row of ``len(u)`` values per level, at u = linspace(-1, 1, n).
    coord : the scheduling coordinate the rows are interpolated in.
    """

    def __init__(self, x3, x2_halfwidth, values, coord: str = "x3"):
        coordinate(coord, 1.0)
        self.x3 = tuple(float(v) for v in x3)
        self.x2_halfwidth = tuple(float(v) for v in x2_halfwidth)
        self.values = tuple(tuple(float(v) for v in row) for row in values)
        self.coordinate = coord
        if len(self.x3) < 2 or len(self.x2_halfwidth) != len(self.x3) or len(self.values) != len(self.x3):
            raise ValueError("Table: needs at least two levels, with one half-width and one row per level")
        if len({len(r) for r in self.values}) != 1 or len(self.values[0]) < 2:
            raise ValueError("Table: every row needs the same number (>= 2) of values")
        if any(b <= a for a, b in zip(self.x3, self.x3[1:])):
            raise ValueError("Table: levels must be strictly ascending")
        self.domain = Domain(self.x3, self.x2_halfwidth, len(self.values[0]))
        self.n = len(self.values[0])
        self._s = tuple(coordinate(coord, v) for v in self.x3)
        self._grid = np.array(self.values)

    def __call__(self, x2, x3):
        if isinstance(x2, np.ndarray) or isinstance(x3, np.ndarray):
            return self._array(*np.broadcast_arrays(np.asarray(x2, dtype=float), np.asarray(x3, dtype=float)))
        x3 = self.domain.clamp_x3(x3)
        k, a = self.domain.locate(x3)                                   # the half-width is linear in X3
        return self.at(x2, x3, k, a)

    def at(self, x2, x3, k, a) -> float:
        """The value at a point inside the domain, its segment ``k`` and half-width ``a`` given
        (:meth:`Domain.place`)."""
        s0, s1 = self._s[k], self._s[k + 1]
        t = (coordinate(self.coordinate, x3) - s0) / (s1 - s0)          # the rows are linear in s
        p = (min(max(float(x2) / a, -1.0), 1.0) + 1.0) * 0.5 * (self.n - 1)
        i = min(int(math.floor(p)), self.n - 2)
        w = p - i
        lo, hi = self.values[k], self.values[k + 1]
        return (1.0 - t) * ((1.0 - w) * lo[i] + w * lo[i + 1]) + t * ((1.0 - w) * hi[i] + w * hi[i + 1])

    def column(self, x2, a) -> int:
        """The column i of the cell :meth:`at` reads at X2 (half-width ``a``): it interpolates
        between columns i and i + 1 of levels k and k + 1."""
        p = (min(max(float(x2) / a, -1.0), 1.0) + 1.0) * 0.5 * (self.n - 1)
        return min(int(math.floor(p)), self.n - 2)

    def cells_array(self, x2, x3) -> tuple[np.ndarray, np.ndarray]:
        """(k, i) of the cell :meth:`_array` reads at each point (X3 clamped as there)."""
        x3 = np.minimum(np.maximum(x3, self.x3[0]), self.x3[-1])
        k, a = self.domain.locate_array(x3)
        p = (np.minimum(np.maximum(x2 / a, -1.0), 1.0) + 1.0) * 0.5 * (self.n - 1)
        return k, np.minimum(np.floor(p).astype(int), self.n - 2)

    def _array(self, x2, x3):
        s = np.array(self._s)
        x3 = np.minimum(np.maximum(x3, self.x3[0]), self.x3[-1])
        k, a = self.domain.locate_array(x3)
        t = (coordinate(self.coordinate, x3) - s[k]) / (s[k + 1] - s[k])
        p = (np.minimum(np.maximum(x2 / a, -1.0), 1.0) + 1.0) * 0.5 * (self.n - 1)
        i = np.minimum(np.floor(p).astype(int), self.n - 2)
        w = p - i
        g = self._grid
        return (1.0 - t) * ((1.0 - w) * g[k, i] + w * g[k, i + 1]) + t * ((1.0 - w) * g[k + 1, i] + w * g[k + 1, i + 1])
