"""The safe motion limits of a surface document: per box, the shortest platform ramp that keeps the
envelope over the uncertainty box the design searched (``motion_limits``, schema version 4), and the
highest step frequency on the stairs at which the motor holds the box level (``stair_limits``,
version 6)."""

from __future__ import annotations

import numpy as np

from .contract import MOTION_QUANTITY, STAIR_QUANTITY
from .fields import finite_number, integral_number, read_number, read_section, read_table
from .models import Table

__all__ = ["MotionLimits", "StairLimits", "NoMotionLimits", "NoSafeMotion", "parse_motion_limits",
           "parse_stair_limits"]


class NoMotionLimits(LookupError):
    """The document carries no ``motion_limits`` (a paper surface, or a version below 4), or no
    ``stair_limits`` (below version 6)."""


class NoSafeMotion(Exception):
    """No ramp keeps the box at (X2, X3) inside the envelope: the cell of the table it reads touches
    a point where even the slowest ramp leaves it. The planner must refuse the motion (or the box).
    Not a ValueError: an input check that catches those cannot take it for a bad number."""


class _Limits:
    """A limit table bilinear in (u = X2 / a(X3), X3) like the gains' (:class:`Table`), with the
    table's points that have no safe motion (``infeasible``, [level, column]). A box whose cell (the four
    points the interpolation reads) holds one has no safe motion: :meth:`at` raises
    :class:`NoSafeMotion`, :meth:`array` gives ``never`` there."""

    never: float
    what: str
    reason: str

    def __init__(self, table: Table, infeasible: tuple):
        self.table, self.infeasible = table, infeasible
        levels, n = len(table.values), table.n
        unsafe = np.zeros((levels - 1, n - 1), dtype=bool)     # per cell (k, i): a corner is infeasible
        for level, col in infeasible:
            unsafe[max(level - 1, 0):min(level, levels - 2) + 1, max(col - 1, 0):min(col, n - 2) + 1] = True
        self.unsafe_cells = unsafe

    def _clip(self, value):
        raise NotImplementedError

    def at(self, x2, x3, k, a) -> float:
        """The limit at a point inside the domain (segment ``k``, half-width ``a``); raises
        :class:`NoSafeMotion` where its cell touches an infeasible point."""
        i = self.table.column(x2, a)
        if self.unsafe_cells[k, i]:
            raise NoSafeMotion(f"no safe motion for the box at X2 = {x2:.6g}, X3 = {x3:.6g}: the {self.what}' cell "
                               f"(level {k}-{k + 1}, column {i}-{i + 1}) touches a point where {self.reason}")
        return float(self._clip(float(self.table.at(x2, x3, k, a))))

    def array(self, x2c, x3c) -> np.ndarray:
        """:meth:`at` at arrays of points inside the domain: ``never`` where there is no safe motion."""
        value = self._clip(np.broadcast_to(self.table(x2c, x3c), x2c.shape))
        k, i = self.table.cells_array(x2c, x3c)
        return np.where(self.unsafe_cells[k, i], self.never, value)


class MotionLimits(_Limits):
    """The safe motion limits of a version-4 document (``motion_limits``): the shortest ramp time
    (s) of the platform to ``tilt_deg`` that keeps the envelope, kept inside [fastest, slowest].

    fastest: the fastest ramp the design considered (a limit equal to it: no limit found);
    slowest: the slowest; envelope: the overshoot (deg) and settling (s) bounds it keeps;
    infeasible: the table's points where even the slowest ramp leaves the envelope (their value is
    the slowest); where there is no safe motion :meth:`array` gives ``inf`` (never a ramp time)."""

    never, what, reason = np.inf, "motion limits", "even the slowest ramp leaves the envelope"

    def __init__(self, table: Table, tilt_deg: float, fastest: float, slowest: float, envelope: dict,
                 infeasible: tuple):
        super().__init__(table, infeasible)
        self.tilt_deg, self.fastest, self.slowest, self.envelope = tilt_deg, fastest, slowest, envelope

    def _clip(self, value):
        return np.clip(value, self.fastest, self.slowest)


class StairLimits(_Limits):
    """The stair limits of a version-6 document (``stair_limits``): the highest step frequency (Hz) of
    the stairs' rocking (``amplitude_deg``, the robot tilted ``tilt_deg`` onto the flight) at which
    the motor holds the box level with ``torque_share`` of its torque at the table's points, kept
    inside [0, frequency] (``frequency``: the climb the design assumes). infeasible: the points where
    no climb fits (their value 0); where there is no safe motion :meth:`array` gives 0 Hz."""

    never, what, reason = 0.0, "stair limits", "no climb lets the motor hold the box level"

    def __init__(self, table: Table, amplitude_deg: float, tilt_deg: float, frequency: float, torque_share: float,
                 infeasible: tuple):
        super().__init__(table, infeasible)
        self.amplitude_deg, self.tilt_deg, self.frequency, self.torque_share = (amplitude_deg, tilt_deg, frequency,
                                                                                torque_share)

    def _clip(self, value):
        return np.clip(value, 0.0, self.frequency)


def _infeasible(section, where, problems, domain, table):
    bad = section.get("infeasible", [])
    if not (isinstance(bad, list) and all(isinstance(p, list) and len(p) == 2 and all(integral_number(i) for i in p)
                                          and 0 <= p[0] < len(domain.x3) and 0 <= p[1] < table.n for p in bad)):
        problems.append(f"{where}.infeasible: expected [level, column] pairs of the table")
        return None
    return tuple(tuple(int(i) for i in p) for p in bad)


_MOTION_KEYS = {"quantity", "unit", "tilt_deg", "fastest", "slowest", "envelope", "values", "infeasible"}


def parse_motion_limits(doc, problems, version, domain):
    """The ``motion_limits`` section of a version-4 document: None where there is none."""
    if "motion_limits" not in doc:
        return None
    if version < 4:
        problems.append(f"motion_limits: not part of schema version {version} (version 4 adds it)")
        return None
    ml = read_section(doc, "motion_limits", problems)
    if ml is None or domain is None:
        return None
    extra = sorted(set(ml) - _MOTION_KEYS)
    if extra:
        problems.append(f"motion_limits.{extra[0]}: unknown key (expected {sorted(_MOTION_KEYS)})")
        return None
    if ml.get("quantity") != MOTION_QUANTITY or ml.get("unit") != "s":
        problems.append(f"motion_limits.quantity/unit: expected {MOTION_QUANTITY!r} in 's', "
                        f"got {ml.get('quantity')!r} in {ml.get('unit')!r}")
        return None
    numbers = [read_number(ml, key, "motion_limits", problems, positive=True)
               for key in ("tilt_deg", "fastest", "slowest")]
    if None in numbers:
        return None
    tilt, fastest, slowest = numbers
    if fastest > slowest:
        problems.append(f"motion_limits.fastest: {fastest!r} above slowest {slowest!r}")
        return None
    env = ml.get("envelope")
    if not (isinstance(env, dict) and set(env) == {"overshoot_deg", "settling_s"}
            and all(finite_number(v) and v > 0 for v in env.values())):
        problems.append("motion_limits.envelope: expected {overshoot_deg, settling_s}, positive numbers")
        return None
    table = read_table("motion_limits", ml, problems, "x3", domain)
    if table is None:
        return None
    if any(not fastest <= v <= slowest for row in table.values for v in row):
        problems.append(f"motion_limits.values: every ramp must lie in [fastest, slowest] = [{fastest:g}, {slowest:g}]")
        return None
    infeasible = _infeasible(ml, "motion_limits", problems, domain, table)
    if infeasible is None:
        return None
    return MotionLimits(table, tilt, fastest, slowest, dict(env), infeasible)


_STAIR_KEYS = {"quantity", "unit", "amplitude_deg", "tilt_deg", "frequency", "torque_share", "values", "infeasible"}


def parse_stair_limits(doc, problems, version, domain):
    """The ``stair_limits`` section of a version-6 document: None where there is none."""
    if "stair_limits" not in doc:
        return None
    if version < 6:
        problems.append(f"stair_limits: not part of schema version {version} (version 6 adds it)")
        return None
    sl = read_section(doc, "stair_limits", problems)
    if sl is None or domain is None:
        return None
    extra = sorted(set(sl) - _STAIR_KEYS)
    if extra:
        problems.append(f"stair_limits.{extra[0]}: unknown key (expected {sorted(_STAIR_KEYS)})")
        return None
    if sl.get("quantity") != STAIR_QUANTITY or sl.get("unit") != "Hz":
        problems.append(f"stair_limits.quantity/unit: expected {STAIR_QUANTITY!r} in 'Hz', "
                        f"got {sl.get('quantity')!r} in {sl.get('unit')!r}")
        return None
    numbers = [read_number(sl, key, "stair_limits", problems, positive=True)
               for key in ("amplitude_deg", "frequency", "torque_share")]
    tilt = read_number(sl, "tilt_deg", "stair_limits", problems, minimum=0.0)
    if None in numbers or tilt is None:
        return None
    amplitude, frequency, share = numbers
    if share > 1:
        problems.append(f"stair_limits.torque_share: must be <= 1 (of the torque limit), got {share!r}")
        return None
    table = read_table("stair_limits", sl, problems, "x3", domain)
    if table is None:
        return None
    if any(not 0 <= v <= frequency for row in table.values for v in row):
        problems.append(f"stair_limits.values: every frequency must lie in [0, frequency] = [0, {frequency:g}]")
        return None
    infeasible = _infeasible(sl, "stair_limits", problems, domain, table)
    if infeasible is None:
        return None
    return StairLimits(table, amplitude, tilt, frequency, share, infeasible)
