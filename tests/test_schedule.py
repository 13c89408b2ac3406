"""Surface files: every field the runtime reads is required and checked, by the parser and
by surfaces/schema.json alike; a file the runtime accepts is safe everywhere in its domain."""

import copy
import json
import math
import re
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from conftest import cli

from design.config import load_axis
from design.runtime import (
    AdaptiveController,
    GainSchedule,
    NoMotionLimits,
    SurfaceFileError,
    check_document,
    check_file,
)

ROOT = Path(__file__).resolve().parents[1]
GOOD = json.loads((ROOT / "surfaces" / "paper" / "pitch.json").read_text())  # polynomial surfaces
TABLES = json.loads((ROOT / "surfaces" / "pitch.json").read_text())         # lookup tables
SCHEMA = json.loads((ROOT / "surfaces" / "schema.json").read_text())
COMMITTED = ["pitch.json", "roll.json", "paper/pitch.json", "paper/roll.json"]


def _mutated(f):
    """GOOD changed by ``f``; a mutation tagged ``f.tables`` changes TABLES instead."""
    doc = copy.deepcopy(TABLES if getattr(f, "tables", False) else GOOD)
    f(doc)
    return doc


def _on_tables(f):
    f.tables = True
    return f


def _pop(*keys):
    def f(doc):
        for k in keys[:-1]:
            doc = doc[k]
        doc.pop(keys[-1])
    return f


def _set(value, *keys):
    def f(doc):
        for k in keys[:-1]:
            doc = doc[k]
        doc[keys[-1]] = value
    return f


# (field named in the message, mutation): each breaks what the runtime reads. Structural ones
# the schema refuses too; the last group is beyond what a JSON Schema can say.
STRUCTURAL = [
    ("schema", _set("gimbal-gain-surface/9", "schema")),
    ("axis", _set("yaw", "axis")),
    ("units", _set("deg", "units", "angle")),
    ("gains.kp.model", _pop("gains", "kp", "model")),
    ("gains.ki.model", _set("spline", "gains", "ki", "model")),
    ("gains.kp.terms[2]", lambda d: d["gains"]["kp"]["terms"][2].__setitem__(2, "0.5")),
    ("gains.ki.x.std", _set(0.0, "gains", "ki", "x", "std")),
    ("gains.ki.y.std", _set(-1.4, "gains", "ki", "y", "std")),
    ("gains.kx", _set({"fixed": 1.0}, "gains", "kx")),
    ("domain", _pop("domain")),
    ("domain.x2_points", _pop("domain", "x2_points")),
    ("plant.torque_limit", _set(0.0, "plant", "torque_limit")),
    ("plant.damping", _pop("plant", "damping")),
    ("plant.torque_lag", _pop("plant", "torque_lag")),                       # required from version 5 on
    ("plant.torque_lag", _set(-0.01, "plant", "torque_lag")),
    ("estimator.weights.w1", _set([1.2], "estimator", "weights", "w1")),
    ("estimator.smoothing_time_constant", _pop("estimator", "smoothing_time_constant")),
    ("controller", _pop("controller")),
    ("controller.d_filter", _pop("controller", "d_filter")),
    ("controller.integrator_limit", _set(-1.0, "controller", "integrator_limit")),
    ("controller.gain_bounds", _pop("controller", "gain_bounds")),
    ("source", _set("mine", "source")),
    ("gains.kp.fixed", _set(1.0, "gains", "kp", "fixed")),                   # fixed and a model at once
    ("gains.ki.colour", _set("red", "gains", "ki", "colour")),                # a key a gain does not have
    ("controller.gain_bounds.kx", _set([0.0, 1.0], "controller", "gain_bounds", "kx")),
    ("domain.x2_points", _set(41.5, "domain", "x2_points")),
    ("controller.sample_time", _pop("controller", "sample_time")),
    ("controller.loop_delay", _set(-0.001, "controller", "loop_delay")),
    ("gains.kp.coordinate", _pop("gains", "kp", "coordinate")),              # required from version 3 on
    ("gains.ki.coordinate", _set("x2", "gains", "ki", "coordinate")),
    ("gains.kd.coordinate", _on_tables(_set("mass", "gains", "kd", "coordinate"))),
    ("gains.kp.values", _on_tables(_pop("gains", "kp", "values"))),
    ("gains.ki.terms", _on_tables(_set([[0, 0, 1.0]], "gains", "ki", "terms"))),  # a table has no terms
    ("gains.kd.values[1]", _on_tables(lambda d: d["gains"]["kd"]["values"][1].__setitem__(3, "0.5"))),
]
SEMANTIC = [
    ("gains.kd.terms", lambda d: d["gains"]["kd"]["terms"].pop()),
    ("gains.kd.terms", lambda d: d["gains"]["kd"]["terms"][3].__setitem__(0, 7)),
    ("domain.x3", lambda d: d["domain"].update(x3=d["domain"]["x3"][::-1])),
    ("domain.x2_halfwidth", lambda d: d["domain"]["x2_halfwidth"].pop()),
    ("controller.gain_bounds.kd", _set([5.0, 1.0], "controller", "gain_bounds", "kd")),  # lower > upper
    ("controller.gain_bounds.kd", lambda d: d["controller"]["gain_bounds"]["kd"].__setitem__(1, 1.0)),
    ("gains.kp.values", _on_tables(lambda d: d["gains"]["kp"]["values"].pop())),        # a level without a row
    ("gains.ki.values", _on_tables(lambda d: d["gains"]["ki"]["values"][2].pop())),     # rows of unequal length
]


@pytest.mark.parametrize("field, mutation", STRUCTURAL + SEMANTIC, ids=[f for f, _ in STRUCTURAL + SEMANTIC])
def test_bad_surface_file_names_file_and_field(tmp_path, field, mutation):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_mutated(mutation)))
    with pytest.raises(SurfaceFileError) as info:
        GainSchedule.load(path)
    assert isinstance(info.value, ValueError)
    assert str(path) in str(info.value) and field in str(info.value), str(info.value)
    assert any(field in line for line in check_file(path))


@pytest.mark.parametrize("field, mutation", STRUCTURAL, ids=[f for f, _ in STRUCTURAL])
def test_schema_refuses_what_the_parser_refuses(field, mutation):
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(_mutated(mutation), SCHEMA, cls=jsonschema.Draft202012Validator)


def test_integers_as_json_schema_reads_them():
    """41.0 is an integer to JSON Schema; the parser agrees (the grid's points, term powers)."""
    doc = copy.deepcopy(GOOD)
    doc["domain"]["x2_points"] = 41.0
    doc["gains"]["kp"]["terms"][1][0] = 1.0
    jsonschema.validate(doc, SCHEMA, cls=jsonschema.Draft202012Validator)
    assert GainSchedule(doc).gains(1.0, 8.0) == GainSchedule(GOOD).gains(1.0, 8.0)


@pytest.mark.slow
@pytest.mark.parametrize("path", COMMITTED)
def test_schema_requires_every_field_the_runtime_reads(path):
    """Removing any one field of a committed file that the parser needs makes the schema
    refuse it too (and nothing the parser ignores is required by the schema)."""
    doc = json.loads((ROOT / "surfaces" / path).read_text())
    validator = jsonschema.Draft202012Validator(SCHEMA)
    assert validator.is_valid(doc)

    def leaves(d, prefix=()):
        for k, v in d.items():
            yield prefix + (k,)
            if isinstance(v, dict):
                yield from leaves(v, prefix + (k,))

    for keys in leaves(doc):
        broken = copy.deepcopy(doc)
        _pop(*keys)(broken)
        assert validator.is_valid(broken) == (check_document(broken) == []), keys


def test_not_json(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"schema": "gimbal-gain-surface/1", ')
    with pytest.raises(SurfaceFileError, match="broken.json: not JSON"):
        GainSchedule.load(path)


@pytest.mark.parametrize("mutation, message", [
    # a Kp coefficient of 1e300: the controller would run saturated with Kp near 1e300
    (lambda d: d["gains"]["kp"]["terms"][0].__setitem__(2, 1e300), "gains.kp: 1e+300"),
    # a negative Kd region (the constant term lowered until the minimum is below 0)
    (lambda d: d["gains"]["kd"]["terms"][0].__setitem__(2, d["gains"]["kd"]["terms"][0][2] - 1.5), "gains.kd: -"),
    # a Ki above the design's upper bound
    (lambda d: d["controller"]["gain_bounds"]["ki"].__setitem__(1, 0.02), "gains.ki: "),
        # the paper's Ki is about 0.066
])
def test_loading_refuses_gains_unsafe_in_the_domain(tmp_path, mutation, message):
    path = tmp_path / "unsafe.json"
    path.write_text(json.dumps(_mutated(mutation)))
    with pytest.raises(SurfaceFileError, match="gain bounds") as info:
        AdaptiveController.from_json(path, sample_time=0.001)
    assert message in str(info.value)
    assert len(check_file(path)) == 1


def test_schedule_keeps_every_gain_inside_its_bounds():
    s = GainSchedule.load(ROOT / "surfaces" / "pitch.json")
    x2, x3 = s.domain.samples(8)
    g = s.gains_array(np.concatenate([x2, 3 * x2]), np.concatenate([x3, x3 + 50]))
    for k, (lo, hi) in enumerate(s.gain_bounds):
        assert lo <= g[k].min() and g[k].max() <= hi
    assert s.gain_bounds == ((0.1, 50.0), (0.0, 100.0), (0.0, 10.0))  # design/axes/pitch.toml [gains]


def test_check_command(tmp_path):
    bad = tmp_path / "bad.json"
    doc = copy.deepcopy(GOOD)
    doc["gains"]["ki"]["x"]["std"] = 0
    doc["domain"]["x3"] = doc["domain"]["x3"][::-1]
    bad.write_text(json.dumps(doc))
    good = [str(ROOT / "surfaces" / p) for p in COMMITTED]
    assert cli("check", *good) == (0, "", "")
    code, out, _ = cli("check", good[0], bad)
    assert code == 2
    lines = out.strip().splitlines()
    assert len(lines) == 2, lines
    assert all(line.startswith(f"{bad}: ") for line in lines)
    assert any("gains.ki.x.std" in line for line in lines) and any("domain.x3" in line for line in lines)


def test_step_never_raises_and_stays_finite():
    """Any sensor values, finite or not, extreme or not: a finite torque within the limit."""
    ctrl = AdaptiveController.from_json(ROOT / "surfaces" / "roll.json", sample_time=0.001)
    values = [0.0, 1e-300, -1e300, 1e300, math.nan, math.inf, -math.inf, 3.0]
    for a in values:
        for b in values:
            u = ctrl.step(a, b, b * 1e10, a, torque=b)
            assert math.isfinite(u) and abs(u) <= ctrl.schedule.torque_limit
            assert all(math.isfinite(v) for v in ctrl.state.x_filtered)


# --------------------------------------------------------------------------------------
# Motion limits (schema version 4)

def _with_section(section, values=None, **changes):
    """pitch.json with its ``section`` (motion_limits, stair_limits) changed: its values and other keys."""
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    if values is not None:
        doc[section]["values"] = values
    doc[section].update(changes)
    return doc


def _with_limits(values=None, **changes):
    return _with_section("motion_limits", values, **changes)


def test_motion_limit_reads_the_table_like_a_gain_clamped_and_bilinear():
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    schedule = GainSchedule(doc)
    ml = doc["motion_limits"]
    dom = schedule.domain
    rows, n = ml["values"], len(ml["values"][0])
    # at the nodes, the values; between two levels at X2 = 0 (the middle column) linear in X3
    for k, (x3, a) in enumerate(zip(dom.x3, dom.x2_halfwidth)):
        for i, u in enumerate(np.linspace(-1, 1, n)):
            assert schedule.motion_limit(u * a, x3) == pytest.approx(rows[k][i], abs=1e-12)
    mid = (dom.x3[0] + dom.x3[1]) / 2
    assert schedule.motion_limit(0.0, mid) == pytest.approx((rows[0][n // 2] + rows[1][n // 2]) / 2, abs=1e-12)
    # outside the domain: the clamped point's, never extrapolated
    assert schedule.motion_limit(0.0, dom.x3[0] / 10) == schedule.motion_limit(0.0, dom.x3[0])
    assert schedule.motion_limit(1e9, dom.x3[-1]) == schedule.motion_limit(dom.x2_halfwidth[-1], dom.x3[-1])
    with pytest.raises(ValueError):
        schedule.motion_limit(math.nan, 8.0)


@pytest.mark.parametrize("change, message", [
    (dict(quantity="speed"), "motion_limits.quantity/unit"),
    (dict(fastest=2.0, slowest=1.0), "above slowest"),
    (dict(tilt_deg=-1.0), "tilt_deg"),
    (dict(envelope={"overshoot_deg": 2.0}), "motion_limits.envelope"),
    (dict(infeasible=[[99, 0]]), "motion_limits.infeasible"),
    (dict(extra=1), "motion_limits.extra: unknown key"),
])
def test_bad_motion_limits_are_refused_by_name(change, message):
    with pytest.raises(SurfaceFileError, match=message):
        GainSchedule(_with_limits(**change))


def test_motion_limits_outside_fastest_slowest_or_of_the_wrong_shape_are_refused():
    doc = _with_limits()
    rows = doc["motion_limits"]["values"]
    with pytest.raises(SurfaceFileError, match=r"motion_limits.values: every ramp must lie in"):
        GainSchedule(_with_limits([[0.01] * len(r) for r in rows]))
    with pytest.raises(SurfaceFileError, match="one row per level"):
        GainSchedule(_with_limits(rows[:-1]))


def test_motion_limits_only_in_version_4_and_absent_is_a_clear_error():
    doc = _with_limits()
    doc["schema"] = "gimbal-gain-surface/3"
    del doc["stair_limits"]
    with pytest.raises(SurfaceFileError, match="not part of schema version 3"):
        GainSchedule(doc)
    del doc["motion_limits"]
    schedule = GainSchedule(doc)   # a version-3 file still loads, without limits
    with pytest.raises(NoMotionLimits, match="no motion_limits"):
        schedule.motion_limit(0.0, 8.0)


def test_torque_lag_from_version_5_and_zero_before():
    """A version-4 document has no torque lag: it reads as 0 (the controller then models the torque
    as the last command, as before); version 5 carries it (surfaces/<axis>.json: 10 ms)."""
    import copy

    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    assert GainSchedule(doc).torque_lag == 0.01
    old = copy.deepcopy(doc)
    old["schema"] = "gimbal-gain-surface/4"
    old["plant"].pop("torque_lag")
    old.pop("stair_limits")
    assert GainSchedule(old).torque_lag == 0.0


# --------------------------------------------------------------------------------------
# Stair limits (schema version 6)

def _with_stairs(values=None, **changes):
    return _with_section("stair_limits", values, **changes)


def test_stair_limit_reads_the_table_like_a_gain_clamped_and_within_the_configured_climb():
    doc = json.loads((ROOT / "surfaces" / "pitch.json").read_text())
    schedule = GainSchedule(doc)
    sl, dom = schedule.stair_limits, schedule.domain
    rows, n = doc["stair_limits"]["values"], len(doc["stair_limits"]["values"][0])
    assert sl.frequency == load_axis("pitch").stairs.frequency
    for k, (x3, a) in enumerate(zip(dom.x3, dom.x2_halfwidth)):
        for i, u in enumerate(np.linspace(-1, 1, n)):
            if not sl.unsafe_cells[min(k, len(dom.x3) - 2), min(i, n - 2)]:
                assert schedule.stair_limit(u * a, x3) == pytest.approx(rows[k][i], abs=1e-12)
    assert schedule.stair_limit(0.0, dom.x3[-1]) == sl.frequency       # the empty box climbs as configured
    assert schedule.stair_limit(0.0, dom.x3[-1] * 10) == sl.frequency  # outside: the clamped point's
    x2, x3 = dom.samples(4)
    f = schedule.stair_limit_array(x2, x3)
    assert np.all((f >= 0) & (f <= sl.frequency)) and (f < sl.frequency).any()   # some boxes climb slower
    with pytest.raises(ValueError):
        schedule.stair_limit(math.nan, 8.0)


@pytest.mark.parametrize("change, message", [
    (dict(quantity="speed"), "stair_limits.quantity/unit"),
    (dict(unit="s"), "stair_limits.quantity/unit"),
    (dict(amplitude_deg=0.0), "stair_limits.amplitude_deg"),
    (dict(tilt_deg=-1.0), "stair_limits.tilt_deg"),
    (dict(torque_share=1.5), "stair_limits.torque_share"),
    (dict(frequency=math.inf), "stair_limits.frequency"),
    (dict(infeasible=[[0, 99]]), "stair_limits.infeasible"),
    (dict(extra=1), "stair_limits.extra: unknown key"),
])
def test_bad_stair_limits_are_refused_by_name(change, message):
    with pytest.raises(SurfaceFileError, match=message):
        GainSchedule(_with_stairs(**change))


def test_stair_limits_beyond_the_configured_climb_are_refused_and_only_in_version_6():
    rows = _with_stairs()["stair_limits"]["values"]
    with pytest.raises(SurfaceFileError, match=r"stair_limits.values: every frequency must lie in"):
        GainSchedule(_with_stairs([[9.0] * len(r) for r in rows]))
    with pytest.raises(SurfaceFileError, match=r"stair_limits.values: every frequency must lie in"):
        GainSchedule(_with_stairs([[-0.1] * len(r) for r in rows]))
    doc = _with_stairs()
    doc["schema"] = "gimbal-gain-surface/5"
    with pytest.raises(SurfaceFileError, match="stair_limits: not part of schema version 5"):
        GainSchedule(doc)
    del doc["stair_limits"]
    schedule = GainSchedule(doc)   # a version-5 file still loads, without stair limits
    with pytest.raises(NoMotionLimits, match="no stair_limits"):
        schedule.stair_limit(0.0, 8.0)


@pytest.mark.parametrize("bad, says", [("1", "X2 = '1': expected a real number"), (True, "X2 = True: expected a real"),
                                       (10**400, "non-finite input X2 = inf"), (math.nan, "non-finite input")])
def test_a_planner_asking_with_what_is_no_number_gets_one_clear_error(bad, says):
    """motion_limit, stair_limit and the gains take real numbers: a string or a bool is refused (before, '1'
    and True returned a limit), an int beyond the doubles reads as infinite (before, OverflowError), each one
    ValueError naming it; the array forms likewise."""
    s = GainSchedule.load(ROOT / "surfaces" / "pitch.json")
    for ask in (s.motion_limit, s.stair_limit, s.gains):
        with pytest.raises(ValueError, match=re.escape(says)):
            ask(bad, 8.0)
    with pytest.raises(ValueError, match="X2: expected real numbers"):
        s.motion_limit_array(np.array(["1", "2"]), np.array([8.0, 8.0]))
    with pytest.raises(ValueError, match="X3: expected real numbers"):
        s.gains_array(np.zeros(2), np.array([True, False]))
