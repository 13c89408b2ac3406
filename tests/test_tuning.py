"""The per-point NLP: its optima are true optima of the stated problem, interior, symmetric."""

import itertools

import numpy as np
import pytest

from design.model.closedloop import LAYOUT, STATES, initial_state, scenario_params
from design.tuning.problem import IPOPT_DEFAULTS, SolveFailure, TuningProblem, fingerprint, merged_options

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not


def _point(cfg, level, frac):
    return cfg.point(level, frac * cfg.grid.x2_halfwidth[level])


@pytest.mark.parametrize("axis, level, frac", [("pitch", 0, 0.0), ("pitch", 3, 0.6), ("pitch", 5, -1.0),
                                               ("roll", 0, 0.5), ("roll", 1, 0.9)])  # roll's Ki is free there
def test_solution_is_a_local_optimum(axis, level, frac, request):
    """Perturbing the optimised gains within the bounds and the Ms constraint never lowers J."""
    problem = request.getfixturevalue(f"{axis}_problem")
    x = _point(problem.cfg, level, frac)
    r = problem.solve_point(x)
    k0 = r.gains
    j0 = problem.objective(k0, x, r.variant)  # J with the variant gimbal the point was solved for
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
            assert problem.objective(k, x, r.variant) >= j0 * (1 - 1e-7), (rel, signs)
    assert checked >= 6  # feasible perturbations (Ki ~ 0 or Ms active remove some)
    assert r.at_bound == ""
    # the Ms bound holds on the constraint's 120 frequencies to IPOPT's feasibility (1e-6 in
    # |1 + L|^2); between them (the recorded Ms is on 4000) the peak can sit up to 0.3 % higher
    # (measured 1.9053 against 1.9 on the empty roll box): the spacing of the constraint grid
    assert problem.meets_constraint(k0, x)
    assert r.ms <= problem.cfg.max_sensitivity_at(x[2]) * 1.004


def test_optimum_symmetric_in_x2(pitch_problem, pitch_cfg):
    x = _point(pitch_cfg, 2, 0.5)
    xm = x * [1, -1, 1]
    a, b = pitch_problem.solve_point(x), pitch_problem.solve_point(xm)
    np.testing.assert_allclose(a.gains, b.gains, rtol=1e-4)
    k = np.array([4.0, 8.0, 1.0])
    assert pitch_problem.objective(k, x) == pytest.approx(pitch_problem.objective(k, xm), rel=1e-9)


def test_integral_action_at_zero_offset(pitch_problem, roll_problem, pitch_cfg, roll_cfg):
    """At X2 = 0 the unknown-sign torque keeps Ki well above zero (docs/decisions.md)."""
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
    o = merged_options(pitch_cfg, {"ipopt.max_iter": 7})
    assert o["ipopt.max_iter"] == 7
    assert o["ipopt.print_level"] == IPOPT_DEFAULTS["ipopt.print_level"] == 0  # defaults survive an override
    assert o["ipopt.tol"] == pitch_cfg.solver.ipopt["ipopt.tol"]                 # the configuration's survive
    assert o["ipopt.max_wall_time"] == pitch_cfg.solver.max_wall_time
    assert fingerprint(pitch_cfg, {"ipopt.max_iter": 7}) != fingerprint(pitch_cfg)
    assert fingerprint(pitch_cfg) == fingerprint(pitch_cfg.replace())


def test_fingerprint_is_the_nlp_and_not_the_grid(pitch_cfg):
    import dataclasses

    grid = dataclasses.replace(pitch_cfg.grid, x2_points=11)
    assert fingerprint(pitch_cfg.replace(grid=grid)) == fingerprint(pitch_cfg)  # p carries the plant
    tilt = dataclasses.replace(pitch_cfg.scenario, tilt_deg=19.0)
    assert fingerprint(pitch_cfg.replace(scenario=tilt)) != fingerprint(pitch_cfg)


def test_failure_names_the_point(pitch_problem, pitch_cfg, monkeypatch):
    x = _point(pitch_cfg, 1, 0.25)
    monkeypatch.setattr(pitch_problem, "_solve_once", lambda x, start, variant, slots: (
        np.asarray(start), "Infeasible_Problem_Detected", 3))
    with pytest.raises(SolveFailure, match=r"X2 = 2\.25, X3 = 9\.699 \(level 1\) failed from 4 starts: "
                                           r"Infeasible_Problem_Detected, Infeasible"):
        pitch_problem.solve_point(x, warm_start=[3.0, 3.0, 0.6], level=1)


def test_state_layout_is_named(pitch_cfg):
    assert len(LAYOUT) == len(STATES) == 8 * 5 + 3  # eight channels and three cost integrals
    assert STATES[LAYOUT.index("theta", "a")] == "theta_a" and LAYOUT.index("cost_effort") == 41
    p = scenario_params(pitch_cfg, _point(pitch_cfg, 2, 0.5))
    z0 = initial_state(p)
    hold = -p[1] / p[2]
    for c in "abef":  # the tilt channels start holding their plant's luggage torque
        h = hold if c in "ab" else -p[4] / p[5]
        assert z0[LAYOUT.index("torque", c)] == z0[LAYOUT.index("integral", c)] == pytest.approx(h)
    assert np.all(np.array(LAYOUT.channel(z0, "c")) == 0) and np.all(np.array(LAYOUT.channel(z0, "d")) == 0)


def test_a_point_solved_twice_gives_the_same_optimum(pitch_problem, pitch_cfg):
    x = _point(pitch_cfg, 4, 0.3)
    a, b = pitch_problem.solve_point(x, explore=True), TuningProblem(pitch_cfg).solve_point(x, explore=True)
    assert (a.kp, a.ki, a.kd, a.objective) == (b.kp, b.ki, b.kd, b.objective)  # deterministic, bit for bit
