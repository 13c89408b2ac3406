"""Bad input gets a clear error; faults never produce a bad gain, a NaN torque or a partial file."""

import copy
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from design.runtime import GainSchedule, SurfaceFileError

ROOT = Path(__file__).resolve().parents[1]
GOOD = json.loads((ROOT / "surfaces" / "pitch.json").read_text())


def _mutations():
    def m(f):
        doc = copy.deepcopy(GOOD)
        f(doc)
        return doc

    return [
        ("schema", m(lambda d: d.update(schema="gimbal-gain-surface/2"))),
        ("gains.kp.model", m(lambda d: d["gains"]["kp"].pop("model"))),
        ("gains.ki.model", m(lambda d: d["gains"]["ki"].update(model="spline"))),
        ("gains.kd.terms", m(lambda d: d["gains"]["kd"]["terms"].pop())),
        ("gains.kd.terms", m(lambda d: d["gains"]["kd"]["terms"][3].__setitem__(0, 7))),
        ("gains.kp.terms[2]", m(lambda d: d["gains"]["kp"]["terms"][2].__setitem__(2, "0.5"))),
        ("gains.kp.terms[0]", m(lambda d: d["gains"]["kp"]["terms"][0].__setitem__(2, math.nan))),
        ("gains.ki.x.std", m(lambda d: d["gains"]["ki"]["x"].update(std=0.0))),
        ("gains.ki.y.std", m(lambda d: d["gains"]["ki"]["y"].update(std=-1.4))),
        ("domain.x3", m(lambda d: d["domain"].update(x3=d["domain"]["x3"][::-1]))),
        ("domain.x2_halfwidth", m(lambda d: d["domain"]["x2_halfwidth"].pop())),
        ("gains.kx", m(lambda d: d["gains"].update(kx={"fixed": 1.0}))),
        ("plant.torque_limit", m(lambda d: d["plant"].update(torque_limit=0.0))),
    ]


@pytest.mark.parametrize("field, doc", _mutations(), ids=[f for f, _ in _mutations()])
def test_bad_surface_file_names_file_and_field(tmp_path, field, doc):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))  # NaN is written as the JSON extension NaN
    with pytest.raises(SurfaceFileError) as info:
        GainSchedule.load(path)
    assert isinstance(info.value, ValueError)
    assert str(path) in str(info.value) and field in str(info.value), str(info.value)


def test_not_json(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"schema": "gimbal-gain-surface/1", ')
    with pytest.raises(SurfaceFileError, match="broken.json: not JSON"):
        GainSchedule.load(path)


def test_check_command(tmp_path):
    bad = tmp_path / "bad.json"
    doc = copy.deepcopy(GOOD)
    doc["gains"]["ki"]["x"]["std"] = 0
    doc["domain"]["x3"] = doc["domain"]["x3"][::-1]
    bad.write_text(json.dumps(doc))
    good = [str(ROOT / "surfaces" / p) for p in ("pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json")]
    ok = subprocess.run([sys.executable, "-m", "design", "check", *good], capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0 and ok.stdout == "" and ok.stderr == ""
    run = subprocess.run([sys.executable, "-m", "design", "check", good[0], str(bad)], capture_output=True, text=True,
                         cwd=ROOT)
    assert run.returncode == 2
    lines = run.stdout.strip().splitlines()
    assert len(lines) == 2, lines
    assert all(line.startswith(f"{bad}: ") for line in lines)
    assert any("gains.ki.x.std" in line for line in lines) and any("domain.x3" in line for line in lines)
    assert "Traceback" not in run.stderr


# --------------------------------------------------------------------------------------
# Solver faults, interruption, determinism (on a reduced pitch grid: 3 levels x 5 points)

def _reduced_toml(tmp_path, points=5) -> Path:
    text = (ROOT / "design" / "axes" / "pitch.toml").read_text()
    text = text.replace("x3 = [10.32, 9.699, 9.017, 8.190, 7.236, 6.215]", "x3 = [10.32, 8.190, 6.215]")
    text = text.replace("x2_halfwidth = [9.5, 9.0, 8.2, 7.2, 6.5, 5.5]", "x2_halfwidth = [9.5, 7.2, 5.5]")
    text = text.replace("x2_points = 41", f"x2_points = {points}")
    text = text.replace("luggage_mass = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]", "luggage_mass = [0.0, 3.0, 5.0]")
    path = tmp_path / "pitch_small.toml"
    path.write_text(text)
    return path


def _surfaces(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "design", "surfaces", *map(str, args)], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout)


def test_injected_solver_failure_stops_run_and_keeps_cache(tmp_path):
    cfg = _reduced_toml(tmp_path)
    out, cache = tmp_path / "out", tmp_path / "cache"
    run = _surfaces("--axis", cfg, "--out", out, "--cache", cache, "--inject-failure", "pitch:1:3")
    assert run.returncode == 1, run.stderr
    assert "X2 = 3.6, X3 = 8.19 (level 1) failed from 4 starts" in run.stderr  # warm start + 3 configured
    assert "Traceback" not in run.stderr
    assert not (out / "pitch.json").exists() and not (out / "pitch_points.csv").exists()
    assert len(list(cache.rglob("*.json"))) == 14  # every other point is kept
    run = _surfaces("--axis", cfg, "--out", out, "--cache", cache, "--inject-failure", "pitch:1:3", "--allow-failures")
    assert run.returncode == 0, run.stderr
    doc = json.loads((out / "pitch.json").read_text())
    assert len(doc["failed_points"]) == 1
    assert doc["failed_points"][0] == pytest.approx([1, 3.6, 8.19], rel=1e-12)
    assert doc["provenance"]["solver"]["failed"] == 1
    assert "0 solved now" in run.stderr  # the 14 good points came from the cache


def test_killed_sweep_leaves_no_partial_file_and_resumes(tmp_path):
    cfg = _reduced_toml(tmp_path, points=9)
    out, cache = tmp_path / "out", tmp_path / "cache"
    proc = subprocess.Popen([sys.executable, "-m", "design", "surfaces", "--axis", str(cfg), "--out", str(out),
                             "--cache", str(cache), "--jobs", "1"], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(cache.rglob("L*.json"))) < 5:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(cache.rglob("L*.json")))
    assert 5 <= done < 27
    for f in cache.rglob("L*.json"):
        json.loads(f.read_text())  # every cached point is complete
    assert not (out / "pitch.json").exists() and not (out / "pitch_points.csv").exists()
    run = _surfaces("--axis", cfg, "--out", out, "--cache", cache)
    assert run.returncode == 0, run.stderr
    assert f"27 points ({27 - done} solved now)" in run.stderr
    json.loads((out / "pitch.json").read_text())


def test_two_cold_runs_identical_but_for_timing(tmp_path):
    cfg = _reduced_toml(tmp_path)
    outs = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        run = _surfaces("--axis", cfg, "--out", out, "--no-cache")
        assert run.returncode == 0, run.stderr
        outs.append(out)
    assert (outs[0] / "pitch.json").read_bytes() == (outs[1] / "pitch.json").read_bytes()
    import pandas as pd

    a, b = (pd.read_csv(o / "pitch_points.csv", keep_default_na=False) for o in outs)
    assert list(a.columns) == list(b.columns)
    differ = [c for c in a.columns if not a[c].equals(b[c])]
    assert set(differ) <= {"seconds"}, differ
