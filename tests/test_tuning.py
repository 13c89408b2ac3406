"""The per-point NLP: its optima are true optima of the stated problem, interior, symmetric."""

import itertools

import numpy as np
import pytest

from design.loop import LoopConstants, is_stable, loop_response, phase_margin_deg, sensitivity_peak
from design.tuning import SolveFailure, TuningProblem


def _point(cfg, level, frac):
    x1 = cfg.physical.x1(cfg.grid.x3)[level]
    return np.array([x1, frac * cfg.grid.x2_halfwidth[level], cfg.grid.x3[level]])


@pytest.mark.parametrize("axis, level, frac", [("pitch", 0, 0.0), ("pitch", 3, 0.6), ("pitch", 5, -1.0),
                                               ("roll", 0, 0.5), ("roll", 4, 0.0)])
def test_solution_is_a_local_optimum(axis, level, frac, request):
    """Perturbing the optimised gains within the bounds and the Ms constraint never lowers J."""
    problem = request.getfixturevalue(f"{axis}_problem")
    x = _point(problem.cfg, level, frac)
    r = problem.solve_point(x)
    k0 = r.gains
    j0 = problem.objective(k0, x)
    free = np.nonzero(~problem.fixed)[0]
    checked = 0
    for rel in (1e-3, 1e-2, 5e-2):
        for signs in itertools.product((-1, 0, 1), repeat=len(free)):
            if not any(signs):
                continue
            k = k0.copy()
            k[free] *= 1 + rel * np.array(signs)
            if np.any(k < problem.lbx) or np.any(k > problem.ubx) or problem.constraint_margin(k, x) < 0:
                continue
            checked += 1
            assert problem.objective(k, x) >= j0 * (1 - 1e-7), (rel, signs)
    assert checked >= 6  # feasible perturbations (Ki ~ 0 or Ms active remove some)
    assert r.at_bound == ""
    assert r.ms <= problem.cfg.max_sensitivity_at(x[2]) * 1.01


def test_optimum_symmetric_in_x2(pitch_problem, pitch_cfg):
    x = _point(pitch_cfg, 2, 0.5)
    xm = x * [1, -1, 1]
    a, b = pitch_problem.solve_point(x), pitch_problem.solve_point(xm)
    np.testing.assert_allclose(a.gains, b.gains, rtol=1e-4)
    k = np.array([4.0, 8.0, 1.0])
    assert pitch_problem.objective(k, x) == pytest.approx(pitch_problem.objective(k, xm), rel=1e-9)


def test_integral_action_at_zero_offset(pitch_problem, roll_problem, pitch_cfg, roll_cfg):
    """At X2 = 0 the unknown-sign torque keeps Ki well above zero (DESIGN.md)."""
    for problem, cfg in ((pitch_problem, pitch_cfg), (roll_problem, roll_cfg)):
        r = problem.solve_point(_point(cfg, 0, 0.0))
        assert r.ki > 0.5, cfg.axis
        assert r.kp / r.ki < 5.0  # integral time of a few seconds at most


def test_gains_rise_with_offset(pitch_problem, pitch_cfg):
    r0 = pitch_problem.solve_point(_point(pitch_cfg, 3, 0.0))
    r1 = pitch_problem.solve_point(_point(pitch_cfg, 3, 0.8), r0.gains)
    assert r1.kp > r0.kp and r1.ki > r0.ki


def test_roll_keeps_kp_fixed(roll_problem, roll_cfg):
    r = roll_problem.solve_point(_point(roll_cfg, 2, 0.3))
    assert r.kp == 1.2


def test_ipopt_options_merge(pitch_cfg):
    p = TuningProblem(pitch_cfg, {"ipopt.max_iter": 7})
    assert p.options["ipopt.max_iter"] == 7
    assert p.options["ipopt.print_level"] == 0  # defaults survive an override
    assert p.options["ipopt.tol"] == pitch_cfg.solver.ipopt["ipopt.tol"]


def test_failure_names_the_point(pitch_problem, pitch_cfg):
    x = _point(pitch_cfg, 1, 0.25)
    with pytest.raises(SolveFailure, match=r"X2 = 2\.25, X3 = 9\.699 \(level 1\)"):
        pitch_problem.solve_point(x, level=1, inject_failure=True)


def test_loop_response_matches_transfer_function():
    c = LoopConstants(damping=0.02, torque_lag=0.01, d_filter=0.01, delay=0.0015)
    kp, ki, kd, x1, x3 = 4.0, 6.0, 0.9, -20.0, 8.0
    w = np.logspace(-1, 3, 50)
    s = 1j * w
    ctrl = kp + ki / s + kd * s / (c.d_filter * s + 1)
    loop = ctrl * x3 / (s**2 + x3 * c.damping * s - x1) / (c.torque_lag * s + 1) * np.exp(-s * c.delay)
    re, im = loop_response(kp, ki, kd, x1, x3, w, c)
    np.testing.assert_allclose(re + 1j * im, loop, rtol=1e-12)
    assert sensitivity_peak(kp, ki, kd, x1, x3, c) == pytest.approx(np.max(1 / np.abs(1 + loop)), rel=0.05)
    assert 0 < phase_margin_deg(kp, ki, kd, x1, x3, c) < 90
    assert is_stable(kp, ki, kd, x1, x3, c)
    assert not is_stable(-kp, ki, kd, x1, x3, c)  # positive feedback
