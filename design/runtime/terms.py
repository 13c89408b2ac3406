"""Surface terms: MATLAB's polyIJ term order and the evaluation of sum c x^i y^j.

``fit(..., 'polyIJ')`` names its coefficients by ascending total degree and, within one
degree, by descending power of x (as the paper prints its surfaces, eq. 18-20 and 23-24):
poly51 is p00 p10 p01 p20 p11 p30 p21 p40 p31 p50 p41. The design side fits in this order
(:mod:`design.fit.surface`), the runtime evaluates in it.
"""

from __future__ import annotations

import re

import numpy as np

from .contract import MAX_DEGREE

__all__ = ["poly_terms", "evaluate_terms", "evaluate_powers"]


def poly_terms(model: str) -> list[tuple[int, int]]:
    """(i, j) powers of x and y of a MATLAB ``polyIJ`` model, in MATLAB's coefficient order.

    Degree <= I in x, <= J in y, total degree <= max(I, J).
    """
    m = re.fullmatch(r"poly([0-9])([0-9])", model) if isinstance(model, str) else None
    if not m or max(int(m.group(1)), int(m.group(2))) > MAX_DEGREE:
        raise ValueError(f"unknown surface model {model!r}: expected 'polyIJ' with 0 <= I, J <= {MAX_DEGREE}")
    deg_x, deg_y = int(m.group(1)), int(m.group(2))
    terms = []
    for total in range(max(deg_x, deg_y) + 1):
        for i in range(min(total, deg_x), -1, -1):
            j = total - i
            if j <= deg_y:
                terms.append((i, j))
    return terms


def evaluate_terms(terms, x, y):
    """sum c x^i y^j over ``terms`` = [(i, j, c), ...] at normalised x, y.

    Python floats in, a float out (the runtime's per-sample path, no numpy overhead);
    arrays in, an array out (broadcasting). Powers are built by repeated multiplication and
    summed in term order, the same arithmetic on both paths.
    """
    return evaluate_powers(terms, max(i for i, _, _ in terms), max(j for _, j, _ in terms), x, y)


def evaluate_powers(terms, deg_x: int, deg_y: int, x, y):
    """:func:`evaluate_terms` with the largest powers of x and y given (kept by a caller
    that evaluates the same terms many times)."""
    px, py = [1.0], [1.0]
    for _ in range(deg_x):
        px.append(px[-1] * x)
    for _ in range(deg_y):
        py.append(py[-1] * y)
    out = 0.0
    for i, j, c in terms:
        out = out + c * px[i] * py[j]
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        out = out + np.zeros(np.broadcast(x, y).shape)
    return out
