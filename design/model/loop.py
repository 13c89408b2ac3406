"""Linearised loop of one axis: frequency response, sensitivity peak, phase margin, stability.

Around the level box (theta = 0, docs/method.md §1 linearised) the loop transfer function is::

    L(s) = C(s) P(s) lag(s) exp(-s Td)
    C(s) = Kp + Ki/s + Kd s/(Tf s + 1)      (PID with filtered derivative)
    P(s) = X3 / (s^2 + X3 Dm s - X1)        (pendulum with motor damping)
    lag(s) = 1 / (tau s + 1)                (current loop)

:func:`loop_response` is written in real arithmetic so that the same lines give the CasADi
constraint of the optimiser and the numpy analysis of its result. Imports numpy only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["LoopConstants", "Margins", "DiskMargin", "loop_response", "dense_grid", "sensitivity_peak", "margins",
           "is_stable", "disk_margin", "stacked", "corner_peaks"]


class LoopConstants(NamedTuple):
    """Fixed parts of the loop (SI): Dm (N m s/rad), current-loop lag, derivative filter and
    dead time (s)."""

    damping: float
    torque_lag: float
    d_filter: float
    delay: float


def loop_response(kp, ki, kd, x1, x3, w, c: LoopConstants, ops=np):
    """Real and imaginary part of L(jw) at the frequencies ``w`` (rad/s).

    ``ops`` provides ``cos`` and ``sin`` of the constant frequency grid only; the gains and
    the plant may be numpy values or CasADi symbols.
    """
    tf, tau, td = c.d_filter, c.torque_lag, c.delay
    # C(jw) = Kp + Ki/(jw) + Kd jw/(1 + jw Tf)
    c_re = kp + kd * w**2 * tf / (1 + (w * tf) ** 2)
    c_im = -ki / w + kd * w / (1 + (w * tf) ** 2)
    # P(jw) = X3 / ((-w^2 - X1) + j w X3 Dm)
    d_re, d_im = -(w**2) - x1, w * x3 * c.damping
    den = d_re**2 + d_im**2
    p_re, p_im = x3 * d_re / den, -x3 * d_im / den
    # lag(jw) exp(-jw Td) = (1 - jw tau)/(1 + (w tau)^2) * (cos w Td - j sin w Td)
    cw, sw = ops.cos(w * td), ops.sin(w * td)
    lag = 1 / (1 + (w * tau) ** 2)
    g_re = lag * (cw - w * tau * sw)
    g_im = lag * (-sw - w * tau * cw)
    pg_re, pg_im = p_re * g_re - p_im * g_im, p_re * g_im + p_im * g_re
    return c_re * pg_re - c_im * pg_im, c_re * pg_im + c_im * pg_re


def dense_grid(w_min=1e-2, w_max=1e4, n=4000) -> np.ndarray:
    """The log-spaced frequencies (rad/s) on which Ms and the phase margin are evaluated."""
    if (w_min, w_max, n) == (1e-2, 1e4, 4000):
        return _DENSE
    return np.logspace(np.log10(w_min), np.log10(w_max), n)


_DENSE = np.logspace(-2.0, 4.0, 4000)
_DENSE.flags.writeable = False


def sensitivity_peak(kp, ki, kd, x1, x3, c: LoopConstants, w=None) -> float:
    """Ms = max |1 / (1 + L(jw))| on a dense grid."""
    w = dense_grid() if w is None else w
    re, im = loop_response(kp, ki, kd, x1, x3, w, c)
    return float(1 / np.sqrt(np.min((1 + re) ** 2 + im**2)))


def stacked(corners) -> tuple[LoopConstants, np.ndarray]:
    """Loops ``corners`` ([(LoopConstants, torque constant)]) as one LoopConstants of columns (m, 1)
    and the torque constants (m, 1): :func:`loop_response` of all at once on a row of frequencies,
    each element the same arithmetic as one loop's."""
    col = lambda v: np.array(v, dtype=float)[:, None]  # noqa: E731
    c = LoopConstants(*(col([getattr(k, f) for k, _ in corners]) for f in LoopConstants._fields))
    return c, col([kt for _, kt in corners])


def corner_peaks(kp, ki, kd, x1, x3, stack: tuple[LoopConstants, np.ndarray], w=None) -> np.ndarray:
    """(m,): Ms of each loop of a :func:`stacked` set, the torque constant scaling the gains."""
    c, kt = stack
    w = dense_grid() if w is None else w
    re, im = loop_response(kt * kp, kt * ki, kt * kd, x1, x3, w[None, :], c)
    return 1 / np.sqrt(np.min((1 + re) ** 2 + im ** 2, axis=1))


class DiskMargin(NamedTuple):
    """The balanced disk margin (skew 0) of the loop: ``alpha`` = 1 / max |S - T| / 2 over the
    frequencies, and the gain (dB) and phase (deg) variations it tolerates at once, as
    python-control's ``disk_margins`` defines them."""

    alpha: float
    gain_db: float
    phase_deg: float

    @classmethod
    def of(cls, alpha: float) -> "DiskMargin":
        """The gain and phase variations a balanced disk margin ``alpha`` tolerates."""
        if alpha >= 2:
            return cls(alpha, math.inf, 90.0)
        g = (1 + alpha / 2) / (1 - alpha / 2)
        return cls(alpha, float(20 * np.log10(g)), float(np.degrees(np.arccos(2 / (g + 1 / g)))))


def disk_margin(kp, ki, kd, x1, x3, c: LoopConstants, w=None) -> DiskMargin:
    """:class:`DiskMargin` of the loop on a dense grid: alpha = 1 / max |S(jw) - 1/2|."""
    w = dense_grid() if w is None else w
    re, im = loop_response(kp, ki, kd, x1, x3, w, c)
    den = (1 + re) ** 2 + im ** 2
    s_re, s_im = (1 + re) / den - 0.5, -im / den            # S - 1/2 = (S - T) / 2
    return DiskMargin.of(float(1 / np.sqrt(np.max(s_re ** 2 + s_im ** 2))))


class Margins(NamedTuple):
    """Classical margins of L(jw): gain margin (dB, inf if the phase never crosses -180 deg),
    phase margin (deg) and gain crossover (rad/s) at the crossover with the smallest |phase
    margin|, delay margin (s: the smallest extra dead time that puts L(jw) on -1 at some
    crossover), Ms, and every gain crossover as (rad/s, phase margin deg).

    A crossover's phase margin is 180 deg + arg L wrapped to (-180, 180], as MATLAB's allmargin
    and python-control's stability_margins give it; a dead time only adds lag, so at a negative
    phase margin it must turn L by 360 deg + PM (the same convention)."""

    gain_margin_db: float
    phase_margin_deg: float
    crossover: float
    delay_margin_s: float
    ms: float
    crossovers: tuple = ()


def _crossings(values):
    """Indices k where ``values`` changes sign between k and k + 1, and the interpolation factor."""
    k = np.nonzero(values[:-1] * values[1:] <= 0)[0]
    f = np.where(values[k + 1] != values[k], values[k] / (values[k] - values[k + 1]), 0.0)
    return k, f


def margins(kp, ki, kd, x1, x3, c: LoopConstants, w=None) -> Margins:
    """:class:`Margins` on a dense grid (crossings interpolated linearly between its points).

    Gain margin: the smallest 1/|L| where L crosses the negative real axis; phase margin at the
    gain crossover with the smallest |phase margin|; delay margin the smallest over all crossovers
    (a low-frequency crossover can be the first a delay closes)."""
    w = dense_grid() if w is None else w
    re, im = loop_response(kp, ki, kd, x1, x3, w, c)
    k, f = _crossings(im)
    at = re[k] + f * (re[k + 1] - re[k])
    neg = at < 0
    gm = float(-20 * np.log10(np.max(-at[neg]))) if neg.any() else float("inf")
    mag = np.hypot(re, im)
    k, f = _crossings(mag - 1)
    if k.size == 0:
        return Margins(gm, float("inf"), float("nan"), float("inf"), sensitivity_peak(kp, ki, kd, x1, x3, c, w))
    r, i = re[k] + f * (re[k + 1] - re[k]), im[k] + f * (im[k + 1] - im[k])
    arg = np.degrees(np.arctan2(i, r))          # (-180, 180]
    distance = 180.0 - np.abs(arg)              # the angular distance of L(jw_c) from -1: |PM|
    pm = np.where(arg > 0.0, -distance, distance)  # 180 + arg L wrapped to (-180, 180]
    wc = np.exp(np.log(w[k]) + f * (np.log(w[k + 1]) - np.log(w[k])))
    j = int(np.argmin(distance))
    lag = np.radians(np.where(pm < 0, pm + 360.0, pm))  # the lag a dead time must add
    return Margins(gm, float(pm[j]), float(wc[j]), float(np.min(lag / wc)),
                   float(1 / np.sqrt(np.min((1 + re) ** 2 + im**2))),
                   tuple((float(a), float(b)) for a, b in zip(wc, pm)))


def is_stable(kp, ki, kd, x1, x3, c: LoopConstants) -> bool:
    """Closed-loop stability of the linearised loop, dead time as a 2nd-order Pade approximant."""
    tf, tau, td = c.d_filter, c.torque_lag, c.delay
    # L = num/den as polynomials in s (highest power first)
    if ki == 0:  # PD: no integrator pole to cancel against the plant
        c_num = np.polyadd(np.polymul([kp], [tf, 1]), [kd, 0])  # Kp (Tf s + 1) + Kd s
        c_den = [tf, 1]
    else:
        c_num = np.polyadd(np.polymul([kp, ki], [tf, 1]), [kd, 0, 0])  # (Kp s + Ki)(Tf s + 1) + Kd s^2
        c_den = np.polymul([1, 0], [tf, 1])
    p_num = [x3]
    p_den = [1, x3 * c.damping, -x1]
    pade_num = [td**2 / 12, -td / 2, 1]
    pade_den = [td**2 / 12, td / 2, 1]
    num = np.polymul(np.polymul(c_num, p_num), pade_num)
    den = np.polymul(np.polymul(np.polymul(c_den, p_den), [tau, 1]), pade_den)
    poles = np.roots(np.polyadd(den, num))
    # a vanishing Ki leaves a pole at -O(Ki) that round-off can put at +1e-14: not a real mode
    return bool(np.all(poles.real < 1e-9))
