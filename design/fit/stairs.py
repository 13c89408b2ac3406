"""The stair limits (docs/method.md §14): per box the fastest step frequency at which the motor can hold
it level on the stairs, exported beside the ramp limits (``stair_limits``, schema version 6).

The stairs rock the robot by ``stairs.amplitude_deg`` at ``stairs.frequency`` Hz while it climbs; the
pivot's acceleration grows with the square of the frequency, so a heavy, offset box the motor holds at
rest may be beyond it at the configured climb (:mod:`design.model.levelling`). At the motion limits'
points (``motion_limits.columns`` per level, u = X2 / a(X3) from -1 to 1) the search finds the largest
share of the configured frequency at which the torque that holds the box level stays within
``motion_limits.stairs_torque_share`` of the motor in the gimbals of ``[uncertainty]`` that need the most
as a limit read at the controller's estimate sees them (:func:`design.model.levelling.estimated_gimbals`:
the estimate's X3 carries the torque constant; the damping and friction at their upper ends, the
pivot at either end of its range) and for the luggage's centre of gravity at either end of its depth
range (X1, which the schedule does not know): the torque is affine in the pivot height and in X1, so
its peak over those ranges is at their ends.
A point where even a robot that does not rock (the tilt onto the flight and the holding torque alone)
needs more, or that allows less than :data:`MIN_SHARE` of the climb, has no safe stair climb
(``infeasible``, its value 0). Between the points the bilinear reading is not searched: on 400 random
boxes it let the torque reach up to 1.06 (pitch) and 1.10 (roll) of the motor in those gimbals, for
1-2 % of the boxes (tests/test_capacity.py holds it there); a table that is never above the limit
inside its cells (each point the lowest limit of the cells around it, searched 4 times finer) slowed
48 % and 76 % of the Monte Carlo's boxes instead of 20 % and 45 %.
"""

from __future__ import annotations

import numpy as np

from ..config import AxisConfig
from ..model.levelling import estimated_gimbals, stair_speed_share
from ..runtime.contract import STAIR_QUANTITY
from .limits import x1_range

__all__ = ["stair_limits", "MIN_SHARE"]

MIN_SHARE = 0.1
"""Assumption: a climb slower than this share of the configured one is no climb (ten times slower than the
stairs the design assumes); a point that allows no more has no safe stair climb (``infeasible``)."""


def stair_limits(cfg: AxisConfig) -> dict:
    """The ``stair_limits`` section of the axis's surface document."""
    prof, ml, g = cfg.stairs_profile(), cfg.motion_limits, cfg.grid
    cols = np.linspace(-1.0, 1.0, ml.columns)
    limit = ml.stairs_torque_share * cfg.plant.torque_limit
    values, infeasible = [], []
    for row, x3 in enumerate(g.domain.x3):          # the table's rows: the domain's X3, ascending
        k = list(g.x3).index(x3)
        base = np.array([cfg.point(k, u * g.x2_halfwidth[k]) for u in cols]).T
        share = np.ones(len(cols))
        for x1 in np.unique(x1_range(cfg, [k])):    # the luggage's CG at either end of its depth range
            boxes = np.vstack([np.full(len(cols), x1), base[1:]])
            share = np.minimum(share, stair_speed_share(prof, boxes, estimated_gimbals(cfg), limit))
        share = np.where(share < MIN_SHARE, 0.0, share)
        values.append([round(float(prof.frequency * s), 6) for s in share])
        infeasible += [[row, int(c)] for c in np.flatnonzero(share == 0.0)]
    return {"quantity": STAIR_QUANTITY, "unit": "Hz", "amplitude_deg": float(cfg.stairs.amplitude_deg),
            "tilt_deg": float(cfg.stairs.tilt_deg), "frequency": float(cfg.stairs.frequency),
            "torque_share": float(ml.stairs_torque_share), "values": values, "infeasible": infeasible}

