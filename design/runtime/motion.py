"""The safe motion limits of a surface document (``motion_limits``, schema version 4): per box,
the shortest platform ramp that keeps the envelope over the uncertainty box the design searched."""

from __future__ import annotations

import numpy as np

from .contract import MOTION_QUANTITY
from .fields import _finite, _integral, _number, _parse_table, _section
from .models import Table

__all__ = ["MotionLimits", "NoMotionLimits", "NoSafeMotion", "parse_motion_limits"]


class NoMotionLimits(LookupError):
    """The document carries no ``motion_limits`` (a paper surface, or a version below 4)."""


class NoSafeMotion(Exception):
    """No ramp keeps the box at (X2, X3) inside the envelope: the cell of the table it reads touches
    a point where even the slowest ramp leaves it. The planner must refuse the motion (or the box).
    Not a ValueError: an input check that catches those cannot take it for a bad number."""


class MotionLimits:
    """The safe motion limits of a version-4 document (``motion_limits``): the shortest ramp time
    (s) of the platform to ``tilt_deg`` that keeps the envelope, a lookup table bilinear in
    (u = X2 / a(X3), X3) like the gains' (:class:`Table`), kept inside [fastest, slowest].

    fastest: the fastest ramp the design considered (a limit equal to it: no limit found);
    slowest: the slowest; envelope: the overshoot (deg) and settling (s) bounds it keeps;
    infeasible: [level, column] of the table's points where even the slowest ramp leaves the
    envelope (their value is the slowest). A box whose cell (the four points the interpolation
    reads) holds one has no safe motion: :meth:`at` raises :class:`NoSafeMotion`, :meth:`array`
    gives ``inf`` there."""

    def __init__(self, table: Table, tilt_deg: float, fastest: float, slowest: float, envelope: dict,
                 infeasible: tuple):
        self.table, self.tilt_deg, self.fastest, self.slowest = table, tilt_deg, fastest, slowest
        self.envelope, self.infeasible = envelope, infeasible
        levels, n = len(table.values), table.n
        unsafe = np.zeros((levels - 1, n - 1), dtype=bool)     # per cell (k, i): a corner is infeasible
        for level, col in infeasible:
            unsafe[max(level - 1, 0):min(level, levels - 2) + 1, max(col - 1, 0):min(col, n - 2) + 1] = True
        self.unsafe_cells = unsafe

    def at(self, x2, x3, k, a) -> float:
        """The limit at a point inside the domain (segment ``k``, half-width ``a``); raises
        :class:`NoSafeMotion` where its cell touches an infeasible point."""
        i = self.table.column(x2, a)
        if self.unsafe_cells[k, i]:
            raise NoSafeMotion(f"no safe motion for the box at X2 = {x2:.6g}, X3 = {x3:.6g}: the limits' cell "
                               f"(level {k}-{k + 1}, column {i}-{i + 1}) touches a point where even the slowest "
                               f"ramp ({self.slowest:g} s) leaves the envelope")
        return min(max(float(self.table.at(x2, x3, k, a)), self.fastest), self.slowest)

    def array(self, x2c, x3c) -> np.ndarray:
        """:meth:`at` at arrays of points inside the domain: ``inf`` (never a ramp time) where there is
        no safe motion."""
        ramp = np.clip(np.broadcast_to(self.table(x2c, x3c), x2c.shape), self.fastest, self.slowest)
        k, i = self.table.cells_array(x2c, x3c)
        return np.where(self.unsafe_cells[k, i], np.inf, ramp)


_MOTION_KEYS = {"quantity", "unit", "tilt_deg", "fastest", "slowest", "envelope", "values", "infeasible"}


def parse_motion_limits(doc, problems, version, domain):
    """The ``motion_limits`` section of a version-4 document: None where there is none."""
    if "motion_limits" not in doc:
        return None
    if version < 4:
        problems.append(f"motion_limits: not part of schema version {version} (version 4 adds it)")
        return None
    ml = _section(doc, "motion_limits", problems)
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
    numbers = [_number(ml, key, "motion_limits", problems, positive=True) for key in ("tilt_deg", "fastest", "slowest")]
    if None in numbers:
        return None
    tilt, fastest, slowest = numbers
    if fastest > slowest:
        problems.append(f"motion_limits.fastest: {fastest!r} above slowest {slowest!r}")
        return None
    env = ml.get("envelope")
    if not (isinstance(env, dict) and set(env) == {"overshoot_deg", "settling_s"}
            and all(_finite(v) and v > 0 for v in env.values())):
        problems.append("motion_limits.envelope: expected {overshoot_deg, settling_s}, positive numbers")
        return None
    table = _parse_table("motion_limits", ml, problems, "x3", domain)
    if table is None:
        return None
    if any(not fastest <= v <= slowest for row in table.values for v in row):
        problems.append(f"motion_limits.values: every ramp must lie in [fastest, slowest] = [{fastest:g}, {slowest:g}]")
        return None
    bad = ml.get("infeasible", [])
    if not (isinstance(bad, list) and all(isinstance(p, list) and len(p) == 2 and all(_integral(i) for i in p)
                                          and 0 <= p[0] < len(domain.x3) and 0 <= p[1] < table.n for p in bad)):
        problems.append("motion_limits.infeasible: expected [level, column] pairs of the table")
        return None
    return MotionLimits(table, tilt, fastest, slowest, dict(env), tuple(tuple(int(i) for i in p) for p in bad))
