"""Platform motions planned per box when the motion starts (the robot's planner reading the controller's
estimate): the platform test's ramp (:class:`PlannedRamp`) and the stairs' step frequency
(:class:`PlannedStairs`), for :func:`design.studies.simulate.simulate_batch`."""

from __future__ import annotations

import math

import numpy as np

from ..model.scenario import PlatformProfile

__all__ = ["PlannedRamp", "PlannedStairs"]


class PlannedRamp:
    """The platform test of a batch whose ramp time the robot's planner sets per box when the motion
    starts: tilt ``amplitude`` (rad, (n,)) from ``start`` s, held ``hold`` s, and back, each ramp
    ``max(requested, limit(x_filtered))`` s, ``limit`` the planner's rule on the controller's
    estimate at that moment (``GainSchedule.motion_limit_array``; None: the requested ramp).
    ``ramp`` holds the ramps once planned; ``PlatformProfile`` per box by :meth:`box`.
    ``refused`` marks the boxes the limit gave no safe motion (``inf``): the robot would not move
    them; the study moves them at ``refused_ramp`` s all the same, to show what that would do."""

    def __init__(self, amplitude, start: float, hold: float, requested, limit=None, refused_ramp: float = math.inf):
        self.amplitude, self.requested = np.asarray(amplitude, float), np.asarray(requested, float)
        self.start, self.hold, self.limit, self.refused_ramp = float(start), float(hold), limit, float(refused_ramp)
        self.ramp = self.requested.copy()
        self.refused = np.zeros(len(self.requested), dtype=bool)

    def plan(self, x_filtered) -> None:
        if self.limit is not None:
            limit = self.limit(x_filtered[1], x_filtered[2])
            self.refused = np.isinf(limit)
            if self.refused.any() and not math.isfinite(self.refused_ramp):
                raise ValueError("PlannedRamp: the limit gives no safe motion for some boxes and no refused_ramp "
                                 "is set to move them with")
            self.ramp = np.maximum(self.requested, np.where(self.refused, self.refused_ramp, limit))

    __call__ = PlatformProfile.__call__  # the same tilt and return, on arrays of amplitudes and ramps

    def box(self, j: int) -> PlatformProfile:
        return PlatformProfile(float(self.amplitude[j]), self.start, float(self.ramp[j]), self.hold)


class PlannedStairs:
    """The stair profile of a batch whose step frequency the robot's planner sets per box when the motion
    starts: ``min(profile.frequency, limit(x_filtered))`` Hz, ``limit`` the planner's rule on the
    controller's estimate at ``profile.start`` (``GainSchedule.stair_limit_array``). ``frequency``
    holds the frequencies once planned; ``refused`` the boxes the limit gave no safe climb (0 Hz): the
    robot would not climb with them; the study climbs at the configured frequency all the same, to show
    what that would do."""

    def __init__(self, profile, n: int, limit):
        self.profile, self.limit = profile, limit
        self.frequency = np.full(n, float(profile.frequency))
        self.refused = np.zeros(n, dtype=bool)

    def __getattr__(self, name):          # start, ramp, climb, tilt, end: the profile's
        if name == "profile":
            raise AttributeError(name)
        return getattr(self.profile, name)

    def plan(self, x_filtered) -> None:
        limit = np.asarray(self.limit(x_filtered[1], x_filtered[2]), dtype=float)
        self.refused = limit <= 0.0
        self.frequency = np.where(self.refused, self.profile.frequency, np.minimum(self.profile.frequency, limit))

    def __call__(self, t):
        return self.profile(t, self.frequency)
