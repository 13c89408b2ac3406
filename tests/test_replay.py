"""Sensor logs replayed through the Python and the C runtime: the committed example logs, the
log a simulation writes, and logs with gaps, missing columns and wrong units."""

import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, cli

from design import stages
from design.config import load_axis
from design.firmware.replay import COMMAND_TOLERANCE, LogError, read_log, replay, simulated_log, summary, write_log
from design.runtime import GainSchedule

pytestmark = pytest.mark.slow  # C builds and 19000-sample replays: make test runs it, make test-fast does not

LOGS = {axis: ROOT / "examples" / "logs" / f"{axis}_stairs_3kg.csv" for axis in ("pitch", "roll")}
SAMPLES = 19000
"""The stair run's 19 s at 1 kHz."""


@pytest.mark.parametrize("axis", sorted(LOGS))
def test_committed_log_replays_equal_in_python_and_c_and_to_its_simulation(axis, tmp_path):
    """The example log (the stair profile, Table 2's 3 kg box, a robot's noisy sensors) through
    `python -m design replay`: Python and C equal at every sample (difference 0 in double) and
    equal to the commands of the simulation that wrote it; the CSV and the plot written."""
    run = subprocess.run([sys.executable, "-m", "design", "replay", str(LOGS[axis]), "--surfaces",
                          f"surfaces/{axis}.json", "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"Python and C equal at every one of the {SAMPLES} samples" in run.stdout, run.stdout
    assert "equals the recorded command at every sample given (largest difference" in run.stdout, run.stdout
    import pandas as pd

    table = pd.read_csv(tmp_path / f"{axis}_stairs_3kg_replay.csv")
    assert len(table) == SAMPLES and not table["differ"].any()
    # the simulation's commands again, to the last bits a machine or a regeneration within
    # design.stages.TOLERANCE moves them (replay.COMMAND_TOLERANCE)
    assert np.abs(table["torque_python"] - table["command"]).max() <= COMMAND_TOLERANCE
    assert (tmp_path / f"{axis}_stairs_3kg_replay.png").stat().st_size > 10_000
    x3_true = load_axis(axis).cases[1].x[2]  # the box identified: X3 within 5 % at the end of the run
    assert abs(table["x3_f_python"].iloc[-1] / x3_true - 1) < 0.05


def test_committed_log_is_what_the_simulation_writes_today(tmp_path, monkeypatch):
    """The pitch example is the simulation's own log (make surfaces regenerates it), to the tolerance
    within which Make keeps a regenerated output's committed bytes (design.stages.TOLERANCE: the last
    bits of floating point differ between machines, 1.5e-17 rad seen)."""
    cfg = load_axis("pitch")
    monkeypatch.chdir(ROOT)   # the log names its surfaces as make's command does
    columns, comment, _ = simulated_log(cfg, "surfaces/pitch.json", "3kg-offset", "stairs", "noisy", 0)
    write_log(tmp_path / "today.csv", columns, comment)
    committed, today = LOGS["pitch"].read_bytes(), (tmp_path / "today.csv").read_bytes()
    assert stages.difference("log.csv", committed, today) is None
    log = read_log(LOGS["pitch"])
    assert sorted(log.columns) == sorted(columns)
    theta = columns["theta"].copy()
    theta[1234] += 1e-4   # a change a sensor resolves (0.006 deg) is not the committed log
    write_log(tmp_path / "changed.csv", {**columns, "theta": theta}, comment)
    assert stages.difference("log.csv", committed, (tmp_path / "changed.csv").read_bytes()) is not None


def _short_log(tmp_path, name="log.csv", n=3000, **changes):
    """The first ``n`` samples of the pitch example, columns changed or dropped (None)."""
    log = read_log(LOGS["pitch"])
    cols = {k: v[:n].copy() for k, v in log.columns.items()}
    for k, v in changes.items():
        if v is None:
            cols.pop(k)
        else:
            cols[k] = v
    path = tmp_path / name
    write_log(path, cols)
    return path


def test_gaps_and_missing_optional_columns_are_not_given(tmp_path):
    """NaN gaps in theta (a lost IMU), an empty alpha stretch and no alpha column at all: the
    runtimes hold or integrate as their contract says, never a non-finite torque, and still
    equal to the bit."""
    log = read_log(LOGS["pitch"])
    theta = log.columns["theta"][:3000].copy()
    theta[1000:1050] = math.nan
    alpha = log.columns["alpha"][:3000].copy()
    alpha[2000:2400] = math.nan
    schedule = GainSchedule.load(ROOT / "surfaces" / "pitch.json")
    results = {name: replay(read_log(_short_log(tmp_path, f"{name}.csv", **changes)), schedule)
               for name, changes in (("gaps", {"theta": theta, "alpha": alpha}), ("no_alpha", {"alpha": None}))}
    for name, result in results.items():
        assert not result["differ"].any(), (name, summary(result)[0])
        assert np.all(np.isfinite(result["torque_c"])), name
    assert results["gaps"]["held_samples_python"].max() == 50  # the 50 lost IMU samples held the command


@pytest.mark.parametrize("edit, says", [
    (lambda t: t.replace("theta [rad]", "theta [deg]", 1), "column 'theta [deg]': its unit must be given as "
                                                           "'theta [rad]'"),
    (lambda t: t.replace("theta [rad],", "", 1), "no column 'theta' (required: time, theta, theta_dot, alpha_dot)"),
    (lambda t: t.replace("alpha_dot [rad/s]", "beta [rad/s]", 1), "'beta [rad/s]': not a column of the log format"),
    (lambda t: t.replace("theta_dot [rad/s],", "", 1).replace("time [s],", "time [s],theta_dot,", 1),
     "column 'theta_dot': its unit must be given"),
    (lambda t: t.replace("\n0.002,", "\n0.0025,", 1), "line 4, column 'time': 0.0025 s after 0.001 s, not one period"),
    (lambda t: t.replace("\n0.001,", "\n0.001,abc", 1), "is not a number"),
    (lambda t: t.replace("\n0.001,", "\n0.001," + "x" * 200000, 1), "'" + "x" * 40 + "' is not a number"),  # > csv's
    (lambda t: t.replace("\n0.001,", "\n0.001,1_0", 1), "line 3, column 'theta': '1_0"),   # Python's float() takes 1_0
    (lambda t: t.replace("\n0.001,", "\n0.001,\u0661", 1), "is not a number"),            # an Arabic-Indic one
])
def test_a_log_that_cannot_be_replayed_is_refused_in_one_line(tmp_path, edit, says):
    path = _short_log(tmp_path, n=50)
    path.write_text(edit(path.read_text()))
    with pytest.raises(LogError) as info:
        read_log(path)
    assert says in str(info.value), str(info.value)
    code, _, err = cli("replay", path, "--surfaces", ROOT / "surfaces" / "pitch.json", "--out", tmp_path / "out")
    assert code == 2 and err.strip().splitlines() == [f"error: {info.value}"], err
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


@pytest.mark.parametrize("tolerance", ["-1e-9", "nan", "inf", "tiny"])
def test_replay_refuses_a_tolerance_that_is_not_a_finite_number_from_0(tolerance, tmp_path):
    code, out, err = cli("replay", LOGS["pitch"], "--surfaces", ROOT / "surfaces" / "pitch.json",
                         f"--tolerance={tolerance}", "--out", tmp_path)
    assert code == 2 and f"--tolerance: expected a finite number >= 0, got '{tolerance}'" in err, err


def test_replay_names_the_sample_where_the_runtime_leaves_the_recording(tmp_path):
    """A recorded command changed at one sample: the replay names that sample, exit 1."""
    log = read_log(LOGS["pitch"])
    command = log.columns["command"][:500].copy()
    command[321] += 1e-3
    path = _short_log(tmp_path, n=500, command=command)
    code, out, err = cli("replay", path, "--surfaces", ROOT / "surfaces" / "pitch.json", "--out", tmp_path / "out")
    assert code == 1, out + err
    assert ("differs from the recorded command at 1 samples (by more than 1e-09 N m), first at sample 321 "
            "(t = 0.321 s)") in out, out
    assert "Python and C equal at every one of the 500 samples" in out


def test_a_log_timed_in_unix_epoch_seconds_replays(tmp_path):
    """A clock in epoch seconds at 1 kHz: its steps jitter by the last place of a double at 1.7e9 s
    (0.24 us), finer than the period's rounding allows, and the log is read."""
    log = read_log(LOGS["pitch"])
    path = _short_log(tmp_path, n=1000, time=1.7e9 + log.columns["time"][:1000])
    assert read_log(path).sample_time == pytest.approx(1e-3, rel=1e-6)
    code, out, err = cli("replay", path, "--surfaces", ROOT / "surfaces" / "pitch.json", "--out", tmp_path / "out")
    assert code == 0, out + err


def test_a_log_run_through_other_surfaces_is_told_by_its_gains(tmp_path):
    """A pitch log with its gains but no command, replayed through roll's surfaces: the gains differ
    from the recorded ones, exit 1, the first sample named."""
    path = _short_log(tmp_path, n=1000, command=None)
    code, out, err = cli("replay", path, "--surfaces", ROOT / "surfaces" / "roll.json", "--out", tmp_path / "out")
    assert code == 1, out + err
    assert "the runtime's kp differs from the recorded one at 1000 samples, first at sample 0" in out, out
    assert "np.float64" not in out and "the log's head names" not in out   # this log's head names none
    head = tmp_path / "named.csv"
    head.write_text("# surfaces: surfaces/pitch.json\n" + path.read_text())
    code, out, _ = cli("replay", head, "--surfaces", ROOT / "surfaces" / "roll.json", "--out", tmp_path / "out")
    assert code == 1 and "the log's head names the surfaces it ran: surfaces/pitch.json" in out, out
    code, out, _ = cli("replay", path, "--surfaces", ROOT / "surfaces" / "pitch.json", "--out", tmp_path / "out")
    assert code == 0 and "differs" not in out, out


def test_replay_without_a_c_compiler_says_so_in_one_line(tmp_path, monkeypatch):
    from design.firmware import driver

    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(driver, "_library", driver._library.__wrapped__)   # none built before in this process
    code, _, err = cli("replay", _short_log(tmp_path, n=100), "--surfaces", ROOT / "surfaces" / "pitch.json",
                       "--out", tmp_path / "out")
    assert code == 1 and len(err.strip().splitlines()) == 1 and "no C compiler" in err, err
