"""The numpy-only runtime: estimator, weights, filter, domain, scheduler, PID, adaptive controller.

Sign convention throughout: error e = 0 - theta; a positive torque drives theta positive.
"""

import ast
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from design.model import plant
from design.runtime import (
    PID,
    AdaptiveController,
    Domain,
    GainSchedule,
    IdentifyingEstimator,
    SmoothingFilter,
    estimate,
    estimate_batch,
    regressor,
    weight_factors,
    weights,
)

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ROOT / "design" / "runtime"
X_EMPTY_T1 = plant.x_from_physical(plant.PendulumParams(0.718, 0.0642, 0.0, 0.0102))
X_LOADED_T1 = plant.x_from_physical(plant.PendulumParams(5.718, 0.0683, 0.007, 0.0588))


def test_runtime_imports_numpy_only():
    code = ("import sys, design.runtime; heavy = {'casadi', 'scipy', 'pandas', 'matplotlib', 'joblib', 'tqdm'}; "
            "print(sorted(heavy & set(sys.modules)), sorted(m for m in sys.modules if m.startswith('design.') "
            "and not m.startswith('design.runtime')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[] []"


def test_runtime_source_imports_nothing_else_of_design():
    for path in RUNTIME.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert node.level <= 1 and not (node.module or "").startswith("design"), (path.name, node.module)
            if isinstance(node, ast.Import):
                assert all(a.name in {"numpy"} or a.name.split(".")[0] in sys.stdlib_module_names
                           for a in node.names), (path.name, [a.name for a in node.names])


def _numpy_only_python(folder: Path) -> Path:
    """A Python whose only package beyond the standard library is numpy: a venv without
    pip whose site-packages holds links to this environment's numpy."""
    venv = folder / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    site = next(venv.glob("lib/python*/site-packages"))
    import numpy

    src = Path(numpy.__file__).parent
    for name in [src.name] + [p.name for p in src.parent.glob("numpy.libs")]:
        (site / name).symlink_to(src.parent / name)
    return venv / "bin" / "python"


def test_runtime_lifts_out_into_another_project(tmp_path):
    """design/runtime/ copied with an empty design/__init__.py into a folder of its own runs
    with numpy only, and gives exactly the in-tree results."""
    project = tmp_path / "sim"
    shutil.copytree(RUNTIME, project / "design" / "runtime", ignore=shutil.ignore_patterns("__pycache__"))
    (project / "design" / "__init__.py").write_text("")
    shutil.copy(ROOT / "surfaces" / "pitch.json", project / "pitch.json")
    python = _numpy_only_python(tmp_path)
    script = """
import json, sys
from design.runtime import AdaptiveController, GainSchedule
s = GainSchedule.load("pitch.json")
gains = [s.gains(x2, x3) for x2, x3 in [(-4.9, 8.19), (0.0, 10.32), (30.0, 1.0)]]
c = AdaptiveController.from_json("pitch.json", sample_time=0.001)
torques = [c.step(0.01 * k, -0.02, 0.5, 0.1) for k in range(50)]
print(json.dumps({"gains": gains, "torques": torques, "modules": sorted(m.split(".")[0] for m in sys.modules
                  if m.split(".")[0] not in sys.stdlib_module_names)}))
"""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    run = subprocess.run([str(python), "-c", script], cwd=project, capture_output=True, text=True, env=env, timeout=60)
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert set(out["modules"]) - {"__main__"} == {"design", "numpy"}, out["modules"]
    s = GainSchedule.load(ROOT / "surfaces" / "pitch.json")
    assert out["gains"] == [list(s.gains(x2, x3)) for x2, x3 in [(-4.9, 8.19), (0.0, 10.32), (30.0, 1.0)]]
    c = AdaptiveController.from_json(ROOT / "surfaces" / "pitch.json", sample_time=0.001)
    assert out["torques"] == [c.step(0.01 * k, -0.02, 0.5, 0.1) for k in range(50)]


# --------------------------------------------------------------------------------------
# Estimator

def test_table1_steady_state_single_sample():
    # docs/method.md §4: at steady state theta = 0, Tm = M g CH = 0.3927 N m, theta'' = 0;
    # plain gives [-44.333, -33.353, 84.943], NSS (w = [1.5, 0.5, 6]) [-64.552, -6.740, 17.164]
    tm = -X_LOADED_T1[1] / X_LOADED_T1[2]
    assert tm == pytest.approx(0.3927, abs=5e-5)
    n = np.array(regressor(0.0, tm, 0.0, 0.02))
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
    ns = np.column_stack(regressor(theta, tm, ad, 0.02))
    accs = ns @ X_LOADED_T1 + rng.normal(0, 0.5, k)
    ws = np.column_stack([1.5 + 0 * tm, 0.5 + 0 * tm, 6.0 + 0 * tm]) if weighted else None
    oracle = _literal_accumulated(X_EMPTY_T1, ns, accs, ws)
    fast = np.array([estimate(X_EMPTY_T1, n, a, None if ws is None else ws[i]) for i, (n, a) in enumerate(zip(ns,
                                                                                                              accs))])
    np.testing.assert_allclose(fast, oracle, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(estimate_batch(X_EMPTY_T1, ns, accs, ws), fast, rtol=1e-10, atol=1e-10)
    # the estimate fits every sample exactly: N^T X_est = theta'' (docs/method.md §2)
    np.testing.assert_allclose(np.sum(ns * fast, axis=1), accs, atol=1e-9)


def test_estimator_at_orthogonal_or_zero_weights():
    """w^T N = 0 makes the refinement undefined (docs/method.md §2): least squares instead, which
    fits the sample along N; w^T N != 0 corrects along w. Both fit theta'' exactly."""
    n = np.array([0.0, 1.0, 0.0])       # zero torque: N = [0, 1, 0]
    e = 3.0 - n @ X_EMPTY_T1
    for w in ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]):       # w^T N = 0: dX = N e / |N|^2
        np.testing.assert_allclose(estimate(X_EMPTY_T1, n, 3.0, w), X_EMPTY_T1 + n * e, rtol=1e-15)
    w = np.array([0.2, -0.5, 0.1])                      # w^T N = -0.5: dX = w e / (w^T N)
    x = estimate(X_EMPTY_T1, n, 3.0, w)
    np.testing.assert_allclose(x, X_EMPTY_T1 + w * e / -0.5, rtol=1e-15)
    assert n @ x == pytest.approx(3.0, rel=1e-15)
    np.testing.assert_array_equal(estimate(X_EMPTY_T1, [0, 0, 0], 1.0), X_EMPTY_T1)  # no information
    np.testing.assert_array_equal(estimate(X_EMPTY_T1, [0, 1, math.nan], 1.0, [1, 1, 1]), X_EMPTY_T1)


def test_mirrored_luggage_gives_mirrored_estimate():
    """CH -> -CH with signed-torque weights: X2 -> -X2, X1 and X3 unchanged (docs/method.md §3:
    X2 = -7.569 and +7.569 at steady state with the roll weights of eq. 26)."""
    doc = json.loads((ROOT / "surfaces" / "roll.json").read_text())
    factors = weight_factors(doc["estimator"])
    x_empty = np.array([-44.333, 0.0, 98.039])
    a, b = (estimate(x_empty, regressor(0.0, tm, 0.0, 0.02), 0.0, weights(factors, 0.0, tm)) for tm in (0.3927,
                                                                                                        -0.3927))
    assert a[1] == pytest.approx(-7.569, abs=5e-4)
    assert b[1] == pytest.approx(-a[1], rel=1e-12)
    assert (b[0], b[2]) == pytest.approx((a[0], a[2]), rel=1e-12)
    assert a[2] > 0


def test_weights_formula():
    # paper eq. 25: w1 = 1.2 Tm / 0.9, w2 = cos(theta)/2, w3 = 0.3 Tm / 0.9
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    w = weights(weight_factors(doc["estimator"]), 0.1, -0.45)
    np.testing.assert_allclose(w, [1.2 * -0.45 / 0.9, math.cos(0.1) / 2, 0.3 * -0.45 / 0.9], rtol=1e-15)


def test_smoothing_filter_sequence_nan_and_reset():
    f = SmoothingFilter([1.0, 2.0, 3.0], time_constant=0.009, sample_time=0.001)  # alpha = 0.1
    np.testing.assert_allclose(f.update([2.0, 2.0, 3.0]), [1.1, 2.0, 3.0], rtol=1e-15)
    np.testing.assert_allclose(f.update([2.0, 2.0, 3.0]), [1.19, 2.0, 3.0], rtol=1e-15)
    np.testing.assert_allclose(f.update([math.nan, 0.0, 0.0]), [1.19, 2.0, 3.0], rtol=1e-15)  # refused whole
    f.reset()
    np.testing.assert_array_equal(f.value, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="time_constant"):
        SmoothingFilter([0, 0, 0], time_constant=0.0, sample_time=0.001)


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
    state = (pid.integral, pid.components)
    for bad in (math.nan, math.inf):
        assert pid.step(bad, 0.0) == u
        assert pid.step(0.0, bad) == u
    assert (pid.integral, pid.components) == state
    assert pid.step(0.3, 0.1) == pytest.approx(u - 0.3 * 0.01)  # the rate filter kept its value: only I moved
    with pytest.raises(ValueError, match="ki"):
        pid.set_gains(1.0, math.nan, 0.0)


def test_a_tilt_beyond_pi_is_no_reading_in_python_and_c_one_axis_batch_and_pair():
    """An IMU reports its angles within +-pi: 4 rad held the command as 1e308 does (before, 4 rad
    commanded the full torque), in the one-axis, batch and pair controllers, Python and C, the held
    samples counted; 1e308 raises no overflow warning in the batch forms (run under -W error)."""
    import subprocess
    import sys

    script = """
import numpy as np
from design.firmware.driver import CController
from design.runtime import AdaptiveController, BatchController, GainSchedule, GimbalController
s = GainSchedule.load("surfaces/pitch.json")
r = GainSchedule.load("surfaces/roll.json")
for ctrl in (AdaptiveController(s, 0.001), CController(s, 0.001)):
    u = ctrl.step(0.1, 0.0, None, 0.0, alpha=0.1)
    assert [ctrl.step(v, 0.0, None, 0.0, alpha=0.1) for v in (4.0, -3.2, 1e308)] == [u] * 3
    assert ctrl.state.held_samples == 3
b = BatchController(s, 3, 0.001)
u = b.step(np.full(3, 0.1), np.zeros(3), None, np.zeros(3), alpha=np.full(3, 0.1))
assert np.array_equal(b.step(np.array([4.0, 1e308, -1e308]), np.zeros(3), None, np.zeros(3), alpha=np.zeros(3)), u)
p = GimbalController([s, r], 0.001, n=2)
z = np.zeros(2)
first = p.step((np.full(2, 0.1), z), (z, z), (z, z), (z, z), (z, z, z))
held = p.step((np.array([4.0, 1e308]), z), (z, z), (z, z), (z, z), (z, z, z))
assert np.array_equal(held[0], first[0]) and np.array_equal(held[1], first[1])
print("ok")
"""
    run = subprocess.run([sys.executable, "-W", "error", "-c", script], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stdout + run.stderr


# --------------------------------------------------------------------------------------
# Domain and scheduler

def test_domain_clamps_into_the_trapezoid():
    d = Domain([6.0, 8.0, 10.0], [5.0, 7.0, 9.0], x2_points=5)
    assert d.clamp(0.0, 20.0) == (0.0, 10.0, True)
    assert d.clamp(100.0, 7.0) == (6.0, 7.0, True)          # half-width linear in X3: 5 + (7-6)/2 * 2
    assert d.clamp(-5.5, 6.5) == (-5.5, 6.5, False)
    assert d.halfwidth(9.0) == 8.0 and d.halfwidth(-1.0) == 5.0
    x2 = np.array([0.0, 100.0, -5.5, 3.0])
    x3 = np.array([20.0, 7.0, 6.5, 1.0])
    a2, a3, flags = d.clamp_array(x2, x3)
    for k in range(4):
        assert (a2[k], a3[k], bool(flags[k])) == d.clamp(x2[k], x3[k])  # the same arithmetic, bit for bit
    s2, s3 = d.samples(2)
    assert s2.size == s3.size == 5 * 9                        # 5 rows in X3, (5 - 1) 2 + 1 across each
    assert np.all(np.abs(s2) <= np.array([d.halfwidth(c) for c in s3]))
    np.testing.assert_allclose(np.unique(s3), [6.0, 7.0, 8.0, 9.0, 10.0])
    for bad, match in (((6.0, 6.0), "ascending"), ((6.0,), "two levels"), ((6.0, -1.0), "positive")):
        with pytest.raises(ValueError, match=match):
            Domain(bad, [1.0] * len(bad))
    with pytest.raises(ValueError, match="non-finite"):
        d.clamp(math.nan, 7.0)


@pytest.mark.parametrize("path", ["pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json"])
def test_schedule_clamps_and_never_extrapolates(path):
    s = GainSchedule.load(ROOT / "surfaces" / path)
    lo, hi = s.domain.x3[0], s.domain.x3[-1]
    a_hi = s.domain.x2_halfwidth[-1]
    assert s.gains(100.0, 1e3) == s.gains(a_hi, hi)
    assert s.gains(-100.0, -5.0) == s.gains(-s.domain.x2_halfwidth[0], lo)
    assert s.lookup(100.0, 1e3)[1] and not s.lookup(0.5 * a_hi, hi)[1]
    x2 = np.linspace(-2 * a_hi, 2 * a_hi, 7)
    x3 = np.linspace(lo - 1, hi + 1, 7)
    vec = s.gains_array(x2, x3)
    for k in range(7):
        assert tuple(vec[:, k]) == s.gains(x2[k], x3[k])
    with pytest.raises(ValueError, match="non-finite"):
        s.gains(math.nan, lo)


def test_paper_schedule_matches_printed_polynomial():
    s = GainSchedule.load(ROOT / "surfaces" / "paper" / "pitch.json")
    x2, x3 = 2.0, 8.0
    x, y = x2 / 4.610, (x3 - 8.446) / 1.412
    # paper eq. 18 (signs restored, docs/method.md §6)
    p = (2.376 - 0.0426 * x - 0.257 * y + 2.315 * x**2 + 0.02246 * x * y + 0.05377 * x**3 - 0.6863 * x**2 * y
         - 0.6768 * x**4 + 0.01042 * x**3 * y - 0.01188 * x**5 + 0.3795 * x**4 * y)
    assert s.gains(x2, x3)[0] == pytest.approx(p, rel=1e-12)
    assert GainSchedule.load(ROOT / "surfaces" / "paper" / "roll.json").gains(0.0, 40.0)[0] == 1.2


# --------------------------------------------------------------------------------------
# Adaptive controller

@pytest.fixture
def roll_controller():
    return AdaptiveController.from_json(ROOT / "surfaces" / "roll.json", sample_time=0.001)


def test_adaptive_controller_steady_state_and_state(roll_controller):
    ctrl = roll_controller
    u = ctrl.step(0.01, 0.0, 0.0, 0.0)
    assert math.isfinite(u) and abs(u) <= ctrl.schedule.torque_limit
    assert u < 0                                           # positive tilt -> negative torque
    assert ctrl.state.gains == ctrl.schedule.gains(*ctrl.state.x_filtered[1:])
    assert ctrl.step(math.nan, 0.0, 0.0, 0.0) == u         # non-finite IMU: last safe output


def test_adaptive_controller_reset_is_a_fresh_controller(roll_controller):
    samples = [(0.02 * math.sin(k / 30), 0.01, 0.3 * math.cos(k / 20), 0.05) for k in range(300)]
    first = [roll_controller.step(*s) for s in samples]
    assert roll_controller.state.gains != roll_controller.schedule.gains(*roll_controller.schedule.x_empty[1:])
    roll_controller.reset()
    assert roll_controller.state.gains == roll_controller.schedule.gains(*roll_controller.schedule.x_empty[1:])
    assert [roll_controller.step(*s) for s in samples] == first


def test_adaptive_controller_estimator_forms_and_measured_torque(roll_controller):
    """The paper's estimator (refine=False: least squares) and the identifying one; without a
    measured torque the regressor has the commands through the motor's lag (T_1 = (1 - exp(-dt /
    torque_lag)) u_0 from T_0 = 0), a measured one replaces it."""
    s = roll_controller.schedule
    theta, rate, acc, alpha = 0.01, 0.02, 0.4, 0.03
    paper = AdaptiveController(s, sample_time=0.001, estimator="paper")
    paper.step(theta, rate, acc, alpha, torque=0.25)
    n = regressor(theta, 0.25, alpha, s.damping)
    np.testing.assert_array_equal(paper.state.x_estimate,
                                  estimate(s.x_empty, n, acc, weights(s.weight_factors, theta, 0.25)))
    plain = AdaptiveController(s, sample_time=0.001, estimator="paper", refine=False)
    u0 = plain.step(theta, rate, acc, alpha)                       # applied torque: the initial 0 output
    np.testing.assert_array_equal(plain.state.x_estimate, estimate(s.x_empty, regressor(theta, 0.0, alpha, s.damping),
                                                                   acc))
    plain.step(theta, rate, acc, alpha)                            # now u0 through one period of the lag
    lagged = -math.expm1(-0.001 / s.torque_lag) * u0
    assert u0 != 0 and 0 < lagged / u0 < 0.1                       # 1 ms of a 10 ms lag
    np.testing.assert_array_equal(plain.state.x_estimate, estimate(s.x_empty, regressor(theta, lagged, alpha,
                                                                                        s.damping), acc))
    ident = IdentifyingEstimator(s.identifying, s.x_empty, s.damping, s.pivot_height, s.gravity, 0.001)
    for k in range(30):  # the identifying one learns from the torque it is given
        roll_controller.step(theta, rate, acc, alpha, torque=0.1 * k, alpha=0.001 * k, platform_accel=0.2)
        x = ident.update(theta, rate, alpha, 0.1 * k, acc, 0.001 * k, 0.2)
    np.testing.assert_array_equal(roll_controller.state.x_estimate, x)


def test_sample_time_tolerance_lower_bound_and_warm_up(roll_controller):
    """Within 1e-6 of the design's period (a float 0.001f passes), not below a thousandth of
    it, and a warm-up count that fits the runtime's 32 bits (the C runtime's checks)."""
    s = roll_controller.schedule
    for dt in (float(np.float32(0.001)), np.float32(0.001), 0.001 * (1 + 9e-7), 1e-6):
        assert AdaptiveController(s, sample_time=dt).dt == float(dt)
    for dt, message in ((0.001 * (1 + 2e-6), "at most 0.001 s"), (0.999e-6, "shorter than 1e-06 s, a thousandth"),
                        (1e-12, "a thousandth"), (0.0, "finite period > 0"), (math.nan, "finite period > 0")):
        with pytest.raises(ValueError, match=message):
            AdaptiveController(s, sample_time=dt)
    doc = json.loads((ROOT / "surfaces" / "roll.json").read_text())
    doc["estimator"]["identifying"]["filter"] = 1e9
    slow = GainSchedule(doc, "slow.json")
    for estimator in ("identifying", "paper"):  # as the C runtime, which sets up both at init
        with pytest.raises(ValueError, match="slow.json: estimator.identifying.filter 1e.09 s: its warm-up"):
            AdaptiveController(slow, sample_time=0.001, estimator=estimator)


def test_held_samples_and_the_estimate_box_of_a_version_1_document():
    """A version-1 document has no prior spreads: the box is 10 |X| of the empty box, X1's
    for X1 and X2 (both 1/s^2, X2 of the empty box 0) and X3's for X3."""
    doc = json.loads((ROOT / "surfaces" / "paper" / "pitch.json").read_text())
    doc["schema"] = "gimbal-gain-surface/1"
    for gain in doc["gains"].values():
        gain.pop("coordinate")
    for key in ("pivot_height", "gravity"):
        doc["plant"].pop(key)
    doc["estimator"].pop("identifying")
    schedule = GainSchedule(doc, "v1.json")
    x1, _, x3 = schedule.x_empty
    low = np.array([x1 - 10 * abs(x1), -10 * abs(x1), x3 - 10 * x3])
    high = np.array([x1 + 10 * abs(x1), 10 * abs(x1), x3 + 10 * x3])
    ctrl = AdaptiveController(schedule, 0.001, estimator="paper")
    held = []
    for k in range(3000):
        ctrl.step(math.nan if 100 <= k < 103 else 0.01, 0.0, 1e300, 0.1, torque=0.3)
        x = ctrl.state.x_filtered
        assert np.all(np.isfinite(x)) and np.all(x >= low) and np.all(x <= high)
        held.append(ctrl.state.held_samples)
    assert held[99:104] == [0, 1, 2, 3, 0] and max(held) == 3
    x = ctrl.state.x_filtered  # driven into a corner of the box, not beyond
    assert np.all(np.isclose(x, low, rtol=1e-3) | np.isclose(x, high, rtol=1e-3)), (x, low, high)
