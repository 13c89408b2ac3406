"""The coupled gimbal's equations of motion (design.model.coupled, derived here from a Lagrangian)
against MuJoCo's, an engine no one here wrote, built from the same bodies (design.model.mujoco_gimbal)."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra '.[sim]' (make test installs it)")

from design.config import load_axis  # noqa: E402
from design.config.coupled import load_coupled  # noqa: E402
from design.model.bodies import montecarlo_boxes, table2_boxes  # noqa: E402
from design.model.coupled import coupled_plant  # noqa: E402
from design.model.mujoco_gimbal import MujocoGimbal, gimbal_mjcf  # noqa: E402

RELATIVE = 1e-9
"""The issue's agreement: relative to the largest entry of the row block compared."""


def _boxes():
    cc, pitch, roll = load_coupled(), load_axis("pitch"), load_axis("roll")
    mc = montecarlo_boxes(cc, pitch, roll, 40, 4)
    # MuJoCo takes real rigid bodies only: not the draws whose moments are no body's, nor the flat
    # plates (height spread cut to the limit: a moment on the triangle inequality's edge)
    keep = [j for j in range(mc.n) if mc.physical[j] and not mc.height_cut[j]]
    assert len(keep) >= 25
    return table2_boxes(cc, pitch, roll), mc.select(keep)


def _states(rng, n):
    z = np.vstack([rng.uniform(-0.6, 0.6, (2, n)), rng.uniform(-3, 3, (2, n)), rng.uniform(-1.2, 1.2, (2, n))])
    pl = np.r_[rng.uniform(-0.6, 0.6, 2), rng.uniform(-2, 2, 2), rng.uniform(-10, 10, 2)]
    return z, pl


def _relative(ours, theirs):
    return np.abs(ours - theirs).max() / np.abs(theirs).max()


def test_mass_matrix_and_bias_forces_equal_mujocos():
    """Random joint states, platform motions and luggage (the Table 2 boxes and random draws): the
    gimbal rows of the joint-space mass matrix and the bias forces (Coriolis, centrifugal, gravity)
    equal MuJoCo's to 1e-9 relative."""
    ours = coupled_plant(False)
    rng = np.random.default_rng(12)
    worst = {"mass": 0.0, "bias": 0.0}
    for boxes in _boxes():
        engine = MujocoGimbal(boxes.params)
        for j in range(boxes.n):
            for _ in range(8):
                z, pl = _states(rng, 1)
                m, b = engine.mass_bias(z, pl, j)
                col = boxes.params[:, j]
                ours_m, ours_b = ours.mass_function(z, pl, col).full(), ours.bias_function(z, pl, col).full().ravel()
                worst["mass"] = max(worst["mass"], _relative(ours_m[2:], m[2:]))
                worst["bias"] = max(worst["bias"], _relative(ours_b[2:], b[2:]))
    assert worst["mass"] <= RELATIVE and worst["bias"] <= RELATIVE, worst


def test_accelerations_and_sensed_motion_equal_mujocos():
    """The joints' accelerations under motor torques, damping and a prescribed platform motion, free
    and with either joint locked, and what the sensors see (the box's attitude, MuJoCo's gyro, the
    angular accelerations from its Newton-Euler pass): equal to 1e-9 relative."""
    ours = coupled_plant(False)
    rng = np.random.default_rng(5)
    for boxes in _boxes():
        engine = MujocoGimbal(boxes.params)
        for _ in range(6):
            z, pl = _states(rng, boxes.n)
            for lock in (None, "pitch", "roll"):
                acc = ours.accelerations(z, pl, boxes.params, lock)
                assert _relative(acc, engine.accelerations(z, pl, lock=lock)) <= RELATIVE, lock
            acc = ours.accelerations(z, pl, boxes.params)
            sensed, theirs = ours.sense(z, pl, acc), engine.sense(z, pl, acc)
            for row in range(8):
                assert _relative(sensed[row], theirs[row]) <= RELATIVE, row


def test_the_bodies_are_real_rigid_bodies_for_mujoco():
    """MuJoCo compiles every Table 2 box and the outer frame (its moments about its own CG keep the
    triangle inequality), and its total mass is the two bodies' and the platform's."""
    boxes, _ = _boxes()
    for j in range(boxes.n):
        model = mujoco.MjModel.from_xml_string(gimbal_mjcf(boxes.params[:, j]))
        assert model.nv == 4 and model.nu == 2
        np.testing.assert_allclose(model.body_mass[-2:], [boxes.params[0, j], boxes.params[10, j]], rtol=1e-12)


def test_table2_on_mujoco_is_the_coupled_plants():
    """reports/coupled.json's Table 2 on the MuJoCo gimbal through the runtime (both motions at once,
    exact and noisy sensors): inside Table 2's envelope, and every figure the project's coupled
    plant's to 1e-9 (overshoot in deg, settling in s, X3's error)."""
    import json
    from pathlib import Path

    from design.fit.paper import TABLE2_ENVELOPE

    d = json.loads((Path(__file__).resolve().parents[1] / "reports" / "coupled.json").read_text())["mujoco"]
    assert d["engine"].startswith("MuJoCo") and len(d["table2"]) == 12 and d["inside"]
    for r in d["table2"]:
        assert r["overshoot_deg_mujoco"] <= TABLE2_ENVELOPE["overshoot_deg"]
        assert r["settling_s_mujoco"] <= TABLE2_ENVELOPE["settling_s"]
        for key in ("overshoot_deg", "settling_s", "x3_error_end"):
            assert abs(r[f"{key}_mujoco"] - r[f"{key}_coupled"]) <= 1e-9, (r["case"], r["axis"], key)


@pytest.mark.slow
def test_the_example_runs_the_exported_surfaces_in_mujoco(tmp_path):
    """examples/mujoco_gimbal.py, run from another folder: what it does first, one line per axis and
    Table 2 box, inside the envelope, X3 found within 5 % (exact sensors); --help runs nothing."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "mujoco_gimbal.py"
    usage = subprocess.run([sys.executable, example, "--help"], cwd=tmp_path, capture_output=True, text=True,
                           check=True, timeout=60).stdout
    assert usage.startswith("usage:") and "--noisy" in usage
    out = subprocess.run([sys.executable, example], cwd=tmp_path, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0].startswith("simulating 3 boxes") and out[1].startswith("done in"), out
    rows = [re.search(r"overshoot ([\d.]+) deg, (?:settling ([\d.]+) s|never left the 5 % band), "
                      r".*\(box [\d.]+, ([-+\d.]+) %\)", line) for line in out[2:]]
    assert len(rows) == 6 and all(rows), out
    for m in rows:
        assert float(m[1]) <= 1.9 and float(m[2] or 0) <= 2.35 and abs(float(m[3])) <= 5.0, m[0]
