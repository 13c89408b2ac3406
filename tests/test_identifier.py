"""The identifying estimator: it finds the box actually loaded, stays sound on any input, and
one controller or many at once give the same numbers."""

import math
from pathlib import Path

import numpy as np
import pytest

from design.config import load_axis
from design.firmware.driver import CBatchController
from design.model import luggage
from design.runtime import AdaptiveController, BatchController, GainSchedule, IdentifyingEstimator
from design.runtime.identifier import identifier_constants, identifier_start, identifier_update
from design.runtime.ops import ARRAY
from design.studies.simulate import EXACT, NOISY, Luggage, PlantSetup, simulate, simulate_batch

ROOT = Path(__file__).resolve().parents[1]
SCHEDULES = {axis: GainSchedule.load(ROOT / "surfaces" / f"{axis}.json") for axis in ("pitch", "roll")}


def _messy(rng, n, scale):
    """Samples: mostly normal, some exact zeros, NaN, +-inf and huge values."""
    v = rng.normal(0, scale, n)
    kind = rng.integers(0, 20, n)
    v = np.where(kind == 0, np.nan, np.where(kind == 1, np.inf, np.where(kind == 2, -np.inf, v)))
    return np.where(kind == 3, 0.0, np.where(kind == 4, rng.normal(0, 1e6, n), v))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_estimator_stays_finite_and_its_covariance_bounded(axis):
    """1e5 random samples per form (1000 estimators x 100 steps), NaN, inf, zero excitation and
    huge values among them: every state finite, the information matrix symmetric positive
    definite with eigenvalues >= 1, i.e. the covariance R^-1 never beyond the prior's."""
    s = SCHEDULES[axis]
    c = identifier_constants(s.identifying, s.x_empty, s.damping, s.pivot_height, s.gravity, 0.001)
    rng = np.random.default_rng(7)
    n = 1000
    state = identifier_start(np.zeros(n))
    smallest, largest = np.inf, 0.0
    with np.errstate(all="ignore"):
        for _ in range(100):
            th, om, ad, tq, acc, al, pa = (_messy(rng, n, sc) for sc in (0.3, 2.0, 2.0, 0.5, 20.0, 0.5, 5.0))
            for measured in ((None, None, None), (acc, al, pa)):  # the filtered form, then the direct one
                state, _ = identifier_update(state, c, th, om, ad, tq, *measured, ops=ARRAY)
            assert all(np.all(np.isfinite(v)) for v in state.t + state.info)
            r00, r01, r02, r11, r12, r22 = state.info
            info = np.stack([np.stack([r00, r01, r02], -1), np.stack([r01, r11, r12], -1),
                             np.stack([r02, r12, r22], -1)], -2)
            eig = np.linalg.eigvalsh(info)
            smallest, largest = min(smallest, eig.min()), max(largest, eig.max())
            np.linalg.cholesky(info)  # positive definite, every one of them
    # R >= I: the covariance never beyond the prior's (to the round-off of eigvalsh, ~eps times the largest)
    assert smallest >= 1 - 1e-12 * largest and np.isfinite(largest), (smallest, largest)


def test_one_estimator_and_a_batch_agree_to_the_bit():
    s = SCHEDULES["roll"]
    rng = np.random.default_rng(3)
    samples = [tuple(rng.normal(0, sc) for sc in (0.05, 0.3, 0.3, 0.2, 3.0, 0.05, 1.0)) for _ in range(400)]
    samples[50] = (math.nan,) + samples[50][1:]
    single = IdentifyingEstimator(s.identifying, s.x_empty, s.damping, s.pivot_height, s.gravity, 0.001)
    c = single.constants
    batch = identifier_start(np.zeros(2))
    for th, om, ad, tq, acc, al, pa in samples:
        x = single.update(th, om, ad, tq)
        batch, _ = identifier_update(batch, c, *(np.array([v, v]) for v in (th, om, ad, tq)), ops=ARRAY)
        assert tuple(batch.t[k][1] for k in range(3)) == single.state.t
    assert all(math.isfinite(v) for v in x)
    cov = np.array(single.covariance)
    np.testing.assert_allclose(cov, cov.T, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(cov) > 0)


@pytest.mark.slow
@pytest.mark.parametrize("sensors", [EXACT, NOISY], ids=["exact", "noisy"])
def test_batch_controller_equals_single_controllers(sensors):
    """A batch of boxes in simulate_batch gives each box's torques and angles of simulate with
    one AdaptiveController, to the last bit (the same noise per run too)."""
    import dataclasses

    cfg = load_axis("pitch")
    prof = dataclasses.replace(cfg.experiment_profile(), start=1.0)  # loading, then into the tilt
    x = np.array([case.x for case in cfg.cases]).T
    dt, duration = cfg.controller.sample_time, prof.start + 1.5
    batch = simulate_batch(PlantSetup.from_config(cfg, x), BatchController(SCHEDULES["pitch"], 3, dt), prof,
                           duration, dt, sensors=sensors, seed=11)
    for j in range(3):
        one = simulate(PlantSetup.from_config(cfg, x[:, j]), AdaptiveController(SCHEDULES["pitch"], dt), prof,
                       duration, dt, sensors=sensors, seed=11, run=j)
        np.testing.assert_array_equal(one["theta"].to_numpy(), batch.theta[:, j])
        np.testing.assert_array_equal(one["torque"].to_numpy(), batch.torque[:, j])


@pytest.mark.parametrize("estimator", ["identifying", "paper"])
def test_batch_controller_keeps_absurd_accelerations_in_the_box(estimator):
    """theta'' = +-1e300, +-1e308 (finite: a NaN in a batch is a lost sample, in one controller
    "not measured") in a batch: no ValueError from the lookup, the filtered X finite and in the
    box, and equal to one AdaptiveController per box (to the bit; the paper's to rounding)."""
    from design.runtime.smoothing import ESTIMATE_BOX

    s = SCHEDULES["roll"]
    rng = np.random.default_rng(8)
    spread = np.array(s.identifying.prior_std)
    low, high = (s.x_empty - ESTIMATE_BOX * spread)[:, None], (s.x_empty + ESTIMATE_BOX * spread)[:, None]
    batch = BatchController(s, 3, 0.001, estimator)
    singles = [AdaptiveController(s, 0.001, estimator=estimator) for _ in range(3)]
    for k in range(400):
        theta, rate, ad, tq, pa = (rng.normal(0, sc, 3) for sc in (0.02, 0.1, 0.2, 0.3, 1.0))
        acc = rng.normal(0, 1.0, 3) if k % 2 else rng.choice([1e300, -1e300, 1e308, -1e308], 3)
        with np.errstate(over="ignore", invalid="ignore"):  # the arrays' overflows are the point
            batch.step(theta, rate, acc, ad, tq, platform_accel=pa)
        x = batch.x_filtered
        assert np.all(np.isfinite(x)) and np.all(x >= low) and np.all(x <= high)
        for j, one in enumerate(singles):
            one.step(*(float(v[j]) for v in (theta, rate, acc, ad, tq)), platform_accel=float(pa[j]))
            np.testing.assert_allclose(x[:, j], one.state.x_filtered, rtol=1e-12 if estimator == "paper" else 0)


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("sensors", [EXACT, NOISY], ids=["exact", "noisy"])
def test_a_new_load_is_found_within_two_seconds(axis, sensors):
    """Luggage added (1 -> 4 kg) or removed (4 -> 1 kg) mid-climb: the scheduled X3 is within
    5 % of the new truth in at most 2 s (noisy sensors: within 10 %)."""
    cfg = load_axis(axis)
    prof = cfg.stairs_profile()
    light, heavy = (luggage.boxes(cfg, [m], [0.069], [0.3])[:, 0] for m in (1.0, 4.0))
    t_change = prof.start + prof.ramp + prof.climb / 2
    tolerance = 0.05 if sensors is EXACT else 0.10
    for before, after in ((light, heavy), (heavy, light)):
        log = simulate(PlantSetup.from_config(cfg, before, Luggage(t_change, tuple(after))),
                       AdaptiveController(SCHEDULES[axis], cfg.controller.sample_time), prof, t_change + 2.5,
                       cfg.controller.sample_time, sensors=sensors)
        t = log["time"].to_numpy()
        err = np.abs(log["x3_f"].to_numpy() / after[2] - 1)
        assert err[t < t_change][-1] > 0.2  # the change is a real one for the estimator
        late = t >= t_change + 2.0
        assert err[late].max() <= tolerance, (axis, before[2], after[2], err[late].max())



@pytest.mark.slow
def test_a_change_the_holding_torque_hides_is_found_within_two_seconds():
    """Pitch's hardest change of the Monte Carlo (its box 116: 4.6 -> 1.6 kg at the offset's edge, the
    climb at the stair limit read off the estimate, about 0.78 Hz; exact sensors): the holding torque
    changes by 3 %, only the inertia tells. With the committed surfaces X3 is within 5 % of the new truth
    from 2 s after the change on (the Monte Carlo measured 1.94 s); at the alarm threshold 1.0 the change
    was missed and X3 stayed 29 % off to the end of the run (8.49 s, the figure the sign-off failed)."""
    import copy
    import json

    from design.studies.montecarlo import _profile
    from design.studies.simulate import PlannedStairs

    cfg = load_axis("pitch")
    dt = cfg.controller.sample_time
    before, after = (luggage.boxes(cfg, [m], [0.0475], [0.99]) for m in (4.6, 1.6))
    assert abs(before[1, 0] / before[2, 0] / (after[1, 0] / after[2, 0]) - 1) < 0.05   # the holding torque
    t_change = cfg.experiment.settle + cfg.stairs.ramp + cfg.stairs.climb / 2
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    missed = copy.deepcopy(doc)
    missed["estimator"]["identifying"]["change_threshold"] = 1.0

    def x3_error(document):
        schedule = GainSchedule(document)
        climb = PlannedStairs(_profile(cfg, "stairs")[0], 1, schedule.stair_limit_array)
        log = simulate_batch(PlantSetup.from_config(cfg, before, Luggage(t_change, after)),
                             BatchController(schedule, 1, dt), climb, t_change + 2.5, dt, sensors=EXACT)
        late = log.time_coarse >= t_change + 2.0
        return np.abs(log.x_filtered[late, 2, 0] / after[2, 0] - 1)

    assert x3_error(doc).max() <= 0.05
    assert x3_error(missed).min() > 0.2   # the case is one a threshold of 1 misses

def test_identifying_estimator_needs_its_settings(tmp_path):
    """A version-1 document carries no settings for it: refused by name, the paper's works."""
    import json

    doc = json.loads((ROOT / "surfaces" / "paper" / "pitch.json").read_text())  # polynomials: in version 1 too
    doc["schema"] = "gimbal-gain-surface/1"
    for gain in doc["gains"].values():
        gain.pop("coordinate")  # version 3's
    for key in ("pivot_height", "gravity"):
        doc["plant"].pop(key)
    doc["estimator"].pop("identifying")
    schedule = GainSchedule(doc, "v1.json")
    assert schedule.version == 1 and schedule.identifying is None
    with pytest.raises(ValueError, match="v1.json: a version-1 document has no settings of the identifying"):
        AdaptiveController(schedule, 0.001)
    assert math.isfinite(AdaptiveController(schedule, 0.001, estimator="paper").step(0.01, 0.0, 0.0, 0.0))


class _Recorder:
    """An AdaptiveController that keeps the torque its estimator was given at every sample."""

    def __init__(self, controller):
        self.controller, self.state, self.applied = controller, controller.state, []

    def step(self, *args, **kwargs):
        out = self.controller.step(*args, **kwargs)
        self.state = self.controller.state
        self.applied.append(self.controller._torque)
        return out


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_torque_not_measured_is_the_command_through_the_motors_lag(axis):
    """Without a measured torque the controller's model of it (the commands through plant.torque_lag,
    exactly discretised for the held command) equals the simulated motor's torque, which the RK4
    integrates from the same held commands (to its truncation error, (dt/tau)^5 / 120 ~ 1e-7 of a
    command step: < 1e-6 N m), while the command itself is off by more than 1e-2 N m; the document
    carries the configuration's lag."""
    cfg = load_axis(axis)
    s = SCHEDULES[axis]
    assert s.torque_lag == cfg.plant.torque_lag > 0
    prof = cfg.experiment_profile()
    x = cfg.cases[1].x
    rec = _Recorder(AdaptiveController(s, cfg.controller.sample_time))
    log = simulate(PlantSetup.from_config(cfg, x), rec, prof, prof.start + 2.0, cfg.controller.sample_time,
                   sensors=NOISY, seed=2)
    torque, command = log["torque"].to_numpy(), log["command"].to_numpy()
    model = np.array(rec.applied)
    assert np.abs(model - torque).max() < 1e-6
    assert np.abs(np.r_[0.0, command[:-1]] - torque).max() > 1e-2  # what the model is needed for


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_the_load_is_found_from_the_commands_alone(axis):
    """The sensor set a robot has (noisy IMU angle and gyro, encoders, the torque command; no torque,
    no theta''), 12 random boxes through Table 2's test: the X3 estimate at the end as good as with
    the torque measured (within 0.5 % of X3 at every box) and within 5 % for all but at most one box
    (the issue's P95 <= 5 % is the Monte Carlo's, over 200). With the command taken for the torque (a
    document without the lag) roll's median box ends 14 % off: the model is what makes it."""
    import dataclasses
    import json

    cfg = load_axis(axis)
    draws = luggage.draw_luggage(cfg, 12, 5)
    prof = cfg.experiment_profile()
    dt = cfg.controller.sample_time
    duration = prof.end + cfg.experiment.after

    def errors(schedule, sensors=NOISY):   # the C batch: the Python batch's estimates, eight times faster
        ctrl = CBatchController(schedule, draws.x.shape[1], dt)   # (tests/test_c_runtime.py: the batches equal)
        log = simulate_batch(PlantSetup.from_config(cfg, draws.x), ctrl, prof, duration, dt, sensors=sensors, seed=3)
        return np.abs(log.x_filtered[-1, 2] / draws.x[2] - 1)

    err = errors(SCHEDULES[axis])
    measured = errors(SCHEDULES[axis], dataclasses.replace(NOISY, torque=True))
    assert np.abs(err - measured).max() <= 0.005, (err, measured)
    assert np.sum(err > 0.05) <= 1, err
    doc = json.loads((ROOT / "surfaces" / f"{axis}.json").read_text())
    doc["plant"]["torque_lag"] = 0.0
    if axis == "roll":
        assert np.median(errors(GainSchedule(doc))) > 0.1
