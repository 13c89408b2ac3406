"""Platform profile and the response metrics of Table 2 on synthetic signals."""

import numpy as np
import pytest

from design.model.scenario import PlatformProfile, response_metrics


@pytest.fixture
def profile():
    # tilt 20 deg from t = 1 s on 1 s ramps, 1 s hold: the return starts at t = 3 s, ends at 4 s
    return PlatformProfile(np.radians(20.0), start=1.0, ramp=1.0, hold=1.0)


def test_overshoot_is_the_largest_tilt_from_the_start_of_the_motion(profile):
    t = np.arange(0, 8, 0.001)
    theta = np.where(t < 1.0, np.radians(5.0), 0.0)         # a 5 deg tilt before the motion does not count
    theta = theta + np.where((t >= 1.5) & (t < 1.6), np.radians(-1.25), 0.0)
    overshoot, settling = response_metrics(t, theta, profile)
    assert overshoot == pytest.approx(1.25, rel=1e-12)


def test_settling_is_the_last_exit_from_the_band_after_either_motion(profile):
    band = 0.05 * np.radians(20.0)                            # 5 % of the platform tilt (paper §4)
    t = np.arange(0, 8, 0.001)
    theta = np.zeros_like(t)
    theta[(t >= 1.2) & (t < 1.7)] = 2 * band                  # out of the band until 1.7 s: 0.7 s after the tilt
    theta[(t >= 3.1) & (t < 4.9)] = 1.5 * band                # out until 4.9 s: 1.9 s after the return starts
    overshoot, settling = response_metrics(t, theta, profile)
    assert settling == pytest.approx(1.9 - 0.001, abs=1e-9)  # the last sample outside is at 4.899 s
    assert overshoot == pytest.approx(np.degrees(2 * band), rel=1e-12)


def test_a_box_that_never_leaves_the_band_settles_at_once(profile):
    t = np.arange(0, 8, 0.001)
    theta = 0.5 * 0.05 * np.radians(20.0) * np.sin(t)
    assert response_metrics(t, theta, profile)[1] == 0.0
    assert response_metrics(t, theta, profile, band_fraction=0.01)[1] > 0  # a narrower band it does leave


def test_profile_rejects_bad_values():
    with pytest.raises(ValueError, match="ramp > 0"):
        PlatformProfile(0.3, start=0.0, ramp=0.0, hold=1.0)
    with pytest.raises(ValueError, match="finite"):
        PlatformProfile(float("nan"), start=0.0, ramp=1.0, hold=1.0)


def test_stair_profile_derivatives_and_shape():
    from design.model.scenario import StairProfile

    prof = StairProfile(tilt=np.radians(30), amplitude=np.radians(2), frequency=1.5, start=1.0, ramp=1.5, climb=8.0,
                        fade=0.5)
    t = np.linspace(0, 14, 140001)
    phi, dphi, ddphi = prof(t)
    np.testing.assert_allclose(np.gradient(phi, t), dphi, atol=2e-3)
    np.testing.assert_allclose(np.gradient(dphi, t), ddphi, atol=5e-3)
    on = (t > 2.5 + 0.5) & (t < 10.5 - 0.5)  # climbing, steps at full amplitude
    assert np.degrees(phi[on].max()) == pytest.approx(32.0, abs=0.01)
    assert np.degrees(phi[on].min()) == pytest.approx(28.0, abs=0.01)
    assert phi[0] == 0 and abs(phi[-1]) < 1e-15 and prof.end == 12.0
