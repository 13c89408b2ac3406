"""The linearised loop (design/model/loop.py) against the transfer function and against
python-control, an outside oracle for Ms and phase margin."""

import control  # python-control, a dev dependency (pyproject.toml)
import numpy as np
import pytest

from design.config import load_axis
from design.model.loop import (
    LoopConstants,
    corner_peaks,
    disk_margin,
    is_stable,
    loop_response,
    margins,
    sensitivity_peak,
    stacked,
)


def test_loop_response_matches_transfer_function():
    c = LoopConstants(damping=0.02, torque_lag=0.01, d_filter=0.01, delay=0.0015)
    kp, ki, kd, x1, x3 = 4.0, 6.0, 0.9, -20.0, 8.0
    w = np.logspace(-1, 3, 50)
    s = 1j * w
    ctrl = kp + ki / s + kd * s / (c.d_filter * s + 1)
    loop = ctrl * x3 / (s**2 + x3 * c.damping * s - x1) / (c.torque_lag * s + 1) * np.exp(-s * c.delay)
    re, im = loop_response(kp, ki, kd, x1, x3, w, c)
    np.testing.assert_allclose(re + 1j * im, loop, rtol=1e-12)
    assert is_stable(kp, ki, kd, x1, x3, c)
    assert not is_stable(-kp, ki, kd, x1, x3, c)  # positive feedback


def _oracle(kp, ki, kd, x1, x3, c: LoopConstants, w):
    """Ms and phase margin of L(s) from python-control: the rational part as a transfer
    function, the dead time exactly through its frequency response, margins of the FRD."""
    s = control.tf("s")
    rational = (kp + ki / s + kd * s / (c.d_filter * s + 1)) * x3 / (s**2 + x3 * c.damping * s - x1) \
        / (c.torque_lag * s + 1)
    response = rational(1j * w) * np.exp(-1j * w * c.delay)
    _, pm, sm, _, _, _ = control.stability_margins(control.frd(response, w))
    return 1.0 / float(sm), float(pm)  # sm: the Nyquist curve's least distance from -1, 1 / Ms


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_margins_agree_with_python_control(axis):
    """20 grid points of each axis with their optimised gains (surfaces/<axis>_points.csv)."""
    import pandas as pd
    from conftest import ROOT

    cfg = load_axis(axis)
    c = cfg.loop_constants
    table = pd.read_csv(ROOT / "surfaces" / f"{axis}_points.csv", keep_default_na=False)
    w = np.logspace(-2, 4, 2000)
    for r in table.iloc[::12].head(20).itertuples():
        ms_ref, pm_ref = _oracle(r.kp, r.ki, r.kd, r.x1, r.x3, c, w)
        # ours: the peak on 4000 log-spaced frequencies; python-control interpolates its 2000
        assert sensitivity_peak(r.kp, r.ki, r.kd, r.x1, r.x3, c) == pytest.approx(ms_ref, rel=1e-4)
        assert margins(r.kp, r.ki, r.kd, r.x1, r.x3, c).phase_margin_deg == pytest.approx(pm_ref, abs=0.01)


@pytest.mark.parametrize("delay", [0.0, 0.0035])
def test_disk_margin_agrees_with_python_control(delay):
    """Balanced disk margin (skew 0) of our loop against python-control's disk_margins on the same
    frequencies; the dead time as a 10th-order Pade approximant, exact below 1000 rad/s where the
    margin is decided (the loop's crossover is near 100 rad/s)."""
    c = LoopConstants(damping=0.01, torque_lag=0.02, d_filter=0.01, delay=delay)
    w = np.logspace(-2, 3, 3000)
    cases = ((7.1, 5.7, 1.77, -27.0, 6.2), (1.2, 4.0, 0.5, -80.0, 33.8), (1.2, 6.0, 0.3, -44.0, 98.0))
    for kp, ki, kd, x1, x3 in cases:
        s = control.tf("s")
        loop = (kp + ki / s + kd * s / (c.d_filter * s + 1)) * x3 / (s**2 + x3 * c.damping * s - x1) \
            / (c.torque_lag * s + 1)
        if delay:
            loop = loop * control.tf(*control.pade(delay, 10))
        alpha, gain_db, phase_deg = control.disk_margins(loop, w)
        ours = disk_margin(kp, ki, kd, x1, x3, c, w)
        assert ours.alpha == pytest.approx(alpha, rel=1e-6)
        assert ours.gain_db == pytest.approx(gain_db, rel=1e-6) and ours.phase_deg == pytest.approx(phase_deg, rel=1e-6)
        assert 0 < ours.alpha < 2


def test_corner_peaks_are_each_loops_sensitivity_peak():
    """The stacked evaluation of many loops gives each loop's own Ms, to the last bit."""
    corners = [(LoopConstants(d, lag, 0.01, td), kt) for d in (0.01, 0.06) for lag in (0.005, 0.02)
               for td in (0.0015, 0.0035) for kt in (0.85, 1.15)]
    kp, ki, kd, x1, x3 = 6.0, 8.0, 1.2, -25.0, 8.0
    peaks = corner_peaks(kp, ki, kd, x1, x3, stacked(corners))
    assert list(peaks) == [sensitivity_peak(kt * kp, kt * ki, kt * kd, x1, x3, c) for c, kt in corners]
