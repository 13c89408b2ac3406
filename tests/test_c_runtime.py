"""The C runtime (design/runtime/c) against the Python runtime (design/runtime), through ctypes.

The C is built with the machine's compiler and the firmware's flags (every warning an error,
design.firmware.driver.WARNINGS), in double and in float (GIMBAL_FLOAT32), with every schedule at
once in one translation unit: the committed surfaces/pitch.h and roll.h, the paper's
polynomial documents and a document with a polynomial in 1/X3, exported here. A missing
compiler fails these tests. Tolerances: double gains 1e-12 relative and torques
1e-9 N m; float gains 1e-5 relative and torques 1e-4 of the torque limit. Run with -s to see
the measured differences (double: none at all, the arithmetic is the same).

Sign convention: e = 0 - theta; a positive torque drives theta positive.
"""

import ctypes
import hashlib
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import cli

from design.config import load_axis
from design.firmware import driver as firmware
from design.firmware.headers import header_text
from design.model.luggage import draw_luggage
from design.runtime.controller import AdaptiveController, BatchController
from design.runtime.schedule import GainSchedule
from design.runtime.smoothing import ESTIMATE_BOX
from design.runtime.terms import poly_terms
from design.studies.simulate import EXACT, NOISY, Faults, PlantSetup, simulate, simulate_batch

ROOT = Path(__file__).resolve().parents[1]
SURFACES = ROOT / "surfaces"
PRECISIONS = ("double", "float")
DOCUMENTS = ("pitch", "roll", "paper_pitch", "paper_roll", "inverse_poly")
N_POINTS = 100_000


def _inverse_poly_document() -> dict:
    """roll.json with Ki a poly33 in (X2, 1/X3), least squares on the table (a model no
    committed document uses), Kp fixed and Kd the table: the three forms in one document."""
    doc = json.loads((SURFACES / "roll.json").read_text())
    schedule = GainSchedule(doc)
    x2, x3 = schedule.domain.samples(2)
    ki = schedule.gains_array(x2, x3)[1]
    x_std, s = float(np.std(x2)), 1.0 / x3
    y_mean, y_std = float(np.mean(s)), float(np.std(s))
    powers = poly_terms("poly33")
    a = np.column_stack([(x2 / x_std) ** i * ((s - y_mean) / y_std) ** j for i, j in powers])
    c = np.linalg.lstsq(a, ki, rcond=None)[0]
    doc["gains"]["ki"] = {"model": "poly33", "coordinate": "inverse_x3", "x": {"mean": 0.0, "std": x_std},
                          "y": {"mean": y_mean, "std": y_std},
                          "terms": [[i, j, float(v)] for (i, j), v in zip(powers, c)]}
    doc["controller"]["gain_bounds"]["ki"][0] = 0.0  # the least-squares fit dips a little below the table's lowest Ki
    return doc


@pytest.fixture(scope="module")
def documents(tmp_path_factory):
    """{C name: (GainSchedule, header)}: the committed headers and three exported here."""
    folder = tmp_path_factory.mktemp("headers")
    out = {axis: (GainSchedule.load(SURFACES / f"{axis}.json"), SURFACES / f"{axis}.h") for axis in ("pitch", "roll")}
    texts = {f"paper_{axis}": ((SURFACES / "paper" / f"{axis}.json").read_text(), None) for axis in ("pitch", "roll")}
    texts["inverse_poly"] = (json.dumps(_inverse_poly_document()), "inverse_poly")
    texts["infeasible"] = (json.dumps(_infeasible_document()), "infeasible")
    texts["stairs_infeasible"] = (json.dumps(_infeasible_document("stair_limits", 0.0)), "stairs_infeasible")
    for name, (text, c_name) in texts.items():
        header = folder / f"{name}.h"
        header.write_text(header_text(text, name, c_name))
        out[name] = (GainSchedule(json.loads(text)), header)
    return out


@pytest.fixture(scope="module")
def libraries(documents, tmp_path_factory):
    headers = {name: header for name, (_, header) in documents.items()}
    return {p: firmware.CLibrary(firmware.build(headers, tmp_path_factory.mktemp(p), p == "float"), list(headers),
                                 p == "float") for p in PRECISIONS}


# --------------------------------------------------------------------------------------
# Build and headers

def test_compiler_missing_is_an_error_that_says_so(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(firmware.CompilerError, match="no C compiler: 'no-such-compiler-here' is not on PATH"):
        firmware.compiler()


@pytest.mark.parametrize("precision", PRECISIONS)
def test_runtime_and_both_headers_compile_warning_free(tmp_path, precision):
    """gimbal.c and one translation unit with surfaces/pitch.h and roll.h, under
    -std=c99 -pedantic -Wall -Wextra -Werror -Wconversion -Wdouble-promotion -Wshadow
    (build raises on any output of the compiler; without a compiler it fails here)."""
    headers = {axis: SURFACES / f"{axis}.h" for axis in ("pitch", "roll")}
    single = precision == "float"
    lib = firmware.CLibrary(firmware.build(headers, tmp_path, single), list(headers), single)
    assert set(lib.schedules) == {"pitch", "roll"}
    assert all(lib.lib.gimbal_schedule_check(s) == 0 for s in lib.schedules.values())
    print(f"\n{precision}: {' '.join(firmware.WARNINGS)}: no warnings")


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_committed_headers_are_their_json_exported(axis):
    text = (SURFACES / f"{axis}.json").read_bytes()
    header = (SURFACES / f"{axis}.h").read_text()
    assert header == header_text(text, f"surfaces/{axis}.json"), \
        f"surfaces/{axis}.h is stale: python -m design export-c (make surfaces)"
    assert f'.json_sha256 = "{hashlib.sha256(text).hexdigest()}"' in header
    assert f"static const gimbal_schedule gimbal_schedule_{axis} = {{" in header


@pytest.mark.slow
def test_export_c_command_writes_the_committed_headers_and_refuses_a_bad_file(tmp_path):
    code, _, err = cli("export-c", "--out", tmp_path, SURFACES / "pitch.json", SURFACES / "roll.json")
    assert code == 0, err
    for axis in ("pitch", "roll"):
        assert (tmp_path / f"{axis}.h").read_bytes() == (SURFACES / f"{axis}.h").read_bytes()
    doc = json.loads((SURFACES / "pitch.json").read_text())
    doc["controller"]["gain_bounds"]["kp"] = [0.1, 1.0]  # the surface leaves its bounds
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    code, _, err = cli("export-c", bad)
    assert code == 2 and "gains.kp" in err and not (tmp_path / "bad.h").exists(), err


# --------------------------------------------------------------------------------------
# Gains

INFEASIBLE = [[0, 0], [2, 5], [5, 10], [3, 10]]
"""Points of the motion limits' table given no safe motion in a copy of pitch's document: a corner,
the interior, the far corner and an edge."""


def _infeasible_document(section: str = "motion_limits", value=None) -> dict:
    doc = json.loads((SURFACES / "pitch.json").read_text())
    ml = doc[section]
    for k, c in INFEASIBLE:
        ml["values"][k][c] = ml["slowest"] if value is None else value
    ml["infeasible"] = INFEASIBLE
    return doc


def _limits(schedule: GainSchedule, x2, x3, which: str = "motion") -> tuple[np.ndarray, np.ndarray]:
    """GainSchedule.motion_limit (or stair_limit) point by point: the values (inf, or 0 Hz, where it raised
    NoSafeMotion) and gimbal_motion_limit's (gimbal_stair_limit's) flags as Python sees them (clamped 1, no
    safe motion 2)."""
    from design.runtime import NoSafeMotion

    read, never = (schedule.motion_limit, math.inf) if which == "motion" else (schedule.stair_limit, 0.0)
    values, flags = [], []
    for a, b in zip(x2.tolist(), x3.tolist()):
        clamped = int(schedule.lookup(a, b)[1])
        try:
            values.append(read(a, b))
            flags.append(clamped)
        except NoSafeMotion:
            values.append(never)
            flags.append(clamped | 2)
    return np.array(values), np.array(flags)


def _points(schedule: GainSchedule, rng, n: int = N_POINTS):
    """(X2, X3): n random points, half inside the domain and half around and far outside
    it, as float32 values (the float runtime gets the same numbers), then every grid node
    and five far points."""
    levels, widths = np.array(schedule.domain.x3), np.array(schedule.domain.x2_halfwidth)
    span = levels[-1] - levels[0]
    x3_in = rng.uniform(levels[0], levels[-1], n // 2)
    x2_in = rng.uniform(-1, 1, n // 2) * np.interp(x3_in, levels, widths)
    x3_out = rng.uniform(levels[0] - 0.5 * span, levels[-1] + 0.5 * span, n - n // 2)
    x2_out = rng.uniform(-2, 2, n - n // 2) * widths.max()
    nodes = [(u * a, v) for v, a in zip(levels, widths) for u in np.linspace(-1, 1, schedule.domain.x2_points)]
    far = [(1e30, 1e30), (-1e30, -1e30), (1e-30, 1e-30), (-0.0, levels[0]), (0.0, -1e30)]
    x2, x3 = np.concatenate([x2_in, x2_out]), np.concatenate([x3_in, x3_out])
    x2, x3 = (v.astype(np.float32).astype(float) for v in (x2, x3))
    extra = np.array(nodes + far)
    return np.concatenate([x2, extra[:, 0]]), np.concatenate([x3, extra[:, 1]])


@pytest.mark.slow
@pytest.mark.parametrize("name", DOCUMENTS)
def test_gains_equal_python_inside_and_outside_the_domain(name, documents, libraries, rng):
    schedule = documents[name][0]
    x2, x3 = _points(schedule, rng)
    looked = [schedule.lookup(a, b) for a, b in zip(x2.tolist(), x3.tolist())]
    ref = np.array([g for g, _ in looked])
    ref_flags = np.array([c for _, c in looked], dtype=int)
    gains, flags = libraries["double"].gains(name, x2, x3)
    rel = np.abs(gains - ref) / np.maximum(np.abs(ref), 1e-300)
    print(f"\n{name}: {len(x2)} points, {ref_flags.sum()} clamped; double: max relative difference {rel.max():.3g}")
    assert rel.max() <= 1e-12, f"{name}: double gains off Python's at X2, X3 = {x2[rel.argmax() // 3]}, " \
                               f"{x3[rel.argmax() // 3]}"
    np.testing.assert_array_equal(flags, ref_flags, err_msg=f"{name}: double clamp flags")

    # float: the same points (float32 values, but the grid nodes), float arithmetic
    gains, flags = libraries["float"].gains(name, x2, x3)
    rel = np.abs(gains - ref) / np.maximum(np.abs(ref), 1e-300)
    # where the point lies within float rounding of the domain's edge the float clamp may decide otherwise
    levels = schedule.domain.x3
    a = np.interp(x3, levels, schedule.domain.x2_halfwidth)
    edge = (np.abs(np.abs(x2) - a) <= 1e-6 * a) | (np.abs(x3 - levels[0]) <= 1e-6 * levels[0]) | \
        (np.abs(x3 - levels[-1]) <= 1e-6 * levels[-1])
    edge[N_POINTS:] = True
    print(f"{name}: float: max relative difference {rel.max():.3g}, clamp flags differ at "
          f"{int(np.sum(flags != ref_flags))} points ({int(edge.sum())} within rounding of the edge)")
    assert rel.max() <= 1e-5, f"{name}: float gains off Python's at X2, X3 = {x2[rel.argmax() // 3]}, " \
                              f"{x3[rel.argmax() // 3]}"
    np.testing.assert_array_equal(flags[~edge], ref_flags[~edge], err_msg=f"{name}: float clamp flags")


@pytest.mark.parametrize("precision", PRECISIONS)
def test_gains_refuse_non_finite_input_and_leave_gains_untouched(precision, documents, libraries):
    lib, schedule = libraries[precision], documents["pitch"][0]
    for x2, x3 in [(np.nan, 8.0), (0.0, np.nan), (np.inf, 8.0), (0.0, -np.inf), (np.nan, np.inf)]:
        with pytest.raises(ValueError):
            schedule.lookup(x2, x3)
        gains = (lib.real * 3)(7.0, 8.0, 9.0)
        assert lib.lib.gimbal_gains(lib.schedules["pitch"], x2, x3, gains) == -1
        assert list(gains) == [7.0, 8.0, 9.0]


# --------------------------------------------------------------------------------------
# Motion limits

@pytest.mark.parametrize("name", ["pitch", "roll", "infeasible"])
def test_motion_limit_equals_python_inside_and_outside_the_domain(name, documents, libraries, rng):
    """gimbal_motion_limit against GainSchedule.motion_limit at 20000 points in and around the domain
    (the design's documents carry limits): double to 1e-12 relative, float to 1e-5, the same flags
    (clamped, no safe motion) in double; inf for no safe motion in both and in motion_limit_array."""
    schedule = documents[name][0]
    assert schedule.motion_limits is not None, f"surfaces/{name}.json has no motion_limits (make surfaces)"
    x2, x3 = _points(schedule, rng, 20_000)
    ref, ref_flags = _limits(schedule, x2, x3)
    np.testing.assert_allclose(schedule.motion_limit_array(x2, x3), ref, rtol=1e-12)
    safe = np.isfinite(ref)
    assert (~safe).any() == bool(schedule.motion_limits.infeasible), name
    for precision, tol in (("double", 1e-12), ("float", 1e-5)):
        ramps, flags = libraries[precision].motion_limits(name, x2, x3)
        both = safe & np.isfinite(ramps)
        rel = np.abs(ramps[both] - ref[both]) / ref[both]
        print(f"\n{name} {precision}: motion limit max relative difference {rel.max():.3g}, "
              f"no safe motion at {(~safe).sum()} points")
        assert rel.max() <= tol, f"{name} {precision}: motion limit off Python's at X2, X3 = " \
                                 f"{x2[both][rel.argmax()]}, {x3[both][rel.argmax()]}"
        assert np.array_equal(np.isinf(ramps), flags & 2 == 2), f"{name} {precision}: inf without the flag"
        if precision == "double":
            np.testing.assert_array_equal(flags, ref_flags)
    ml = schedule.motion_limits
    assert np.all((ref[safe] >= ml.fastest) & (ref[safe] <= ml.slowest))


@pytest.mark.parametrize("name", ["pitch", "roll", "stairs_infeasible"])
def test_stair_limit_equals_python_inside_and_outside_the_domain(name, documents, libraries, rng):
    """gimbal_stair_limit against GainSchedule.stair_limit at 20000 points: double to 1e-12 relative, float to
    1e-5, the same flags in double; 0 Hz and the flag where there is no safe climb, in both and in
    stair_limit_array."""
    schedule = documents[name][0]
    assert schedule.stair_limits is not None, f"surfaces/{name}.json has no stair_limits (make surfaces)"
    x2, x3 = _points(schedule, rng, 20_000)
    ref, ref_flags = _limits(schedule, x2, x3, "stairs")
    np.testing.assert_allclose(schedule.stair_limit_array(x2, x3), ref, rtol=1e-12)
    safe = ref_flags & 2 == 0
    assert (~safe).any() == bool(schedule.stair_limits.infeasible), name
    for precision, tol in (("double", 1e-12), ("float", 1e-5)):
        values, flags = libraries[precision].stair_limits(name, x2, x3)
        both = safe & (flags & 2 == 0)
        scale = schedule.stair_limits.frequency       # the frequencies run down to 0: relative to the climb's
        diff = np.abs(values[both] - ref[both]) / scale
        print(f"\n{name} {precision}: stair limit max difference {diff.max():.3g} of the climb, "
              f"no safe climb at {(~safe).sum()} points")
        assert diff.max() <= tol, f"{name} {precision}: stair limit off Python's"
        assert np.all(values[flags & 2 == 2] == 0.0)
        if precision == "double":
            np.testing.assert_array_equal(flags, ref_flags)


@pytest.mark.parametrize("which", ["motion", "stairs"])
@pytest.mark.parametrize("precision", PRECISIONS)
def test_no_safe_motion_at_every_infeasible_point_and_in_every_cell_touching_one(precision, which, documents, libraries,
                                                                                   rng):
    """At each infeasible point, and at random points of every cell with one among its corners, Python
    raises NoSafeMotion, motion_limit_array gives inf (stair_limit_array 0 Hz), C returns GIMBAL_NO_SAFE_MOTION
    with INFINITY (0 Hz); in the cells touching none (sampled), a ramp (a frequency above 0) from both."""
    from design.runtime import NoSafeMotion

    name = "infeasible" if which == "motion" else "stairs_infeasible"
    schedule, lib = documents[name][0], libraries[precision]
    limits = schedule.motion_limits if which == "motion" else schedule.stair_limits
    read, read_array, c_read = ((schedule.motion_limit, schedule.motion_limit_array, lib.motion_limits)
                                if which == "motion" else
                                (schedule.stair_limit, schedule.stair_limit_array, lib.stair_limits))
    never = limits.never
    dom, n = schedule.domain, len(limits.table.values[0])
    levels, cols = len(dom.x3), np.linspace(-1, 1, n)
    touching = {(k, i) for lk, lc in INFEASIBLE for k in (lk - 1, lk) for i in (lc - 1, lc)
                if 0 <= k < levels - 1 and 0 <= i < n - 1}
    assert len(touching) == 1 + 4 + 1 + 2  # the corners' one cell, the interior's four, the edge's two

    def point(k, i, t, w):      # X3 linear between levels k, k + 1; u between columns i, i + 1
        x3 = dom.x3[k] + t * (dom.x3[k + 1] - dom.x3[k])
        return (cols[i] + w * (cols[i + 1] - cols[i])) * np.interp(x3, dom.x3, dom.x2_halfwidth), x3

    inside = [point(k, i, *rng.uniform(0.02, 0.98, 2)) for k, i in sorted(touching) for _ in range(25)]
    nodes = [(cols[c] * dom.x2_halfwidth[k], dom.x3[k]) for k, c in INFEASIBLE]
    others = [point(k, i, *rng.uniform(0.02, 0.98, 2)) for k in range(levels - 1) for i in range(n - 1)
              if (k, i) not in touching for _ in range(3)]
    for group, unsafe in ((inside + nodes, True), (others, False)):
        x2, x3 = (np.array(v, dtype=np.float32).astype(float) for v in zip(*group))
        values, flags = c_read(name, x2, x3)
        assert np.array_equal(flags & 2 == 2, np.full(len(x2), unsafe)), (precision, unsafe)
        assert np.array_equal(values == never, np.full(len(x2), unsafe))
        assert np.array_equal(read_array(x2, x3) == never, np.full(len(x2), unsafe))
        for a, b in zip(x2.tolist(), x3.tolist()):
            if unsafe:
                with pytest.raises(NoSafeMotion, match="no safe motion for the box"):
                    read(a, b)
            else:
                assert read(a, b) != never


@pytest.mark.parametrize("precision", PRECISIONS)
def test_motion_limit_refused_without_limits_or_for_non_finite_input(precision, documents, libraries):
    """A paper document has no limits: Python raises NoMotionLimits, C returns -1 and leaves the ramp."""
    from design.runtime.schedule import NoMotionLimits

    lib = libraries[precision]
    with pytest.raises(NoMotionLimits, match="no motion_limits"):
        documents["paper_pitch"][0].motion_limit(0.0, 8.0)
    for name, x2, x3 in [("paper_pitch", 0.0, 8.0), ("pitch", np.nan, 8.0), ("pitch", 0.0, np.inf)]:
        ramp = lib.real(7.0)
        assert lib.lib.gimbal_motion_limit(ctypes.c_void_p(lib.schedules[name]), lib.real(x2), lib.real(x3),
                                           ctypes.byref(ramp)) == -1
        assert ramp.value == 7.0


# --------------------------------------------------------------------------------------
# The adaptive controller in the simulator

RUNS = {  # Table 2's adaptive controllers (design/studies/table2.py CONTROLLERS, RUNS): document, estimator, sensors
    "adaptive": ("{axis}", "identifying", EXACT),
    "adaptive-noisy": ("{axis}", "identifying", NOISY),   # gyro only: the filtered regressor
    "adaptive-paper-estimator": ("{axis}", "paper", EXACT),
    "paper": ("paper_{axis}", "paper", EXACT),             # the paper's polynomial surfaces
}


class _Tee:
    """The first controller drives the plant; the others are stepped with the same sensor
    readings at every sample. Their commands and the Python one's state are kept."""

    def __init__(self, drive, *others):
        self.controllers = (drive, *others)
        self.commands = [[] for _ in self.controllers]
        self.python_states = []

    @property
    def state(self):  # what simulate logs: the driving controller's estimates and gains
        return self.controllers[0].state

    def step(self, *args, **kwargs):
        for c, out in zip(self.controllers, self.commands):
            out.append(c.step(*args, **kwargs))
        self.python_states.append(self.controllers[1].state)
        return self.commands[0][-1]


def _run(cfg, controller, case, sensors, faults=None):
    """One Table 2 case as design.studies.table2.run_case simulates it, with any controller."""
    profile = cfg.experiment_profile()
    return simulate(PlantSetup.from_config(cfg, case.x), controller, profile, profile.end + cfg.experiment.after,
                    cfg.controller.sample_time, sensors=sensors, faults=faults)


def _controllers(documents, libraries, name, sample_time, estimator):
    """The C controller in double, the Python one, the C one in float."""
    schedule = documents[name][0]
    c_double, c_float = (firmware.CController(schedule, sample_time, estimator, library=libraries[p], name=name)
                         for p in PRECISIONS)
    return c_double, AdaptiveController(schedule, sample_time, estimator=estimator), c_float


def _tee_run(cfg, documents, libraries, axis, run, case, faults=None):
    """A Table 2 case driven by the C controller (double), the Python and the float C
    controllers beside it: (log, commands C double, Python, C float, Python states)."""
    doc, estimator, sensors = RUNS[run]
    tee = _Tee(*_controllers(documents, libraries, doc.format(axis=axis), cfg.controller.sample_time, estimator))
    log = _run(cfg, tee, case, sensors, faults)
    return (log, *(np.array(c) for c in tee.commands), tee.python_states)


@pytest.mark.slow
@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_table2_cases_with_the_c_controller(axis, run, documents, libraries):
    """Every Table 2 case with the C controller driving the plant and the Python one (and the
    float C one) given the same readings at every sample: the commands, and the estimates
    and gains. With the double commands equal, this is the Python controller's own run."""
    cfg = load_axis(axis)
    limit = cfg.plant.torque_limit
    for case in cfg.cases:
        log, c_double, python, c_float, states = _tee_run(cfg, documents, libraries, axis, run, case)
        d_double, d_float = np.abs(c_double - python).max(), np.abs(c_float - python).max()
        print(f"\n{axis} {case.name:10s} {run:24s}: max |torque difference| double {d_double:.3g} N m, "
              f"float {d_float / limit:.3g} of the torque limit", end="")
        where = f"{axis} {case.name} {run}"
        np.testing.assert_array_less(np.abs(c_double - python), 1e-9, err_msg=f"{where}: double torque")
        np.testing.assert_array_less(np.abs(c_float - python), 1e-4 * limit, err_msg=f"{where}: float torque")
        for k, values in (("x{}_est", [s.x_estimate for s in states]), ("x{}_f", [s.x_filtered for s in states]),
                          ("{}", [s.gains for s in states])):
            names = [k.format(j) for j in (1, 2, 3)] if k != "{}" else ["kp", "ki", "kd"]
            np.testing.assert_allclose(log[names].to_numpy(), np.array(values), rtol=1e-12, atol=0,
                                       err_msg=f"{where}: {names}")


@pytest.mark.slow
@pytest.mark.parametrize("run", ["adaptive", "adaptive-noisy"])
@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_float_controller_driving_the_plant(axis, run, documents, libraries):
    """The float C controller in the loop (its own trajectory) against the Python one in
    the loop, on the case with the most to learn (3 kg offset), the identifying estimator."""
    cfg = load_axis(axis)
    doc, estimator, sensors = RUNS[run]
    c_double, python, c_float = _controllers(documents, libraries, doc.format(axis=axis), cfg.controller.sample_time,
                                             estimator)
    py, flt = (_run(cfg, c, cfg.cases[1], sensors) for c in (python, c_float))
    d = max(np.abs(flt[k] - py[k]).max() for k in ("command", "torque"))
    print(f"\n{axis} {cfg.cases[1].name} {run}: float in the loop, max |torque difference| "
          f"{d / cfg.plant.torque_limit:.3g} of the torque limit")
    assert d <= 1e-4 * cfg.plant.torque_limit


@pytest.mark.slow
@pytest.mark.parametrize("axis, run", [("pitch", "adaptive"), ("roll", "adaptive-noisy")])
def test_nan_imu_window_holds_the_same_torque(axis, run, documents, libraries):
    cfg = load_axis(axis)
    window = (6.0, 6.3)  # while the platform tilts
    log, *commands, _ = _tee_run(cfg, documents, libraries, axis, run, cfg.cases[1], Faults(imu_nan=[window]))
    t = log["time"].to_numpy()
    inside = (t >= window[0]) & (t < window[1])
    held = np.flatnonzero(inside)[0] - 1
    python = commands[1]
    for command, tol in zip(commands, (1e-9, 0.0, 1e-4 * cfg.plant.torque_limit)):
        assert np.all(command[inside] == command[held]), "the command is held through the window"
        np.testing.assert_array_less(np.abs(command - python), tol + 1e-300)
    print(f"\n{axis} {run}: NaN IMU {window[0]}-{window[1]} s: held {python[held]:.9f} N m (Python), "
          f"{commands[0][held]:.9f} (C double), {commands[2][held]:.9f} (C float)")


@pytest.mark.parametrize("axis, estimator, sensors", [("pitch", "identifying", EXACT), ("roll", "identifying", NOISY),
                                                      ("pitch", "paper", EXACT)])
@pytest.mark.slow
def test_batch_of_c_controllers_equals_the_python_batch(axis, estimator, sensors, documents, libraries):
    """gimbal_controller_step_many through CBatchController, as the Monte Carlo drives it."""
    cfg = load_axis(axis)
    schedule = documents[axis][0]
    x = draw_luggage(cfg, 6).x
    profile = cfg.experiment_profile()
    logs = [simulate_batch(PlantSetup.from_config(cfg, x), ctrl, profile, 3.0, cfg.controller.sample_time,
                           sensors=sensors)
            for ctrl in (BatchController(schedule, 6, cfg.controller.sample_time, estimator),
                         firmware.CBatchController(schedule, 6, cfg.controller.sample_time, estimator,
                                                   library=libraries["double"]))]
    d = np.abs(logs[1].torque - logs[0].torque).max()
    print(f"\n{axis} {estimator}: 6 boxes, max |torque difference| {d:.3g} N m")
    assert d <= 1e-9
    np.testing.assert_allclose(logs[1].x_filtered, logs[0].x_filtered, rtol=1e-12, atol=0)


def test_controller_refuses_a_slower_loop_and_resets_to_a_fresh_one(documents, libraries):
    schedule = documents["pitch"][0]
    lib = libraries["double"]
    for dt in (0.002, 0.0, float("nan")):
        with pytest.raises(ValueError, match="sample_time"):
            firmware.CController(schedule, dt, library=lib, name="pitch")
    raw = np.zeros(lib.layout["controller"] // 8)
    assert lib.lib.gimbal_controller_init_estimator(raw.ctypes.data, lib.schedules["pitch"], 0.002, 0) == -1
    inputs = lib.inputs(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert lib.lib.gimbal_controller_step(raw.ctypes.data, ctypes.byref(inputs)) == 0.0  # a refused one commands 0

    rng = np.random.default_rng(3)
    samples = np.column_stack([rng.normal(0, s, 500) for s in (0.02, 0.1, 1.0, 0.2, 0.3, 0.02, 1.0)])
    ctrl = firmware.CController(schedule, 0.001, library=lib, name="pitch")
    first = ctrl.run(samples)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.run(samples), first)
    py = AdaptiveController(schedule, 0.001)
    np.testing.assert_array_equal(first, [py.step(*s[:4], s[4], alpha=s[5], platform_accel=s[6]) for s in samples])


def test_a_lost_acceleration_sample_teaches_the_estimator_nothing(documents, libraries):
    """NaN is "not given" in C: a direct-form stream with one theta'' missing runs that
    sample in the filtered form, whose filters (re)start there and learn nothing, as the
    Python's direct form learns nothing from a NaN sample: the estimates stay equal."""
    schedule = documents["roll"][0]
    rng = np.random.default_rng(4)
    samples = np.column_stack([rng.normal(0, s, 400) for s in (0.02, 0.1, 1.0, 0.2, 0.3, 0.02, 1.0)])
    samples[200, 2] = np.nan
    py = AdaptiveController(schedule, 0.001)
    ctrl = firmware.CController(schedule, 0.001, library=libraries["double"], name="roll")
    for s in samples:
        py.step(*s[:4], s[4], alpha=s[5], platform_accel=s[6])
        ctrl.step(*s[:4], s[4], alpha=s[5], platform_accel=s[6])
        np.testing.assert_array_equal(ctrl.state.x_estimate, py.state.x_estimate)


# --------------------------------------------------------------------------------------
# Sample time, bounded estimates, IMU dropouts

FLOAT_MS = float(np.float32(0.001))  # 0.001f: 1.00000005e-3 s, 5e-8 above the design's 1 ms


def _samples(seed: int, n: int) -> np.ndarray:
    """n random samples, the columns of firmware.INPUTS (every input given)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.normal(0, s, n) for s in (0.02, 0.1, 1.0, 0.2, 0.3, 0.02, 1.0)])


@pytest.mark.parametrize("precision", PRECISIONS)
def test_sample_time_is_checked_in_double_within_1e6_and_not_below_a_thousandth(precision, documents, libraries):
    """gimbal_controller_init returns 0 / -1 as the Python controller accepts / refuses, in both
    builds (float: the sample time itself a float); a refused controller commands 0 N m."""
    schedule, lib = documents["pitch"][0], libraries[precision]
    raw = np.zeros(lib.layout["controller"] // 8)
    inputs = lib.inputs(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for dt in (0.001, FLOAT_MS, 0.001 * (1 + 5e-7), 0.0005, 1.001e-6):
        assert lib.lib.gimbal_controller_init(raw.ctypes.data, lib.schedules["pitch"], dt) == 0, dt
        assert lib.lib.gimbal_controller_step(raw.ctypes.data, ctypes.byref(inputs)) < 0, dt
        AdaptiveController(schedule, dt)
    for dt in (0.001 * (1 + 2e-6), 0.002, 0.999e-6, 2e-11, 1e-300, 0.0, -0.001, math.nan, math.inf):
        assert lib.lib.gimbal_controller_init(raw.ctypes.data, lib.schedules["pitch"], dt) == -1, dt
        assert lib.lib.gimbal_controller_step(raw.ctypes.data, ctypes.byref(inputs)) == 0.0, dt
        with pytest.raises(ValueError, match="sample_time"):
            AdaptiveController(schedule, dt)
    with pytest.raises(ValueError, match="a thousandth of the design's period"):
        AdaptiveController(schedule, 2e-11)


def test_a_float_sample_time_runs_as_in_python(documents, libraries):
    schedule = documents["roll"][0]
    samples = _samples(5, 500)
    ctrl = firmware.CController(schedule, FLOAT_MS, library=libraries["double"], name="roll")
    py = AdaptiveController(schedule, FLOAT_MS)
    np.testing.assert_array_equal(ctrl.run(samples), [py.step(*s[:4], s[4], alpha=s[5], platform_accel=s[6])
                                                      for s in samples])


def _box(schedule):
    spread = np.array(schedule.identifying.prior_std)
    return schedule.x_empty - ESTIMATE_BOX * spread, schedule.x_empty + ESTIMATE_BOX * spread


@pytest.mark.parametrize("estimator", ["identifying", "paper"])
@pytest.mark.parametrize("name", ["pitch", "roll", "paper_pitch"])
def test_absurd_accelerations_keep_the_filtered_estimate_finite_and_in_its_box(name, estimator, documents, libraries):
    """theta'' = +-1e308, +-1e300, +-inf or NaN at every other sample (the rest ordinary), with
    and without phi'': the filtered X and the gains stay finite and inside the box, the double
    C equal to the Python to the bit (the unbounded filter went to NaN in C, and Python's
    lookup raised). 1e300 is finite enough for both estimators to return an estimate far
    outside the box (the identifying one keeps it: it learns from the sample), which the box
    then holds."""
    schedule = documents[name][0]
    low, high = _box(schedule)
    samples = np.repeat(_samples(6, 300), 2, axis=0)
    samples[1::2, 2] = np.resize([1e308, -1e308, np.inf, -np.inf, np.nan, 1e300, -1e300, 1e308], 300)
    samples[450:, 6] = np.nan  # the identifying estimator's filtered form
    c_double, python, c_float = _controllers(documents, libraries, name, 0.001, estimator)
    worst, outside = 0.0, 0
    for k, s in enumerate(samples.tolist()):
        args, kwargs = (*s[:4], s[4]), dict(alpha=s[5], platform_accel=None if math.isnan(s[6]) else s[6])
        u = python.step(*args, **kwargs)
        assert c_double.step(*args, **kwargs) == u, k
        uf = c_float.step(*args, **kwargs)
        assert math.isfinite(uf) and abs(uf) <= schedule.torque_limit
        for ctrl, tol in ((python, 0.0), (c_double, 0.0), (c_float, 1e-6)):
            x = ctrl.state.x_filtered
            assert np.all(np.isfinite(x)) and all(math.isfinite(g) for g in ctrl.state.gains), (k, x)
            assert np.all(x >= low - tol * np.abs(low)) and np.all(x <= high + tol * np.abs(high)), (k, x)
        np.testing.assert_array_equal(c_double.state.x_filtered, python.state.x_filtered)
        np.testing.assert_array_equal(c_double.state.x_estimate, python.state.x_estimate)
        worst = max(worst, float(np.max(np.abs(python.state.x_filtered - schedule.x_empty)
                                        / np.array(schedule.identifying.prior_std))))
        outside += bool(np.any((python.state.x_estimate < low) | (python.state.x_estimate > high)))
    assert outside > 0  # the box did hold something
    print(f"\n{name} {estimator}: theta'' +-1e308/1e300/inf/NaN: estimate outside the box at {outside} samples, "
          f"filtered X within {worst:.3g} spreads of x_empty, C double equal to Python at every sample")


def test_a_filtered_estimate_that_overflows_starts_again_at_the_empty_box():
    """A box wider than the doubles (prior spreads of 1e307): the filtered X driven to one
    edge and then fed the other overflows, and starts again at x_empty; the C (built for
    this document, double) as the Python at every sample."""
    doc = json.loads((SURFACES / "pitch.json").read_text())
    doc["estimator"]["identifying"]["prior_std"] = [1e307] * 3
    schedule = GainSchedule(doc)
    python = AdaptiveController(schedule, 0.001, estimator="paper")
    c = firmware.CController(schedule, 0.001, "paper")
    for k in range(3001):
        acc = 1e308 if k < 3000 else -1e308  # torque 1 N m: X1's estimate +-1.6e308, fed to the filter as +-1e308
        assert c.step(0.0, 0.0, acc, 0.0, torque=1.0) == python.step(0.0, 0.0, acc, 0.0, torque=1.0), k
        np.testing.assert_array_equal(c.state.x_filtered, python.state.x_filtered)
        if k == 2999:
            assert python.state.x_filtered[0] > 9.9e307
    np.testing.assert_array_equal(python.state.x_filtered, schedule.x_empty)
    assert python.state.nonfinite_resets == c.state.nonfinite_resets == 1  # the restart, counted alike


@pytest.mark.parametrize("estimator", ["identifying", "paper"])
def test_held_samples_count_the_unusable_imu_samples_in_a_row(estimator, documents, libraries):
    samples = _samples(7, 300)
    samples[50:60, 0] = np.nan       # theta lost for 10 samples
    samples[100:103, 1] = np.inf     # theta_dot
    samples[150, :2] = np.nan        # both
    samples[200:204, 0] = 1e308      # finite but the PID's terms overflow: held too (as Python)
    bad = ~(np.isfinite(samples[:, 0]) & np.isfinite(samples[:, 1]))
    expected, run = [], 0
    for b in bad:
        run = run + 1 if b else 0
        expected.append(run)
    controllers = _controllers(documents, libraries, "pitch", 0.001, estimator)
    for k, s in enumerate(samples.tolist()):
        held = []
        for ctrl in controllers:
            ctrl.step(*s[:4], s[4], alpha=s[5], platform_accel=s[6])
            held.append(ctrl.state.held_samples)
        assert held[0] == held[1] == held[2], (k, held)
        if not 200 <= k < 204:
            assert held[1] == expected[k], (k, held, expected[k])
    assert [c.state.held_samples for c in controllers] == [0, 0, 0]
    assert [c.state.nonfinite_resets for c in controllers] == [0, 0, 0]  # lost samples restart nothing
    controllers[0].step(math.nan, 0.0, 0.0, 0.0)
    controllers[0].reset()
    assert controllers[0].state.held_samples == 0
    print(f"\n{estimator}: held_samples equal in Python, C double and C float; longest run {max(expected)}")


# --------------------------------------------------------------------------------------
# Schedule checks, NULL, build options, C++

_CHECKS = r"""/* gimbal_schedule_check and the NULL guards (tests/test_c_runtime.py) */
#include <stdio.h>
#include "gimbal.h"
#include "pitch.h"          /* lookup tables */
#include "paper_pitch.h"    /* polynomials */

#define BAD(what) bad(&s, what, __LINE__)
#define CHECK(cond) check(cond, #cond, __LINE__)

static int failures;

static void check(int ok, const char *what, int line)
{
    if (!ok) {
        printf("line %d: %s\n", line, what);
        failures++;
    }
}

/* the mutated schedule refused by the check and by init, which leaves the controller refused */
static void bad(const gimbal_schedule *s, const char *what, int line)
{
    gimbal_controller c;
    gimbal_inputs in = {GIMBAL_REAL(0.1), GIMBAL_REAL(0.0), GIMBAL_NOT_GIVEN, GIMBAL_REAL(0.0),
                        GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN};
    check(gimbal_schedule_check(s) == -1, what, line);
    check(gimbal_controller_init(&c, s, GIMBAL_REAL(0.001)) == -1 && !c.enabled
          && gimbal_controller_step(&c, &in) == GIMBAL_REAL(0.0), what, line);
}

int main(void)
{
    const gimbal_real nan = GIMBAL_NOT_GIVEN, inf = (gimbal_real)INFINITY;
    const gimbal_schedule *pitch = &gimbal_schedule_pitch, *poly = &gimbal_schedule_paper_pitch;
    gimbal_schedule s;
    gimbal_real x3[6], width[6], values[6 * 41], gains[3] = {0}, out[1];
    gimbal_term terms[64];
    gimbal_controller c;
    gimbal_inputs in = {GIMBAL_REAL(0.1), GIMBAL_REAL(0.0), GIMBAL_NOT_GIVEN, GIMBAL_REAL(0.0),
                        GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN};
    size_t k;

    CHECK(pitch->domain.levels == 6 && pitch->gains[0].kind == GIMBAL_TABLE && poly->gains[0].kind == GIMBAL_POLY
          && poly->gains[0].n_terms <= 64);
    CHECK(gimbal_schedule_check(pitch) == 0 && gimbal_schedule_check(poly) == 0);
    for (k = 0; k < 6; k++) {
        x3[k] = pitch->domain.x3[k];
        width[k] = pitch->domain.x2_halfwidth[k];
    }
    for (k = 0; k < 6 * 41; k++)
        values[k] = pitch->gains[0].values[k];
    for (k = 0; k < poly->gains[0].n_terms; k++)
        terms[k] = poly->gains[0].terms[k];

    /* domain */
    s = *pitch; s.domain.levels = 1; BAD("one level");
    s = *pitch; s.domain.levels = 0; BAD("no level");
    s = *pitch; s.domain.x3 = NULL; BAD("x3 NULL");
    s = *pitch; s.domain.x2_halfwidth = NULL; BAD("half-widths NULL");
    s = *pitch; s.domain.x3 = x3; x3[2] = x3[1]; BAD("levels not strictly ascending"); x3[2] = pitch->domain.x3[2];
    s = *pitch; s.domain.x3 = x3; x3[4] = nan; BAD("NaN level"); x3[4] = pitch->domain.x3[4];
    s = *pitch; s.domain.x3 = x3; x3[0] = -x3[0]; BAD("negative level"); x3[0] = pitch->domain.x3[0];
    s = *pitch; s.domain.x2_halfwidth = width; width[3] = GIMBAL_REAL(0.0); BAD("zero half-width");
    s = *pitch; s.domain.x3 = x3; s.domain.x2_halfwidth = width; width[3] = pitch->domain.x2_halfwidth[3];
    CHECK(gimbal_schedule_check(&s) == 0);   /* the copies restored */

    /* models */
    s = *pitch; s.gains[1].kind = (gimbal_model_kind)7; BAD("unknown kind");
    s = *pitch; s.gains[1].coordinate = (gimbal_coordinate)5; BAD("unknown coordinate");
    s = *pitch; s.gains[0].n_u = 1; BAD("n_u 1");
    s = *pitch; s.gains[0].values = NULL; BAD("table NULL");
    s = *pitch; s.gains[0].values = values; values[100] = inf; BAD("infinite table value");
    s = *poly; s.gains[0].deg_x = GIMBAL_MAX_DEGREE + 1u; BAD("degree beyond the power buffers");
    s = *poly; s.gains[0].deg_y = 0u; BAD("a term's power beyond its degree");
    s = *poly; s.gains[0].terms = terms; terms[1].i = (uint8_t)(poly->gains[0].deg_x + 1u); BAD("term power");
    terms[1] = poly->gains[0].terms[1];
    s = *poly; s.gains[0].terms = terms; terms[2].c = nan; BAD("NaN coefficient"); terms[2] = poly->gains[0].terms[2];
    s = *poly; s.gains[0].terms = NULL; BAD("terms NULL");
    s = *poly; s.gains[0].n_terms = 0; BAD("no term");
    s = *poly; s.gains[0].x_std = GIMBAL_REAL(0.0); BAD("zero x spread");
    s = *poly; s.gains[0].y_mean = nan; BAD("NaN y mean");
    s = *poly; s.gains[0].terms = terms; CHECK(gimbal_schedule_check(&s) == 0);
    s = *pitch; s.gains[2].kind = GIMBAL_FIXED; s.gains[2].value = GIMBAL_REAL(-1.0); BAD("negative fixed gain");
    s = *pitch; s.gains[2].kind = GIMBAL_FIXED; s.gains[2].value = nan; BAD("NaN fixed gain");
    s = *pitch; s.gain_bounds[1][0] = GIMBAL_REAL(200.0); BAD("lower bound above the upper");
    s = *pitch; s.gain_bounds[1][1] = inf; BAD("infinite bound");
    s = *pitch; s.gain_bounds[0][0] = GIMBAL_REAL(-1.0); BAD("negative bound");

    /* plant, estimators, controller */
    s = *pitch; s.plant.x_empty[1] = inf; BAD("x_empty");
    s = *pitch; s.plant.torque_limit = GIMBAL_REAL(0.0); BAD("torque limit");
    s = *pitch; s.plant.damping = GIMBAL_REAL(-0.1); BAD("damping");
    s = *pitch; s.plant.gravity = nan; BAD("gravity");
    s = *pitch; s.estimator.w1[1] = GIMBAL_REAL(0.0); BAD("w1 scale");
    s = *pitch; s.estimator.smoothing_time_constant = GIMBAL_REAL(0.0); BAD("smoothing");
    s = *pitch; s.estimator.identifying.prior_std[2] = GIMBAL_REAL(0.0); BAD("prior spread");
    s = *pitch; s.estimator.identifying.filter = nan; BAD("filter");
    s = *pitch; s.estimator.identifying.memory = GIMBAL_REAL(-1.0); BAD("memory");
    s = *pitch; s.estimator.identifying.x3_min = GIMBAL_REAL(0.0); BAD("x3_min");
    s = *pitch; s.controller.sample_time = GIMBAL_REAL(0.0); BAD("sample time");
    s = *pitch; s.controller.integrator_limit = GIMBAL_REAL(0.0); BAD("integrator limit");
    s = *pitch; s.controller.d_filter = GIMBAL_REAL(-1.0); BAD("d filter");
    s = *pitch; s.controller.loop_delay = nan; BAD("loop delay");
    /* a filter so slow the warm-up count overflows: a valid schedule, refused at this period */
    s = *pitch; s.estimator.identifying.filter = GIMBAL_REAL(1e9);
    CHECK(gimbal_schedule_check(&s) == 0 && gimbal_controller_init(&c, &s, GIMBAL_REAL(0.001)) == -1);

    /* NULL, and a refused controller */
    CHECK(gimbal_schedule_check(NULL) == -1);
    CHECK(gimbal_controller_init(NULL, pitch, GIMBAL_REAL(0.001)) == -1);
    CHECK(gimbal_controller_init(&c, NULL, GIMBAL_REAL(0.001)) == -1 && !c.enabled);
    CHECK(gimbal_controller_init_estimator(&c, pitch, GIMBAL_REAL(0.001), (gimbal_estimator)9) == -1);
    CHECK(gimbal_gains(NULL, GIMBAL_REAL(0.0), GIMBAL_REAL(8.0), gains) == -1);
    CHECK(gimbal_gains(pitch, GIMBAL_REAL(0.0), GIMBAL_REAL(8.0), NULL) == -1);
    CHECK(gimbal_controller_step(NULL, &in) == GIMBAL_REAL(0.0));
    gimbal_controller_reset(NULL);
    gimbal_controller_step_many(NULL, 1, &in, out);
    CHECK(gimbal_controller_init(&c, pitch, GIMBAL_REAL(0.002)) == -1
          && gimbal_controller_step(&c, &in) == GIMBAL_REAL(0.0));
    gimbal_controller_reset(&c);
    CHECK(!c.enabled && c.schedule == NULL && gimbal_controller_step(&c, &in) == GIMBAL_REAL(0.0));
    CHECK(gimbal_controller_init(&c, pitch, GIMBAL_REAL(0.001)) == 0
          && gimbal_controller_step(&c, NULL) == GIMBAL_REAL(0.0));
    CHECK(gimbal_controller_step(&c, &in) < GIMBAL_REAL(0.0));
    out[0] = GIMBAL_REAL(7.0);
    gimbal_controller_step_many(&c, 1, NULL, out);
    gimbal_controller_step_many(&c, 1, &in, NULL);
    CHECK(out[0] == GIMBAL_REAL(7.0));
    printf("%d failures\n", failures);
    return failures != 0;
}
"""


@pytest.mark.parametrize("precision", PRECISIONS)
def test_schedule_check_and_null_guards_in_a_c_program(precision, documents, tmp_path):
    """A C program (the firmware's flags, every warning an error) that mutates the committed
    pitch.h and the paper's polynomial pitch one field at a time: every bad schedule refused
    by gimbal_schedule_check and by init; NULL caught everywhere."""
    source = tmp_path / "checks.c"
    source.write_text(_CHECKS)
    program = tmp_path / "checks"
    flags = [*firmware.WARNINGS, "-O2", "-ffp-contract=off", *(["-DGIMBAL_FLOAT32"] if precision == "float" else [])]
    build = subprocess.run([*firmware.compiler(), *flags, f"-I{firmware.C_DIR}", f"-I{SURFACES}",
                            f"-I{documents['paper_pitch'][1].parent}", str(firmware.C_DIR / "gimbal.c"), str(source),
                            "-o", str(program), "-lm"], capture_output=True, text=True)
    assert build.returncode == 0 and not build.stderr.strip(), build.stderr
    run = subprocess.run([str(program)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "0 failures", run.stdout
    print(f"\n{precision}: {_CHECKS.count('BAD(')-1} bad schedules refused, NULL caught")


@pytest.mark.parametrize("option", ["-ffast-math", "-ffinite-math-only"])
def test_gimbal_c_refuses_to_compile_without_isfinite(option):
    run = subprocess.run([*firmware.compiler(), "-std=c99", option, f"-I{firmware.C_DIR}", "-fsyntax-only",
                          str(firmware.C_DIR / "gimbal.c")], capture_output=True, text=True)
    assert run.returncode != 0 and "-ffast-math and -ffinite-math-only make isfinite() always true" in run.stderr


def test_gimbal_h_links_from_cpp(tmp_path):
    """gimbal.h in a C++ file (extern "C"), the schedule in its one C file."""
    cxx = os.environ.get("CXX", "c++")
    if shutil.which(cxx) is None:
        pytest.skip(f"no C++ compiler ({cxx!r})")
    (tmp_path / "pitch.c").write_text('#include "gimbal.h"\n#include "pitch.h"\n'
                                      "const gimbal_schedule *pitch_schedule(void);\n"
                                      "const gimbal_schedule *pitch_schedule(void)\n"
                                      "{ return &gimbal_schedule_pitch; }\n")
    (tmp_path / "main.cpp").write_text(
        '#include "gimbal.h"\n'
        'extern "C" const gimbal_schedule *pitch_schedule(void);\n'
        "int main()\n{\n    gimbal_controller c;\n    if (gimbal_controller_init(&c, pitch_schedule(), 0.001) != "
        "0)\n        return 1;\n    const gimbal_inputs in = {0.1, 0.0, GIMBAL_NOT_GIVEN, 0.0, GIMBAL_NOT_GIVEN, "
        "GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN};\n    return gimbal_controller_step(&c, &in) < 0.0 ? 0 : 2;\n}\n")
    include = [f"-I{firmware.C_DIR}", f"-I{SURFACES}"]
    objects = []
    for source in (firmware.C_DIR / "gimbal.c", tmp_path / "pitch.c"):
        objects.append(tmp_path / f"{source.stem}.o")
        run = subprocess.run([*firmware.compiler(), *firmware.WARNINGS, "-O2", "-ffp-contract=off", *include, "-c",
                              str(source), "-o", str(objects[-1])], capture_output=True, text=True)
        assert run.returncode == 0 and not run.stderr.strip(), run.stderr
    program = tmp_path / "main"
    run = subprocess.run([cxx, "-std=c++11", "-pedantic", "-Wall", "-Wextra", "-Werror", *include,
                          str(tmp_path / "main.cpp"), *map(str, objects), "-o", str(program), "-lm"],
                         capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr.strip(), run.stderr
    assert subprocess.run([str(program)]).returncode == 0
