"""The smoothing filter on the estimated X (the paper's §3.2), with the box that keeps it finite.

The per-sample estimate is "overly sensitive" (the paper), so the scheduler reads a first-order
low-pass of it::

    x_f <- x_f + a (clamp(x, low, high) - x_f),    a = dt / (T + dt)

where [low, high] is x_empty +- :data:`ESTIMATE_BOX` prior spreads: far beyond any box the gimbal
carries, but finite, so that an absurd acceleration (+-1e308) cannot drive the filtered X, and with
it the gains, to infinity or NaN. A sample the estimator could not use, or whose estimate is not
finite, leaves x_f as it is; a filtered X that is still not finite (a box too wide for the
arithmetic) starts again at the empty box (:func:`smooth_step` says when: the controllers count it
in their ``nonfinite_resets``).

:func:`smooth` is the kernel (floats or numpy arrays, ``ops``), used by both controllers;
:class:`SmoothingFilter` is one filter around it. The C runtime does the same arithmetic.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .ops import FLOAT

__all__ = ["ESTIMATE_BOX", "SmoothingConstants", "smoothing_constants", "estimate_box", "smooth", "smooth_step",
           "SmoothingFilter"]

ESTIMATE_BOX = 10.0
"""Each component of the estimate fed to the smoothing filter is kept within this many spreads of
x_empty (the identifying settings' ``prior_std``; in a version-1 document, which has none,
``max(|X1|, |X2|)`` of the empty box for X1 and X2 and ``|X3|`` for X3): far beyond any box the
gimbal carries (Table 2's estimates stay within 1.4 spreads), but finite (the C runtime's
``GIMBAL_ESTIMATE_BOX``)."""


class SmoothingConstants(NamedTuple):
    """a = dt / (T + dt) of the first-order filter, the box [low, high] of its input, and x_empty."""

    a: float
    low: tuple[float, float, float]
    high: tuple[float, float, float]
    x_empty: tuple[float, float, float]


def estimate_box(x_empty, spread) -> tuple[tuple, tuple]:
    """(low, high): x_empty -+ ESTIMATE_BOX spreads (``spread``: the identifying settings'
    ``prior_std``, or None for a version-1 document, see :data:`ESTIMATE_BOX`)."""
    xe = tuple(float(v) for v in x_empty)
    if spread is None:  # X1 and X2 are both gravity's torque over the inertia (1/s^2); X2 of the empty box is 0
        gravity = max(abs(xe[0]), abs(xe[1]))
        spread = (gravity, gravity, abs(xe[2]))
    return (tuple(x - ESTIMATE_BOX * s for x, s in zip(xe, spread)),
            tuple(x + ESTIMATE_BOX * s for x, s in zip(xe, spread)))


def smoothing_constants(x_empty, spread, time_constant: float, sample_time: float) -> SmoothingConstants:
    """The filter's constants; ValueError for a time constant or period that is not finite and > 0."""
    if not (math.isfinite(time_constant) and time_constant > 0 and math.isfinite(sample_time) and sample_time > 0):
        raise ValueError("SmoothingFilter: time_constant and sample_time must be finite and > 0")
    low, high = estimate_box(x_empty, spread)
    return SmoothingConstants(sample_time / (time_constant + sample_time), low, high,
                              tuple(float(v) for v in x_empty))


def smooth_step(x_f, x, ok, c: SmoothingConstants, ops=FLOAT):
    """One sample: (the new filtered X, whether it moved, whether it was not finite and started
    again at x_empty). ``x_f`` and ``x`` are 3-sequences (of floats, or of arrays for many filters
    at once); ``ok`` whether the estimator could use the sample."""
    ok = ok & ops.isfinite(x[0]) & ops.isfinite(x[1]) & ops.isfinite(x[2])
    moved = [ops.where(ok, f + c.a * (ops.minimum(ops.maximum(v, lo), hi) - f), f)
             for f, v, lo, hi in zip(x_f, x, c.low, c.high)]
    finite = ops.isfinite(moved[0]) & ops.isfinite(moved[1]) & ops.isfinite(moved[2])
    return tuple(ops.where(finite, v, e) for v, e in zip(moved, c.x_empty)), ok, ops.where(finite, False, True)


def smooth(x_f, x, ok, c: SmoothingConstants, ops=FLOAT):
    """One sample: (the new filtered X, whether it moved) (:func:`smooth_step`)."""
    x_f, moved, _ = smooth_step(x_f, x, ok, c, ops)
    return x_f, moved


class SmoothingFilter:
    """One smoothing filter (:func:`smooth` on floats), starting at x_empty.

    Parameters
    ----------
    x_empty : (3,) X of the empty box, where the filter starts.
    time_constant, sample_time : float (s).
    spread : (3,) the prior's spread (the box of the input is x_empty +- ESTIMATE_BOX spreads), or
        None (a version-1 document's box, :data:`ESTIMATE_BOX`).
    """

    def __init__(self, x_empty, time_constant: float, sample_time: float, spread=None):
        self.constants = smoothing_constants(x_empty, spread, time_constant, sample_time)
        self.reset()

    def reset(self) -> None:
        self.value = self.constants.x_empty

    def update(self, x, ok: bool = True) -> tuple[float, float, float]:
        """The filtered X after one estimate ``x`` (left as it was if ``ok`` is False or ``x`` is not finite)."""
        self.value, _ = smooth(self.value, tuple(float(v) for v in x), ok, self.constants)
        return self.value
