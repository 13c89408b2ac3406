"""The gain bounds of a surface document over the whole domain, proven (not sampled)."""

from __future__ import annotations

import math

import numpy as np

from .contract import MAX_DEGREE
from .domain import Domain
from .models import Fixed, Poly, Table

__all__ = ["check_gain"]

# The gain bounds over the whole domain, proven
#
# A fixed gain is its value. A lookup table is bilinear in (u, t) on each cell between two
# levels and two of its columns, so its extremes over the domain are its nodes: exact. A polyIJ
# is bounded by branch and bound on the cells between levels: a box of a cell, u = X2 / a(X3) in
# [u0, u1] and t in [t0, t1] of the way between the levels (:func:`_cell_points`: these
# squares cover the domain exactly), lies inside the box of normalised (x, y) that interval
# arithmetic gives for it (a(X3) between its values at t0 and t1, s(X3) monotone in X3), and the
# polynomial's Bernstein coefficients on that (x, y) box enclose its values there (the range of a
# polynomial lies between its least and greatest Bernstein coefficient). A box whose enclosure
# lies inside the bounds is proven; of the others, the values at their corners and centres (points
# of the domain) are evaluated as the runtime evaluates them, and one outside the bounds or not
# finite refuses the document; the rest are halved in u and in t and tried again, the enclosure
# closing in quadratically on the values as the boxes shrink. What is not proven within
# PROOF_ROUNDS halvings or PROOF_BOXES boxes at once is refused as not proven.

PROOF_ROUNDING = 2.0 ** -40
"""The rounding allowance of a computed Bernstein coefficient, relative to the same computation on
the absolute values of every factor (the coefficients, the powers of the intervals' ends and
widths): each coefficient is three sums of at most 10 products of factors rounded a few times,
some 40 units of rounding (2^-53) at most by the usual a-priori bound (4 measured against exact
rational arithmetic); this is 8192 units."""
PROOF_WIDEN = 2.0 ** -48
"""Each interval of normalised x and y is widened by this much of its size (16 units of rounding),
so it holds every x and y the runtime computes with rounding for a point of the box."""
PROOF_ROUNDS = 30
"""Halvings of a cell's box at most: 2^-30 of a cell is below what the coordinates resolve."""
PROOF_BOXES = 4096
"""Boxes tried at once at most (memory: some 10 KB each)."""

_BINOMIALS = np.array([[math.comb(n, k) for k in range(MAX_DEGREE + 1)] for n in range(MAX_DEGREE + 1)],
                      dtype=float)


def _bernstein(lo, hi, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, n + 1, n + 1) matrices T: T @ a are the Bernstein coefficients of degree n on [lo, hi]
    (arrays of N intervals) of the polynomial sum a_i z^i; and the same product on the factors'
    absolute values (what T's rounding is relative to)."""
    k = np.arange(n + 1)
    rows, cols = np.meshgrid(k, k, indexing="ij")
    upper = cols >= rows
    # z = lo + (hi - lo) w: z^i = sum_r C(i, r) lo^(i - r) (hi - lo)^r w^r
    shift = np.where(upper, cols - rows, 0)
    lo_pow, h_pow = lo[:, None] ** k, (hi - lo)[:, None] ** k
    monomial = np.where(upper, _BINOMIALS[cols, rows] * lo_pow[:, shift] * h_pow[:, rows], 0.0)
    # w^r in Bernstein form of degree n: coefficient C(q, r) / C(n, r) at q >= r
    to_bernstein = np.where(cols <= rows, _BINOMIALS[rows, cols] / _BINOMIALS[n, cols], 0.0)
    return to_bernstein @ monomial, to_bernstein @ np.abs(monomial)


def _cell_points(domain: Domain, k, u, t) -> tuple[np.ndarray, np.ndarray]:
    """(X2, X3) of the cell between levels ``k`` and ``k + 1`` at u = X2 / a(X3) in [-1, 1] and t in
    [0, 1] of the way from level k to k + 1 (arrays, broadcast together): the cells' (u, t) squares
    cover the domain exactly."""
    levels, widths = np.array(domain.x3), np.array(domain.x2_halfwidth)
    k, u, t = np.broadcast_arrays(np.asarray(k, dtype=int), np.asarray(u, dtype=float), np.asarray(t, dtype=float))
    x3 = np.where(t == 1.0, levels[k + 1], levels[k] + t * (levels[k + 1] - levels[k]))
    return u * ((1.0 - t) * widths[k] + t * widths[k + 1]), x3


def _widened(lo, hi):
    pad = PROOF_WIDEN * (np.abs(lo) + np.abs(hi)) + 1e-300
    return lo - pad, hi + pad


def _bounds_text(name: str, bounds) -> str:
    return f"the design's gain bounds controller.gain_bounds.{name} = [{bounds[0]:g}, {bounds[1]:g}]"


def _value_problem(name: str, v: float, x2: float, x3: float, bounds, where: str = "") -> str:
    if not math.isfinite(v):
        return (f"gains.{name}{where}: {v!r} at X2 = {x2:.4g}, X3 = {x3:.4g} is not a finite number, so not inside "
                f"{_bounds_text(name, bounds)}")
    return f"gains.{name}{where}: {v:.4g} at X2 = {x2:.4g}, X3 = {x3:.4g} is outside {_bounds_text(name, bounds)}"


def _table_problem(name: str, table: Table, bounds) -> str | None:
    """The node of a lookup table outside the bounds (exact: a bilinear cell's extremes are its corners)."""
    values = table._grid
    lo, hi = bounds
    excess = np.maximum(lo - values, values - hi)
    if not np.any(excess > 0):
        return None
    k, i = np.unravel_index(int(np.argmax(excess)), values.shape)
    u = np.linspace(-1.0, 1.0, table.n)[i]
    return _value_problem(name, float(values[k, i]), float(u * table.x2_halfwidth[k]), table.x3[k], bounds,
                          f".values[{k}][{i}]")


def _poly_problem(name: str, poly: Poly, domain: Domain, bounds) -> str | None:
    """Branch and bound (above) of a polyIJ over the domain: None if proven inside the bounds."""
    lo, hi = bounds
    xm, xs, ym, ys = poly.norm
    dx, dy = poly._degrees
    c = np.zeros((dx + 1, dy + 1))
    for i, j, v in poly.terms:
        c[i, j] = v
    levels, widths = np.array(domain.x3), np.array(domain.x2_halfwidth)
    k = np.arange(len(levels) - 1)
    u0, u1, t0, t1 = -np.ones(len(k)), np.ones(len(k)), np.zeros(len(k)), np.ones(len(k))
    with np.errstate(all="ignore"):
        for _ in range(PROOF_ROUNDS):
            step = levels[k + 1] - levels[k]
            x3a, x3b = levels[k] + t0 * step, np.where(t1 == 1.0, levels[k + 1], levels[k] + t1 * step)
            a0, a1 = (1.0 - t0) * widths[k] + t0 * widths[k + 1], (1.0 - t1) * widths[k] + t1 * widths[k + 1]
            amin, amax = np.minimum(a0, a1), np.maximum(a0, a1)
            x2a, x2b = np.minimum(u0 * amin, u0 * amax), np.maximum(u1 * amin, u1 * amax)  # a > 0
            xa, xb = _widened((x2a - xm) / xs, (x2b - xm) / xs)
            sa, sb = (x3a, x3b) if poly.coordinate == "x3" else (1.0 / x3b, 1.0 / x3a)
            ya, yb = _widened((sa - ym) / ys, (sb - ym) / ys)
            (tx, tx_abs), (ty, ty_abs) = _bernstein(xa, xb, dx), _bernstein(ya, yb, dy)
            coef = tx @ c @ ty.transpose(0, 2, 1)
            slack = PROOF_ROUNDING * (tx_abs @ np.abs(c) @ ty_abs.transpose(0, 2, 1))
            proven = ((coef - slack).min(axis=(1, 2)) >= lo) & ((coef + slack).max(axis=(1, 2)) <= hi)
            if proven.all():
                return None
            k, u0, u1, t0, t1 = (v[~proven] for v in (k, u0, u1, t0, t1))
            um, tm = 0.5 * (u0 + u1), 0.5 * (t0 + t1)
            x2, x3 = _cell_points(domain, k[:, None, None], np.stack([u0, um, u1], axis=1)[:, :, None],
                                        np.stack([t0, tm, t1], axis=1)[:, None, :])
            v = np.asarray(poly(x2, x3), dtype=float)
            excess = np.where(np.isfinite(v), np.maximum(lo - v, v - hi), np.inf)
            if np.any(excess > 0):
                j = int(np.argmax(excess))
                return _value_problem(name, float(v.flat[j]), float(x2.flat[j]), float(x3.flat[j]), bounds)
            if 4 * len(k) > PROOF_BOXES:
                break
            k = np.tile(k, 4)
            u0, u1 = np.concatenate([u0, um, u0, um]), np.concatenate([um, u1, um, u1])
            t0, t1 = np.concatenate([t0, t0, tm, tm]), np.concatenate([tm, tm, t1, t1])
    margin = np.minimum(v - lo, hi - v)[:, 1, 1]
    j = int(np.argmin(margin))
    return (f"gains.{name}: not proven inside {_bounds_text(name, bounds)}: at X2 = {x2[j, 1, 1]:.4g}, "
            f"X3 = {x3[j, 1, 1]:.4g} it is {v[j, 1, 1]:.6g}, within {margin[j]:.3g} of a bound, closer than the "
            f"proof resolves ({PROOF_BOXES} boxes, {PROOF_ROUNDS} halvings)")


def check_gain(name: str, model, domain: Domain, bounds) -> str | None:
    """Why a gain model leaves (or is not proven inside) its bounds somewhere in the domain, or None."""
    if isinstance(model, Fixed):
        if bounds[0] <= model.value <= bounds[1]:
            return None
        return f"gains.{name}.fixed: {model.value:.4g} is outside {_bounds_text(name, bounds)}"
    if isinstance(model, Table):
        return _table_problem(name, model, bounds)
    return _poly_problem(name, model, domain, bounds)
