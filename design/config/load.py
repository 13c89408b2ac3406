"""Reading and checking an axis configuration (design/axes/<axis>.toml) before any work.

Loading validates the whole file and reports each problem with the name of its key
(:class:`ConfigError`); the helpers (:func:`number`, :func:`integer`, :func:`known`) serve
every configuration file of the project.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..runtime.contract import AXES, GAIN_NAMES
from ..runtime.models import COORDINATES
from .schema import (
    CONFIG_DIR,
    FIT_MAX_DEGREE,
    AxisConfig,
    Case,
    ConfigError,
    ControllerConfig,
    EstimatorConfig,
    ExperimentConfig,
    GainBounds,
    Grid,
    MonteCarloConfig,
    MotionLimitsConfig,
    ObjectiveConfig,
    Physical,
    PlantConfig,
    ScenarioConfig,
    SolverConfig,
    StairsConfig,
    UncertaintyConfig,
)

__all__ = ["load_axis", "config_from_dict", "known", "number", "integer", "read_toml"]

# --------------------------------------------------------------------------------------
# Loading and validation

_SECTIONS = {
    "grid": Grid,
    "physical": Physical,
    "plant": PlantConfig,
    "controller": ControllerConfig,
    "estimator": EstimatorConfig,
    "scenario": ScenarioConfig,
    "objective": ObjectiveConfig,
    "solver": SolverConfig,
    "experiment": ExperimentConfig,
    "stairs": StairsConfig,
    "montecarlo": MonteCarloConfig,
    "uncertainty": UncertaintyConfig,
    "motion_limits": MotionLimitsConfig,
}
_GAINS = GAIN_NAMES


def known(data: dict, names: set, prefix: str) -> None:
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key")


def _build(cls, data: Any, where: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table")
    known(data, {f.name for f in dataclasses.fields(cls)}, f"{where}.")
    required = {f.name for f in dataclasses.fields(cls)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}
    missing = sorted(required - set(data))
    if missing:
        raise ConfigError(f"{where}.{missing[0]}: missing")
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        v = data[f.name]
        if isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        values[f.name] = v
    return cls(**values)


def number(value, key: str, *, positive=False, nonneg=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{key}: must be a finite number, got {value!r}")
    if positive and not value > 0:
        raise ConfigError(f"{key}: must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise ConfigError(f"{key}: must be >= 0, got {value!r}")
    return float(value)


def integer(value, key: str, minimum: int, maximum: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{key}: must be an integer >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise ConfigError(f"{key}: must be an integer <= {maximum}, got {value!r}")


# Sizes no real design reaches, refused before any work: each multiplies memory or solve time.
X2_POINTS_MAX = 1001         # the paper's grid has 41 X2 values per level; 1001 is 25 times denser
LEVELS_MAX = 100             # luggage levels (the paper's 6); the sweep solves levels * x2_points points
FREQUENCY_POINTS_MAX = 10_000  # the Ms evaluation's grid (120 in the design), per solve
SIMULATION_STEPS_MAX = 1_000_000  # RK4 steps of one design simulation (the design's: 2.7 s / 2 ms = 1350)
TILT_MAX_DEG = 60.0          # a robot's tilt, a stair's slope: a gimbal's range, not a number's


def _levels(values, key: str, levels: int, **checks) -> None:
    """One finite number per luggage level under ``key``."""
    if len(values) != levels:
        raise ConfigError(f"{key}: {len(values)} values for {levels} levels")
    for k, v in enumerate(values):
        number(v, f"{key}[{k}]", **checks)


def _check_grid(g: Grid) -> None:
    if len(g.x3) < 2:
        raise ConfigError(f"grid.x3: needs at least two levels, got {len(g.x3)}")
    if len(g.x2_halfwidth) != len(g.x3):
        raise ConfigError(f"grid.x2_halfwidth: {len(g.x2_halfwidth)} values for {len(g.x3)} levels of grid.x3")
    if len(g.x3) > LEVELS_MAX:
        raise ConfigError(f"grid.x3: at most {LEVELS_MAX} levels, got {len(g.x3)}")
    _levels(g.x3, "grid.x3", len(g.x3), positive=True)
    for k in range(1, len(g.x3)):  # the empty box first, each level's luggage heavier: more inertia, less X3
        if not g.x3[k] < g.x3[k - 1]:
            raise ConfigError(f"grid.x3[{k}]: levels must decrease strictly (more luggage, more inertia), got "
                              f"{g.x3[k]!r} after {g.x3[k - 1]!r}")
    _levels(g.x2_halfwidth, "grid.x2_halfwidth", len(g.x3), positive=True)
    integer(g.x2_points, "grid.x2_points", 2, X2_POINTS_MAX)


def _per_level(value, key: str, levels: int) -> tuple[tuple[str, Any], ...]:
    """(key, value) of a setting given once or once per luggage level."""
    if not isinstance(value, tuple):
        return ((key, value),)
    if len(value) != levels:
        raise ConfigError(f"{key}: {len(value)} values for {levels} levels")
    return tuple((f"{key}[{k}]", v) for k, v in enumerate(value))


def _check_physical(ph: Physical, g: Grid) -> None:
    number(ph.empty_mass, "physical.empty_mass", positive=True)
    number(ph.empty_cp, "physical.empty_cp")
    for key, v in _per_level(ph.luggage_cg_depth, "physical.luggage_cg_depth", len(g.x3)):
        number(v, key)
    _levels(ph.luggage_mass, "physical.luggage_mass", len(g.x3), nonneg=True)
    for k in range(1, len(ph.luggage_mass)):
        if not ph.luggage_mass[k] > ph.luggage_mass[k - 1]:
            raise ConfigError(f"physical.luggage_mass[{k}]: must increase strictly level by level (the levels of "
                              f"grid.x3), got {ph.luggage_mass[k]!r} after {ph.luggage_mass[k - 1]!r}")
    if np.any(ph.x1(g.x3) >= 0):
        raise ConfigError("physical: X1 must be negative at every level (centre of gravity below the axis)")


_SIGNED = {"scenario.tilt_deg", "plant.pivot_height"}                           # any finite number
_NONNEG = {"scenario.start", "scenario.hold", "controller.loop_delay"}          # >= 0; the rest > 0


def _check_numbers(cfg: AxisConfig) -> None:
    for section, obj in (("plant", cfg.plant), ("controller", cfg.controller), ("scenario", cfg.scenario)):
        for f in dataclasses.fields(obj):
            key = f"{section}.{f.name}"
            number(getattr(obj, f.name), key, positive=key not in _SIGNED | _NONNEG, nonneg=key in _NONNEG)
    hold = cfg.grid.holding_torque_max
    if cfg.plant.torque_limit <= hold:
        raise ConfigError(f"plant.torque_limit: {cfg.plant.torque_limit} N m is not above the grid's largest "
                          f"holding torque {hold:.3f} N m (max x2_halfwidth / x3)")
    sc = cfg.scenario
    if sc.start + 2 * sc.ramp + sc.hold >= sc.duration:
        raise ConfigError("scenario.duration: must be longer than start + 2 ramp + hold")
    if sc.step > sc.duration / 10:
        raise ConfigError("scenario.step: too coarse for scenario.duration")
    if sc.duration / sc.step > SIMULATION_STEPS_MAX:
        raise ConfigError(f"scenario.step: {sc.step!r} s makes {sc.duration / sc.step:.3g} steps of scenario.duration, "
                          f"at most {SIMULATION_STEPS_MAX}")
    if not abs(sc.tilt_deg) <= TILT_MAX_DEG:
        raise ConfigError(f"scenario.tilt_deg: must be within +-{TILT_MAX_DEG:g} deg, got {sc.tilt_deg!r}")


def _check_objective(ob: ObjectiveConfig, levels: int) -> None:
    for f in dataclasses.fields(ob):
        key = f"objective.{f.name}"
        v = getattr(ob, f.name)
        if f.name == "frequency_points":
            integer(v, key, 2, FREQUENCY_POINTS_MAX)
        elif f.name == "corner_max_sensitivity":
            if number(v, key) <= 1:
                raise ConfigError(f"{key}: must be > 1, got {v!r}")
        elif f.name == "max_sensitivity":
            for where, m in _per_level(v, key, levels):
                if number(m, where) <= 1:
                    raise ConfigError(f"{where}: must be > 1, got {m!r}")
        else:
            number(v, key, positive=f.name in ("frequency_min", "frequency_max", "scale"), nonneg=True)
    if ob.robust_weight > 1:
        raise ConfigError(f"objective.robust_weight: must be in [0, 1], got {ob.robust_weight!r}")
    if ob.frequency_max <= ob.frequency_min:
        raise ConfigError("objective.frequency_max: must be above objective.frequency_min")


def _check_estimator(es: EstimatorConfig) -> None:
    for key, pair in (("estimator.w1", es.w1), ("estimator.w3", es.w3)):
        if len(pair) != 2:
            raise ConfigError(f"{key}: expected [coefficient, torque scale]")
        number(pair[0], key)
        number(pair[1], key, positive=True)
    number(es.w2_cos_factor, "estimator.w2_cos_factor")
    for key in ("smoothing_time_constant", "memory", "filter", "noise", "prior_spread", "change_window",
                "change_threshold"):
        number(getattr(es, key), f"estimator.{key}", positive=True)


def _check_gains(cfg: AxisConfig) -> None:
    for name in _GAINS:
        b = cfg.gains[name]
        number(b.typical, f"gains.{name}.typical", positive=True)
        if b.fixed is not None:
            number(b.fixed, f"gains.{name}.fixed", nonneg=True)
        else:
            number(b.lower, f"gains.{name}.lower", nonneg=True)
            number(b.upper, f"gains.{name}.upper", positive=True)
            if b.upper <= b.lower:
                raise ConfigError(f"gains.{name}.upper: must be above gains.{name}.lower")
            if not b.lower <= b.typical <= b.upper:
                raise ConfigError(f"gains.{name}.typical: {b.typical!r} is outside [lower, upper] = "
                                  f"[{b.lower!r}, {b.upper!r}]")
        model = cfg.surfaces[name]
        if model not in ("fixed", "auto", "lut") and not (
                isinstance(model, str) and re.fullmatch(f"poly[0-{FIT_MAX_DEGREE}][0-{FIT_MAX_DEGREE}]", model)):
            raise ConfigError(f"surfaces.{name}: unknown model {model!r}, expected 'fixed', 'auto' (chosen by "
                              f"cross-validation), 'lut' or polyIJ with I, J <= {FIT_MAX_DEGREE}")
        if (model == "fixed") != (b.fixed is not None):
            raise ConfigError(f"surfaces.{name}: 'fixed' goes with gains.{name}.fixed and only with it")


def _check_solver(so: SolverConfig) -> None:
    if not so.starts:
        raise ConfigError("solver.starts: needs at least one starting point [kp, ki, kd]")
    for k, s in enumerate(so.starts):
        if len(s) != 3:
            raise ConfigError(f"solver.starts[{k}]: expected [kp, ki, kd]")
    number(so.max_wall_time, "solver.max_wall_time", positive=True)
    if not isinstance(so.jit, bool):
        raise ConfigError(f"solver.jit: must be true or false, got {so.jit!r}")
    if not isinstance(so.ipopt, dict):
        raise ConfigError("solver.ipopt: expected a table of IPOPT options")


def _check_experiment(ex: ExperimentConfig, cases: tuple[Case, ...]) -> None:
    number(ex.settle, "experiment.settle", nonneg=True)
    number(ex.after, "experiment.after", positive=True)
    number(ex.band_fraction, "experiment.band_fraction", positive=True)
    for c in cases:
        for f in ("mass", "inertia"):
            number(getattr(c, f), f"cases.{c.name}.{f}", positive=True)
        for f in ("cp", "ch"):
            number(getattr(c, f), f"cases.{c.name}.{f}")


def _check_montecarlo(mc: MonteCarloConfig, st: StairsConfig) -> None:
    integer(mc.runs, "montecarlo.runs", 1)
    integer(mc.seed, "montecarlo.seed", 0)
    for key, lo_min in (("mass", 0.0), ("cg_depth", None), ("offset", -1.0)):
        pair = getattr(mc, key)
        if len(pair) != 2 or not number(pair[0], f"montecarlo.{key}") <= number(pair[1], f"montecarlo.{key}"):
            raise ConfigError(f"montecarlo.{key}: expected [low, high] with low <= high, got {pair!r}")
        if lo_min is not None and pair[0] < lo_min:
            raise ConfigError(f"montecarlo.{key}: must be >= {lo_min}, got {pair!r}")
    if mc.offset[1] > 1.0:
        raise ConfigError("montecarlo.offset: a share of the domain's holding torque, within [-1, 1], got "
                          f"{mc.offset!r}")
    number(mc.change_mass, "montecarlo.change_mass", positive=True)
    for f in dataclasses.fields(st):
        number(getattr(st, f.name), f"stairs.{f.name}", positive=f.name not in ("tilt_deg", "amplitude_deg"))
    for name in ("tilt_deg", "amplitude_deg"):
        if not abs(getattr(st, name)) <= TILT_MAX_DEG:
            raise ConfigError(f"stairs.{name}: must be within +-{TILT_MAX_DEG:g} deg, got {getattr(st, name)!r}")
    if 2 * st.fade > st.climb:
        raise ConfigError("stairs.fade: twice the fade must fit in stairs.climb")


def _check_uncertainty(cfg: AxisConfig) -> None:
    """Each range [low, high] with low <= high, physical signs, and the design's nominal value inside."""
    un = cfg.uncertainty
    nominal = {"torque_lag": cfg.plant.torque_lag, "loop_delay": 0.0, "torque_constant": 1.0, "damping": 1.0,
               "friction": 0.0, "pivot_height": cfg.plant.pivot_height, "ramp": cfg.scenario.ramp, "tilt": 1.0}
    for name in UncertaintyConfig.RANGES:
        key, pair = f"uncertainty.{name}", getattr(un, name)
        if not isinstance(pair, tuple) or len(pair) != 2:
            raise ConfigError(f"{key}: expected [low, high], got {pair!r}")
        low, high = (number(v, key, nonneg=True) for v in pair)
        if not low <= high:
            raise ConfigError(f"{key}: expected [low, high] with low <= high, got {list(pair)!r}")
        if name in ("torque_lag", "torque_constant", "damping", "ramp", "tilt") and not low > 0:
            raise ConfigError(f"{key}: must be > 0, got {list(pair)!r}")
        if not low <= nominal[name] <= high:
            raise ConfigError(f"{key}: {list(pair)!r} does not hold the design's nominal {nominal[name]:g}")
    for name in ("imu_bias", "gyro_bias"):
        number(getattr(un, name), f"uncertainty.{name}", nonneg=True)


def _check_motion_limits(cfg: AxisConfig) -> None:
    ml = cfg.motion_limits
    integer(ml.columns, "motion_limits.columns", 3)
    if ml.columns % 2 == 0:
        raise ConfigError(f"motion_limits.columns: must be odd (a column at X2 = 0), got {ml.columns}")
    fastest = cfg.uncertainty.ramp[0]
    if not number(ml.slowest, "motion_limits.slowest") > fastest:
        raise ConfigError(f"motion_limits.slowest: must be above the fastest ramp uncertainty.ramp[0] = {fastest:g} s, "
                          f"got {ml.slowest!r}")
    for name in ("overshoot_margin", "settling_margin"):
        number(getattr(ml, name), f"motion_limits.{name}", nonneg=True)
    if not 0 < number(ml.resolution, "motion_limits.resolution") < 0.5:
        raise ConfigError(f"motion_limits.resolution: expected 0 < resolution < 0.5, got {ml.resolution!r}")
    if not 0 < number(ml.stairs_torque_share, "motion_limits.stairs_torque_share") <= 1:
        raise ConfigError("motion_limits.stairs_torque_share: expected 0 < share <= 1 (of plant.torque_limit), "
                          f"got {ml.stairs_torque_share!r}")


def _validate(cfg: AxisConfig) -> None:
    _check_grid(cfg.grid)
    _check_physical(cfg.physical, cfg.grid)
    _check_numbers(cfg)
    _check_objective(cfg.objective, len(cfg.grid.x3))
    _check_estimator(cfg.estimator)
    _check_gains(cfg)
    _check_solver(cfg.solver)
    _check_experiment(cfg.experiment, cfg.cases)
    _check_montecarlo(cfg.montecarlo, cfg.stairs)
    _check_uncertainty(cfg)
    _check_motion_limits(cfg)


def config_from_dict(data: dict) -> AxisConfig:
    """Build and validate an :class:`AxisConfig` from a parsed TOML document."""
    if not isinstance(data, dict):
        raise ConfigError("configuration: expected a table")
    top = {"axis", "gains", "surfaces", "cases", *_SECTIONS}
    known(data, top, "")
    for key in sorted(top - {"cases"}):
        if key not in data:
            raise ConfigError(f"{key}: missing")
    if data["axis"] not in AXES:
        raise ConfigError(f"axis: must be one of {AXES}, got {data['axis']!r}")
    sections = {name: _build(cls, data[name], name) for name, cls in _SECTIONS.items()}
    for name in ("gains", "surfaces"):
        if not isinstance(data[name], dict):
            raise ConfigError(f"{name}: expected a table")
        known(data[name], set(_GAINS) | ({"coordinate"} if name == "surfaces" else set()), f"{name}.")
        for g in _GAINS:
            if g not in data[name]:
                raise ConfigError(f"{name}.{g}: missing")
    gains = {g: _build(GainBounds, data["gains"][g], f"gains.{g}") for g in _GAINS}
    cases_data = data.get("cases", {})
    if not isinstance(cases_data, dict):
        raise ConfigError("cases: expected a table of cases")
    cases = tuple(_build(Case, {"name": n, **v}, f"cases.{n}") for n, v in cases_data.items())
    surfaces = {g: data["surfaces"][g] for g in _GAINS}
    coord = data["surfaces"].get("coordinate", "x3")
    if coord not in COORDINATES:
        raise ConfigError(f"surfaces.coordinate: expected one of {COORDINATES}, got {coord!r}")
    cfg = AxisConfig(axis=data["axis"], gains=gains, surfaces=surfaces, cases=cases, coordinate=coord, **sections)
    _validate(cfg)
    return cfg


def read_toml(path: Path) -> dict:
    """The parsed TOML of a configuration file; :class:`ConfigError` naming the file if it cannot be read."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: a folder, expected a configuration file")
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such configuration file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}), as TOML must be") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: nested too deep") from None


def load_axis(axis_or_path: str | Path) -> AxisConfig:
    """Load ``design/axes/<axis>.toml`` (or a TOML file by path) and validate it."""
    path = Path(axis_or_path)
    if str(axis_or_path) in AXES:
        path = CONFIG_DIR / f"{axis_or_path}.toml"
    data = read_toml(path)
    try:
        return config_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
