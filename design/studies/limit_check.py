"""The exported motion limits checked by simulation at random boxes (docs/method.md §14).

At each box (luggage drawn as the Monte Carlo draws it, its own seed) the runtime reads the limit
and the gains off the surface file at the true X, as the robot's planner and the scheduler would.
Then, on the sampled loop the limits were searched with (:class:`design.model.sampled.SampledLoop`):

- at the limit, every case of the uncertainty box (2^10: each parameter's ends, the tilt's ends,
  both directions; the box's own X1) must keep the envelope (overshoot <= 2 deg, settling <= 2.45 s, Table 2's);
- 10 % faster, the worst case the limits' search finds must leave the envelope itself (not only
  the margins the limits keep), for most boxes: a limit that is merely slow would not. The limit is
  a function of (X2, X3): it stands for every box with that X2 and X3, whatever the depth of its
  luggage's centre of gravity (X1, which the schedule does not use), so the count searches X1 over
  that range too; the count at each box's own X1 is kept beside it. Boxes whose limit is the
  fastest ramp considered are left out of the counts; boxes with no safe motion are refused, counted
  and not checked.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..config import AxisConfig
from ..fit.limits import CASE_NAMES, X1_CASE, LimitSearch, envelope_violation, worst_case
from ..fit.paper import TABLE2_ENVELOPE
from ..model.luggage import boxes, draw_luggage
from ..runtime.schedule import GainSchedule

__all__ = ["check_limits", "FASTER", "LIMIT_SEED"]

FASTER = 0.9
"""The ramp, as a share of the limit, that must leave the envelope at some case."""
LIMIT_SEED = 7
"""The boxes' generator is (the Monte Carlo's seed, LIMIT_SEED)."""


def check_limits(cfg: AxisConfig, doc: dict, n_boxes: int = 20, seed: int | None = None) -> dict:
    """The check at ``n_boxes`` random boxes: per box its X, limit (s), the worst overshoot (deg) and
    settling (s) over all cases at the limit, whether all are inside, and 10 % faster the worst
    case's violation of the envelope (> 1: outside), at the box's own X1 and over its depth range."""
    schedule = GainSchedule(doc)
    draws = draw_luggage(cfg, n_boxes, (cfg.montecarlo.seed if seed is None else seed) * 1000 + LIMIT_SEED)
    limit = schedule.motion_limit_array(draws.x[1], draws.x[2])
    carried = np.isfinite(limit)        # the others have no safe motion: refused, nothing to check
    refused, n_boxes = int(n_boxes - carried.sum()), int(carried.sum())
    x, limit, mass, offset = draws.x[:, carried], limit[carried], draws.mass[carried], draws.offset[carried]
    gains = schedule.gains_array(x[1], x[2])
    search = LimitSearch(cfg)
    # every case of the uncertainty box (the box's own X1: the X1 case is moot)
    cases = np.insert(np.array(list(itertools.product((0, 1), repeat=len(CASE_NAMES) - 1)), dtype=np.int8),
                      X1_CASE, 0, axis=1)
    x4 = np.vstack([x, x[0]])
    worst_ov, worst_st = np.zeros(n_boxes), np.zeros(n_boxes)
    for j in range(n_boxes):
        m = len(cases)
        _, ov, st = search.violation(np.repeat(gains[:, j:j + 1], m, 1), np.repeat(x4[:, j:j + 1], m, 1), cases,
                                     np.full(m, limit[j]))
        worst_ov[j], worst_st[j] = ov.max(), st.max()
    env = TABLE2_ENVELOPE
    inside = (worst_ov <= env["overshoot_deg"]) & (worst_st <= env["settling_s"])
    faster = FASTER * limit

    def outside_faster(xs):
        found, _ = worst_case(search, gains, xs, faster)
        _, ov_f, st_f = search.violation(gains, xs, found, faster)
        return envelope_violation(ov_f, st_f, cfg, margins=False)   # > 1: outside the envelope

    v_faster = outside_faster(x4)                       # the box itself
    # the boxes the limit stands for: this X2 and X3 with the luggage's centre of gravity anywhere in its range
    depth = [boxes(cfg, mass, np.full(n_boxes, d), offset)[0] for d in cfg.montecarlo.cg_depth]
    v_faster_x1 = outside_faster(np.vstack([depth[0], x[1:], depth[1]]))
    at_fastest = limit <= schedule.motion_limits.fastest * (1 + 1e-9)
    return {"boxes": n_boxes, "x": x.T.tolist(), "limit_s": limit.tolist(),
            "overshoot_at_limit_deg": worst_ov.tolist(), "settling_at_limit_s": worst_st.tolist(),
            "inside_at_limit": inside.tolist(), "violation_10pct_faster": v_faster.tolist(),
            "violation_10pct_faster_any_depth": v_faster_x1.tolist(),
            "at_fastest": at_fastest.tolist(), "runs": search.runs,
            "summary": {"inside_share": float(inside.mean()),
                        "faster_outside_share": float(np.mean(v_faster_x1[~at_fastest] > 1)) if (~at_fastest).any()
                        else None,
                        "faster_outside_share_own_depth": float(np.mean(v_faster[~at_fastest] > 1))
                        if (~at_fastest).any() else None,
                        "boxes_at_fastest": int(at_fastest.sum()), "boxes_refused": refused,
                        "worst_overshoot_deg": float(worst_ov.max()), "worst_settling_s": float(worst_st.max())}}

