"""The capacity study: the torque that holds a box level through a motion, against the motor's."""

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import ROOT

from design.config import load_axis
from design.model.levelling import Gimbal, gimbals, levelling_torque, peak_torque, stair_speed_share
from design.model.plant import GRAVITY
from design.studies.capacity import service_peaks
from design.studies.montecarlo import MonteCarloResult


def _boxes(cfg, n=5):
    """n points across the heaviest level of the grid (the largest holding torques)."""
    k = int(np.argmin(cfg.grid.x3))
    return np.array([cfg.point(k, u * cfg.grid.x2_halfwidth[k]) for u in np.linspace(-1, 1, n)]).T


def test_on_a_still_platform_the_levelling_torque_is_the_holding_torque():
    cfg = load_axis("pitch")
    x = _boxes(cfg)
    t = np.zeros(3)
    still = (t, t, t)
    for g in gimbals(cfg):
        torque = levelling_torque(x, still, g)
        np.testing.assert_allclose(torque, np.broadcast_to(-x[1] / x[2] / g.torque_constant, torque.shape), rtol=1e-12)


def test_the_levelling_torque_on_a_rocking_platform_follows_the_pivot_and_the_damping():
    """X2 = 0 (no offset), platform phi = A sin(w t): from the pendulum's equation with theta = 0 by hand,
    Kt Tm = -(X1 / X3) a_x / g - Dm phi' - Fc tanh(phi' / v0) (a_x = h (-phi'' cos phi + phi'^2 sin phi):
    the joint turns at -phi' against the box), Kt = 0.9."""
    x1, x3, h, dm, kt, fc = -60.0, 30.0, 0.3, 0.05, 0.9, 0.01
    t = np.linspace(0.0, 2.0, 2001)
    a, w = math.radians(2.0), 2 * math.pi * 1.5
    phi, dphi, ddphi = a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)
    a_x = h * (-ddphi * np.cos(phi) + dphi**2 * np.sin(phi))
    a_z = h * (-ddphi * np.sin(phi) - dphi**2 * np.cos(phi))
    assert np.abs(a_z).max() > 0  # (it scales X2, which is 0 here)
    expected = (-(x1 / x3) * a_x / GRAVITY - dm * dphi - fc * np.tanh(dphi / 1e-3)) / kt
    got = levelling_torque(np.array([[x1], [0.0], [x3]]), (phi, dphi, ddphi), Gimbal("test", h, kt, dm, fc))[:, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


def test_the_stair_speed_share_is_where_the_peak_meets_the_motor():
    """For the boxes that need a slower climb the peak at the share found fits the motor and 1 % faster
    does not; the boxes it calls carried fit at the configured frequency."""
    cfg = load_axis("pitch")
    x = _boxes(cfg, 9)
    weakest = gimbals(cfg)[2]
    prof, limit = cfg.stairs_profile(), cfg.plant.torque_limit
    share = stair_speed_share(prof, x, (weakest,), limit)

    def peak(j, s):
        return peak_torque(x[:, j:j + 1], dataclasses.replace(prof, frequency=prof.frequency * s), prof.end, weakest)[0]

    assert ((share > 0) & (share < 1)).any(), share  # the heaviest level's offsets need a slower climb
    for j, s in enumerate(share):
        if s == 1.0:
            assert peak(j, 1.0) <= limit
        elif s == 0.0:
            assert peak(j, 0.0) > limit
        else:
            assert peak(j, s) <= limit < peak(j, min(s * 1.01, 1.0))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_the_boxes_at_the_torque_limit_on_the_stairs_are_the_ones_near_the_motor(axis):
    """The committed Monte Carlo: every box whose stairs run reaches the torque limit needs at least 90 % of
    the motor to be held level (the limit is the hardware's there, not the gains')."""
    mc = MonteCarloResult.from_dict(json.loads((ROOT / "reports" / "montecarlo.json").read_text())).axes[axis]
    cfg = load_axis(axis)
    needed = service_peaks(cfg, mc.draws)["stairs"]
    for sensors in ("exact", "noisy"):
        at_limit = np.asarray(mc.figures("stairs", sensors)["torque_limit_share"]) > 0
        assert at_limit.any()
        assert needed[at_limit].min() >= 0.9 * cfg.plant.torque_limit, (sensors, needed[at_limit])
