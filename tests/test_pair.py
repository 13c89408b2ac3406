"""Both axes as one gimbal: the pair estimator's regressor is the coupled model's, and the pair controller
finds the load with the robot pitching and rolling at once."""

import math
import re
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
from conftest import ROOT, OneBox, coupled_table2_run

from design.config import load_axis
from design.config.coupled import load_coupled
from design.model.bodies import montecarlo_boxes
from design.model.coupled import coupled_plant, rot_x, rot_y
from design.model.plant import GRAVITY
from design.runtime import GainSchedule
from design.runtime.pair import GimbalController, pair_regressor


def _kinematics():
    """(q, q', q'') -> the robot's body rates and their rates, the box frame's Euler pitch and roll
    and its x rate's rate: what the sensors read, from the coupled model's geometry."""
    q, qd, qdd = ca.SX.sym("q", 4), ca.SX.sym("qd", 4), ca.SX.sym("qdd", 4)
    r_p = rot_y(q[0]) @ rot_x(q[1])
    r_b = r_p @ rot_y(q[2]) @ rot_x(q[3])

    def rate(r):
        w = r.T @ ca.reshape(ca.jtimes(ca.vec(r), q, qd), 3, 3)
        return ca.vertcat(w[2, 1], w[0, 2], w[1, 0])

    d = lambda e: ca.jtimes(e, ca.vertcat(q, qd), ca.vertcat(qd, qdd))  # noqa: E731
    w_p, w_b = rate(r_p), rate(r_b)
    euler = ca.vertcat(ca.asin(-r_b[2, 0]), ca.atan2(r_b[2, 1], r_b[2, 2]))
    return ca.Function("sensed", [q, qd, qdd], [w_p, d(w_p), euler, w_b, d(w_b)])


_SYMBOLIC = SimpleNamespace(sin=ca.sin, cos=ca.cos)
"""CasADi's sin and cos for the runtime's kernels: pair_regressor on symbols."""


def _regressor_terms():
    """(q, q', q'', k) -> each axis's regressor columns c1, c2, c4, c5 (bases plus the coefficients times
    the time derivatives of its rates, taken symbolically), its own rate's derivative and the box's yaw
    rate, with pair_regressor fed what the sensors read."""
    q, qd, qdd, k = ca.SX.sym("q", 4), ca.SX.sym("qd", 4), ca.SX.sym("qdd", 4), ca.SX.sym("k")
    w, _, euler, w_b, _ = _kinematics()(q, qd, qdd)
    reg = pair_regressor(euler[0], euler[1], q[2], q[3], qd[2], qd[3], w_b[0], w_b[1], w[0], w[1], w[2], k,
                         _SYMBOLIC)
    d = lambda e: ca.jtimes(e, ca.vertcat(q, qd), ca.vertcat(qd, qdd))  # noqa: E731
    out = [reg["yaw_rate"]]
    for axis in ("pitch", "roll"):
        bases, coefficients, rates = reg[axis]
        out.append(d(rates[0]))
        out.append(ca.vertcat(*(b + sum(cf * d(r) for cf, r in zip(row, rates[1:]))
                                for b, row in zip(bases, coefficients))))
    return ca.Function("regressor", [q, qd, qdd, k], out)


@pytest.mark.parametrize("roll_locked", [False, True])
def test_regressor_is_the_coupled_lagrangians(roll_locked):
    """At random joint and robot states and accelerations, for random luggage: each axis's c1, c2 (the
    robot's angular accelerations through the derivatives of its rates, as the filtered form takes them)
    are -/+ the joint row's derivative by the body's first moment over g, and its y the derivative by the
    body's moment about the joint axis, of the coupled model's Lagrangian rows (design.model.coupled,
    CasADi), to 1e-12: the outer frame for pitch (and the inner body when the roll joint is at 0), the
    inner body for roll."""
    cc, pitch, roll = load_coupled(), load_axis("pitch"), load_axis("roll")
    boxes = montecarlo_boxes(cc, pitch, roll, 6, 2)
    plant = coupled_plant(False)
    q, qd, qdd, p = (ca.MX.sym(n, k) for n, k in (("q", 4), ("qd", 4), ("qdd", 4), ("p", 23)))
    jac = ca.Function("row_jacobian", [q, qd, qdd, p], [ca.jacobian(plant.rows_function(q, qd, qdd, p), p)])
    kin, terms = _kinematics(), _regressor_terms()
    rng = np.random.default_rng(4)
    for j in range(boxes.n):
        par = boxes.params[:, j]
        k = par[20] / GRAVITY
        for _ in range(20):
            qv, qdv, qddv = rng.uniform(-0.5, 0.5, 4), rng.uniform(-2, 2, 4), rng.uniform(-8, 8, 4)
            if roll_locked:
                qv[3] = qdv[3] = qddv[3] = 0.0
            y = jac(qv, qdv, qddv, par).full()             # (2 rows, 23 params)
            w, w_dot, euler, w_b, wb_dot = (v.full().ravel() for v in kin(qv, qdv, qddv))
            yaw, own_p, fit_p, own_r, fit_r = (v.full().ravel() for v in terms(qv, qdv, qddv, k))
            # the floats' kernel is the symbols' (the same expressions)
            reg = pair_regressor(euler[0], euler[1], qv[2], qv[3], qdv[2], qdv[3], w_b[0], w_b[1], *w, k)
            assert abs(reg["yaw_rate"] - w_b[2]) < 1e-12 and abs(yaw[0] - w_b[2]) < 1e-12
            # pitch row (0): the outer frame's cg (1:4) over its mass (0) and yy moment (5); the inner body's
            # xy (17) and yz (19) products
            d_mc = y[0, 1:4] / par[0]
            np.testing.assert_allclose(fit_p, (-d_mc[2] / GRAVITY, -d_mc[0] / GRAVITY, -y[0, 17], -y[0, 19]),
                                       rtol=0, atol=1e-12)
            np.testing.assert_allclose(w_dot[1] + qddv[2], y[0, 5], rtol=0, atol=1e-12)
            np.testing.assert_allclose(own_p, w_dot[1] + qddv[2], rtol=0, atol=1e-12)
            if roll_locked:  # the inner body's first-moment coefficients are the outer frame's
                np.testing.assert_allclose(y[0, 11:14] / par[10], d_mc, rtol=0, atol=1e-12)
            # roll row (1): the inner body's cg (11:14) over its mass (10), its xx moment (14), xy (17) and
            # xz (18) products
            d_mc = y[1, 11:14] / par[10]
            np.testing.assert_allclose(fit_r, (-d_mc[2] / GRAVITY, d_mc[1] / GRAVITY, -y[1, 17], -y[1, 18]),
                                       rtol=0, atol=1e-12)
            np.testing.assert_allclose(wb_dot[0], y[1, 14], rtol=0, atol=1e-12)
            np.testing.assert_allclose(own_r, wb_dot[0], rtol=0, atol=1e-12)


def test_no_coefficient_of_a_filtered_derivative_turns_with_the_joints():
    """The filtered form is exact only where a filtered derivative is multiplied by a constant: roll's
    (every column) and pitch's c1, c2 coefficients are constants, whatever the state."""
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(20):
        reg = pair_regressor(*rng.uniform(-0.6, 0.6, 6), *rng.uniform(-2, 2, 5), 0.03)
        seen.add((reg["roll"][1], reg["pitch"][1][:2]))
    assert len(seen) == 1


def test_pair_controller_on_floats_equals_the_batch():
    """One GimbalController on floats and a batch of three on arrays give the same torques and X
    to the last bit on random sensor samples (one kernel, two operation sets)."""
    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in ("pitch", "roll")]
    batch = GimbalController(schedules, 0.001, n=3)
    singles = [GimbalController(schedules, 0.001) for _ in range(3)]
    rng = np.random.default_rng(1)
    for _ in range(300):
        th, om, al, ad = (rng.normal(0, 0.05, (2, 3)) for _ in range(4))
        w = rng.normal(0, 0.3, (3, 3))
        out = batch.step(th, om, al, ad, w)
        for j, one in enumerate(singles):
            single = one.step(th[:, j].tolist(), om[:, j].tolist(), al[:, j].tolist(), ad[:, j].tolist(),
                              w[:, j].tolist())
            assert single == tuple(float(u[j]) for u in out)
            for a in ("pitch", "roll"):
                assert tuple(float(v[j]) for v in batch.x_filtered[a]) == tuple(one.x_filtered[a])


def _python_on_floats(schedules, sample_time, n):
    assert n == 1
    return OneBox(GimbalController(schedules, sample_time))


@pytest.mark.slow
@pytest.mark.parametrize("sensors", ["exact", "noisy"])
def test_c_pair_controller_equals_the_python_one(sensors, coupled_table2):
    """The coupled Table 2 runs (both motions at once) with the C pair controller (gimbal_pair_step,
    double) and with design.runtime.pair.GimbalController: the same torques at every sample (difference
    0) and the same filtered X; in float within the one-axis runtime's tolerance. Exact sensors: the
    three boxes (the session's run); noisy: the box with most to learn, the 3 kg offset with its products
    of inertia, the Python on floats (OneBox: the batch's to the bit, a third of the three boxes' time)."""
    from design.firmware.driver import CPairController
    from design.studies.simulate import EXACT, NOISY

    if sensors == "exact":
        box, ours = None, coupled_table2(EXACT)
    else:
        box, ours = "3kg-offset", coupled_table2_run(_python_on_floats, NOISY, box="3kg-offset")
    s = {"exact": EXACT, "noisy": NOISY}[sensors]
    theirs = coupled_table2_run(CPairController, s, box=box)
    assert np.abs(ours.torque).max() > 0.1   # a run that holds a box
    assert np.array_equal(ours.torque, theirs.torque)
    assert np.array_equal(ours.x_filtered, theirs.x_filtered)
    single = coupled_table2_run(CPairController, s, box=box, float32=True)
    for j, a in enumerate(("pitch", "roll")):  # the one-axis runtime's float tolerance: 1e-4 of its torque limit
        assert np.abs(single.torque[:, j] - ours.torque[:, j]).max() <= 1e-4 * load_axis(a).plant.torque_limit


def test_readings_no_sensor_gives_teach_nothing():
    """A finite but impossible reading teaches the estimators nothing, exactly as its NaN: the robot
    gyro or an encoder rate at 1e6 rad/s, an encoder angle of 10 rad (none of them reaches the PIDs)
    leave both axes in the state their NaN leaves, and not in the state of the run without them."""
    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in ("pitch", "roll")]
    rng = np.random.default_rng(3)
    samples = [[rng.normal(0, s, n) for s, n in ((0.05, 2), (0.2, 2), (0.05, 2), (0.2, 2), (0.3, 3))]
               for _ in range(600)]

    def run(where=None, value=None):
        ctrl = GimbalController(schedules, 0.001)
        for k, sample in enumerate(samples):
            sample = [v.copy() for v in sample]
            if k == 300 and where is not None:
                sample[where[0]][where[1]] = value
            ctrl.step(*(v.tolist() for v in sample))
        return [ctrl.x_filtered[a] for a in ("pitch", "roll")], [ctrl.torque[a] for a in ("pitch", "roll")]

    clean = run()
    for where, value in (((4, 2), 1e6), ((3, 1), -1e6), ((2, 0), 10.0)):
        spiked, nan = run(where, value), run(where, np.nan)
        assert spiked == nan != clean, where


def test_a_corrupted_command_starts_the_axis_again_in_c_and_python():
    """A last command found not finite (a corrupted state, which no input can make) starts that axis
    again in both runtimes: on a sample its PID holds the command is 0, not the NaN, and its
    nonfinite_resets counts it (the C's sound_output checks the whole command, PID and feed-forward;
    so does the Python's)."""
    import math

    from design.firmware.driver import CPairController

    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in ("pitch", "roll")]
    py, c = GimbalController(schedules, 0.001), CPairController(schedules, 0.001, n=1)
    rng = np.random.default_rng(5)

    def sample():
        return [rng.normal(0, s, n).tolist() for s, n in ((0.05, 2), (0.2, 2), (0.05, 2), (0.2, 2), (0.3, 3))]

    for _ in range(200):
        args = sample()
        assert py.step(*args) == tuple(float(x[0]) for x in c.step(*args))
    for j, a in enumerate(("pitch", "roll")):
        py.torque[a], c.torque[a][0] = math.nan, math.nan
        args = sample()
        args[1][j] = math.nan  # this axis's rate not given: its PID holds
        u, v = py.step(*args), tuple(float(x[0]) for x in c.step(*args))
        assert u == v and u[j] == 0.0, (a, u, v)
        assert py.nonfinite_resets[a] == c.nonfinite_resets[a][0] == 1, a


def test_c_pair_refuses_schedules_swapped():
    import ctypes

    from design.firmware.driver import CPairController

    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in ("pitch", "roll")]
    c = CPairController(schedules, 0.001, n=1)
    lib, buf = c.library, np.zeros(c._structs.size)
    address = buf.ctypes.data
    pitch, roll = lib.schedules["pitch"], lib.schedules["roll"]
    assert lib.lib.gimbal_pair_init(address, pitch, roll, 0.001) == 0
    for a, b in ((roll, pitch), (pitch, pitch), (roll, roll), (None, roll)):
        assert lib.lib.gimbal_pair_init(address, a, b, 0.001) == -1
    assert lib.lib.gimbal_pair_init(ctypes.c_void_p(), pitch, roll, 0.001) == -1


@pytest.mark.slow
def test_the_products_feedforward_cancels_what_the_one_axis_model_leaves_out(coupled_table2):
    """Table 2's offset box (its luggage gives the inner body products of inertia, K_xy and K_xz) on the
    coupled plant, both motions at once, exact sensors: roll's ISE over the one-axis plant's on the same
    base motion (the sign-off's reference, which has no products) with the products feed-forward and
    without it. Without, the products' torque is left to the PID (measured 0.971); with it the loop is
    the design model's (measured 1.006 at PRODUCT_SPREAD 0.1, 1.001 at (0.3, 0.1)): a feed-forward of the
    wrong sign, or none, fails it."""
    from design.model.bodies import locked_x, table2_boxes
    from design.studies.coupled import _duration, _metrics, _one_axis_task, _profiles
    from design.studies.coupled_sim import JointBase, JointTilt, simulate_coupled
    from design.studies.simulate import EXACT

    cc = load_coupled()
    cfgs = {a: load_axis(a) for a in ("pitch", "roll")}
    docs = {a: GainSchedule.load(ROOT / "surfaces" / f"{a}.json").document for a in cfgs}
    cases = table2_boxes(cc, cfgs["pitch"], cfgs["roll"])
    box = cases.select([cases.names.index("3kg-offset")])
    assert abs(box.params[18, 0]) > 0.1 * box.params[14, 0]  # K_xz of the inner body: over a tenth of its J_xx
    tilt = JointTilt("roll", cfgs["pitch"].experiment_profile(), cfgs["roll"].experiment_profile())
    base = JointBase("roll", tilt.pitch, tilt.roll, cfgs["roll"].plant.pivot_height)
    reference = _one_axis_task(cfgs["roll"], docs["roll"], locked_x(box.params)[1], "exact", 0, [0],
                               variant="true-x", base=base)["ise"][0]
    table2 = coupled_table2(EXACT)   # the product: the feed-forward on (the offset box's column is its run alone)
    with_it = _metrics(cfgs["roll"], table2.time, table2.theta[:, 1], _profiles(cfgs, "both")["roll"])["ise"]
    without = simulate_coupled(coupled_plant(True), box, cfgs, OneBox(GimbalController(
        [GainSchedule(docs[a]) for a in ("pitch", "roll")], cfgs["roll"].controller.sample_time, feedforward=False)),
        _profiles(cfgs, "both"), _duration(cfgs), sensors=EXACT, seed=0, runs=[0])
    ratio = {True: with_it[cases.names.index("3kg-offset")] / reference,
             False: _metrics(cfgs["roll"], without.time, without.theta[:, 1], _profiles(cfgs, "both")["roll"])["ise"][0]
             / reference}
    assert abs(ratio[True] - 1) <= 0.01, ratio
    assert abs(ratio[False] - 1) >= 2 * abs(ratio[True] - 1) + 0.01, ratio


BAD_QUANTITIES = [math.nan, 1.0, True, np.array(0.0), {0: 0.1, 1: 0.2}, {0.1, 0.2}, (v for v in (0.1, 0.2)),
                  (0.1, 0.2, 0.3), "ab"]
"""What a caller may pass in place of a pair of values: a number, a 0-d array, a dict, a set, an iterator,
three values, a string."""


@pytest.mark.parametrize("bad", BAD_QUANTITIES, ids=lambda v: type(v).__name__)
def test_a_quantity_that_is_not_a_pair_is_refused_alike_in_python_and_c(bad):
    """GimbalController.step and the C pair's driver take a list, a tuple or an array of the quantity's
    values or None; anything else is one ValueError naming it in both (before, a scalar raised TypeError in
    Python, which read a dict or a set where the driver read other values or none)."""
    from design.firmware.driver import CPairController

    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in ("pitch", "roll")]
    rest = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0))
    messages = []
    for pair in (GimbalController(schedules, 0.001), CPairController(schedules, 0.001, 1)):
        with pytest.raises(ValueError) as info:
            pair.step(bad if not hasattr(bad, "__next__") else (v for v in (0.1, 0.2)), *rest)
        messages.append(str(info.value))
    assert messages[0] == messages[1] and messages[0].startswith("GimbalController.step: theta: expected 2 values")


@pytest.mark.parametrize("bad, says", [(np.array([True]), "array of bool"), (np.array(["0.3"]), "array of <U3"),
                                       (np.array([0.3 + 1j]), "array of complex128"),
                                       (np.array([0.3], dtype=object), "array of object"),
                                       (np.array([0.3, 0.1]), "got one of shape (2,)")],
                         ids=["bool", "str", "complex", "object", "size"])
def test_the_c_pair_driver_refuses_an_array_that_is_no_reading(bad, says):
    """An array value of a pair quantity is a real array of one value per gimbal: the C driver refuses a bool,
    string, complex or object array and one of another size with one ValueError naming the value (before,
    numpy's cast read True as 1 rad and "0.3" as 0.3, or raised a broadcasting error naming nothing); a
    masked value reads as not given (the axis's torque held), a real array as its values."""
    from design.firmware.driver import CPairController

    schedules = [GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in ("pitch", "roll")]
    pair = CPairController(schedules, 0.001, 1)
    rest = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=re.escape("GimbalController.step: theta[0]: ") + ".*" + re.escape(says)):
        pair.step((bad, 0.2), *rest)
    first = pair.step((0.01, 0.0), *rest)
    held = pair.step((np.ma.array([0.3], mask=[True]), 0.0), *rest)
    assert held[0][0] == first[0][0] and pair.held_samples["pitch"][0] == 1
    assert pair.step((np.array([0.3]), 0.0), *rest)[0][0] != first[0][0]
