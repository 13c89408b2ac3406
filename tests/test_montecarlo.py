"""The Monte Carlo of the whole chain: its draws, its batches, its summary, and the committed
study (reports/montecarlo.json) against the criteria the release depends on."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from design.config import load_axis
from design.fit.paper import TABLE2_ENVELOPE
from design.model import luggage
from design.model.scenario import PlatformProfile
from design.studies import montecarlo
from design.studies.signoff import OVERSHOOT_GAP_DEG, SETTLE_LIMIT_S, X3_ERROR_LIMITS

ROOT = Path(__file__).resolve().parents[1]


def test_draws_are_seeded_and_inside_the_domain():
    cfg = load_axis("roll")
    a, b = luggage.draw_luggage(cfg, 50, 3), luggage.draw_luggage(cfg, 50, 3)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, luggage.draw_luggage(cfg, 50, 4).x)
    mc, domain = cfg.montecarlo, cfg.grid.domain
    assert np.all((a.mass >= mc.mass[0]) & (a.mass <= mc.mass[1]))
    for x2, x3 in a.x[1:].T:
        assert (x2, x3) == domain.clamp(x2, x3)[:2]  # every box is inside the scheduler's domain
    # the grid's own boxes: a grid level's mass gives that level's X3, its X1 with the level's depth
    level = 2
    x = luggage.boxes(cfg, cfg.physical.luggage_mass[level], cfg.physical.luggage_cg_depth, 0.5)[:, 0]
    np.testing.assert_allclose(x[[0, 2]], cfg.point(level, 0.0)[[0, 2]], rtol=1e-12)
    assert x[1] == pytest.approx(-0.5 * cfg.grid.x2_halfwidth[level], rel=1e-12)


@pytest.mark.slow
def test_a_batch_gives_each_variant_its_figures(monkeypatch):
    """The three controllers on two boxes over a short platform test; the same twice."""
    cfg = load_axis("pitch")
    short = PlatformProfile(np.radians(20.0), start=1.0, ramp=0.5, hold=0.2)
    monkeypatch.setattr(montecarlo, "_profile", lambda cfg, scenario: (short, short.end + 0.5))
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    d = luggage.draw_luggage(cfg, 2, 1)
    gains = np.array([[4.0, 4.0], [5.0, 5.0], [1.2, 1.2]])
    runs = {v: montecarlo._simulate(cfg, doc, "table2", "noisy", v, d.x, gains, [0, 1], 5)
            for v in ("adaptive", "true-x", "oracle")}
    assert runs["adaptive"] == montecarlo._simulate(cfg, doc, "table2", "noisy", "adaptive", d.x, gains, [0, 1], 5)
    for r in runs.values():
        assert len(r["overshoot_deg"]) == len(r["settling_s"]) == 2
        assert all(np.isfinite(r["ise"])) and max(r["max_torque"]) <= cfg.plant.torque_limit
    assert runs["oracle"]["overshoot_deg"] != runs["true-x"]["overshoot_deg"]


def test_summary_reads_the_per_run_figures():
    n = 100
    ovs = np.linspace(0.5, 2.5, n)  # 25 of 100 above the 2 deg envelope
    run = {"overshoot_deg": ovs, "settling_s": np.full(n, 1.0), "ise": np.full(n, 2.0),
           "x3_error_end": np.linspace(-0.1, 0.1, n), "x3_error_end_of_loading": np.zeros(n),
           "x3_error_end_of_motion": np.zeros(n)}
    per_run = {f"{s}/{sensors}/{v}": run for s in ("table2", "stairs") for sensors in ("exact", "noisy")
               for v in ("adaptive", "true-x")}
    per_run["table2/exact/oracle"] = {**run, "ise": np.full(n, 1.0)}
    per_run.update({f"load-change/{sensors}/adaptive": {"x3_settle_s": np.linspace(0, 1, n), "x3_settled": np.ones(n)}
                    for sensors in ("exact", "noisy")})
    s = montecarlo.summary(per_run)
    assert s["table2/exact"]["inside_envelope"] == pytest.approx(np.mean(ovs <= TABLE2_ENVELOPE["overshoot_deg"]))
    assert s["table2/exact"]["overshoot_p95_deg"] == pytest.approx(np.percentile(ovs, 95))
    assert s["table2/exact"]["ise_over_oracle_max"] == 2.0 and s["table2/noisy"].get("ise_over_oracle_max") is None
    assert s["stairs/noisy"]["x3_error_end_median"] == pytest.approx(0.05, abs=0.002)
    assert s["load-change/exact"]["x3_settle_max_s"] == 1.0


@pytest.fixture(scope="module")
def committed():
    return json.loads((ROOT / "reports" / "montecarlo.json").read_text())


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_committed_study_meets_the_release_criteria(committed, axis):
    """reports/montecarlo.json, made from the committed surfaces: >= 200 boxes; on the Table 2
    test every box inside the envelope with exact and with noisy sensors, the end's X3 error
    P95 <= 10 % (exact) and <= 20 % (noisy), P95 overshoot within 0.2 deg of the same boxes'
    with the true X; a load change found within 5 % in at most 2 s (exact sensors) on every box that climbs
    at the configured step frequency. A box the stair limits slow climbs with less rocking to identify the
    change by (the excitation falls with the square of the frequency): those boxes take longer (measured:
    pitch 1 of 37 slowed boxes 8.5 s, roll 2 of 87 4.4 s, exact), and the sign-off's row scores all boxes
    and fails there; here they must at least stay finite and be counted."""
    a = committed["axes"][axis]
    surfaces = (ROOT / "surfaces" / f"{axis}.json").read_bytes()
    assert a["surfaces_sha256"] == hashlib.sha256(surfaces).hexdigest(), "the study is older than the surfaces"
    assert a["runs"] >= 200
    s = a["summary"]
    for sensors, x3_p95 in X3_ERROR_LIMITS.items():
        t2 = s[f"table2/{sensors}"]
        assert t2["inside_envelope"] == 1.0, (sensors, t2)
        assert t2["x3_error_end_p95"] <= x3_p95, (sensors, t2)
        assert abs(t2["overshoot_p95_deg"] - t2["overshoot_p95_true_x_deg"]) <= OVERSHOOT_GAP_DEG, (sensors, t2)
        assert s[f"stairs/{sensors}"]["x3_error_end_p95"] <= x3_p95
    lc = a["per_run"]["load-change/exact/adaptive"]
    f, settle = np.asarray(lc["step_frequency_hz"]), np.asarray(lc["x3_settle_s"])
    full = f == load_axis(axis).stairs.frequency
    assert full.mean() >= 0.5 and settle[full].max() <= SETTLE_LIMIT_S
    assert np.all(np.asarray(lc["x3_settled"])[full]) and np.all(np.isfinite(settle))
    assert s["load-change/exact"]["x3_settle_max_s"] == pytest.approx(settle.max())
    per_run = a["per_run"]["table2/exact/adaptive"]
    assert max(per_run["overshoot_deg"]) == pytest.approx(s["table2/exact"]["overshoot_max_deg"])


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_committed_uncertainty_study_keeps_the_envelope_at_the_exported_limits(committed, axis):
    """The uncertainty Monte Carlo (random gimbals and motions, the robot at or below the exported
    motion limit): every box inside the envelope, exact and noisy; the robot moved at least as slowly
    as the limit read off the true X says (true-x runs: exactly max(requested, limit)); the limit check
    at random boxes: inside at every case at the limit, and 10 % faster outside for most boxes."""
    from design.runtime import GainSchedule

    a = committed["axes"][axis]
    schedule = GainSchedule.load(ROOT / "surfaces" / f"{axis}.json")
    x = np.array(a["draws"]["x"]).T
    for sensors in ("exact", "noisy"):
        assert a["summary"][f"uncertain/{sensors}"]["inside_envelope"] == 1.0, a["summary"][f"uncertain/{sensors}"]
        true_x = a["per_run"][f"uncertain/{sensors}/true-x"]
        limit = schedule.motion_limit_array(x[1], x[2])
        # no safe motion (inf): refused, and moved at the slowest ramp all the same to show what that does
        assert np.array_equal(np.isinf(limit), np.array(true_x["refused"]))
        limit = np.where(np.isinf(limit), schedule.motion_limits.slowest, limit)
        expected = np.maximum(true_x["requested_ramp_s"], limit)
        # the committed figures and draws carry 9 significant digits (design.atomic.STUDY_DIGITS): the ramp to
        # 5e-9, and the limit evaluated at X rounded so moves by its slope times that (2e-8 measured)
        np.testing.assert_allclose(true_x["ramp_s"], expected, rtol=1e-7)
        adaptive = a["per_run"][f"uncertain/{sensors}/adaptive"]
        assert np.all(np.array(adaptive["ramp_s"]) >= np.array(adaptive["requested_ramp_s"]))
    check = a["limit_check"]
    assert check["boxes"] >= 20 and check["summary"]["inside_share"] == 1.0
    assert check["summary"]["faster_outside_share"] > 0.5


def test_boxes_outside_the_domain_leave_it_and_stay_holdable():
    """The Monte Carlo's boxes beyond the design: every one below the lowest X3 level (heavier
    luggage), some beyond the X2 edge, each held by the motor within 90 % of its torque limit."""
    for axis in ("pitch", "roll"):
        cfg = load_axis(axis)
        d = luggage.outside_luggage(cfg, 200, 20221012)
        np.testing.assert_array_equal(d.x, luggage.outside_luggage(cfg, 200, 20221012).x)
        x2, x3 = d.x[1], d.x[2]
        domain = cfg.grid.domain
        assert np.all(x3 < min(cfg.grid.x3))
        beyond = [abs(a) > domain.halfwidth(min(cfg.grid.x3)) for a in x2]
        assert 0.05 < np.mean(beyond) < 0.5
        assert np.max(np.abs(x2 / x3)) <= 0.9 * cfg.plant.torque_limit * (1 + 1e-12)
        # a draw inside the levels' masses is the in-domain boxes' model: the extrapolation starts at the top level
        top = luggage.boxes(cfg, max(cfg.physical.luggage_mass), 0.069, 0.0)[2, 0]
        assert top == pytest.approx(min(cfg.grid.x3), rel=1e-12)


def test_coloured_noise_keeps_its_sigma_and_is_correlated_over_its_time():
    """COLOURED: the white noise's sigma (first-order Gauss-Markov, stationary from the first
    sample), correlation exp(-1/20) from one sample to the next, plus its biases; the white sets
    unchanged (no bias, uncorrelated)."""
    from design.studies.simulate import COLOURED, NOISY

    th, om = COLOURED.noise(40_000, 7, (0, 1, 2))
    w_th, _ = NOISY.noise(40_000, 7, (0, 1, 2))
    for j in range(3):
        c = th[:, j] - COLOURED.bias_theta
        assert np.std(c) == pytest.approx(NOISY.noise_theta, rel=0.1)
        assert np.corrcoef(c[1:], c[:-1])[0, 1] == pytest.approx(np.exp(-1 / 20), abs=0.01)
        assert abs(np.corrcoef(w_th[1:, j], w_th[:-1, j])[0, 1]) < 0.02
    assert np.mean(om - COLOURED.bias_omega) == pytest.approx(0.0, abs=3 * NOISY.noise_omega / np.sqrt(40_000 / 40))
    np.testing.assert_array_equal(w_th, NOISY.noise(40_000, 7, (0, 1, 2))[0])


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_committed_study_has_the_runs_beyond_the_main_grid(committed, axis):
    """Coloured noise and boxes outside the domain, both scenarios: finite, within the torque
    limit; the figures the sign-off reads are there."""
    s = committed["axes"][axis]["summary"]
    limit = load_axis(axis).plant.torque_limit
    for name in ("table2/coloured", "stairs/coloured", "outside-table2/noisy", "outside-stairs/noisy"):
        assert s[name]["finite"] and s[name]["max_torque"] <= limit * (1 + 1e-9), name
        assert 0 <= s[name]["x3_error_end_p95"] < 1, name
    assert 0 <= s["outside-table2/noisy"]["inside_envelope"] <= 1
    assert len(committed["axes"][axis]["draws"]["outside"]["x"]) == committed["axes"][axis]["runs"]
