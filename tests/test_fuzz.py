"""Garbage in: the Python and the C runtime, driven by the same seeded random and garbage samples,
never raise, command a finite torque within the limit, agree to the bit at every sample (torque,
state, the estimators' own state), keep no value that is not finite, and learn the box again once
the garbage stops.

The samples (:func:`_stream`): ordinary readings and, in segments of varying rate, NaN, +-inf,
+-1e308 and other finite absurdities, None, integers beyond the doubles, bools, strings, complex
and numpy scalars, stretches not given; the encoder angle given or omitted, theta'' and phi'' given
or not (the identifying estimator's direct and filtered forms). Each run ends on an excited box
(the platform rocking as on the stairs, Table 2's 3 kg offset luggage, the sensors a robot has),
on which the estimate moves within the filters' warm-up and X3 comes within 10 % of the box's
within :data:`SETTLE` (:func:`_excited_box`; the paper's estimator, memoryless and noisy on roll, within
5 % of a fresh controller's). The C is the double build through ctypes (design/firmware/driver.py), which
reads every input as the Python does (design.runtime.controller.reading).
"""

import dataclasses
import math
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from design.config import load_axis
from design.firmware.driver import CController, CPairController
from design.runtime import AdaptiveController, GainSchedule
from design.runtime.controller import reading
from design.runtime.pair import GimbalController
from design.studies.simulate import EXACT, NOISY, PlantSetup, Sensors, simulate

ROOT = Path(__file__).resolve().parents[1]
AXES = ("pitch", "roll")
SCHEDULES = {a: GainSchedule.load(ROOT / "surfaces" / f"{a}.json") for a in AXES}
DT = 0.001
ABSURD = (math.nan, math.inf, -math.inf, 1e308, -1e308, sys.float_info.max, 1e300, -1e300, 1e200, 1e154, -1e100,
          1e10, 1e6, -1e3, 5e-324, -0.0, 0.0)
"""Floats no sensor reads (and two zeros)."""
NOT_FLOATS = (None, 10**400, -10**400, 2**1024, 2**1023, True, False, "0.1", "nan", 1j, np.float32(0.25),
              np.float64(-0.5), np.int64(7), 3, -1, Fraction(1, 3))
"""Inputs that are not floats: read as not given, or as the number they are (design.runtime.controller.reading)."""
GARBAGE = ABSURD + NOT_FLOATS
ONE_AXIS = (0.05, 0.3, 3.0, 0.3, 0.3, 0.05, 1.0)
"""The spreads of ordinary samples of theta, theta_dot, theta_ddot, alpha_dot, torque, alpha, platform_accel."""
PAIR = (0.05,) * 2 + (0.3,) * 2 + (0.05,) * 2 + (0.3,) * 2 + (0.3,) * 3 + (0.3,) * 2
"""... and of the pair's theta (2), theta_dot (2), alpha (2), alpha_dot (2), robot_rate (3), torque (2)."""
WITHIN = 0.10
"""The filtered X3 within this of the box's ..."""
SETTLE = {"pitch": 2.5, "roll": 3.5}
"""... from this many seconds of the excited box on (each axis's excited box lasts 0.5 s longer): after
the garbage the estimator starts from wherever the garbage left it, as after a change of load (a new
load is found within 2 s: tests/test_identifier.py); measured 0.1 to 2.1 s for pitch and 1.1 to 3.0 s
for roll over 11 seeds of 3000 to 40000 garbage samples."""


def _stream(rng, n: int, scales):
    """n samples of len(scales) channels: segments (50 to 1500 samples) in which each value is garbage
    (:data:`GARBAGE`) with a probability of 0.5, 0.1, 0.01 or 0, else a normal reading; stretches of
    a channel not given (None, 5 to 400 samples) start anywhere. Yields (values, segment flags)."""
    k, off = 0, np.zeros(len(scales), dtype=int)
    while k < n:
        length, rate = int(rng.integers(50, 1500)), float(rng.choice([0.5, 0.1, 0.01, 0.0]))
        flags = {"alpha": bool(rng.random() < 0.5), "form": str(rng.choice(["filtered", "direct", "mixed"])),
                 "whole": bool(rng.random() < 0.3)}
        for _ in range(min(length, n - k)):
            values = []
            for j, scale in enumerate(scales):
                if off[j] == 0 and rng.random() < 0.002:
                    off[j] = int(rng.integers(5, 400))
                if off[j]:
                    off[j] -= 1
                    values.append(None)
                elif rng.random() < rate:
                    values.append(GARBAGE[int(rng.integers(len(GARBAGE)))])
                else:
                    values.append(float(rng.normal(0, scale)))
            yield values, flags
            k += 1


def _bits(v) -> bytes:
    return np.asarray(v, dtype=float).tobytes()


class _Tee:
    """One axis's Python and C controllers stepped together: each sample's torque, state and the
    identifying estimator's own state (estimate, filters, encoder angle, read from the C struct)
    equal to the bit, the torque finite and within the limit, no state value not finite."""

    def __init__(self, axis: str, estimator: str):
        schedule = SCHEDULES[axis]
        self.python = AdaptiveController(schedule, DT, estimator=estimator)
        self.c = CController(schedule, DT, estimator)
        self.limit, self.estimator, self.samples = schedule.torque_limit, estimator, 0

    @property
    def state(self):
        return self.python.state

    def step(self, *args, **kwargs) -> float:
        u = self.python.step(*args, **kwargs)
        v = self.c.step(*args, **kwargs)
        k = self.samples
        assert type(u) is float and u.hex() == v.hex(), (k, u, v, args, kwargs)
        assert math.isfinite(u) and abs(u) <= self.limit, (k, u)
        a, b = self.python.state, self.c.state
        assert _bits(a.x_estimate) == _bits(b.x_estimate) and _bits(a.x_filtered) == _bits(b.x_filtered), (k, a, b)
        assert (_bits(a.gains), a.clamped, a.saturated, a.held_samples, a.nonfinite_resets) == \
            (_bits(b.gains), b.clamped, b.saturated, b.held_samples, b.nonfinite_resets), (k, a, b)
        assert np.all(np.isfinite(a.x_filtered)) and all(math.isfinite(g) for g in a.gains), (k, a)
        c, pid = self.c.internal, self.python._pid_state
        assert (_bits(pid.integral), _bits(pid.rate_f), _bits(self.python._torque)) == \
            (_bits(c("pid.integral")), _bits(c("pid.rate_f")), _bits(c("torque_model"))), (k, pid)
        assert math.isfinite(pid.integral) and math.isfinite(pid.rate_f) and math.isfinite(self.python._torque)
        if self.estimator == "identifying":
            s = self.python._id_state
            assert all(math.isfinite(x) for x in s.t + s.info + s.filt + s.last + (s.alpha, s.alarm)), (k, s)
            assert [_bits(v) for v in (s.t, s.info, s.filt, s.last, s.alpha, s.alarm)] == \
                [_bits(c(f"id.{f}")) for f in ("t", "info", "filt", "last", "alpha", "alarm")], (k, s)
        self.samples += 1
        return u


def _feed(tee: _Tee, rng, n: int) -> None:
    """n samples of :func:`_stream` into the one-axis controllers."""
    for (th, om, acc, ad, tq, al, pa), flags in _stream(rng, n, ONE_AXIS):
        if flags["form"] == "filtered":
            acc = pa = None
        elif flags["form"] == "direct" and (acc is None or pa is None):
            acc, pa = acc or 0.0, pa or 0.0
        kwargs = {"platform_accel": pa, **({"alpha": al} if flags["alpha"] else {})}
        tee.step(th, om, acc, ad, tq, **kwargs)


def _excited_box(axis: str, controller, sensors, duration=None, estimate=None):
    """``controller`` (a :class:`_Tee`, or a :class:`_PairOnPitch` on pitch) on the simulated axis
    with Table 2's 3 kg offset box, the platform rocking (the stairs profile from t = 0), for
    ``duration`` s (default SETTLE + 0.5 s): (when the estimate X first moved (s), from when the
    filtered X3 stayed within WITHIN of the box's (s), the filtered X3 at every sample)."""
    cfg = load_axis(axis)
    case = next(c for c in cfg.cases if c.name == "3kg-offset")
    pair = isinstance(controller, _PairOnPitch)
    before = tuple(controller.tee.python.x_estimate["pitch"] if pair else controller.state.x_estimate)
    rocking = dataclasses.replace(cfg.stairs_profile(), start=0.0)
    log = simulate(PlantSetup.from_config(cfg, case.x), controller, rocking, duration or SETTLE[axis] + 0.5, DT,
                   sensors=sensors)
    t = log["time"].to_numpy()
    estimate = np.array(controller.x) if pair else log[["x1_est", "x2_est", "x3_est"]].to_numpy()
    filtered = np.array(controller.x3_f) if pair else log["x3_f"].to_numpy()
    changed = np.any(estimate != before, axis=1)
    moved = t[np.argmax(changed)] if np.any(changed) else math.inf
    outside = np.nonzero(np.abs(filtered / case.x[2] - 1) >= WITHIN)[0]
    return moved, (t[outside[-1]] + DT if outside.size else 0.0), filtered


def _warmup(axis: str) -> float:
    """s: the identifying estimator's filtered form learns after this."""
    return AdaptiveController(SCHEDULES[axis], DT).constants.identifier.warmup * DT


def _learns_again(axis: str, tee, label: str) -> None:
    """The estimate moves on the excited box within the warm-up (at once: the paper's) and X3 comes
    within 10 % of the box's within SETTLE (the paper's: within 5 % of a fresh controller's)."""
    if tee.estimator == "identifying":
        moved, settled, _ = _excited_box(axis, tee, NOISY)
        print(f"\n{label}; then on the excited box the estimate moved at {moved:.3f} s, X3 within 10 % for good "
              f"from {settled:.3f} s")
        assert moved <= _warmup(axis) + DT and settled <= SETTLE[axis], (moved, settled)
        return
    moved, _, after = _excited_box(axis, tee, EXACT)
    _, _, fresh = _excited_box(axis, _Fresh(axis), EXACT)
    x3 = next(c for c in load_axis(axis).cases if c.name == "3kg-offset").x[2]
    last = slice(-int(0.5 / DT), None)
    apart = np.abs(after - fresh)[last].max() / x3
    print(f"\n{label}; then on the excited box the estimate moved at {moved:.3f} s, the filtered X3 within "
          f"{apart:.2%} of a fresh controller's over the last 0.5 s")
    assert moved <= DT and apart <= 0.05


class _Fresh:
    """A fresh paper-estimator controller with the log interface of a :class:`_Tee`."""

    def __init__(self, axis: str):
        self.python = AdaptiveController(SCHEDULES[axis], DT, estimator="paper")

    @property
    def state(self):
        return self.python.state

    def step(self, *args, **kwargs):
        return self.python.step(*args, **kwargs)


# --------------------------------------------------------------------------------------
# The defects, one by one


def test_an_encoder_rate_of_1e308_neither_raises_nor_stops_the_estimator():
    """alpha' = 1e308 with no encoder angle, 2000 samples: the Python raised ValueError (math domain
    error) at the 1798th, its integrated angle gone to inf; the C kept that angle for good, and the
    estimator learnt nothing again until a reset (after 20 s of an excited box X3 still exactly
    x_empty). Now no rate beyond the gyro's full scale is a reading: the angle stays finite (the C's
    and the Python's equal), nothing is counted, and on the excited box the estimator learns."""
    tee = _Tee("pitch", "identifying")
    for _ in range(2000):
        tee.step(0.0, 0.0, None, 1e308)
    assert tee.python._id_state.alpha == tee.c.internal("id.alpha")[0] == 0.0
    assert tee.state.nonfinite_resets == 0 and tee.state.held_samples == 0
    _learns_again("pitch", tee, "2000 x alpha' = 1e308")


@pytest.mark.parametrize("axis, estimator", [("pitch", "identifying"), ("roll", "paper")])
def test_inputs_that_are_not_finite_numbers_read_as_not_given(axis, estimator):
    """None, an int beyond the doubles, a bool, a string, a complex, a list in any input read as NaN
    (not given: what the C reads), raising nothing (the Python raised TypeError for None in theta,
    theta_dot, alpha_dot and OverflowError for 10**400); an int, a numpy number or a Fraction read as
    the nearest double. The controller given them is, sample by sample, the one given those floats,
    and the C given them the same."""
    cases = [(None, math.nan), (10**400, math.nan), (-(2**1024), math.nan), (True, math.nan), ("0.1", math.nan),
             (1j, math.nan), (np.bool_(False), math.nan), ([0.1], math.nan), (3, 3.0), (2**1023, float(2**1023)),
             (np.int64(-2), -2.0), (np.float32(0.1), float(np.float32(0.1))), (Fraction(1, 3), 1 / 3),
             (np.longdouble(1e-3), float(np.longdouble(1e-3)))]
    for value, expected in cases:
        assert _bits(reading(value)) == _bits(expected), value
    rng = np.random.default_rng(11)
    plain = [list(rng.normal(0, ONE_AXIS)) for _ in range(200)]
    weird = [list(v) for v in plain]
    for k in range(0, 200, 2):
        j, (value, expected) = k % 7, cases[(k // 2) % len(cases)]
        weird[k][j], plain[k][j] = value, expected
    ours = AdaptiveController(SCHEDULES[axis], DT, estimator=estimator)
    floats = AdaptiveController(SCHEDULES[axis], DT, estimator=estimator)
    c = CController(SCHEDULES[axis], DT, estimator)
    for k, (w, p) in enumerate(zip(weird, plain)):
        u = ours.step(*w[:5], alpha=w[5], platform_accel=w[6])
        assert _bits(u) == _bits(floats.step(*p[:5], alpha=p[5], platform_accel=p[6])) \
            == _bits(c.step(*w[:5], alpha=w[5], platform_accel=w[6])), k
        assert _bits(ours.state.x_filtered) == _bits(floats.state.x_filtered) == _bits(c.state.x_filtered), k
        assert ours.state.held_samples == floats.state.held_samples == c.state.held_samples, k


def test_the_pair_reads_anything_that_is_not_a_finite_number_as_not_given():
    """GimbalController.step on floats and the C pair: None for a value or a whole quantity, 10**400,
    a string, a bool: not given (NaN), as the floats; a quantity of the wrong length is refused."""
    schedules = list(SCHEDULES.values())
    py, floats, c = GimbalController(schedules, DT), GimbalController(schedules, DT), CPairController(schedules, DT, 1)
    rng = np.random.default_rng(12)
    for k in range(120):
        plain = [list(rng.normal(0, 0.05, n)) for n in (2, 2, 2, 2, 3, 2)]
        weird = [list(v) for v in plain]
        q, i = k % 6, k % 2
        value = (None, 10**400, "0.2", True, np.float32(0.5))[k % 5]
        weird[q][i], plain[q][i] = value, reading(value)
        if k % 40 == 3:
            weird[q], plain[q] = None, [math.nan] * len(plain[q])
        u = py.step(*weird)
        assert _bits(u) == _bits(floats.step(*plain)) == _bits([float(v[0]) for v in c.step(*weird)]), k
        for a in AXES:
            assert _bits(py.x_filtered[a]) == _bits(floats.x_filtered[a]) == _bits(c.x_filtered[a][:, 0]), k
    with pytest.raises(ValueError, match="robot_rate: expected 3 values, got 2"):
        py.step((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))


def _corrupt(tee: _Tee, field: str, j: int, value: float) -> None:
    """Element j of a field of the state set to ``value`` in the Python controller and the C struct alike."""
    python = tee.python
    if field == "x_filtered":
        python._x_f = python._x_f[:j] + (value,) + python._x_f[j + 1:]
    elif field == "torque_model":
        python._torque = value
    else:
        part, name = field.split(".")
        owner = "_id_state" if part == "id" else "_pid_state"
        old = getattr(getattr(python, owner), name)
        fresh = value if not isinstance(old, tuple) else old[:j] + (value,) + old[j + 1:]
        setattr(python, owner, getattr(python, owner)._replace(**{name: fresh}))
    tee.c.internal(field)[j] = value


CORRUPTIONS = {"identifying": [("id.filt", 3, math.nan), ("id.alpha", 0, math.inf), ("id.last", 2, -math.inf),
                               ("id.t", 1, math.nan), ("id.info", 4, math.inf), ("id.alarm", 0, math.nan),
                               ("pid.rate_f", 0, math.nan), ("torque_model", 0, math.inf), ("x_filtered", 1, math.nan)],
               "paper": [("x_filtered", 2, -math.inf), ("pid.integral", 0, math.nan), ("torque_model", 0, math.nan)]}
"""(field, element, value) of the state corrupted, one per sample."""


@pytest.mark.parametrize("estimator", ["identifying", "paper"])
def test_a_state_found_not_finite_starts_again_and_is_counted(estimator):
    """A state corrupted to NaN or inf in the Python and the C alike, one field at a time (the
    identifying estimator's filters, encoder angle, estimate, information and alarm, the PID's state,
    the torque model, the smoothing filter): found at the next sample and started again (the estimate
    at the prior, the filters restarting, the angle at theta, the PID and the torque model at 0, the
    filtered X at x_empty), counted in nonfinite_resets (the same count in both, one per sample; the
    field was not there); no value that is not finite is kept, and the estimator learns the box again.
    reset() clears the count."""
    tee = _Tee("pitch", estimator)
    rng = np.random.default_rng(13)
    acc = 0.5 if estimator == "paper" else None
    for n, (field, j, value) in enumerate(CORRUPTIONS[estimator], 1):
        for k in range(300 if n == 1 else 20):  # the filters running
            tee.step(*rng.normal(0, 0.02, 2), acc, *rng.normal(0, 0.2, 2))
        _corrupt(tee, field, j, value)
        tee.step(0.01, 0.0, acc, 0.0)  # the _Tee checks every value finite, and the C's equal to the Python's
        assert tee.state.nonfinite_resets == n, (field, tee.state)
        if field.startswith("id."):
            s = tee.python._id_state
            assert s.count == tee.c.internal("id.count")[0] == 0, field  # the filters restart
            if field == "id.alpha":
                assert s.alpha == 0.01 and s.alpha_ready  # the angle starts again at theta
            if field in ("id.t", "id.info", "id.alarm"):
                assert s.t == (0.0, 0.0, 0.0) and s.info == (1.0, 0.0, 0.0, 1.0, 0.0, 1.0), field  # the prior
        if field == "x_filtered":
            assert _bits(tee.state.x_filtered) == _bits(SCHEDULES["pitch"].x_empty)
    _learns_again("pitch", tee, f"pitch {estimator}: {len(CORRUPTIONS[estimator])} corruptions found and counted")
    assert tee.state.nonfinite_resets == len(CORRUPTIONS[estimator])
    tee.python.reset()
    tee.c.reset()
    assert tee.python.state.nonfinite_resets == tee.c.state.nonfinite_resets == 0


def test_the_pair_counts_a_state_found_not_finite():
    """The pair controller: one axis's estimator corrupted (a filter, then the information) in the Python
    and the C alike starts again at the next sample, counted in that axis's nonfinite_resets only."""
    tee = _PairTee()
    sample = ((0.01, -0.01), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0))
    for k in range(200):
        tee.step(*sample)
    for n, (field, j) in enumerate((("filt", 5), ("info", 3)), 1):
        state = tee.python._id["roll"]
        old = getattr(state, field)
        tee.python._id["roll"] = state._replace(**{field: old[:j] + (math.nan,) + old[j + 1:]})
        tee.c.internal("roll", field)[j] = math.nan
        tee.step(*sample)  # the _PairTee checks the estimators' state finite and equal, and the counts
        assert tee.python.nonfinite_resets == {"pitch": 0, "roll": n}
        assert tee.python._id["roll"].count == tee.c.internal("roll", "count")[0] == 0


ABSURD_ONCE = [("pitch", "theta_dot", 1e100), ("pitch", "torque", 1e100), ("pitch", "theta_ddot", 1e300),
               ("roll", "theta_ddot", 1e300), ("roll", "alpha_dot", 1e200)]


def _absurd_once(axis, reading_, value):
    tee = _Tee(axis, "identifying")
    _excited_box(axis, tee, NOISY, duration=1.0)
    args = {"theta": 0.0, "theta_dot": 0.0, "theta_ddot": None, "alpha_dot": 0.0, "torque": None, reading_: value}
    tee.step(*args.values(), platform_accel=0.0 if reading_ == "theta_ddot" else None)
    _learns_again(axis, tee, f"{axis}: {reading_} = {value:g} once")
    assert tee.state.nonfinite_resets == 0


@pytest.mark.parametrize("axis, reading_, value", ABSURD_ONCE[:1])
def test_one_absurd_reading_does_not_leave_the_estimate_wrong(axis, reading_, value):
    """One finite absurd sample amid an excited box's: a gyro at 1e100 rad/s, a measured torque of
    1e100 N m (both were learnt from: X3 stayed at the smoothing box's edge, 5 times the box's, for
    seconds), theta'' = 1e300 in the direct form (learnt from, as before: X2 went to 1e297 spreads,
    tens of seconds to unlearn; roll's X3 was still 25 times the box's after 15 s). Now a rate beyond
    the gyro's full scale and a torque beyond ten torque limits are no readings, the estimate is kept
    within 100 spreads, and a new load seen with the estimate beyond the smoothing box starts from the
    prior: X3 within 10 % again within SETTLE."""
    _absurd_once(axis, reading_, value)


@pytest.mark.slow
@pytest.mark.parametrize("axis, reading_, value", ABSURD_ONCE[1:])
def test_one_absurd_reading_does_not_leave_the_estimate_wrong_all(axis, reading_, value):
    _absurd_once(axis, reading_, value)


# --------------------------------------------------------------------------------------
# Fuzz


def _fuzz_one_axis(axis, estimator, seed, n):
    tee = _Tee(axis, estimator)
    start = time.perf_counter()
    _feed(tee, np.random.default_rng(seed), n)
    spent = time.perf_counter() - start
    assert tee.samples == n
    _learns_again(axis, tee, f"{axis} {estimator} seed {seed}: {n} garbage samples ({spent:.2f} s), the Python and "
                             f"the C equal at every one; held {tee.state.held_samples}, nonfinite_resets "
                             f"{tee.state.nonfinite_resets}")


def test_fuzz_one_axis():
    _fuzz_one_axis("pitch", "identifying", 1, 3000)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3])
@pytest.mark.parametrize("axis, estimator", [(a, e) for a in AXES for e in ("identifying", "paper")])
def test_fuzz_one_axis_long(axis, estimator, seed):
    _fuzz_one_axis(axis, estimator, seed, 40000)


class _PairTee:
    """The Python pair controller on floats and the C pair stepped together: torques, estimates,
    held_samples and nonfinite_resets of both axes equal to the bit, torques finite and within each
    axis's limit, the estimators' state finite and equal to the bit."""

    def __init__(self):
        schedules = list(SCHEDULES.values())
        self.python, self.c, self.samples = GimbalController(schedules, DT), CPairController(schedules, DT, 1), 0

    def step(self, *args):
        u = self.python.step(*args)
        v = tuple(float(x[0]) for x in self.c.step(*args))
        k = self.samples
        assert all(type(x) is float for x in u) and _bits(u) == _bits(v), (k, u, v, args)
        for j, a in enumerate(AXES):
            p, s = self.python, self.python._id[a]
            assert math.isfinite(u[j]) and abs(u[j]) <= SCHEDULES[a].torque_limit, (k, a, u)
            assert _bits(p.x_estimate[a]) == _bits(self.c.x_estimate[a][:, 0]), (k, a)
            assert _bits(p.x_filtered[a]) == _bits(self.c.x_filtered[a][:, 0]), (k, a)
            assert (p.held_samples[a], p.nonfinite_resets[a]) == \
                (self.c.held_samples[a][0], self.c.nonfinite_resets[a][0]), (k, a)
            assert [_bits(v) for v in (s.t, s.info, s.filt, s.last, s.alarm, s.products)] == \
                [_bits(self.c.internal(a, f)) for f in ("t", "info", "filt", "last", "alarm", "products")], (k, a)
            assert all(math.isfinite(x) for x in s.t + s.info + s.filt + s.last + (s.alarm,)), (k, a)
        self.samples += 1
        return u


class _PairOnPitch:
    """The pair driven from the one-axis pitch simulation (:func:`design.studies.simulate.simulate`'s
    controller interface): the box pitching on the robot pitching, roll still and level, which the
    pair's model is the one-axis model of (design/runtime/pair.py); the pitch torque out."""

    def __init__(self, tee: _PairTee):
        self.tee, self.x, self.x3_f = tee, [], []

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha=None, platform_accel=None):
        u = self.tee.step((theta, 0.0), (theta_dot, 0.0), (alpha, 0.0), (alpha_dot, 0.0),
                          (0.0, theta_dot - alpha_dot, 0.0), (torque, None))
        self.x.append(self.tee.python.x_estimate["pitch"])
        self.x3_f.append(self.tee.python.x_filtered["pitch"][2])
        return u[0]


def _fuzz_pair(seed, n):
    tee = _PairTee()
    start = time.perf_counter()
    for values, flags in _stream(np.random.default_rng(seed), n, PAIR):
        quantities = [values[0:2], values[2:4], values[4:6], values[6:8], values[8:11], values[11:13]]
        if flags["whole"] and values[0] is None:  # a whole quantity not given
            quantities[int(seed + tee.samples) % 6] = None
        tee.step(*quantities)
    spent = time.perf_counter() - start
    assert tee.samples == n
    sensors = Sensors(theta_ddot=False, platform_accel=False, torque=False)  # the pair needs no theta''
    moved, settled, _ = _excited_box("pitch", _PairOnPitch(tee), sensors)
    print(f"\npair seed {seed}: {n} garbage samples ({spent:.2f} s), the Python and the C equal at every one; held "
          f"{tee.python.held_samples}, nonfinite_resets {tee.python.nonfinite_resets}; then on the excited box "
          f"pitch's estimate moved at {moved:.3f} s, X3 within 10 % for good from {settled:.3f} s")
    # the pair's filtered form learns after its own warm-up (pair.PAIR_FILTER)
    assert moved <= tee.python.constants["pitch"].identifier.warmup * DT + DT and settled <= SETTLE["pitch"]


def test_fuzz_pair():
    _fuzz_pair(1, 600)


@pytest.mark.slow
def test_fuzz_pair_long():
    _fuzz_pair(2, 15000)
