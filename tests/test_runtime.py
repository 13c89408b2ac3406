"""The numpy-only runtime: estimator, weights, scheduler, PID, adaptive controller.

Sign convention throughout: error e = 0 - theta; a positive torque drives theta positive.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from design import plant
from design.runtime import PID, AdaptiveController, GainSchedule, estimate, estimate_batch, weights

ROOT = Path(__file__).resolve().parents[1]
X_EMPTY_T1 = plant.x_from_physical(plant.PendulumParams(0.718, 0.0642, 0.0, 0.0102))
X_LOADED_T1 = plant.x_from_physical(plant.PendulumParams(5.718, 0.0683, 0.007, 0.0588))


def test_runtime_imports_numpy_only():
    code = ("import sys, design.runtime; heavy = {'casadi', 'scipy', 'pandas', 'matplotlib', 'joblib'}; "
            "print(sorted(heavy & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


# --------------------------------------------------------------------------------------
# Estimator

def test_table1_steady_state_single_sample():
    # PAPER.md §4: at steady state theta = 0, Tm = M g CH = 0.3927 N m, theta'' = 0;
    # plain gives [-44.333, -33.353, 84.943], NSS (w = [1.5, 0.5, 6]) [-64.552, -6.740, 17.164]
    tm = -X_LOADED_T1[1] / X_LOADED_T1[2]
    assert tm == pytest.approx(0.3927, abs=5e-5)
    n = np.array(plant.regressor(0.0, tm, 0.0, 0.02))
    np.testing.assert_allclose(estimate(X_EMPTY_T1, n, 0.0), [-44.333, -33.353, 84.943], atol=5e-4)
    np.testing.assert_allclose(estimate(X_EMPTY_T1, n, 0.0, [1.5, 0.5, 6.0]), [-64.552, -6.740, 17.164], atol=5e-4)


def _literal_accumulated(x_empty, ns, accs, ws=None):
    """Paper eq. 5-8 (and 11-15 with weights) literally: accumulated sums and pseudo-inverses."""
    out, fdx_sum, z_sum = [], 0.0, 0.0
    for k, (n, acc) in enumerate(zip(ns, accs)):
        if ws is None:
            nv = n
            z_sum = z_sum + nv * acc - np.outer(nv, nv) @ x_empty
        else:
            w = ws[k]
            nv = np.concatenate([w + n, -w])
            z_sum = z_sum + nv * (acc - n @ x_empty)
        f = np.outer(nv, nv)
        fp = np.linalg.pinv(f)
        q = fp @ (z_sum - fdx_sum)
        if ws is None:
            dx = q
        else:
            r = np.eye(6) - fp @ f
            a = r[0:3, 0:3] - r[3:6, 0:3]
            v = np.linalg.pinv(a) @ (q[3:6] - q[0:3])
            dx = q + r[:, 0:3] @ v
        fdx_sum = fdx_sum + f @ dx
        out.append(x_empty + dx[0:3])
    return np.array(out)


@pytest.mark.parametrize("weighted", [False, True])
def test_memoryless_form_matches_accumulated_form(rng, weighted):
    k = 2000
    theta = rng.normal(0, 0.2, k)
    tm = rng.normal(0.2, 0.2, k)
    ad = rng.normal(0, 0.5, k)
    ns = np.column_stack(plant.regressor(theta, tm, ad, 0.02))
    accs = ns @ X_LOADED_T1 + rng.normal(0, 0.5, k)
    ws = np.column_stack([1.5 + 0 * tm, 0.5 + 0 * tm, 6.0 + 0 * tm]) if weighted else None
    oracle = _literal_accumulated(X_EMPTY_T1, ns, accs, ws)
    fast = np.array([estimate(X_EMPTY_T1, n, a, None if ws is None else ws[i]) for i, (n, a) in enumerate(zip(ns, accs))])
    np.testing.assert_allclose(fast, oracle, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(estimate_batch(X_EMPTY_T1, ns, accs, ws), fast, rtol=1e-10, atol=1e-10)
    # the estimate fits every sample exactly: N^T X_est = theta'' (PAPER.md §2)
    np.testing.assert_allclose(np.sum(ns * fast, axis=1), accs, atol=1e-9)


def test_estimator_finite_when_weights_orthogonal_or_zero():
    n = np.array([0.0, 1.0, 0.0])       # zero torque
    w = np.array([0.0, 0.0, 0.0])       # torque-proportional weights at zero torque: w^T N = 0
    for ww in (w, [1.0, 0.0, 0.0], [0.0, -0.5, 0.0]):
        x = estimate(X_EMPTY_T1, n, 3.0, ww)
        assert np.all(np.isfinite(x))
        assert n @ x == pytest.approx(3.0, abs=1e-9) or np.allclose(x, X_EMPTY_T1)
    np.testing.assert_array_equal(estimate(X_EMPTY_T1, [0, 0, 0], 1.0), X_EMPTY_T1)
    np.testing.assert_array_equal(estimate(X_EMPTY_T1, [0, 1, math.nan], 1.0, [1, 1, 1]), X_EMPTY_T1)


def test_mirrored_luggage_gives_mirrored_estimate(roll_cfg):
    """CH -> -CH with signed-torque weights: X2 -> -X2, X1 and X3 unchanged (PAPER.md §3:
    X2 = -7.569 and +7.569 at steady state with the roll weights of eq. 26)."""
    x_empty = np.array([-44.333, 0.0, 98.039])
    results = []
    for sign in (1, -1):
        tm = sign * 0.3927
        w = weights(roll_cfg, 0.0, tm)
        results.append(estimate(x_empty, plant.regressor(0.0, tm, 0.0, 0.02), 0.0, w))
    a, b = results
    assert a[1] == pytest.approx(-7.569, abs=5e-4)
    assert b[1] == pytest.approx(-a[1], rel=1e-12)
    assert (b[0], b[2]) == pytest.approx((a[0], a[2]), rel=1e-12)
    assert a[2] > 0


def test_weights_formula(pitch_cfg):
    # paper eq. 25: w1 = 1.2 Tm / 0.9, w2 = cos(theta)/2, w3 = 0.3 Tm / 0.9
    w = weights(pitch_cfg, 0.1, -0.45)
    np.testing.assert_allclose(w, [1.2 * -0.45 / 0.9, math.cos(0.1) / 2, 0.3 * -0.45 / 0.9])
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    np.testing.assert_allclose(weights(doc, 0.1, -0.45), w)


# --------------------------------------------------------------------------------------
# PID: exact step sequences

def test_pid_first_sample_has_no_derivative_kick():
    pid = PID(2.0, 1.0, 0.5, sample_time=0.01, d_filter=0.0, output_limit=10.0)
    u1 = pid.step(0.1)                       # no gyro: derivative from the difference, none yet
    assert u1 == pytest.approx(2.0 * -0.1 + 1.0 * -0.1 * 0.01)
    assert pid.components[2] == 0.0
    u2 = pid.step(0.12)                      # rate (0.12 - 0.1)/0.01 = 2 rad/s -> D = -0.5 * 2
    assert pid.components == pytest.approx((-0.24, -0.001 - 0.0012, -1.0))
    assert u2 == pytest.approx(-0.24 - 0.0022 - 1.0)


def test_pid_rate_filter_starts_at_first_gyro_sample():
    pid = PID(0.0, 0.0, 1.0, sample_time=0.001, d_filter=0.009, output_limit=10.0)
    assert pid.step(0.0, 2.0) == pytest.approx(-2.0)       # filter initialised: no lag transient
    assert pid.step(0.0, 0.0) == pytest.approx(-2.0 * 0.9)  # alpha = dt/(Tf + dt) = 0.1


def test_pid_no_integrator_growth_while_saturated():
    pid = PID(10.0, 5.0, 0.0, sample_time=0.1, d_filter=0.0, output_limit=1.0, integrator_limit=5.0)
    outs = [pid.step(0.5) for _ in range(5)]               # P alone = -5 N m, far beyond the limit
    assert outs == [-1.0] * 5
    assert pid.integral == 0.0 and pid.saturated
    pid.reset(integral=-0.8)
    pid.step(-0.11)                                        # P = +1.1 -> saturated, e > 0 shrinks |I|
    assert pid.integral == pytest.approx(-0.8 + 5.0 * 0.11 * 0.1)


def test_pid_integrator_limit():
    pid = PID(0.0, 10.0, 0.0, sample_time=0.1, d_filter=0.0, output_limit=5.0, integrator_limit=0.3)
    for _ in range(10):
        pid.step(-0.1)                                     # +0.1 N m per step
    assert pid.integral == pytest.approx(0.3)


def test_pid_bumpless_ki_change():
    pid = PID(1.0, 2.0, 0.0, sample_time=0.01, d_filter=0.0, output_limit=5.0)
    for _ in range(50):
        u = pid.step(-0.2)
    integral = pid.integral
    pid.set_gains(1.0, 20.0, 0.0)                          # Ki x 10
    u_next = pid.step(-0.2)
    assert u_next - u == pytest.approx(20.0 * 0.2 * 0.01)  # only the new increment, no jump
    assert pid.integral == pytest.approx(integral + 0.04)


def test_pid_non_finite_measurement_keeps_state():
    pid = PID(1.0, 1.0, 0.1, sample_time=0.01, d_filter=0.01, output_limit=2.0)
    u = pid.step(0.3, 0.1)
    state = (pid.integral, pid._rate_f)
    for bad in (math.nan, math.inf):
        assert pid.step(bad, 0.0) == u
        assert pid.step(0.0, bad) == u
    assert (pid.integral, pid._rate_f) == state
    with pytest.raises(ValueError, match="ki"):
        pid.set_gains(1.0, math.nan, 0.0)


# --------------------------------------------------------------------------------------
# Scheduler

@pytest.mark.parametrize("path", ["pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json"])
def test_schedule_clamps_and_never_extrapolates(path):
    s = GainSchedule.load(ROOT / "surfaces" / path)
    lo, hi = s.x3_levels[0], s.x3_levels[-1]
    a_hi = s.x2_halfwidth[-1]
    assert s.clamp(0.0, hi + 50) == (0.0, hi, True)
    assert s.clamp(10 * a_hi, hi) == (a_hi, hi, True)
    x2c, x3c, clamped = s.clamp(0.5 * a_hi, 0.5 * (lo + hi))
    assert not clamped
    assert s.gains(100.0, 1e3) == s.gains(a_hi, hi)
    assert s.gains(-100.0, -5.0) == s.gains(-s.x2_halfwidth[0], lo)
    mid = 0.5 * (lo + hi)
    a_mid = float(np.interp(mid, s.x3_levels, s.x2_halfwidth))
    assert s.clamp(a_mid * 1.01, mid)[0] == pytest.approx(a_mid)  # trapezoid interpolated linearly
    x2 = np.linspace(-2 * a_hi, 2 * a_hi, 7)
    x3 = np.linspace(lo - 1, hi + 1, 7)
    vec = s.gains_array(x2, x3)
    for k in range(7):
        assert tuple(vec[:, k]) == pytest.approx(s.gains(x2[k], x3[k]), rel=1e-12)
    with pytest.raises(ValueError, match="non-finite"):
        s.gains(math.nan, lo)


def test_paper_schedule_matches_printed_polynomial():
    s = GainSchedule.load(ROOT / "surfaces" / "paper" / "pitch.json")
    x2, x3 = 2.0, 8.0
    x, y = x2 / 4.610, (x3 - 8.446) / 1.412
    # paper eq. 18 (signs restored, PAPER.md §6)
    p = (2.376 - 0.0426 * x - 0.257 * y + 2.315 * x**2 + 0.02246 * x * y + 0.05377 * x**3 - 0.6863 * x**2 * y
         - 0.6768 * x**4 + 0.01042 * x**3 * y - 0.01188 * x**5 + 0.3795 * x**4 * y)
    assert s.gains(x2, x3)[0] == pytest.approx(p, rel=1e-12)
    assert GainSchedule.load(ROOT / "surfaces" / "paper" / "roll.json").gains(0.0, 40.0)[0] == 1.2


def test_adaptive_controller_steady_state_and_state():
    ctrl = AdaptiveController.from_json(ROOT / "surfaces" / "roll.json", sample_time=0.001)
    u = ctrl.step(0.01, 0.0, 0.0, 0.0)
    assert math.isfinite(u) and abs(u) <= ctrl.schedule.torque_limit
    assert u < 0                                           # positive tilt -> negative torque
    assert ctrl.state.gains == pytest.approx(ctrl.schedule.gains(*ctrl.state.x_filtered[1:]))
    assert ctrl.step(math.nan, 0.0, 0.0, 0.0) == u         # non-finite IMU: last safe output
