"""Property-based tests of the runtime with random finite and non-finite inputs (hypothesis)."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from design.config import load_axis
from design.runtime import ESTIMATORS, PID, AdaptiveController, GainSchedule, estimate
from design.runtime.smoothing import ESTIMATE_BOX
from design.studies.simulate import Faults
from design.studies.table2 import run_case

ROOT = Path(__file__).resolve().parents[1]
SCHEDULES = {name: GainSchedule.load(ROOT / "surfaces" / name)
             for name in ("pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json")}
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
anything = st.one_of(finite, st.just(math.nan), st.just(math.inf), st.just(-math.inf))
small = st.floats(min_value=-10, max_value=10, allow_nan=False)
absurd = st.sampled_from([1e308, -1e308, 1e300, -1e300, math.inf, -math.inf, math.nan])


@settings(max_examples=300, deadline=None)
@given(n=st.lists(anything, min_size=3, max_size=3), acc=anything, w=st.one_of(st.none(), st.lists(anything,
                                                                                                   min_size=3,
                                                                                                       max_size=3)))
def test_estimator_always_finite(n, acc, w):
    x = estimate([-44.333, 0.0, 98.039], n, acc, w)
    assert x.shape == (3,) and np.all(np.isfinite(x))


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(sorted(SCHEDULES)), x2=finite, x3=finite)
def test_scheduler_never_extrapolates(name, x2, x3):
    s = SCHEDULES[name]
    x2c, x3c, clamped = s.clamp(x2, x3)
    assert s.x3_levels[0] <= x3c <= s.x3_levels[-1]
    assert abs(x2c) <= np.interp(x3c, s.x3_levels, s.x2_halfwidth) + 1e-12
    assert clamped == (x2c != x2 or x3c != x3)
    gains = s.gains(x2, x3)
    assert gains == s.gains(x2c, x3c)
    assert all(math.isfinite(g) and g >= 0 for g in gains)


@settings(max_examples=200, deadline=None)
@given(seq=st.lists(st.tuples(anything, st.one_of(st.none(), anything)), min_size=1, max_size=60),
       gains=st.tuples(st.floats(0, 50), st.floats(0, 100), st.floats(0, 10)))
def test_pid_output_always_finite_and_limited(seq, gains):
    pid = PID(*gains, sample_time=0.001, d_filter=0.01, output_limit=1.2, integrator_limit=1.0)
    for theta, rate in seq:
        u = pid.step(theta, rate)
        assert math.isfinite(u) and abs(u) <= 1.2
        assert abs(pid.integral) <= 1.0


@settings(max_examples=100, deadline=None)
@given(axis=st.sampled_from(["pitch", "roll"]),
       seq=st.lists(st.tuples(anything, anything, anything, anything), min_size=1, max_size=40))
def test_adaptive_controller_output_always_finite_and_limited(axis, seq):
    ctrl = AdaptiveController(SCHEDULES[f"{axis}.json"], sample_time=0.001)
    for theta, rate, acc, alpha in seq:
        u = ctrl.step(theta, rate, acc, alpha)
        assert math.isfinite(u) and abs(u) <= ctrl.schedule.torque_limit
        assert all(math.isfinite(g) for g in ctrl.state.gains)
        assert not any(math.isnan(v) for v in ctrl.state.x_filtered)


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(sorted(SCHEDULES)), estimator=st.sampled_from(ESTIMATORS), direct=st.booleans(),
       seq=st.lists(st.tuples(small, small, st.one_of(absurd, finite), small, small), min_size=1, max_size=80))
def test_step_never_raises_and_stays_in_the_box_with_absurd_accelerations(name, estimator, direct, seq):
    """theta'' = +-1e308, +-1e300, inf or NaN among ordinary ones, for both estimators (the identifying
    one in its direct form, with phi'', and its filtered form): the filtered X stays finite
    and inside x_empty +- ESTIMATE_BOX prior spreads (it went to NaN before, and the lookup raised)."""
    schedule = SCHEDULES[name]
    spread = np.array(schedule.identifying.prior_std)
    low, high = schedule.x_empty - ESTIMATE_BOX * spread, schedule.x_empty + ESTIMATE_BOX * spread
    ctrl = AdaptiveController(schedule, sample_time=0.001, estimator=estimator)
    for theta, rate, acc, alpha_dot, torque in seq:
        u = ctrl.step(theta, rate, acc, alpha_dot, torque, platform_accel=0.5 if direct else None)
        assert math.isfinite(u) and abs(u) <= schedule.torque_limit
        x = ctrl.state.x_filtered
        assert np.all(np.isfinite(x)) and np.all(x >= low) and np.all(x <= high), x
        assert all(math.isfinite(g) for g in ctrl.state.gains)


@settings(max_examples=100, deadline=None)
@given(seq=st.lists(st.tuples(anything, anything), min_size=1, max_size=60))
def test_held_samples_count_the_unusable_imu_samples_in_a_row(seq):
    ctrl = AdaptiveController(SCHEDULES["roll.json"], sample_time=0.001)
    run = 0
    for theta, rate in seq:
        ctrl.step(theta, rate, 0.0, 0.0)
        # a tilt beyond pi (ANGLE_FULL_SCALE) is no reading either; |theta| <= 1e6: no overflow
        run = 0 if abs(theta) <= math.pi and math.isfinite(rate) else run + 1
        assert ctrl.state.held_samples == run


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_closed_loop_recovers_from_dropouts_stuck_encoder_and_saturation(axis):
    import dataclasses

    cfg = load_axis(axis)
    base = next(c for c in cfg.cases if c.name == "3kg-offset")
    # an offset beyond the grid: holding torque 95 % of the torque limit, so the sag with the
    # integrator empty saturates the motor and the scheduler clamps
    ch = 0.95 * cfg.plant.torque_limit / (base.mass * 9.81)
    case = dataclasses.replace(base, name="overload", ch=ch)
    t0 = cfg.experiment.settle
    faults = Faults(imu_nan=[(0.02, 0.07), (t0 + 0.3, t0 + 0.35), (t0 + 1.5, t0 + 1.52)],
                    encoder_stuck=[(t0 + 0.8, t0 + 1.8)])
    row, log = run_case(cfg, case, "adaptive", ROOT / "surfaces", faults=faults)
    limit = cfg.plant.torque_limit
    assert np.all(np.isfinite(log["command"])) and np.max(np.abs(log["command"])) <= limit
    assert np.any(np.abs(log["command"]) >= limit * (1 - 1e-9))  # the luggage sag saturates the motor
    end = log["time"] > log["time"].iloc[-1] - 0.5
    assert np.max(np.abs(np.degrees(log.loc[end, "theta"]))) < 0.2   # level again at the end
    assert row["overshoot_deg"] < 3.0
