"""The paper's parameter estimator of one axis (Sim & Jin 2022, eq. 4-15 and 25-26); the
smoothing filter on its estimate is :mod:`.smoothing`.

The model is theta'' = N^T X with N = [sin theta, cos theta, Tm - Dm alpha'] and
X = [X1, X2, X3]; X = X_empty + dX. Per sample the paper's estimator returns the X that fits
that sample exactly, by least squares (eq. 8) or with the null-space refinement (eq. 9-15).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

__all__ = ["MATH_OPS", "REFINE_THRESHOLD", "regressor", "estimate", "estimate_batch", "weight_factors", "weights"]

MATH_OPS = SimpleNamespace(sin=math.sin, cos=math.cos, tanh=math.tanh, fmin=min, fmax=max)
"""Elementary operations for plain floats: the per-sample path without numpy's per-call
overhead. ``design.model.plant.NUMPY_OPS`` and the CasADi set have the same names."""


REFINE_THRESHOLD = 1e-12
"""The null-space refinement is used where |w^T N| > this x |N*|^2; below, A of eq. 14 is singular to
rounding and least squares is returned (the C runtime's ``REFINE_THRESHOLD``)."""


def regressor(theta, torque, alpha_dot, damping, ops=np):
    """N = [sin theta, cos theta, Tm - Dm alpha'] of paper eq. 4.

    ``ops`` supplies ``sin`` and ``cos`` (numpy by default, :data:`MATH_OPS` for floats)."""
    return ops.sin(theta), ops.cos(theta), torque - damping * alpha_dot


def estimate(x_empty, n, theta_ddot, w=None) -> np.ndarray:
    """One estimator step: X estimated from one sample.

    Parameters
    ----------
    x_empty : array_like (3,)
        X of the empty box, the prior.
    n : array_like (3,)
        N = [sin theta, cos theta, Tm - Dm alpha'] (paper eq. 4).
    theta_ddot : float
        Measured angular acceleration of the box (IMU).
    w : array_like (3,), optional
        None: the paper's least squares (eq. 8) in its memoryless form. Otherwise the
        null-space refinement (eq. 9-15) with weights w.

    Returns
    -------
    numpy.ndarray (3,)
        X estimate; ``x_empty`` itself when the sample carries no information (N = 0), any
        input is not finite or the arithmetic overflows.

    Notes
    -----
    With e = theta'' - N^T X_empty, both forms return the X that fits the sample exactly
    (N^T X = theta''), differing in the direction of the correction:

    * least squares (eq. 8): dX = N e / (N^T N), the minimum-norm solution of N^T dX = e;
    * null-space refinement (eq. 9-15): dX = w e / (w^T N). With N* = [w + N, -w] (eq. 9),
      R = I - N* N*^T / |N*|^2 and A = R[0:3, 0:3] - R[3:6, 0:3] = I - (2w + N)(w + N)^T / |N*|^2
      (eq. 14), Sherman-Morrison solves eq. 15 in closed form and eq. 11 reduces to this
      correction along w. A is singular exactly when w^T N = 0; there the
      refinement is undefined and the least-squares answer is returned. The literal 6 x 6
      construction is kept in the tests as the oracle of this form.
    """
    x0, x1, x2 = (float(v) for v in x_empty)
    prior = np.array([x0, x1, x2])
    n0, n1, n2 = (float(v) for v in n)
    if not all(math.isfinite(v) for v in (x0, x1, x2, n0, n1, n2, theta_ddot)):
        return prior
    e = float(theta_ddot) - (n0 * x0 + n1 * x1 + n2 * x2)
    direction, k = (n0, n1, n2), None
    if w is not None:
        w0, w1, w2 = (float(v) for v in w)
        if not all(math.isfinite(v) for v in (w0, w1, w2)):
            return prior
        wn = w0 * n0 + w1 * n1 + w2 * n2
        s0, s1, s2 = w0 + n0, w1 + n1, w2 + n2
        norm2 = s0 * s0 + s1 * s1 + s2 * s2 + w0 * w0 + w1 * w1 + w2 * w2  # |N*|^2
        if abs(wn) > REFINE_THRESHOLD * norm2:
            direction, k = (w0, w1, w2), e / wn
    if k is None:
        nn = n0 * n0 + n1 * n1 + n2 * n2
        k = e / nn if nn > 0 else 0.0
    x = (x0 + direction[0] * k, x1 + direction[1] * k, x2 + direction[2] * k)
    return np.array(x) if all(map(math.isfinite, x)) else prior  # an overflow carries no information either


def estimate_batch(x_empty, n, theta_ddot, w=None) -> np.ndarray:
    """:func:`estimate` over many samples at once: ``n`` (k, 3), ``theta_ddot`` (k,), ``w``
    (k, 3) or None; returns (k, 3). Same formulas, vectorised (the estimator is memoryless)."""
    x_empty = np.asarray(x_empty, dtype=float)
    n = np.atleast_2d(np.asarray(n, dtype=float))
    acc = np.asarray(theta_ddot, dtype=float).ravel()
    ok = np.all(np.isfinite(n), axis=1) & np.isfinite(acc)
    n = np.where(ok[:, None], n, 0.0)
    e = np.where(ok, acc - n @ x_empty, 0.0)
    nn = np.sum(n * n, axis=1)
    direction, denominator = n, nn  # least squares: dX = N e / (N^T N)
    if w is not None:
        w = np.asarray(w, dtype=float)
        wn = np.sum(w * n, axis=1)
        norm2 = np.sum((w + n) ** 2, axis=1) + np.sum(w * w, axis=1)
        refine = np.abs(wn) > REFINE_THRESHOLD * norm2  # else least squares
        direction = np.where(refine[:, None], w, n)
        denominator = np.where(refine, wn, nn)
        ok &= np.all(np.isfinite(w), axis=1)
    scale = np.divide(e, denominator, out=np.zeros_like(e), where=ok & (denominator != 0))
    x = x_empty + direction * scale[:, None]
    return np.where(np.all(np.isfinite(x), axis=1)[:, None], x, x_empty)  # an overflow: the prior, as estimate()


def weight_factors(estimator: dict) -> tuple[float, float, float]:
    """(c1 / s1, w2 factor, c3 / s3) of w = [c1 Tm / s1, w2 cos(theta), c3 Tm / s3] from the
    ``estimator`` section of a surface document."""
    ws = estimator["weights"]
    (c1, s1), (c3, s3) = ws["w1"], ws["w3"]
    return c1 / s1, float(ws["w2_cos_factor"]), c3 / s3


def weights(factors, theta, torque, ops=MATH_OPS) -> tuple:
    """Null-space weights w = [w1, w2, w3] (paper eq. 25-26) with the signed motor torque.

    pitch: w1 = 1.2 Tm / 0.9, w2 = cos(theta) / 2, w3 = 0.3 Tm / 0.9 (roll: 1.2/0.4, 5.3/0.4);
    ``factors`` from :func:`weight_factors`; floats, or arrays with ``ops=numpy``.
    """
    k1, k2, k3 = factors
    return k1 * torque, k2 * ops.cos(theta), k3 * torque
