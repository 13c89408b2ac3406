"""Faults never produce a bad gain or a partial file: solver failures, kills and signals."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from design.cli import main as cli_main
from design.tuning.problem import TuningProblem

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not

ROOT = Path(__file__).resolve().parents[1]


def _sub(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, f"{old!r} is not in the configuration once"
    return text.replace(old, new)


def _reduced_toml(tmp_path, points=5, model="auto", one_start=False) -> Path:
    """design/axes/pitch.toml on 3 luggage levels (empty, 2 kg, 5 kg), ``points`` X2 values,
    surface ``model`` and all configured starts or the first only: by default the session's
    reduced pitch configuration (conftest.REDUCED)."""
    text = (ROOT / "design" / "axes" / "pitch.toml").read_text()
    if one_start:
        text = _sub(text, "starts = [[3.0, 3.0, 0.6], [6.0, 20.0, 1.0], [1.5, 0.5, 0.3]]", "starts = [[3.0, 3.0, 0.6]]")
    for gain in ("kp", "ki", "kd"):
        text = _sub(text, f'{gain} = "auto"', f'{gain} = "{model}"')
    text = _sub(text, "x3 = [10.32, 9.699, 9.017, 8.190, 7.236, 6.215]", "x3 = [10.32, 9.017, 6.215]")
    text = _sub(text, "x2_halfwidth = [9.5, 9.0, 8.2, 7.2, 6.5, 5.5]", "x2_halfwidth = [9.5, 8.2, 5.5]")
    text = _sub(text, "x2_points = 41", f"x2_points = {points}")
    text = _sub(text, "luggage_mass = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]", "luggage_mass = [0.0, 2.0, 5.0]")
    text = _sub(text, "columns = 11 ", "columns = 3 ")  # the motion limits at u = 0 and the edges (conftest)
    text = _sub(text, "resolution = 0.02 ", "resolution = 0.25 ")
    path = tmp_path / "pitch_small.toml"
    path.write_text(text)
    return path


def test_solver_failure_stops_run_names_point_and_keeps_cache(tmp_path, monkeypatch, capsys):
    """A point that fails from every start (its warm start and the configured one): exit 1
    naming it, no surface, every other point cached; --allow-failures fits without it and
    lists it."""
    cfg = _reduced_toml(tmp_path, points=5, model="auto", one_start=True)
    out, cache = tmp_path / "out", tmp_path / "cache"
    solve_once = TuningProblem._solve_once

    def failing(self, x, start, variant, slots):
        gains, status, its = solve_once(self, x, start, variant, slots)
        return (gains, "Injected_Failure", its) if np.allclose(x[1:], [8.2, 9.017]) else (gains, status, its)

    monkeypatch.setattr(TuningProblem, "_solve_once", failing)
    args = ["surfaces", "--axis", str(cfg), "--out", str(out), "--cache", str(cache), "--backend", "sequential"]
    assert cli_main(args) == 1
    err = capsys.readouterr().err
    assert "X2 = 8.2, X3 = 9.017 (level 1) failed from 2 starts: Injected_Failure, Injected_Failure" in err
    assert not (out / "pitch.json").exists() and not (out / "pitch_points.csv").exists()
    assert len(list(cache.rglob("*.json"))) == 8  # every other point solved is kept (X2 < 0: mirrors)
    assert "X2 = -8.2, X3 = 9.017 (level 1): as its mirror X2 = 8.2" in err
    assert cli_main(args + ["--allow-failures"]) == 0
    err = capsys.readouterr().err
    doc = json.loads((out / "pitch.json").read_text())
    assert doc["failed_points"] == [[1, pytest.approx(x2, rel=1e-12), pytest.approx(9.017, rel=1e-12)]
                                    for x2 in (-8.2, 8.2)]  # the point and its mirror
    assert doc["provenance"]["solver"]["failed"] == 2
    assert "15 points (0 solved now)" in err  # the 8 good points came from the cache, 5 are their mirrors


def _signals_at_their_defaults():
    """In the child before it starts: SIGINT and SIGTERM as a terminal's command has them, whatever
    this process was started with (a background job, `make test &`, is handed SIGINT ignored)."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)


def _start(cfg, out, cache, *extra):
    return subprocess.Popen([sys.executable, "-m", "design", "surfaces", "--axis", str(cfg), "--out", str(out),
                             "--cache", str(cache), *extra], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_signals_at_their_defaults)


def _alive_in_session(sid: int) -> list[str]:
    """Processes of session ``sid`` that are not zombies (Linux /proc)."""
    alive = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":
                alive.append(d)
    return alive


def _none_left(sid: int, timeout: float = 5.0) -> bool:
    """Whether every process of session ``sid`` has exited within ``timeout`` seconds."""
    deadline = time.time() + timeout
    while _alive_in_session(sid) and time.time() < deadline:
        time.sleep(0.05)
    return not _alive_in_session(sid)


# way of stopping: (signal, to the whole process group, exit code, workers); with one worker
# joblib runs the chains in the main process, so there the signal interrupts IPOPT itself
SIGNALS = {"ctrl-c": (signal.SIGINT, True, 130, 2), "sigint-main": (signal.SIGINT, False, 130, 2),
           "sigterm-one-worker": (signal.SIGTERM, False, 143, 1), "sigkill": (signal.SIGKILL, False, -9, 2)}


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """One sweep per way of stopping it, side by side: Ctrl-C (SIGINT to the process group),
    SIGINT or SIGTERM to the main process alone, SIGKILL; each once 2 points are cached.
    Per way: (config, output folder, cache, return code, stderr, processes of the session
    still alive 5 s later)."""
    runs = {}
    for how in SIGNALS:
        tmp = tmp_path_factory.mktemp(how)
        cfg = _reduced_toml(tmp, points=9)  # 15 points to solve (27 with the mirrored ones): time to stop it
        jobs = str(SIGNALS[how][3])
        runs[how] = (cfg, tmp / "out", tmp / "cache", _start(cfg, tmp / "out", tmp / "cache", "--jobs", jobs))
    pending = dict(runs)
    while pending:  # each run is stopped as soon as it has cached 2 points, however long that takes (a
        for how, (cfg, out, cache, proc) in list(pending.items()):  # busy machine); 13 are left then
            if len(list(cache.rglob("*.json"))) >= 2:
                signum, group, *_ = SIGNALS[how]
                (os.killpg if group else os.kill)(proc.pid, signum)
                del pending[how]
            else:
                assert proc.poll() is None, f"{how}: the sweep ended before 2 points were cached: {proc.stderr.read()}"
        time.sleep(0.02)
    results = {}
    for how, (cfg, out, cache, proc) in runs.items():
        proc.wait(timeout=600)
        results[how] = (cfg, out, cache, proc.returncode, proc.stderr.read(), not _none_left(proc.pid))
    return results


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="process accounting through /proc")
@pytest.mark.parametrize("how", sorted(SIGNALS))
def test_interrupted_sweep_stops_cleanly(interrupted, how):
    """Ctrl-C, SIGINT or SIGTERM: the workers stop, one line, exit 128 + signal, no
    traceback, nothing left running, no partial file. After SIGKILL of the main process its
    workers end by themselves."""
    cfg, out, cache, code, err, left = interrupted[how]
    assert code == SIGNALS[how][2], err
    assert not left
    done = len(list(cache.rglob("*.json")))
    assert 2 <= done < 15  # 3 rows of 9: the middle and the 4 points X2 > 0 solved, X2 < 0 mirrored
    for f in cache.rglob("*.json"):
        json.loads(f.read_text())  # every cached point is complete
    if how != "sigkill":
        assert "Traceback" not in err
        last = err.strip().splitlines()[-1]
        assert last.startswith("interrupted after ") and last.endswith(" of 15 points; they are cached, run again "
                                                                       "to resume"), err
    assert not (out / "pitch.json").exists() and not (out / "pitch_points.csv").exists()


# the long commands besides the sweep: each stopped once its pool's workers run (work left: minutes)
LONG_COMMANDS = {"montecarlo": ["montecarlo", "--axis", "pitch", "--runs", "4", "--out", "{tmp}/montecarlo.json"],
                 "coupled": ["coupled", "--runs", "2", "--out", "{tmp}/coupled.json"],
                 "report": ["report", "--axis", "pitch", "--out", "{tmp}", "--jobs", "2"]}


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="process accounting through /proc")
@pytest.mark.parametrize("command, how", [("montecarlo", "ctrl-c"), ("coupled", "sigterm"), ("report", "ctrl-c"),
                                          ("report", "sigterm")])  # every command, every signal, the report's
def test_long_commands_stop_cleanly(tmp_path, command, how):       # own validation sweep both
    """Ctrl-C (SIGINT to the group) or SIGTERM to the main process while the pool works: one
    line, exit 130 / 143, no traceback or leak warning, no process left, no output written.
    The signal is sent once the workers exist (the command is running), whatever the speed."""
    argv = [a.replace("{tmp}", str(tmp_path)) for a in LONG_COMMANDS[command]]
    proc = subprocess.Popen([sys.executable, "-m", "design", *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_signals_at_their_defaults, env={**os.environ, "PYTHONWARNINGS": "default"})
    while len(_alive_in_session(proc.pid)) < 3:  # the main process and at least two workers
        assert proc.poll() is None, f"{command} ended before its workers started: {proc.stderr.read()}"
        time.sleep(0.05)
    time.sleep(0.5)  # the workers have a task
    if how == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, signal.SIGTERM)
    proc.wait(timeout=600)
    err = proc.stderr.read()
    assert proc.returncode == {"ctrl-c": 130, "sigterm": 143}[how], err
    assert _none_left(proc.pid, timeout=10)
    assert "Traceback" not in err and "leaked" not in err and "Warning" not in err, err
    last = err.strip().splitlines()[-1]
    name = {"ctrl-c": "SIGINT", "sigterm": "SIGTERM"}[how]
    assert last == f"stopped by {name}: outputs not finished are not written" \
        or (last.startswith("interrupted after ") and "points" in last), err  # the validation sweep's own line
    assert not [p for p in tmp_path.rglob("*") if p.is_file()], "an output was written"


def test_interrupted_sweep_resumes(interrupted):
    cfg, out, cache, *_ = interrupted["ctrl-c"]
    done = len(list(cache.rglob("*.json")))
    run = subprocess.run([sys.executable, "-m", "design", "surfaces", "--axis", str(cfg), "--out", str(out),
                          "--cache", str(cache)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    assert f"27 points ({15 - done} solved now)" in run.stderr
    json.loads((out / "pitch.json").read_text())


def test_cold_run_is_identical_to_the_cached_one_but_for_timing(tmp_path, reduced_run):
    """A cold run from the command line (no cache, its own workers) gives the same JSON bytes
    and the same point table (solve times are not in it) as the session's cached two-axis run."""
    cfg = _reduced_toml(tmp_path)
    out = tmp_path / "out"
    assert cli_main(["surfaces", "--axis", str(cfg), "--out", str(out), "--no-cache"]) == 0
    assert (out / "pitch.json").read_bytes() == (reduced_run[0] / "pitch.json").read_bytes()
    a, b = (pd.read_csv(o / "pitch_points.csv", keep_default_na=False) for o in (out, reduced_run[0]))
    assert list(a.columns) == list(b.columns)
    differ = [c for c in a.columns if not a[c].equals(b[c])]
    assert differ == [] and "seconds" not in a.columns, differ
