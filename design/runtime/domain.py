"""The scheduling domain: the trapezoid of the design grid in (X2, X3).

The grid has luggage levels X3 and, at each level, X2 in [-a, a] (paper eq. 16 and 21,
Sim & Jin 2022). Between two levels the half-width a is linear in X3. A consumer clamps
(X2, X3) into this domain before it evaluates a surface and never extrapolates
(``surfaces/schema.json``). The scalar and the array paths do the same arithmetic.
"""

from __future__ import annotations

import bisect
import math
import numbers

import numpy as np

__all__ = ["Domain", "refine_levels"]


def refine_levels(values, density: int) -> np.ndarray:
    """Per-level values on ``density`` times as many levels: ``density - 1`` new ones linear
    between each pair of neighbours (a grid's X3, half-widths, or anything given per level)."""
    values = np.asarray(values, dtype=float)
    n = len(values)
    return np.interp(np.linspace(0, n - 1, (n - 1) * density + 1), np.arange(n), values)


def coordinate(value, name: str) -> float:
    """A coordinate of the domain given as one number: a real number (an int, a float, a numpy number;
    not a bool or a string) as a float, one beyond the doubles as inf. ValueError for anything else."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} = {value!r}: expected a real number")
    try:
        return float(value)
    except OverflowError:   # an int of 400 digits: beyond the doubles
        return math.inf if value > 0 else -math.inf


def coordinates(values, name: str) -> np.ndarray:
    """Coordinates given as an array (or anything numpy reads as one) of real numbers, as floats;
    ValueError for booleans, strings or objects."""
    a = np.asarray(values)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{name}: expected real numbers, got an array of {a.dtype}")
    return a.astype(float)


class Domain:
    """The trapezoid domain of one axis.

    Parameters
    ----------
    x3 : sequence of float
        Luggage levels X3 (1/(kg m^2)), strictly ascending, positive.
    x2_halfwidth : sequence of float
        Half-width a of the X2 range at each level (1/s^2), positive.
    x2_points : int
        Points per level of the design grid (``linspace(-a, a, x2_points)``).
    """

    def __init__(self, x3, x2_halfwidth, x2_points: int = 41):
        levels = tuple(float(v) for v in x3)
        widths = tuple(float(v) for v in x2_halfwidth)
        if len(levels) < 2:
            raise ValueError(f"x3: needs at least two levels, got {len(levels)}")
        if len(widths) != len(levels):
            raise ValueError(f"x2_halfwidth: {len(widths)} values for {len(levels)} levels of x3")
        if not all(math.isfinite(v) and v > 0 for v in levels + widths):
            raise ValueError("x3 and x2_halfwidth must be finite and positive")
        if any(b <= a for a, b in zip(levels, levels[1:])):
            raise ValueError("x3: levels must be strictly ascending")
        if isinstance(x2_points, bool) or not isinstance(x2_points, int) or x2_points < 2:
            raise ValueError(f"x2_points: must be an integer >= 2, got {x2_points!r}")
        self.x3, self.x2_halfwidth, self.x2_points = levels, widths, x2_points
        self._x3 = np.array(levels)
        self._widths = np.array(widths)

    @classmethod
    def from_levels(cls, x3, x2_halfwidth, x2_points: int = 41) -> "Domain":
        """The domain of levels given in any order (a configuration lists them by luggage)."""
        order = sorted(range(len(x3)), key=lambda k: x3[k])
        return cls([x3[k] for k in order], [x2_halfwidth[k] for k in order], x2_points)

    def __repr__(self):
        return f"Domain(x3={list(self.x3)}, x2_halfwidth={list(self.x2_halfwidth)}, x2_points={self.x2_points})"

    def __eq__(self, other):
        return isinstance(other, Domain) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def _key(self):
        return self.x3, self.x2_halfwidth, self.x2_points

    def segment(self, x3c: float) -> int:
        """k with x3[k] <= x3c <= x3[k + 1], for an X3 inside the levels' range (the segment of
        the piecewise-linear half-width, and of every model interpolated between levels)."""
        return min(bisect.bisect_right(self.x3, x3c), len(self.x3) - 1) - 1

    def segments(self, x3c) -> np.ndarray:
        """:meth:`segment` of an array of X3 inside the levels' range."""
        return np.minimum(np.searchsorted(self._x3, x3c, side="right"), len(self.x3) - 1) - 1

    def locate(self, x3c: float) -> tuple[int, float]:
        """(segment k, half-width a) at an X3 inside the levels' range: a linear in X3 between levels."""
        levels, widths = self.x3, self.x2_halfwidth
        k = self.segment(x3c)
        t = (x3c - levels[k]) / (levels[k + 1] - levels[k])
        return k, (1.0 - t) * widths[k] + t * widths[k + 1]

    def locate_array(self, x3c) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`locate` of an array of X3 inside the levels' range."""
        levels, widths = self._x3, self._widths
        k = self.segments(x3c)
        t = (x3c - levels[k]) / (levels[k + 1] - levels[k])
        return k, (1.0 - t) * widths[k] + t * widths[k + 1]

    def clamp_x3(self, x3: float) -> float:
        """X3 clamped into the levels' range."""
        return min(max(float(x3), self.x3[0]), self.x3[-1])

    def halfwidth(self, x3) -> float:
        """Half-width a of the X2 range at X3 (clamped into the levels' range)."""
        return self.locate(self.clamp_x3(x3))[1]

    def clamp(self, x2, x3) -> tuple[float, float, bool]:
        """(X2, X3) clamped into the domain, and whether clamping changed them.

        Raises ValueError for a non-finite input (there is no nearest point to NaN)."""
        return self.place(x2, x3)[:3]

    def place(self, x2, x3) -> tuple[float, float, bool, int, float]:
        """:meth:`clamp`, with the clamped point's segment and half-width (:meth:`locate`), which
        every model interpolated between levels reads: (X2, X3, clamped, k, a)."""
        x2, x3 = coordinate(x2, "X2"), coordinate(x3, "X3")
        if not (math.isfinite(x2) and math.isfinite(x3)):
            raise ValueError(f"Domain.clamp: non-finite input X2 = {x2!r}, X3 = {x3!r}")
        x3c = self.clamp_x3(x3)
        k, a = self.locate(x3c)
        x2c = min(max(x2, -a), a)
        return x2c, x3c, (x2c != x2 or x3c != x3), k, a

    def clamp_array(self, x2, x3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`clamp` for arrays (broadcast together): clamped X2, X3 and the flags."""
        x2, x3 = np.broadcast_arrays(coordinates(x2, "X2"), coordinates(x3, "X3"))
        if not (np.all(np.isfinite(x2)) and np.all(np.isfinite(x3))):
            raise ValueError("Domain.clamp_array: non-finite input")
        x3c = np.minimum(np.maximum(x3, self._x3[0]), self._x3[-1])
        a = self.locate_array(x3c)[1]
        x2c = np.minimum(np.maximum(x2, -a), a)
        return x2c, x3c, (x2c != x2) | (x3c != x3)

    def samples(self, density: int = 4) -> tuple[np.ndarray, np.ndarray]:
        """(X2, X3) on a grid ``density`` times denser than the design grid: ``density``
        rows per interval between levels (X3 linear between them) and ``(x2_points - 1)
        density + 1`` values of X2 across each row."""
        if isinstance(density, bool) or not isinstance(density, int) or density < 1:
            raise ValueError(f"density: must be an integer >= 1, got {density!r}")
        x3 = refine_levels(self._x3, density)
        n2 = (self.x2_points - 1) * density + 1
        x2 = [np.linspace(-a, a, n2) for a in (self.locate(float(c))[1] for c in x3)]
        return np.concatenate(x2), np.repeat(x3, n2)
