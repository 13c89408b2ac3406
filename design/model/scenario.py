"""Motion-platform profiles: the disturbance every design point and simulation sees.

The platform tilts by ``amplitude`` along a quintic ramp (zero velocity and acceleration at
both ends), holds, and returns along the same ramp (docs/method.md §11). Profiles are plain
numpy; the optimiser samples them on its time grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PlatformProfile", "StairProfile", "quintic", "response_metrics", "band_status"]


def quintic(tau, ops=None):
    """Quintic smooth step s(tau) on [0, 1] and its first two derivatives in tau (numpy, or
    CasADi symbols with ``ops`` :data:`design.model.closedloop.CASADI_OPS`)."""
    tau = np.clip(tau, 0.0, 1.0) if ops is None else ops.fmin(ops.fmax(tau, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


@dataclass(frozen=True)
class PlatformProfile:
    """Tilt ``amplitude`` (rad) starting at ``start`` (s), ramps of ``ramp`` s, ``hold`` s between.

    ``amplitude = 0`` gives a still platform.
    """

    amplitude: float
    start: float
    ramp: float
    hold: float

    def __post_init__(self):
        if not all(math.isfinite(v) for v in (self.amplitude, self.start, self.ramp, self.hold)):
            raise ValueError("platform profile values must be finite")
        if self.ramp <= 0 or self.hold < 0 or self.start < 0:
            raise ValueError(f"platform profile needs ramp > 0, hold >= 0, start >= 0: {self}")

    @property
    def end(self) -> float:
        """Time at which the platform is back at zero."""
        return self.start + 2 * self.ramp + self.hold

    def __call__(self, t):
        """Platform angle, rate and acceleration (rad, rad/s, rad/s^2) at times ``t``."""
        t = np.asarray(t, dtype=float)
        up = quintic((t - self.start) / self.ramp)
        down = quintic((t - self.start - self.ramp - self.hold) / self.ramp)
        a, r = self.amplitude, self.ramp
        phi = a * (up[0] - down[0])
        phi_dot = a * (up[1] - down[1]) / r
        phi_ddot = a * (up[2] - down[2]) / r**2
        return phi, phi_dot, phi_ddot


@dataclass(frozen=True)
class StairProfile:
    """The robot on a flight of stairs, about one axis: it pitches by ``tilt`` (rad) onto the
    flight along a quintic ramp of ``ramp`` s starting at ``start``, climbs for ``climb`` s
    with an oscillation of ``amplitude`` (rad) at ``frequency`` (Hz) from the steps, faded in
    and out over ``fade`` s (quintic), then leaves the flight along the same ramp. ``tilt`` 0
    with an amplitude is the sway of the other axis.
    """

    tilt: float
    amplitude: float
    frequency: float
    start: float
    ramp: float
    climb: float
    fade: float

    def __post_init__(self):
        values = (self.tilt, self.amplitude, self.frequency, self.start, self.ramp, self.climb, self.fade)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("stair profile values must be finite")
        if self.ramp <= 0 or self.climb <= 0 or self.fade <= 0 or 2 * self.fade > self.climb or self.start < 0:
            raise ValueError(f"stair profile needs ramp, climb, fade > 0 and 2 fade <= climb: {self}")

    @property
    def end(self) -> float:
        """Time at which the robot is off the flight."""
        return self.start + 2 * self.ramp + self.climb

    def __call__(self, t, frequency=None):
        """Platform angle, rate and acceleration (rad, rad/s, rad/s^2) at times ``t``; ``frequency``
        (Hz, an array broadcast against ``t``: one climb per box) instead of the profile's."""
        t = np.asarray(t, dtype=float)
        climb0 = self.start + self.ramp
        up = quintic((t - self.start) / self.ramp)
        down = quintic((t - climb0 - self.climb) / self.ramp)
        a, r = self.tilt, self.ramp
        phi = a * (up[0] - down[0])
        dphi = a * (up[1] - down[1]) / r
        ddphi = a * (up[2] - down[2]) / r**2
        # the steps: A s(t) sin(w (t - t0)), s the fade-in minus the fade-out
        fi = quintic((t - climb0) / self.fade)
        fo = quintic((t - climb0 - self.climb + self.fade) / self.fade)
        env = fi[0] - fo[0]
        denv = (fi[1] - fo[1]) / self.fade
        ddenv = (fi[2] - fo[2]) / self.fade**2
        w = 2 * np.pi * (self.frequency if frequency is None else np.asarray(frequency, dtype=float))
        sn, cs = np.sin(w * (t - climb0)), np.cos(w * (t - climb0))
        amp = self.amplitude
        phi = phi + amp * env * sn
        dphi = dphi + amp * (denv * sn + env * w * cs)
        ddphi = ddphi + amp * (ddenv * sn + 2 * denv * w * cs - env * w * w * sn)
        return phi, dphi, ddphi


def response_metrics(t, theta, profile: PlatformProfile, band_fraction: float = 0.05) -> tuple[float, float]:
    """Overshoot and settling of the box tilt under a platform motion (paper §4, Table 2).

    Overshoot is the largest |theta| from the start of the platform motion on (deg).
    Settling uses a band of ``band_fraction`` of the platform tilt and is measured from the
    start of each platform motion (tilt out, return) to the last time |theta| is outside
    the band before the next motion starts; the longer of the two is returned (s), as the
    paper's "longest settling time".
    """
    t = np.asarray(t, dtype=float)
    theta = np.abs(np.asarray(theta, dtype=float))
    band = band_fraction * abs(profile.amplitude)
    after = t >= profile.start
    overshoot = float(np.degrees(theta[after].max())) if np.any(after) else 0.0
    starts = (profile.start, profile.start + profile.ramp + profile.hold)
    ends = (starts[1], np.inf)
    settling = 0.0
    for t0, t1 in zip(starts, ends):
        window = (t >= t0) & (t < t1)
        outside = np.nonzero(window & (theta > band))[0]
        if outside.size:
            settling = max(settling, float(t[outside[-1]] - t0))
    return overshoot, settling


def band_status(t, theta, profile: PlatformProfile, band_fraction: float = 0.05) -> tuple[bool, bool]:
    """(left, settled) of :func:`response_metrics`'s band: whether the box left the band at
    all after the platform started, and whether it was back inside at the end of each
    motion's window (else the settling time is only the window's end)."""
    t = np.asarray(t, dtype=float)
    outside = np.abs(np.asarray(theta, dtype=float)) > band_fraction * abs(profile.amplitude)
    after = t >= profile.start
    return_start = profile.start + profile.ramp + profile.hold
    last_tilt = np.nonzero(t < return_start)[0]
    settled = not outside[-1] and not (last_tilt.size and outside[last_tilt[-1]])
    return bool(np.any(outside & after)), bool(settled)
