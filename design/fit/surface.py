"""Gain surfaces: MATLAB's polyIJ models fitted with ``'Normalize', 'on'`` (docs/method.md §6).

``fit(..., 'polyIJ', 'Normalize', 'on')`` centres and scales each input by its mean and
standard deviation (N-1 normalisation, as MATLAB's ``std``) and fits, by linear least
squares, the polynomial of degree <= I in x, <= J in y and total degree <= max(I, J). Its
coefficient order is by ascending total degree, and within one degree by descending power
of x: poly51 is p00 p10 p01 p20 p11 p30 p21 p40 p31 p50 p41.

The term order and the evaluation are the runtime's (:mod:`design.runtime.terms`), so that
what is fitted here is exactly what a consumer evaluates. The surface's y is the scheduling
coordinate s of X3 (X3 itself as in the paper, or 1/X3; :mod:`design.runtime.models`),
normalised the same way. :class:`TableSurface` is the lookup-table model: the optima
themselves, interpolated as the runtime does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..runtime.domain import Domain
from ..runtime.models import Table, coordinate
from ..runtime.terms import evaluate_terms, poly_terms

__all__ = ["poly_terms", "Normalisation", "Surface", "TableSurface", "fit_surface", "fit_table", "fit_model",
           "evaluate_terms"]


@dataclass(frozen=True)
class Normalisation:
    """x = (X2 - x_mean) / x_std,  y = (s - y_mean) / y_std (s: the scheduling coordinate of X3)."""

    x_mean: float
    x_std: float
    y_mean: float
    y_std: float

    @classmethod
    def from_points(cls, x2, s) -> "Normalisation":
        """MATLAB ``'Normalize', 'on'``: mean and N-1 standard deviation of the data."""
        x2, s = np.asarray(x2, float), np.asarray(s, float)
        return cls(float(np.mean(x2)), float(np.std(x2, ddof=1)), float(np.mean(s)), float(np.std(s, ddof=1)))

    def __call__(self, x2, s):
        return (np.asarray(x2) - self.x_mean) / self.x_std, (np.asarray(s) - self.y_mean) / self.y_std


@dataclass(frozen=True)
class Surface:
    """A fitted gain surface and its goodness of fit."""

    model: str
    norm: Normalisation
    terms: tuple[tuple[int, int, float], ...]
    r2: float = float("nan")
    rmse: float = float("nan")
    max_error: float = float("nan")
    coordinate: str = "x3"

    def __call__(self, x2, x3):
        return evaluate_terms(self.terms, *self.norm(x2, coordinate(self.coordinate, np.asarray(x3, dtype=float))))

    @property
    def coefficients(self) -> np.ndarray:
        return np.array([c for _, _, c in self.terms])


def fit_surface(x2, x3, values, model: str, norm: Normalisation | None = None, coord: str = "x3") -> Surface:
    """Least-squares fit of a ``polyIJ`` surface to ``values`` at the points (X2, X3), in
    (X2, s) with s the scheduling coordinate ``coord`` of X3.

    ``norm`` defaults to the data's own normalisation (MATLAB ``'Normalize', 'on'``).
    Goodness of fit as MATLAB's ``gof``: R2 = 1 - SSE/SST and RMSE = sqrt(SSE / (n - m)) with
    m coefficients; ``max_error`` is the largest absolute residual.
    """
    x2, x3, values = (np.asarray(v, dtype=float).ravel() for v in (x2, x3, values))
    if not (x2.size == x3.size == values.size):
        raise ValueError("fit_surface: x2, x3 and values must have the same length")
    if not np.all(np.isfinite(values)):
        raise ValueError("fit_surface: values contain NaN or inf (a failed point?)")
    powers = poly_terms(model)
    if x2.size <= len(powers):
        raise ValueError(f"fit_surface: {x2.size} points cannot determine the {len(powers)} terms of {model}")
    s = coordinate(coord, x3)
    norm = norm or Normalisation.from_points(x2, s)
    x, y = norm(x2, s)
    a = np.column_stack([x**i * y**j for i, j in powers])
    coef, *_ = np.linalg.lstsq(a, values, rcond=None)
    residual = values - a @ coef
    sse = float(residual @ residual)
    sst = float(np.sum((values - values.mean()) ** 2))
    return Surface(
        model=model, norm=norm, terms=tuple((i, j, float(c)) for (i, j), c in zip(powers, coef)),
        r2=1 - sse / sst if sst > 0 else float("nan"),
        rmse=float(np.sqrt(sse / (x2.size - len(powers)))),
        max_error=float(np.max(np.abs(residual))), coordinate=coord,
    )


TABLE_DIGITS = 10
"""Significant digits of a lookup table's values: those of the committed points table."""


@dataclass(frozen=True)
class TableSurface:
    """The lookup-table model: ``values[level][i]`` at X2 = linspace(-a, a, n)[i] of each level,
    evaluated by the runtime's :class:`~design.runtime.models.Table`."""

    domain: Domain
    values: tuple[tuple[float, ...], ...]
    coordinate: str = "x3"
    model: str = "lut"
    r2: float = 1.0
    rmse: float = 0.0
    max_error: float = 0.0

    def __call__(self, x2, x3):
        table = Table(self.domain.x3, self.domain.x2_halfwidth, self.values, self.coordinate)
        return table(np.asarray(x2, dtype=float), np.asarray(x3, dtype=float))


def fit_table(x2, x3, values, domain: Domain, coord: str = "x3") -> TableSurface:
    """The lookup table of ``values`` at the points (X2, X3): one level of ``domain`` per distinct
    X3, its ``x2_points`` values of X2 at linspace(-a, a, n), each value to :data:`TABLE_DIGITS`
    significant digits (those of the points table); a grid point missing from the points (a
    failed solve) is interpolated linearly in X2 between its level's neighbours. Raises
    ValueError for points off that grid."""
    x2, x3, values = (np.asarray(v, dtype=float).ravel() for v in (x2, x3, values))
    if not np.all(np.isfinite(values)):
        raise ValueError("fit_table: values contain NaN or inf (a failed point?)")
    rows, matched = [], 0
    for level, a in zip(domain.x3, domain.x2_halfwidth):
        at = np.isclose(x3, level, rtol=1e-12, atol=0)
        grid = np.linspace(-a, a, domain.x2_points)
        index = np.rint((x2[at] + a) / (2 * a) * (domain.x2_points - 1)).astype(int)
        if (at.sum() < 2 or len(set(index)) != at.sum() or index.min() < 0 or index.max() >= domain.x2_points
                or not np.allclose(x2[at], grid[np.clip(index, 0, domain.x2_points - 1)], rtol=0, atol=1e-9 * a)):
            raise ValueError(f"fit_table: the points at X3 = {level:g} are not values of the level's grid of "
                             f"{domain.x2_points} X2 across [-{a:g}, {a:g}] (at least two)")
        order = np.argsort(index)
        # a point missing (a failed solve, --allow-failures): linear between its neighbours in X2
        row = np.interp(grid, grid[index[order]], values[at][order])
        rows.append(tuple(float(f"{v:.{TABLE_DIGITS}g}") for v in row))
        matched += int(at.sum())
    if matched != x3.size:
        raise ValueError("fit_table: points at an X3 that is no level of the domain")
    table = TableSurface(domain=domain, values=tuple(rows), coordinate=coord)
    # against the values as the points table writes them: the table reproduces them exactly (the
    # optima's digits beyond those are solver noise, and would make the statistics noise too)
    residual = np.array([float(f"{v:.{TABLE_DIGITS}g}") for v in values]) - table(x2, x3)
    residual[np.abs(residual) <= 1e-12 * np.abs(values).max()] = 0.0  # the interpolation's own rounding
    return dataclasses.replace(table, rmse=float(np.sqrt(np.mean(residual ** 2))),
                               max_error=float(np.max(np.abs(residual))),
                               r2=float(1 - residual @ residual / np.sum((values - values.mean()) ** 2)))


def fit_model(x2, x3, values, model: str, domain: Domain, coord: str = "x3"):
    """:func:`fit_table` for ``model == "lut"``, else :func:`fit_surface`."""
    if model == "lut":
        return fit_table(x2, x3, values, domain, coord)
    return fit_surface(x2, x3, values, model, coord=coord)
