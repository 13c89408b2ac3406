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
