"""The calibration of the plant to the paper's Table 2 (design/studies/calibration.py)."""

import math

import numpy as np
import pytest
from conftest import ROOT, cli

from design.config import load_axis
from design.model.scenario import PlatformProfile
from design.model.variant import PlantVariant
from design.runtime.controller import BatchController
from design.studies import calibration as cal
from design.studies.calibration_result import identifiability, load, plausible, profiles
from design.studies.simulate import EXACT, PlantSetup, simulate_batch

COMMITTED = ROOT / "reports" / "calibration.json"


def test_the_paper_s_gains_read_per_degree_are_180_over_pi_times_per_radian():
    for axis in ("pitch", "roll"):
        rad, deg = cal._schedule(axis, "per_radian", ROOT / "surfaces"), cal._schedule(axis, "per_degree",
                                                                                      ROOT / "surfaces")
        x2, x3 = np.array([0.0, 3.0, -4.0]), np.array(load_axis(axis).grid.x3[:3])
        np.testing.assert_allclose(deg.gains_array(x2, x3), 180 / math.pi * rad.gains_array(x2, x3), rtol=1e-12)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_a_rested_start_is_at_rest_where_its_integrator_leaves_the_box(axis):
    """settle(): with the integrator at the holding torque the box rests level; with it empty, at the angle
    where the P term and gravity hold it (the loading's sag on the slow mode). On a still platform either
    stays where it starts (the fast modes are not excited); a box loaded with the integrator empty and
    simulated sags degrees (the design's runs)."""
    cfg = load_axis(axis)
    x = np.array([c.x for c in cfg.cases], dtype=float).T
    n = x.shape[1]
    sched = cal._schedule(axis, "per_radian", ROOT / "surfaces")
    p = cfg.plant
    variant = PlantVariant(np.full(n, p.torque_lag), np.ones(n), np.full(n, p.damping), np.zeros(n),
                           np.full(n, p.pivot_height), np.zeros(n, int), np.zeros(n), np.zeros(n))
    still = PlatformProfile(0.0, 0.0, 1.0, 0.0)
    setup = PlantSetup.from_config(cfg, x, variant=variant)
    hold = -x[1] / x[2]
    for integral in (None, np.zeros(n), 0.5 * hold):
        ctrl = BatchController(sched, n, cfg.controller.sample_time, estimator="paper")
        theta, torque = ctrl.settle(x, integral)
        i0 = hold if integral is None else integral
        kp = sched.gains_array(x[1], x[2])[0]
        np.testing.assert_allclose(theta, (i0 - hold) / (kp - x[0] / x[2]), atol=1e-15)
        np.testing.assert_allclose(torque, i0 - kp * theta, atol=1e-15)
        log = simulate_batch(setup, ctrl, still, 1.0, cfg.controller.sample_time, sensors=EXACT,
                             state0=np.vstack([theta, np.zeros(n), torque]))
        # the box stays where it starts: level within 0.01 deg when settled; else within 15 % of its sag (at rest
        # the paper's estimator drifts towards the empty box's X and moves the gains: 9 % measured, pitch 3 kg)
        assert np.all(np.abs(log.theta - theta) <= (0.0 if integral is None else 0.15) * np.abs(theta)
                      + np.radians(0.01))
    assert np.degrees(abs(theta[1])) > 1.0   # half the 3 kg offset box's integrator: a sag of degrees
    loaded = simulate_batch(setup, BatchController(sched, n, cfg.controller.sample_time, estimator="paper"), still,
                            1.0, cfg.controller.sample_time, sensors=EXACT)
    assert np.degrees(np.abs(loaded.theta[:, 1]).max()) > 1.0   # the 3 kg offset box, loaded at t = 0


def test_a_trapezoidal_ramp_reaches_its_tilt_at_constant_acceleration():
    tau = np.linspace(0, 1, 20001)
    for blend in (0.05, 0.25, 0.5):
        s, ds, dds = cal.trapezoid(tau, blend)
        assert s[0] == 0 and s[-1] == pytest.approx(1.0, abs=1e-12)
        h = tau[1] - tau[0]
        np.testing.assert_allclose(np.gradient(s, h)[1:-1], ds[1:-1], atol=2e-3 / blend)
        assert ds.max() == pytest.approx(1 / (1 - blend))
        assert set(np.unique(np.round(dds[1:-1] * blend * (1 - blend), 9))) <= {-1.0, 0.0, 1.0}


def test_residuals_are_the_figures_off_the_paper_in_tolerances():
    paper = cal.paper_figures()
    # the paper's Table 2 (Sim & Jin 2022, section 4), pitch's 3 kg offset case: 1.21 deg, 2.11 s
    assert paper["pitch"][1].tolist() == [1.21, 2.11]
    figs = {a: v[None].copy() for a, v in paper.items()}
    assert np.all(cal.residuals(figs) == 0)
    figs["roll"][0, 2, 1] += 0.3   # roll, 5 kg, settling 0.3 s long
    r = cal.residuals(figs)[0]
    assert r[11] == pytest.approx(1.0) and np.count_nonzero(r) == 1


def test_identifiability_names_the_parameters_the_figures_cannot_tell_apart():
    rng = np.random.default_rng(1)
    rows = 2 * len(cal.NAMES)   # more figures than parameters: with Table 2's 12 the rank is at most 12
    jac = rng.normal(size=(rows, len(cal.NAMES)))
    jac[:, 3] = jac[:, 2]   # two parameters with the same effect on every figure
    ident = identifiability(jac, cal.NAMES)
    assert ident["rank"] == len(cal.NAMES) - 1 and ident["parameters"] == len(cal.NAMES)
    weak = ident["weakest_direction"]
    assert abs(weak[cal.NAMES[2]]) == pytest.approx(abs(weak[cal.NAMES[3]]), abs=1e-9)
    assert abs(weak[cal.NAMES[2]]) == pytest.approx(math.sqrt(0.5), abs=1e-9)
    assert ident["unidentified"][cal.NAMES[2]] == pytest.approx(math.sqrt(0.5), abs=1e-9)
    assert ident["unidentified"][cal.NAMES[0]] < 1e-9
    full = identifiability(rng.normal(size=(rows, len(cal.NAMES))), cal.NAMES)
    assert full["rank"] == len(cal.NAMES) and full["condition"] < 1e3
    short = identifiability(rng.normal(size=(12, len(cal.NAMES))), cal.NAMES)   # Table 2's 12 figures
    assert short["rank"] == 12 < short["parameters"] == len(cal.NAMES)
    assert sum(v ** 2 for v in short["unidentified"].values()) == pytest.approx(len(cal.NAMES) - 12)


def test_profiles_and_plausible_set_follow_the_samples():
    lo, hi = cal.bounds()
    rng = np.random.default_rng(2)
    samples = lo + rng.random((4000, len(lo))) * (hi - lo)
    u = (samples - lo) / (hi - lo)
    costs = 100 * (u[:, 0] - 0.35) ** 2 + 0.01 * u[:, 1]   # the ramp pins the cost, the rest barely does
    prof = profiles(samples, costs, cal.NAMES, lo, hi, bins=10)
    ramp = np.array(prof["ramp"]["cost"], dtype=float)
    assert int(np.argmin(ramp)) == 3 and ramp[-1] > 20
    flat = np.array(prof[cal.NAMES[5]]["cost"])
    assert flat.max() - flat.min() < 0.05
    box = plausible(samples, costs, costs.min(), cal.NAMES, margin=1.0)
    assert box["ramp"][1] - box["ramp"][0] < 0.25 * (hi[0] - lo[0])
    assert box[cal.NAMES[5]][1] - box[cal.NAMES[5]][0] > 0.9 * (hi[5] - lo[5])


@pytest.mark.skipif(not COMMITTED.exists(), reason="no committed calibration")
def test_the_committed_calibration_is_what_its_vector_gives():
    """reports/calibration.json's best figures are the paper's controller on its best plant, simulated again,
    and its cost their residuals'."""
    r = load(COMMITTED)
    best = r.hypotheses[r.best]
    figs = cal.figures(cal.Hypothesis.named(r.best), np.array(best["vector"])[None], ROOT / "surfaces", n_jobs=1)
    for a in figs:
        np.testing.assert_allclose(figs[a][0], best["figures"][a], atol=1e-6)
    res = cal.residuals(figs)[0]
    assert res @ res == pytest.approx(best["cost"], rel=1e-6)
    assert r.best == min(r.hypotheses, key=lambda k: r.hypotheses[k]["cost"])
    for name, (lo, hi) in r.plausible.items():
        v = r.vector()[name]
        assert lo - 1e-9 <= v <= hi + 1e-9, name
    # where the boxes rest when the platform starts: the slow mode's sag, from the best plant's rest
    angles = cal.rest_angles(cal.Hypothesis.named(r.best), np.array(best["vector"]), ROOT / "surfaces")
    for a in angles:
        np.testing.assert_allclose(angles[a], r.ours["rest_deg"][a], atol=1e-9)
        assert angles[a][0] == 0.0   # the empty box has no holding torque


@pytest.mark.parametrize("argv, message", [
    (["--samples", "0"], "expected an integer >= 1"),
    (["--rounds", "x"], "expected an integer >= 1"),
    (["--jobs", "0"], "expected a number of workers"),
    (["--out", "/nonexistent-folder/c.json"], "no folder"),
])
def test_calibrate_refuses_bad_arguments_before_any_work(argv, message):
    code, _, err = cli("calibrate", *argv)
    assert code == 2 and message in err and "Traceback" not in err
