"""The coupled 2-DOF gimbal: locking a joint gives the one-axis plant, the Lagrangian model
conserves energy, and Table 2 on it stays inside the paper's envelope."""

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import ROOT

from design.config import ConfigError, load_axis
from design.config import coupled as coupled_config
from design.fit.paper import TABLE2_ENVELOPE
from design.model import bodies, plant
from design.model import coupled as coupled_model
from design.model.integrate import rk4_step
from design.model.scenario import PlatformProfile
from design.runtime.controller import BatchController
from design.runtime.schedule import GainSchedule
from design.studies import coupled, coupled_result, coupled_sim
from design.studies.simulate import EXACT, NOISY, PlantSetup, simulate_batch

pytestmark = pytest.mark.slow  # the whole module: make test runs it, make test-fast does not


@pytest.fixture(scope="module")
def setup():
    cfgs = {a: load_axis(a) for a in coupled_model.AXES}
    return coupled_config.load_coupled(), cfgs, coupled_model.coupled_plant(True)


@pytest.fixture(scope="module")
def docs():
    return {a: GainSchedule.load(ROOT / "surfaces" / f"{a}.json").document for a in coupled_model.AXES}


def _levels(cc, cfgs, share_p, share_r, levels):
    """Boxes at the luggage levels with X2 a share of the grid's half-width (pitch, roll)."""
    p, r = cfgs["pitch"], cfgs["roll"]
    xp = np.column_stack([p.point(k, share_p * p.grid.x2_halfwidth[k]) for k in levels])
    xr = np.column_stack([r.point(k, share_r * r.grid.x2_halfwidth[k]) for k in levels])
    return bodies.gimbal_boxes(cc, p, r, xp, xr, np.array([p.physical.luggage_mass[k] for k in levels]))


@pytest.mark.parametrize("share", [(0.0, 0.0), (0.7, -0.6), (-1.0, 1.0)])
def test_locked_axis_is_the_one_axis_plant(setup, rng, share):
    """Roll locked at 0 (its platform axis still): the pitch joint follows design.model.plant.box_acceleration
    with pitch's X at that level, and the other way round, to 1e-9 relative (measured: 2e-14)."""
    cc, cfgs, model = setup
    levels = range(6) if share == (0.0, 0.0) else range(1, 6)  # no offset without luggage
    boxes = _levels(cc, cfgs, *share, levels)
    locked = dict(zip(coupled_model.AXES, bodies.locked_x(boxes.params)))
    x = {"pitch": boxes.x_pitch, "roll": boxes.x_roll}
    for a in coupled_model.AXES:
        np.testing.assert_allclose(locked[a], x[a], rtol=1e-12, atol=1e-12, err_msg=f"{a}: locked X")
    n = boxes.n
    for _ in range(25):
        alpha, alpha_dot, torque = rng.normal(0, 0.4, n), rng.normal(0, 1.0, n), rng.normal(0, 0.5, n)
        phi, dphi, ddphi = rng.normal(0, 0.3), rng.normal(0, 0.6), rng.normal(0, 2.0)
        for j, a in enumerate(coupled_model.AXES):
            other = coupled_model.AXES[1 - j]
            z = np.zeros((6, n))
            z[j], z[2 + j], z[4 + j] = alpha, alpha_dot, torque
            pl = np.zeros(6)
            pl[[j, 2 + j, 4 + j]] = phi, dphi, ddphi
            acc = model.accelerations(z, pl, boxes.params, lock=other)
            cfg = cfgs[a]
            # the one-axis plant's theta'' is the box's: the joint's alpha'' plus the platform's phi''
            ref = plant.box_acceleration(x[a], phi + alpha, dphi + alpha_dot, torque, phi, dphi, ddphi,
                                         cfg.plant.damping, cfg.plant.pivot_height)
            np.testing.assert_allclose(acc[j] + ddphi, ref, rtol=1e-9, err_msg=f"{a} with {other} locked")
            assert np.all(acc[1 - j] == 0.0)
            # the box's IMU sees the one-axis angle, rate and acceleration
            s = model.sense(z, pl, acc)
            np.testing.assert_allclose(s[j], np.arctan2(np.sin(phi + alpha), np.cos(phi + alpha)), atol=1e-12)
            np.testing.assert_allclose(s[2 + j], dphi + alpha_dot, atol=1e-12)
            np.testing.assert_allclose(s[4 + j], ref, rtol=1e-9)
            np.testing.assert_allclose(s[6 + j], ddphi, atol=1e-12)


def test_locked_closed_loop_is_the_one_axis_simulation(setup, docs):
    """The coupled simulator with roll locked and the roll platform still runs the pitch loop of
    design.studies.simulate.simulate_batch: the same controller inputs, the same box tilt to 1e-9 rad."""
    cc, cfgs, model = setup
    boxes = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"]).select([1])   # 3 kg offset
    x = bodies.locked_x(boxes.params)[0]
    dt, prof = cfgs["pitch"].controller.sample_time, PlatformProfile(math.radians(20.0), 0.2, 0.5, 0.2)
    still = PlatformProfile(0.0, 0.2, 0.5, 0.2)
    for sensors in (EXACT, NOISY):
        ctrls = {a: BatchController(GainSchedule(docs[a]), 1, dt) for a in coupled_model.AXES}
        log = coupled_sim.simulate_coupled(model, boxes, cfgs, ctrls, {"pitch": prof, "roll": still}, 1.5,
                                           sensors=sensors,
                                       runs=[0], lock="roll")
        ref = simulate_batch(PlantSetup.from_config(cfgs["pitch"], x), BatchController(GainSchedule(docs["pitch"]), 1,
                                                                                       dt),
                             prof, 1.5, dt, sensors=sensors, runs=[0])
        np.testing.assert_allclose(log.theta[:, 0, 0], ref.theta[:, 0], rtol=0, atol=1e-9)
        assert np.all(log.theta[:, 1] == 0) and np.max(np.abs(ref.theta)) > math.radians(0.3)


def test_energy_is_conserved_and_power_balances(setup, rng):
    """No damping, no torque, still platform: the total energy T + V of the Lagrangian model stays
    constant along RK4 to integration accuracy (measured: 7e-12 of the swing's energy); with torque
    and damping its rate is the joints' power (Tm - Dm alpha') alpha' at any state."""
    cc, cfgs, model = setup
    boxes = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"]).select([1])   # offset luggage: products of inertia
    params = boxes.params[:, 0].copy()
    assert np.any(params[17:20] != 0)
    m = np.array(model.mass_function(np.zeros(6), np.r_[0.3, -0.2, 0, 0, 0, 0], params))
    np.testing.assert_allclose(m, m.T, atol=1e-15)
    assert np.linalg.eigvalsh(m[2:, 2:]).min() > 0
    still = np.zeros(6)
    for _ in range(20):
        z = np.r_[rng.normal(0, 0.5, 4), rng.normal(0, 0.5, 2)]
        acc = model.accelerations(z, still, params)[:, 0]
        _, rate = model.energy(z, still, acc, params)
        power = np.sum((z[4:] - params[21:23] * z[2:4]) * z[2:4])
        assert rate == pytest.approx(power, rel=1e-9, abs=1e-12)
    free = params.copy()
    free[21:23] = 0.0
    z = np.array([0.4, -0.5, 0.8, -1.2, 0.0, 0.0])
    e0, _ = model.energy(z, still, model.accelerations(z, still, free)[:, 0], free)
    swing, drift = 0.0, 0.0
    f = lambda s, _: np.r_[s[2:4], model.accelerations(s, still, free)[:, 0], 0.0, 0.0]  # noqa: E731
    for _ in range(3000):   # 3 s at 1 ms
        z = rk4_step(f, z, 1e-3, None, None, None)
        e, _ = model.energy(z, still, f(z, None)[2:4], free)
        drift = max(drift, abs(e - e0))
        swing = max(swing, 0.5 * z[2:4] @ np.array(model.mass_function(z, still, free))[2:, 2:] @ z[2:4])
    assert swing > 0.01
    assert drift < 1e-8 * swing, f"energy drift {drift:.3e} J against a kinetic energy of {swing:.3e} J"


def test_joint_tilt(setup):
    """The tilt a joint cancels: the platform's own when the other axis is still; through the other
    joint otherwise (pitch atan(tan 20 / cos 15) = 20.65 deg, roll asin(sin 15 cos 20) = 14.08 deg);
    rate and acceleration consistent with the angle (central differences)."""
    cc, cfgs, _ = setup
    pp, pr = (cfgs[a].experiment_profile() for a in coupled_model.AXES)
    still = PlatformProfile(0.0, pr.start, pr.ramp, pr.hold)
    t = np.linspace(pp.start - 0.1, pp.end + 0.1, 301)
    alone = coupled_sim.JointTilt("pitch", pp, still)(t)
    for got, want in zip(alone, pp(t)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    tilt = coupled_sim.JointTilt("pitch", pp, pr)
    assert math.degrees(tilt.held()) == pytest.approx(math.degrees(math.atan(math.tan(math.radians(20))
                                                                             / math.cos(math.radians(15)))), abs=1e-9)
    roll = coupled_sim.JointTilt("roll", pp, pr)
    assert math.degrees(roll.held()) == pytest.approx(math.degrees(math.asin(math.sin(math.radians(15))
                                                                             * math.cos(math.radians(20)))), abs=1e-9)
    h = 1e-5
    for jt in (tilt, roll):
        f, df, ddf = jt(t)
        np.testing.assert_allclose((jt(t + h)[0] - jt(t - h)[0]) / (2 * h), df, atol=1e-8)
        np.testing.assert_allclose((jt(t + h)[1] - jt(t - h)[1]) / (2 * h), ddf, atol=1e-7)



def test_the_joint_base_on_one_platform_axis_is_the_one_axis_plant(setup, docs):
    """The one-axis reference on the joint's base (coupled_sim.JointBase, simulate_base) with the other
    platform axis still is the design's one-axis plant under the platform's motion: the same box tilt as
    simulate_batch, both axes, to 1e-12 rad (measured: 5e-18)."""
    cc, cfgs, _ = setup
    boxes = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"])
    profiles = {a: cfgs[a].experiment_profile() for a in coupled_model.AXES}
    for j, a in enumerate(coupled_model.AXES):
        cfg, x = cfgs[a], bodies.locked_x(boxes.params)[j]
        prof, duration, dt = profiles[a], profiles[a].end + cfg.experiment.after, cfg.controller.sample_time
        own = {b: p if b == a else PlatformProfile(0.0, p.start, p.ramp, p.hold) for b, p in profiles.items()}
        base = coupled_sim.JointBase(a, own["pitch"], own["roll"], cfg.plant.pivot_height)
        schedule = GainSchedule(docs[a])
        got = coupled_sim.simulate_base(PlantSetup.from_config(cfg, x), coupled.GivenGainsBatch(schedule, 3, dt, x=x),
                                        base, duration, dt)
        want = simulate_batch(PlantSetup.from_config(cfg, x), coupled.GivenGainsBatch(schedule, 3, dt, x=x), prof,
                              duration, dt)
        assert np.max(np.abs(want.theta)) > math.radians(0.3)
        np.testing.assert_allclose(got.theta, want.theta, rtol=0, atol=1e-12, err_msg=a)


def test_the_joint_base_carries_the_coupled_gimbals_pivot(setup):
    """Both platform axes at once, the joint's pendulum rigid on its base (pitch: the inner joint held at 0 on
    the robot; roll: on the outer frame held level) and the box at the joint's tilt: what the coupled gimbal
    gives the box beyond the one-axis plant on the joint's base (its tilt, the gimbal centre's acceleration,
    the base's turning) does not change with the pivot height: the base's centre terms are the Lagrangian's,
    to 1e-9 of the largest acceleration (measured: 3e-15). What is left is the frames' coupling (with the
    inner joint levelling too, pitch's pendulum is not rigid: its inner body rolls, and the centre's
    acceleration acts on a rolled CG)."""
    cc, cfgs, model = setup
    boxes = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"]).select([1])  # 3 kg offset: products of inertia
    pp, pr = (cfgs[a].experiment_profile() for a in coupled_model.AXES)
    t = np.linspace(pp.start, pp.end, 61)
    (u, du, ddu), (v, dv, ddv) = pp(t), pr(t)
    tilts = [coupled_sim.JointTilt(a, pp, pr)(t) for a in coupled_model.AXES]
    torque = [plant.holding_torque(x[1, 0], x[2, 0]) for x in bodies.locked_x(boxes.params)]

    def beyond(h):
        """(2, t) the box's tilt acceleration on the coupled gimbal less the base's, level and still."""
        params = boxes.params[:, 0].copy()
        params[coupled_model.PIVOT_ROW] = h
        out = np.empty((2, t.size, 2))
        for j, a in enumerate(coupled_model.AXES):
            x = bodies.locked_x(params[:, None])[j][:, 0]
            base = np.vstack(coupled_sim.JointBase(a, pp, pr, h)(t))
            for k in range(t.size):
                inner = 0.0 if a == "pitch" else 1.0  # pitch's pendulum rigid: the inner joint held at 0
                q = np.array([u[k], v[k], -tilts[0][0][k], -inner * tilts[1][0][k]])
                qd = np.array([du[k], dv[k], -tilts[0][1][k], -inner * tilts[1][1][k]])
                qdd = np.array([ddu[k], ddv[k], -tilts[0][2][k], -inner * tilts[1][2][k]])
                rows = [float(model.rows_function(q, qd, qdd + np.eye(4)[2 + j] * e, params)[j]) for e in (0.0, 1.0)]
                joint = (torque[j] - params[21 + j] * qd[2 + j] - rows[0]) / (rows[1] - rows[0]) + qdd[2 + j]
                coupled_acc = joint + tilts[j][2][k]
                base_acc = coupled_sim.base_acceleration(x, 0.0, 0.0, torque[j], base[:, k], params[21 + j])
                out[j, k] = coupled_acc, base_acc
        return out

    ref = beyond(0.0)
    for h in (0.25, 0.4):
        got = beyond(h)
        scale = np.max(np.abs(got[..., 0]))
        assert np.max(np.abs(got[..., 1] - ref[..., 1])) > 1e-3 * scale  # the pivot moves the base's acceleration
        np.testing.assert_allclose(got[..., 0] - got[..., 1], ref[..., 0] - ref[..., 1], rtol=0, atol=1e-9 * scale)



def test_the_joint_base_at_rest_is_the_lagrangian(setup, rng):
    """The platform at rest with any angles and angular accelerations (both axes), the box level, a box without
    products of inertia: the coupled gimbal's box acceleration is the one-axis plant's on the joint's base, to 1e-9
    of the largest (measured: 2e-14): the specific force across the joint (its magnitude and angle) and the base's
    angular acceleration about the joint's axis are the Lagrangian's where no rate and no product of inertia adds
    to them. The box IMU reads a tilt theta about pitch's joint axis as asin(reads sin theta), and a joint rate
    times reads, exactly (CoupledPlant.sense)."""
    cc, cfgs, model = setup
    params = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"]).params[:, 2].copy()  # 5 kg
    params[list(coupled_model.PRODUCT_ROWS)] = 0.0  # no products of inertia in either body
    torque = [plant.holding_torque(x[1, 0], x[2, 0]) for x in bodies.locked_x(params[:, None])]
    worst, scale = 0.0, 0.0
    for _ in range(20):
        q, qdd = rng.uniform(-0.4, 0.4, 2), rng.normal(0, 3.0, 2)
        tilt = [coupled_sim._tilt_function(a)(q).full().ravel() for a in coupled_model.AXES]  # f, grad, Hessian
        for j, a in enumerate(coupled_model.AXES):
            x = bodies.locked_x(params[:, None])[j][:, 0]
            base = coupled_sim.base_rows(a, q, np.zeros(2), qdd, params[coupled_model.PIVOT_ROW])[:, 0]
            accel = [t[1] * qdd[0] + t[2] * qdd[1] for t in tilt]  # the tilts' accelerations at rest
            inner = 0.0 if a == "pitch" else 1.0  # pitch's pendulum rigid: the inner joint held at 0
            joints = np.array([-tilt[0][0], -inner * tilt[1][0]])
            ddq = np.r_[qdd, -accel[0], -inner * accel[1]]
            rows = [float(model.rows_function(np.r_[q, joints], np.zeros(4), ddq + np.eye(4)[2 + j] * e, params)[j])
                    for e in (0.0, 1.0)]
            coupled_acc = (torque[j] - rows[0]) / (rows[1] - rows[0]) + ddq[2 + j] + accel[j]
            base_acc = coupled_sim.base_acceleration(x, 0.0, 0.0, torque[j], base, params[21 + j])
            worst, scale = max(worst, abs(coupled_acc - base_acc)), max(scale, abs(coupled_acc))
            assert abs(base[5]) > 0 or a == "roll"  # the base turns under pitch's joint: the row is exercised
        # the IMU's reading of a tilt about pitch's axis, the roll joint levelling
        reads = coupled_sim.base_rows("pitch", q, np.zeros(2), qdd, params[coupled_model.PIVOT_ROW])[6, 0]
        theta, rate = rng.normal(0, 0.2), rng.normal(0, 1.0)
        z = np.array([theta - tilt[0][0], -tilt[1][0], rate, 0.0, 0.0, 0.0])
        s = model.sense(z, np.r_[q, 0.0, 0.0, qdd], np.zeros(2))[:, 0]
        np.testing.assert_allclose([s[0], s[2]], [np.arcsin(reads * np.sin(theta)), reads * rate], atol=1e-12)
        assert reads < 1 - 1e-3 or abs(q[1]) < 0.05  # the robot's roll tilts pitch's axis
    assert worst <= 1e-9 * scale, (worst, scale)


def test_coupled_table2_case_inside_envelope(setup, coupled_table2):
    """Table 2's 5 kg case (the largest pitch overshoot) with both platform motions at once, exact
    sensors: both axes inside the paper's envelope (measured: pitch 1.58 deg / 1.11 s, roll
    0.97 deg / 0.57 s) and the box level again at the end."""
    cc, cfgs, _ = setup
    j = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"]).names.index("5kg")
    log = coupled_table2(EXACT)   # the product's pair controller; exact sensors: each box's column is its run alone
    profiles = coupled._profiles(cfgs, "both")
    env = TABLE2_ENVELOPE
    for i, a in enumerate(coupled_model.AXES):
        r = coupled._metrics(cfgs[a], log.time, log.theta[:, i], profiles[a])
        assert r["overshoot_deg"][j] <= env["overshoot_deg"], (a, r)
        assert r["settling_s"][j] <= env["settling_s"], (a, r)
        assert r["settled"][j], (a, r)


def test_boxes_from_the_configuration(setup):
    """Table 2's cases and the Monte Carlo's draws on the coupled gimbal: each locked axis is the
    axis configuration's plant (pitch's 5 kg X1 differs by the cases' own disagreement: roll's
    5 kg CP is Table 1's 0.0683 m, pitch's 0.069 m luggage depth), and every joint mass matrix is
    positive definite although some draws are no real rigid body."""
    cc, cfgs, model = setup
    cases = coupled.table2_boxes(cc, cfgs["pitch"], cfgs["roll"])
    xp, xr = bodies.locked_x(cases.params)
    np.testing.assert_allclose(xr, cases.x_roll, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(xp[1:], cases.x_pitch[1:], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(xp[0], cases.x_pitch[0], rtol=2e-3)
    assert np.all(cases.physical)
    draws = bodies.montecarlo_boxes(cc, cfgs["pitch"], cfgs["roll"], runs=40)
    for a, x in zip(coupled_model.AXES, bodies.locked_x(draws.params)):
        np.testing.assert_allclose(x, getattr(draws, f"x_{a}"), rtol=1e-9, atol=1e-12, err_msg=a)
    for z in (np.zeros(6), np.r_[-0.36, -0.25, 0, 0, 0, 0]):
        for j in range(draws.n):
            m = np.array(model.mass_function(z, np.r_[0.35, 0.26, 0, 0, 0, 0], draws.params[:, j]))[2:, 2:]
            assert np.linalg.eigvalsh(m).min() > 0


def test_configuration_errors_name_the_key(tmp_path):
    text = (coupled_config.COUPLED_TOML).read_text()
    bad = tmp_path / "coupled.toml"
    bad.write_text(text.replace("yaw_ratio = 2.0", "yaw_ratio = -2.0"))
    with pytest.raises(ConfigError, match="coupled.outer.yaw_ratio"):
        coupled_config.load_coupled(bad)
    bad.write_text(text.replace("[luggage]", "[luggage]\nshape = 1.0"))
    with pytest.raises(ConfigError, match="coupled.luggage.shape: unknown key"):
        coupled_config.load_coupled(bad)
    cfgs = {a: load_axis(a) for a in coupled_model.AXES}
    roll = cfgs["roll"].replace(plant=dataclasses.replace(cfgs["roll"].plant, pivot_height=0.3))
    with pytest.raises(ConfigError, match="pivot_height"):
        coupled.table2_boxes(coupled_config.load_coupled(), cfgs["pitch"], roll)


def _result() -> coupled_result.CoupledResult:
    """A small stand-in result (the real one simulates for minutes)."""
    fig = {"overshoot_deg": 1.1, "settling_s": 1.0, "ise": 3.2e-4, "left_band": True, "settled": True,
           "x3_error_end": 0.01, "x3_error_max": 0.02}
    coupled = {**fig, "ise": 3.6e-4, "x3_error_end": 0.2}
    rows = [{"case": c, "axis": a, "sensors": s, "one_axis": fig, "coupled": coupled, "ise_ratio": 1.125,
             "inside": True, "ise_ok": False, "x3_error_end_one_axis_estimator": -0.3}
            for s in ("exact", "noisy") for c in ("empty", "5kg") for a in coupled_model.AXES]
    dec = [{"case": c, "axis": a, "ise_ratio": 1.125, "parts": {"geometry": 0.05, "estimation": 0.01, "pivot": 0.06,
                                                                 "rest": 0.005}, "own_platform_ratio": 1.0,
            "x3_error_end": {"one_axis": 0.001, "coupled": 0.2, "coupled_without_pivot": 0.01},
            "joint_tilt_deg": 20.65, "cause": "pivot", "cause_text": "the pivot", "remedy": "a regressor term"}
           for c in ("empty", "5kg") for a in coupled_model.AXES]
    summary = {f"{s}/{a}": {"inside_one_axis": 1.0, "inside_coupled": 0.995, "overshoot_p95_one_axis_deg": 1.234,
                            "overshoot_p95_coupled_deg": 1.357, "ise_ratio_median": 1.05, "ise_ratio_p95": 1.2,
                            "ise_ratio_max": 1.3, "ise_ratio_within_tolerance": 0.9, "x3_error_end_p95_one_axis": 0.01,
                            "x3_error_end_p95_coupled": 0.1, "overshoot_increase_p95_deg": 0.1,
                            "overshoot_increase_max_deg": 0.2,
                            "ise_ratio_median_by_offset_side": {"positive_x2": 1.3, "negative_x2": None}}
               for s in ("exact", "noisy") for a in coupled_model.AXES}
    summary.update({f"{s}/both": {"inside_both_one_axis": 1.0, "inside_both_coupled": 0.99} for s in ("exact",
                                                                                                      "noisy")})
    t = np.arange(0, 12, 0.01)
    series = {"case": "5kg", "time": t.tolist(),
              "coupled": {a: (0.01 * np.sin(t)).tolist() for a in coupled_model.AXES},
              "coupled_alpha": {}, "one_axis": {a: (0.011 * np.sin(t)).tolist() for a in coupled_model.AXES}}
    settings = {"ise_tolerance": 0.1, "envelope": dict(TABLE2_ENVELOPE), "tilt_deg": {"pitch": 20.0, "roll": 15.0},
                "joint_tilt_deg": {"pitch": 20.65, "roll": 14.08}}
    ratios = {"median": 1.01, "p95": 1.05, "max": 1.1, "within_tolerance": 1.0}
    split = {a: {"after_geometry": ratios, "after_geometry_and_estimation": ratios} for a in coupled_model.AXES}
    box = {"overshoot_deg": [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 9.0], "settling_s": [1.0] * 7, "ise": [1.0] * 7,
           "x3_error_end": [0.01] * 6 + [0.9]}   # the last box: the one that is no real rigid body
    per_run = {"noisy/roll": {"one_axis": box, "coupled": {**box, "ise": [1.1] * 7}}}
    mc = {"runs": 7, "seed": 1, "non_physical": 1, "luggage_not_realizable": 2, "summary": summary, "split": split,
          "bodies": {"physical": [True] * 6 + [False]}, "per_run": per_run}
    return coupled_result.CoupledResult(rows, dec, mc, {}, settings, series, 1.0)


def test_coupled_page_and_table(tmp_path):
    """The report's pages render on two A4 pages from the result or its JSON (the tables; the causes
    and one case's response); the printed table lists every row."""
    from matplotlib.backends.backend_pdf import PdfPages
    from pypdf import PdfReader

    from design.pages.coupled import coupled_page

    class Out:  # design.pages.pdf.Pdf needs only save(fig)
        def __init__(self, path):
            self.pdf, self.pages = PdfPages(path), 0

        def save(self, fig):
            import matplotlib.pyplot as plt

            self.pdf.savefig(fig)
            plt.close(fig)
            self.pages += 1

    r = _result()
    path = tmp_path / "coupled.pdf"
    out = Out(path)
    coupled_page(out, r)
    coupled_page(out, r.to_dict())
    out.pdf.close()
    reader = PdfReader(str(path))
    assert out.pages == len(reader.pages) == 4
    text = reader.pages[0].extract_text()
    for number in ("1.36", "1.125", "20.65", "+6.0"):
        assert number in text, number
    assert "rigid 6" in text and "all 7" in text  # noisy roll over the real rigid bodies, beside every draw
    assert "where the excess comes from" in reader.pages[1].extract_text()
    assert reader.pages[2].extract_text() == text  # the result and its JSON give the same page
    table = r.table()
    # the pair estimator's X3 error beside the one-axis estimators' on the same gimbal
    assert table.count("\n5kg") == 4 and "pivot" in table and "+20.0 %" in table and "-30.0 %" in table


def test_the_command_writes_and_prints_the_study(tmp_path, monkeypatch, capsys):
    """`python -m design coupled` writes the study's result as its JSON (which reads back to the same
    result) and prints its table; the study itself is stubbed (the cases' runs are tested above)."""
    from design.cli import main

    result = _result()
    calls = []
    monkeypatch.setattr(coupled, "run", lambda *args, **kwargs: calls.append((args, kwargs)) or result)
    out = tmp_path / "coupled.json"
    assert main(["coupled", "--no-montecarlo", "--runs", "7", "--out", str(out)]) == 0
    assert calls and calls[0][0][0] == 7 and calls[0][0][3] is False  # runs, ..., montecarlo=False
    written = json.loads(out.read_text())
    assert "seconds" not in written  # a regeneration writes the same bytes: no wall time
    from design.atomic import study_json

    assert out.read_text() == study_json(result.to_dict())  # the result, its figures to 9 digits
    back = coupled_result.CoupledResult.from_dict(written)
    assert back.table2 == result.table2 and back.settings == result.settings and back.seconds == 0.0
    assert capsys.readouterr().out.strip() == result.table()
