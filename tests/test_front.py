"""The loading front: the smallest sag any PID of a grid reaches within each corner Ms bound."""

import json
import math

import numpy as np
import pytest
from conftest import ROOT

from design.config import load_axis
from design.model.loop import is_stable, sensitivity_peak
from design.model.variant import loop_corners
from design.studies import front
from design.studies.signoff import OVERSHOOT, sag_limit


@pytest.fixture(scope="module")
def small():
    """Roll's front on a 5 x 5 x 3 grid (the study's is 17 x 16 x 11)."""
    grid = {"kp": (0.5, 8.0, 5), "ki": (1.0, 100.0, 5), "kd": (0.05, 1.0, 3)}
    old, front.GRID = front.GRID, grid
    try:
        cfg = load_axis("roll")
        return cfg, front.loading_front(cfg, json.loads((ROOT / "surfaces" / "roll.json").read_text()))
    finally:
        front.GRID = old


def test_the_front_falls_with_the_bound_and_each_point_keeps_its_bound(small):
    cfg, r = small
    for name in ("loaded", "both"):
        sags = [p["sag_deg"] for p in r["fronts"][name] if p["sag_deg"] is not None]
        assert sags == sorted(sags, reverse=True), name      # a looser bound never does worse
        for p in r["fronts"][name]:
            if p["sag_deg"] is not None:
                assert p["ms"] <= p["ms_bound"]
    loaded = [p["sag_deg"] for p in r["fronts"]["loaded"]]
    both = [p["sag_deg"] for p in r["fronts"]["both"]]
    assert all(b is None or a <= b for a, b in zip(loaded, both))  # Ms on one box is a looser condition
    boxed = [p["sag_deg"] for p in r["fronts"]["design_box"]]
    assert all(b is None or a <= b for a, b in zip(loaded, boxed))  # the gain bounds only take PIDs away
    nearest = min(np.unique(np.asarray(r["gains"])[0]), key=lambda v: abs(v - 1.2))   # roll's Kp is fixed at 1.2
    assert all(p["gains"] is None or p["gains"][0] == nearest for p in r["fronts"]["design_box"])


def test_a_front_point_is_what_its_pid_gives_recomputed_independently(small):
    """The front's point at Ms 2 (loaded box): its Ms the largest sensitivity peak over the 16 corner loops,
    each stable (design.model.loop, one loop at a time); its sag the largest tilt of a plain simulation of
    the loop with that PID on the loaded box (no estimator)."""
    from design.runtime import GainSchedule
    from design.studies.simulate import FixedGainController, PlantSetup, simulate

    cfg, r = small
    p = next(q for q in r["fronts"]["loaded"] if q["ms_bound"] == 2.0)
    kp, ki, kd = p["gains"]
    case = next(c for c in cfg.cases if c.name == r["case"])
    peaks = []
    for c, kt in loop_corners(cfg):
        assert is_stable(kt * kp, kt * ki, kt * kd, case.x[0], case.x[2], c)
        peaks.append(sensitivity_peak(kt * kp, kt * ki, kt * kd, case.x[0], case.x[2], c,
                                      np.logspace(-2, 4, front.FREQUENCIES)))
    assert max(peaks) == pytest.approx(p["ms"], rel=1e-9)
    schedule = GainSchedule.load(ROOT / "surfaces" / "roll.json")
    ctrl = FixedGainController(kp, ki, kd, cfg.controller.sample_time, schedule.d_filter, schedule.torque_limit,
                               schedule.integrator_limit)
    log = simulate(PlantSetup.from_config(cfg, case.x), ctrl, cfg.experiment_profile(), front.SAG_TIME,
                   cfg.controller.sample_time)
    assert math.degrees(np.abs(log["theta"].to_numpy()).max()) == pytest.approx(p["sag_deg"], rel=1e-6)


def test_the_loading_limit_is_the_envelope_where_the_front_reaches_it_and_the_front_where_not():
    cfg = load_axis("roll")
    at = lambda sag: {"fronts": {"loaded": [{"ms_bound": 1.5, "sag_deg": sag + 1}, {"ms_bound": 2.0, "sag_deg": sag},  # noqa: E731
                                            {"ms_bound": 2.5, "sag_deg": sag - 0.5}]}}
    assert sag_limit(cfg, None) is OVERSHOOT
    assert sag_limit(cfg, at(1.2)).bound == OVERSHOOT.bound and sag_limit(cfg, at(1.2)).basis == "front"
    assert sag_limit(cfg, at(2.55)).bound == 2.55
    assert front.front_limit(at(3.0), 1.75) == pytest.approx(3.5)   # between the bounds, linear in Ms


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_the_committed_front_is_of_the_committed_surfaces_and_grid(axis):
    """reports/front.json: every PID of the study's grid, and the fronts read off its own figures."""
    r = json.loads((ROOT / "reports" / "front.json").read_text())
    a = r["axes"][axis]
    n = int(np.prod([v[2] for v in front.GRID.values()]))
    assert len(a["sag_deg"]) == len(a["ms_loaded"]) == n and r["settings"]["ms_bounds"] == list(front.MS_BOUNDS)
    sag, ms = front.as_array(a["sag_deg"]), front.as_array(a["ms_loaded"])
    for p in a["fronts"]["loaded"]:
        inside = ms <= p["ms_bound"]
        assert p["sag_deg"] == pytest.approx(sag[inside].min(), rel=1e-8)
