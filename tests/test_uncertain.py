"""The gimbal that ships in simulation: per-box plants of the uncertainty box, the IMU's delay and
biases, the robot's planned ramp (design/studies/simulate.py, design/studies/uncertain.py)."""

import json
import math

import numpy as np
import pytest
from conftest import ROOT

from design.config import load_axis
from design.model import luggage
from design.model.variant import PARAMETERS, PlantVariant, nominal, ranges
from design.runtime import GainSchedule
from design.studies.simulate import EXACT, GivenGainsBatch, PlannedRamp, PlantSetup, simulate_batch
from design.studies.uncertain import draw_plants


class _Recorder:
    """A batch controller that holds a fixed torque and records the IMU readings it is given."""

    def __init__(self, n, x):
        self.seen, self.x_filtered = [], np.asarray(x, float)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, **sensors):
        self.seen.append((np.array(theta), np.array(theta_dot)))
        return 0.0 * theta + 0.1


def _batch(cfg, n):
    d = luggage.draw_luggage(cfg, n, 3)
    return d.x


def test_the_nominal_variant_is_the_design_plant_to_the_last_bit():
    cfg = load_axis("pitch")
    x = _batch(cfg, 3)
    schedule = GainSchedule.load(ROOT / "surfaces" / "pitch.json")
    profile = cfg.experiment_profile()
    runs = []
    for variant in (None, nominal(cfg)):
        v = None if variant is None else PlantVariant(**{p: np.full(3, getattr(variant, p)) for p in PARAMETERS})
        setup = PlantSetup.from_config(cfg, x, variant=v)
        ctrl = GivenGainsBatch(schedule, 3, cfg.controller.sample_time, x=x)
        runs.append(simulate_batch(setup, ctrl, profile, 6.5, cfg.controller.sample_time).theta)
    np.testing.assert_array_equal(runs[0], runs[1])


def test_each_box_reads_its_imu_late_and_biased_and_has_its_own_motor():
    cfg = load_axis("pitch")
    x = np.repeat(cfg.point(2, 0.0)[:, None], 3, axis=1)   # three equal boxes without offset
    v = nominal(cfg)
    rows = {p: np.full(3, float(getattr(v, p))) for p in PARAMETERS}
    rows["delay"] = np.array([0, 1, 2])
    rows["imu_bias"] = np.array([0.0, 0.01, 0.0])
    rows["torque_constant"] = np.array([1.0, 1.0, 0.5])
    variant = PlantVariant.from_rows(np.array([rows[p] for p in PARAMETERS]))
    ctrl = _Recorder(3, x)
    log = simulate_batch(PlantSetup.from_config(cfg, x, variant=variant), ctrl, cfg.experiment_profile(), 0.2,
                         cfg.controller.sample_time, sensors=EXACT)
    theta = log.theta
    seen = np.array([s[0] for s in ctrl.seen])
    np.testing.assert_array_equal(seen[:, 0], theta[:, 0])
    np.testing.assert_array_equal(seen[1:, 1], theta[:-1, 1] + 0.01)
    np.testing.assert_array_equal(seen[2:, 2], theta[:-2, 2])
    # half the torque constant: the same held command moves the box half as far (delay and bias do not
    # change a held command; the box is a linear pendulum at these angles)
    assert theta[-1, 2] / theta[-1, 0] == pytest.approx(0.5, rel=0.02)
    np.testing.assert_array_equal(theta[:, 0], theta[:, 1])


def test_the_planner_lengthens_the_ramp_to_the_limit_at_the_motion_start():
    cfg = load_axis("roll")
    schedule = GainSchedule.load(ROOT / "surfaces" / "roll.json")
    x = _batch(cfg, 4)
    requested = np.array([0.6, 3.0, 0.7, 1.0])
    profile = PlannedRamp(np.full(4, math.radians(15.0)), 0.5, 0.3, requested, schedule.motion_limit_array)
    ctrl = GivenGainsBatch(schedule, 4, cfg.controller.sample_time, x=x)
    simulate_batch(PlantSetup.from_config(cfg, x), ctrl, profile, 1.0, cfg.controller.sample_time)
    np.testing.assert_array_equal(profile.ramp, np.maximum(requested, schedule.motion_limit_array(x[1], x[2])))
    assert profile.ramp[1] == 3.0 and np.all(profile.ramp >= schedule.motion_limits.fastest)
    box = profile.box(1)
    assert (box.ramp, box.start, box.hold) == (3.0, 0.5, 0.3)


def test_plants_are_drawn_inside_the_uncertainty_box_and_seeded():
    cfg = load_axis("pitch")
    a, b = draw_plants(cfg, 500, 11), draw_plants(cfg, 500, 11)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    ends = ranges(cfg)
    for row, name in zip(a["variant"], PARAMETERS):
        lo, hi = ends[name]
        assert row.min() >= lo and row.max() <= hi, name
    assert set(np.unique(a["variant"][PARAMETERS.index("delay")])) == set(range(ends["delay"][0], ends["delay"][1] + 1))
    tilt = np.abs(a["tilt"]) / math.radians(cfg.scenario.tilt_deg)
    assert tilt.min() >= cfg.uncertainty.tilt[0] and tilt.max() <= cfg.uncertainty.tilt[1]
    assert np.any(a["tilt"] < 0) and np.any(a["tilt"] > 0)
    assert a["ramp"].min() >= cfg.uncertainty.ramp[0] and a["ramp"].max() <= cfg.uncertainty.ramp[1]


def test_the_committed_surfaces_carry_motion_limits_slower_for_heavy_boxes():
    for axis in ("pitch", "roll"):
        doc = json.loads((ROOT / "surfaces" / f"{axis}.json").read_text())
        schedule = GainSchedule(doc)
        ml = schedule.motion_limits
        # no safe motion only at the heaviest level (row 0 of the table: the smallest X3) and large offsets
        assert ml is not None and all(k == 0 and abs(c - 5) >= 4 for k, c in ml.infeasible), ml.infeasible
        heavy, empty = schedule.domain.x3[0], schedule.domain.x3[-1]
        a = schedule.domain.x2_halfwidth[0]
        heavy_limit = schedule.motion_limit_array(np.array([a]), np.array([heavy]))[0]  # inf: no safe motion
        assert heavy_limit >= schedule.motion_limit(0.0, empty), axis
        assert math.isinf(heavy_limit) == ((0, len(ml.table.values[0]) - 1) in ml.infeasible), axis
        assert pytest.approx(ml.tilt_deg) == load_axis(axis).scenario.tilt_deg * load_axis(axis).uncertainty.tilt[1]



def test_the_x3_error_is_taken_against_the_effective_x3():
    """The uncertainty Monte Carlo's X3 error is the filtered X3 against the box's X3 times its gimbal's
    torque constant factor (a motor 15 % strong moves the box as a box of 15 % more X3: the estimator finds
    that, measured 1.2 % from it with exact sensors), at the last coarse sample before the motion starts
    and at the end."""
    from types import SimpleNamespace

    from design.studies.uncertain import x3_errors

    x = np.array([[-20.0, -30.0], [1.0, -2.0], [10.0, 5.0]])
    rows = np.ones((len(PARAMETERS), 2))
    rows[PARAMETERS.index("torque_constant")] = (1.0, 1.15)
    rows[PARAMETERS.index("damping")] = (3.0, 0.5)   # no other row is read
    time = np.array([0.0, 0.5, 1.0, 1.5])
    x3 = np.array([[8.0, 5.0], [10.0, 5.75], [10.5, 5.5], [10.0, 5.75]])
    log = SimpleNamespace(time_coarse=time, x_filtered=np.stack([0 * x3, 0 * x3, x3], axis=1))
    err = x3_errors(log, x, {"variant": rows}, loaded=1.0)
    np.testing.assert_allclose(err["x3_error_end"], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(err["x3_error_end_of_loading"], [0.0, 0.0], atol=1e-15)   # t = 0.5, not 1.0
    err = x3_errors(log, x, {"variant": rows}, loaded=1.2)
    np.testing.assert_allclose(err["x3_error_end_of_loading"], [0.05, 5.5 / 5.75 - 1], rtol=1e-12)
