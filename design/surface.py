"""Gain surfaces: MATLAB's polyIJ models fitted with ``'Normalize', 'on'`` (PAPER.md §6).

``fit(..., 'polyIJ', 'Normalize', 'on')`` centres and scales each input by its mean and
standard deviation (N-1 normalisation, as MATLAB's ``std``) and fits, by linear least
squares, the polynomial of degree <= I in x, <= J in y and total degree <= max(I, J). Its
coefficient order is by ascending total degree, and within one degree by descending power
of x: poly51 is p00 p10 p01 p20 p11 p30 p21 p40 p31 p50 p41.

The term order and the evaluation are the runtime's (:mod:`design.runtime.terms`), so that
what is fitted here is exactly what a consumer evaluates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .runtime.terms import evaluate_terms, poly_terms

__all__ = ["poly_terms", "Normalisation", "Surface", "fit_surface", "evaluate_terms"]


@dataclass(frozen=True)
class Normalisation:
    """x = (X2 - x_mean) / x_std,  y = (X3 - y_mean) / y_std."""

    x_mean: float
    x_std: float
    y_mean: float
    y_std: float

    @classmethod
    def from_points(cls, x2, x3) -> "Normalisation":
        """MATLAB ``'Normalize', 'on'``: mean and N-1 standard deviation of the data."""
        x2, x3 = np.asarray(x2, float), np.asarray(x3, float)
        return cls(float(np.mean(x2)), float(np.std(x2, ddof=1)), float(np.mean(x3)), float(np.std(x3, ddof=1)))

    def __call__(self, x2, x3):
        return (np.asarray(x2) - self.x_mean) / self.x_std, (np.asarray(x3) - self.y_mean) / self.y_std


@dataclass(frozen=True)
class Surface:
    """A fitted gain surface and its goodness of fit."""

    model: str
    norm: Normalisation
    terms: tuple[tuple[int, int, float], ...]
    r2: float = float("nan")
    rmse: float = float("nan")
    max_error: float = float("nan")

    def __call__(self, x2, x3):
        return evaluate_terms(self.terms, *self.norm(x2, x3))

    @property
    def coefficients(self) -> np.ndarray:
        return np.array([c for _, _, c in self.terms])


def fit_surface(x2, x3, values, model: str, norm: Normalisation | None = None) -> Surface:
    """Least-squares fit of a ``polyIJ`` surface to ``values`` at the points (X2, X3).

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
    norm = norm or Normalisation.from_points(x2, x3)
    x, y = norm(x2, x3)
    a = np.column_stack([x**i * y**j for i, j in powers])
    coef, *_ = np.linalg.lstsq(a, values, rcond=None)
    residual = values - a @ coef
    sse = float(residual @ residual)
    sst = float(np.sum((values - values.mean()) ** 2))
    return Surface(
        model=model, norm=norm, terms=tuple((i, j, float(c)) for (i, j), c in zip(powers, coef)),
        r2=1 - sse / sst if sst > 0 else float("nan"),
        rmse=float(np.sqrt(sse / (x2.size - len(powers)))),
        max_error=float(np.max(np.abs(residual))),
    )
