"""The paper's Table 1 and Table 2 reproduced in simulation, and closed-loop fault recovery."""

import json
from pathlib import Path

import numpy as np
import pytest

from design import reproduce
from design.config import load_axis
from design.experiments import run_case
from design.paper import TABLE2_ENVELOPE
from design.simulate import Faults

ROOT = Path(__file__).resolve().parents[1]


def test_table1_estimates_to_every_printed_digit(table1):
    # Table 1 of the paper (PAPER.md §4)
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
def test_table2_adaptive_meets_envelope_and_beats_fixed(axis):
    # paper §4 summary: every overshoot <= 2 deg and every settling time <= 2.45 s; and never
    # worse than the fixed PID in Table 2's own metrics, overshoot and settling
    cfg = load_axis(axis)
    for case in cfg.cases:
        adaptive, _ = run_case(cfg, case, "adaptive", ROOT / "surfaces")
        fixed, _ = run_case(cfg, case, "fixed", ROOT / "surfaces")
        assert adaptive["finite"]
        assert adaptive["overshoot_deg"] <= TABLE2_ENVELOPE["overshoot_deg"], (case.name, adaptive)
        assert adaptive["settling_s"] <= TABLE2_ENVELOPE["settling_s"], (case.name, adaptive)
        assert adaptive["settling_s"] <= fixed["settling_s"], (case.name, adaptive, fixed)
        assert adaptive["overshoot_deg"] <= fixed["overshoot_deg"], (case.name, adaptive, fixed)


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
