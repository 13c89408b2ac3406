"""The plant model: physical <-> X (paper eq. 4), base excitation, one definition for numpy and CasADi."""

import casadi as ca
import numpy as np
import pytest

from design.model import plant
from design.model.closedloop import CASADI_OPS
from design.model.integrate import rk4_step
from design.model.scenario import PlatformProfile, quintic


def test_table1_x_from_physical():
    # docs/method.md §4 (Table 1): empty and loaded roll box
    empty = plant.x_from_physical(plant.PendulumParams(0.718, 0.0642, 0.0, 0.0102))
    loaded = plant.x_from_physical(plant.PendulumParams(5.718, 0.0683, 0.007, 0.0588))
    np.testing.assert_allclose(empty, [-44.333, 0.0, 98.039], atol=5e-4)
    np.testing.assert_allclose(loaded, [-65.156, -6.678, 17.007], atol=5e-4)
    back = plant.physical_from_x(loaded, mass=5.718)
    assert (back.cp, back.ch, back.inertia) == pytest.approx((0.0683, 0.007, 0.0588), rel=1e-12)
    # holding torque M g CH = -X2/X3 (docs/method.md §1)
    assert plant.holding_torque(loaded[1], loaded[2]) == pytest.approx(5.718 * 9.81 * 0.007, rel=1e-12)


def test_physical_params_reject_bad_values():
    with pytest.raises(ValueError, match="mass"):
        plant.PendulumParams(-1.0, 0.05, 0.0, 0.1)
    with pytest.raises(ValueError, match="inertia"):
        plant.PendulumParams(1.0, 0.05, 0.0, float("nan"))


def test_box_acceleration_reduces_to_model_on_still_platform(rng):
    x = np.array([-44.3, -6.7, 98.0])
    for _ in range(20):
        th, om, tm = rng.normal(0, 0.3), rng.normal(0, 1), rng.normal(0, 0.3)
        a = plant.box_acceleration(x, th, om, tm, 0.0, 0.0, 0.0, 0.02, pivot_height=0.25)
        assert a == pytest.approx(plant.model_acceleration(x, th, tm, om, 0.02), rel=1e-12)


def test_box_acceleration_is_odd_in_theta_phi_x2(rng):
    """Mirroring (theta, phi, X2, Tm) -> -(...) mirrors the acceleration: the reason the two
    tilt directions make the design cost symmetric in X2."""
    x = np.array([-20.0, 3.0, 8.0])
    xm = x * [1, -1, 1]
    for _ in range(20):
        s = rng.normal(0, 0.5, 6)
        a = plant.box_acceleration(x, *s, 0.02, 0.25)
        b = plant.box_acceleration(xm, *(-s), 0.02, 0.25)
        assert b == pytest.approx(-a, rel=1e-12, abs=1e-12)


def test_same_definition_in_casadi_and_numpy(rng):
    sym = ca.SX.sym("s", 9)
    expr = plant.box_acceleration(sym[0:3], sym[3], sym[4], sym[5], sym[6], sym[7], sym[8], 0.02, 0.25,
                                  ops=CASADI_OPS)
    f = ca.Function("f", [sym], [expr, plant.torque_rate(sym[5], sym[6], 0.6, 0.01, ops=CASADI_OPS)])
    for _ in range(10):
        v = rng.normal(0, 1, 9)
        a, r = (float(o) for o in f(v))
        assert a == pytest.approx(plant.box_acceleration(v[0:3], *v[3:9], 0.02, 0.25), rel=1e-12)
        assert r == pytest.approx(plant.torque_rate(v[5], v[6], 0.6, 0.01), rel=1e-12)


def test_saturation_and_lag():
    assert plant.saturate(2.0, 1.2) == 1.2
    assert plant.saturate(-2.0, 1.2) == -1.2
    assert plant.torque_rate(0.0, 5.0, 1.2, 0.01) == pytest.approx(120.0)


def test_platform_profile_quintic_and_derivatives():
    prof = PlatformProfile(np.radians(20), start=0.5, ramp=1.0, hold=1.0)
    t = np.linspace(0, 5, 50001)
    phi, dphi, ddphi = prof(t)
    assert phi[0] == 0 and phi[-1] == pytest.approx(0, abs=1e-15)
    assert phi.max() == pytest.approx(np.radians(20), rel=1e-12)
    assert prof.end == 3.5
    np.testing.assert_allclose(np.gradient(phi, t), dphi, atol=1e-3)
    np.testing.assert_allclose(np.gradient(dphi, t), ddphi, atol=2e-3)
    s, ds, dds = quintic(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0, 0.5, 1])
    np.testing.assert_allclose(ds[[0, 2]], 0)
    np.testing.assert_allclose(dds, 0, atol=1e-12)


def test_rk4_step_is_fourth_order():
    """z' = -z over 1 s in 10 steps: the error of RK4 falls 2^4 times per halving of h."""
    def run(n):
        z = np.array([1.0])
        for _ in range(n):
            z = rk4_step(lambda y, u: -y, z, 1.0 / n, None, None, None)
        return abs(z[0] - np.exp(-1.0))

    assert run(10) / run(20) == pytest.approx(16, rel=0.05)
    assert run(10) < 4e-7
