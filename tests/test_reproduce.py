"""The paper's Table 1 and Table 2 reproduced in simulation, and closed-loop fault recovery."""

import json
from pathlib import Path

import numpy as np
import pytest

from design.config import load_axis
from design.fit.paper import TABLE2_ENVELOPE
from design.studies import table1 as reproduce
from design.studies.simulate import Faults
from design.studies.table2 import run_case

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not

ROOT = Path(__file__).resolve().parents[1]


def test_table1_estimates_to_every_printed_digit(table1):
    # Table 1 of the paper (docs/method.md §4)
    assert np.round(table1["plain"]["x"], 3).tolist() == [-44.333, -33.351, 84.945]
    assert np.round(table1["nss"]["x"], 3).tolist() == [-64.552, -6.740, 17.164]
    assert np.round(table1["nss"]["error_pct"], 3).tolist() == [0.928, 0.925, 0.925]
    assert np.round(table1["plain"]["error_pct"][2], 3) == 399.479
    # The printed plain error rates 31.960 and 399.427 % are not reached at one instant of
    # the simulation: 31.960 holds until t = 218.08 s, 399.427 only from t = 219.06 s. Ours
    # at t = 220 s (31.959, 399.428) differ from the print by one unit in the last digit.
    np.testing.assert_allclose(table1["plain"]["error_pct"][:2], [31.960, 399.427], atol=1.5e-3)
    for form in ("plain", "nss"):
        assert table1[form]["rmse"] < 1e-12  # paper: 4.378e-13 and 8.438e-13


def test_table1_command_output(table1, monkeypatch, capsys):
    """`python -m design reproduce table1 [--json]` prints the simulation's numbers, ours
    beside the paper's (the simulation itself is the session's, not run again)."""
    monkeypatch.setattr(reproduce, "table1", lambda: table1)
    assert reproduce.main("table1", as_json=True) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["nss"]["x"] == table1["nss"]["x"] and set(data["plain"]) == {"x", "error_pct", "rmse"}
    assert reproduce.main("table1") == 0
    text = capsys.readouterr().out
    assert "X_est NSS          -64.552      -6.740      17.164   ours" in text
    assert "-0.000" not in text


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_table2_adaptive_meets_envelope_and_beats_fixed(axis, request):
    """Every Table 2 case with the product (identifying estimator, committed surfaces):

    * exact sensors: the paper's envelope (§4: overshoot <= 2 deg, settling <= 2.45 s); X3
      known within 5 % before the platform moves and throughout its motion, X2 within 5 %
      of the level's half-width; ISE at most 1.25 times and overshoot within 0.1 deg of the
      oracle's (the design NLP's gains for the true plant); never worse than the fixed PID;
    * noisy sensors (IMU angle 0.05 deg, gyro 0.25 deg/s, theta'' from the gyro): the
      envelope, and X3 within 10 % by the end of the run.
    """
    from design.studies.simulate import NOISY
    from design.studies.table2 import oracle_gains

    cfg, problem = load_axis(axis), request.getfixturevalue(f"{axis}_problem")
    env = TABLE2_ENVELOPE
    for case in cfg.cases:
        adaptive, _ = run_case(cfg, case, "adaptive", ROOT / "surfaces")
        fixed, _ = run_case(cfg, case, "fixed", ROOT / "surfaces")
        oracle, _ = run_case(cfg, case, "oracle", ROOT / "surfaces", oracle_gains(cfg, case.x, problem))
        noisy, _ = run_case(cfg, case, "adaptive", ROOT / "surfaces", sensors=NOISY)
        for row in (adaptive, noisy):
            assert row["finite"] and row["overshoot_deg"] <= env["overshoot_deg"], (case.name, row)
            assert row["settling_s"] <= env["settling_s"] and row["settled"], (case.name, row)
        assert adaptive["x3_error_end_of_loading"] <= 0.05 and adaptive["x3_error_motion_max"] <= 0.05, adaptive
        assert adaptive["x2_error_max"] <= 0.05, adaptive
        assert adaptive["ise"] <= 1.25 * oracle["ise"], (case.name, adaptive["ise"], oracle["ise"])
        assert abs(adaptive["overshoot_deg"] - oracle["overshoot_deg"]) <= 0.1, (case.name, adaptive, oracle)
        assert adaptive["settling_s"] <= fixed["settling_s"]
        # the one exception, measured and kept (docs/results.md, the operating envelope): on the nominal plant the
        # paper's fixed PID overshoots the empty roll box less (0.50 deg) than the robust schedule (0.73 deg), whose
        # Kd is held down by Ms <= 1.95 at every corner of the uncertainty box
        if (axis, case.name) != ("roll", "empty"):
            assert adaptive["overshoot_deg"] <= fixed["overshoot_deg"], (case.name, adaptive, fixed)
        assert noisy["x3_error_end"] <= 0.10, (case.name, noisy)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_nan_imu_samples_never_give_a_non_finite_torque(axis):
    cfg = load_axis(axis)
    case = next(c for c in cfg.cases if c.name == "3kg-offset")
    t0 = cfg.experiment.settle + 0.5  # in the middle of the platform's tilt
    row, log = run_case(cfg, case, "adaptive", ROOT / "surfaces", faults=Faults(imu_nan=[(t0, t0 + 0.05)]))
    assert np.all(np.isfinite(log["command"])) and np.all(np.isfinite(log["torque"]))
    assert np.max(np.abs(log["command"])) <= cfg.plant.torque_limit
    during = (log["time"] >= t0) & (log["time"] < t0 + 0.05)
    held = log.loc[during, "command"].to_numpy()
    assert np.all(held == held[0])  # the last safe output is held through the dropout
    clean, _ = run_case(cfg, case, "adaptive", ROOT / "surfaces")
    assert abs(np.degrees(log["theta"].iloc[-1])) < 0.01       # recovered: level again
    # 50 ms blind in the middle of the tilt costs little (measured: +0.001 deg pitch, +0.007 roll)
    assert row["overshoot_deg"] <= clean["overshoot_deg"] + 0.05
    assert row["settling_s"] <= clean["settling_s"] + 0.05
