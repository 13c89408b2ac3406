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
def test_the_stair_limits_take_the_boxes_near_the_motor_off_the_torque_limit(axis):
    """The committed Monte Carlo: some boxes need more than the motor at the configured climb (at full speed
    they reached the torque limit, every one of them needing 0.98-1.1 of the motor); climbing at the stair
    limit read off the estimate, every box the limit slows is off the torque limit on the stairs, and any
    box still at it (in the luggage change, the box after the change) needs at least 90 % of the motor at
    the climb it made."""
    mc = MonteCarloResult.from_dict(json.loads((ROOT / "reports" / "montecarlo.json").read_text())).axes[axis]
    cfg = load_axis(axis)
    assert (service_peaks(cfg, mc.draws)["stairs"] > cfg.plant.torque_limit).any()
    for sensors in ("exact", "noisy"):
        runs = ("stairs", "load-change")
        climbed = {run: mc.figures(run, sensors)["step_frequency_hz"] for run in runs}
        needed = service_peaks(cfg, mc.draws, climbed)
        slowed = np.asarray(climbed["stairs"]) < cfg.stairs.frequency
        assert slowed.any()
        assert np.all(np.asarray(mc.figures("stairs", sensors)["torque_limit_share"])[slowed] == 0)
        for run in runs:
            at_limit = np.asarray(mc.figures(run, sensors)["torque_limit_share"]) > 0
            assert np.all(needed[run][at_limit] >= 0.9 * cfg.plant.torque_limit), (run, sensors)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_the_committed_stair_limits_hold_the_torque_the_motor_has(axis):
    """At 400 random boxes (their own centre of gravity), climbing at the stair limit read at their X: the
    torque that holds them level within the motor in the nominal gimbal; in the gimbals the limits are
    searched in, within it at the table's points and at most 10 % beyond it for at most 2 % of the boxes
    between them (the bilinear reading: design/fit/stairs.py states the figures); a refused box none."""
    from design.model.levelling import SAMPLE, estimated_gimbals
    from design.model.luggage import draw_luggage
    from design.runtime import GainSchedule

    cfg = load_axis(axis)
    schedule = GainSchedule.load(ROOT / "surfaces" / f"{axis}.json")
    x = draw_luggage(cfg, 400, 99).x
    f = schedule.stair_limit_array(x[1], x[2])
    carried = f > 0
    prof, motor = cfg.stairs_profile(), cfg.plant.torque_limit
    t = np.arange(prof.start, prof.end + SAMPLE / 2, SAMPLE)[:, None]
    p = prof(t, f[None, :])
    nominal = np.abs(levelling_torque(x, p, gimbals(cfg)[0])).max(axis=0)
    worst = np.max([np.abs(levelling_torque(x, p, g)).max(axis=0) for g in estimated_gimbals(cfg)], axis=0)
    assert (f < prof.frequency).any()                    # the heavy, offset boxes climb slower
    assert nominal[carried].max() <= motor
    assert worst[carried].max() <= 1.1 * motor and np.mean(worst[carried] > motor) <= 0.02
