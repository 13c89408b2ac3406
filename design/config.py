"""Axis configuration: one TOML file per axis read into frozen dataclasses.

Every value that does not come from the paper is marked in the TOML file as an assumption,
with its reason. Loading validates the whole file before anything is solved and reports
each problem with the name of its key (:class:`ConfigError`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .model.loop import LoopConstants
from .model.plant import GRAVITY, PendulumParams, x_from_physical
from .runtime.contract import AXES, GAIN_NAMES
from .runtime.domain import Domain
from .runtime.models import COORDINATES
from .model.scenario import PlatformProfile, StairProfile

__all__ = [
    "ConfigError",
    "AxisConfig",
    "Grid",
    "Physical",
    "PlantConfig",
    "ControllerConfig",
    "EstimatorConfig",
    "ScenarioConfig",
    "ObjectiveConfig",
    "GainBounds",
    "SolverConfig",
    "Case",
    "ExperimentConfig",
    "StairsConfig",
    "MonteCarloConfig",
    "AXES",
    "CONFIG_DIR",
    "load_axis",
    "config_from_dict",
]

CONFIG_DIR = Path(__file__).parent / "axes"


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range; the message names the key."""


@dataclass(frozen=True)
class Grid:
    """The paper's scheduling grid (paper eq. 16 and 21, PAPER.md §5)."""

    x3: tuple[float, ...]
    x2_halfwidth: tuple[float, ...]
    x2_points: int = 41

    def row(self, level: int) -> np.ndarray:
        """X2 of the grid points of one luggage level: ``linspace(-a, a, x2_points)``."""
        a = self.x2_halfwidth[level]
        return np.linspace(-a, a, self.x2_points)

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(level, X2, X3) of every grid point, level-major, X2 ascending within a level."""
        rows = [self.row(k) for k in range(len(self.x3))]
        level = [np.full(r.size, k) for k, r in enumerate(rows)]
        x3 = [np.full(r.size, c) for c, r in zip(self.x3, rows)]
        return np.concatenate(level), np.concatenate(rows), np.concatenate(x3)

    @property
    def domain(self) -> Domain:
        """The trapezoid the grid spans (levels sorted by X3), the scheduler's domain."""
        return Domain.from_levels(self.x3, self.x2_halfwidth, self.x2_points)

    @property
    def holding_torque_max(self) -> float:
        """The largest holding torque in the grid, max a / X3 (N m; PAPER.md §5)."""
        return max(a / c for a, c in zip(self.x2_halfwidth, self.x3))


@dataclass(frozen=True)
class Physical:
    """Physical assumptions behind X1 at each luggage level (not in the paper)."""

    empty_mass: float
    empty_cp: float
    luggage_cg_depth: float | tuple[float, ...]
    luggage_mass: tuple[float, ...]

    def x1(self, x3_levels) -> np.ndarray:
        """X1 = -g (M CP) / J per level, with J = 1/X3 from the grid (paper eq. 4).

        ``luggage_cg_depth`` is one depth for every level or one per level (m)."""
        m_cp = self.empty_mass * self.empty_cp + np.asarray(self.luggage_mass) * np.asarray(self.luggage_cg_depth)
        return -GRAVITY * m_cp * np.asarray(x3_levels)


@dataclass(frozen=True)
class PlantConfig:
    damping: float
    torque_limit: float
    torque_lag: float
    pivot_height: float


@dataclass(frozen=True)
class ControllerConfig:
    sample_time: float
    d_filter: float
    loop_delay: float
    integrator_limit: float


@dataclass(frozen=True)
class EstimatorConfig:
    w1: tuple[float, float]
    w2_cos_factor: float
    w3: tuple[float, float]
    smoothing_time_constant: float
    memory: float          # the identifying estimator: forgetting time constant (s)
    filter: float          # its filtered form's tau (s)
    noise: float           # the acceleration noise its data are weighted with (rad/s^2)
    prior_spread: float    # its prior's spread, in units of the grid's spread about the empty box
    change_window: float   # a load change: the low-pass of the squared residual (s)
    change_threshold: float  # ... and its threshold, in units of the noise squared


@dataclass(frozen=True)
class ScenarioConfig:
    tilt_deg: float
    start: float
    ramp: float
    hold: float
    duration: float
    step: float

    def profile(self, start: float | None = None) -> PlatformProfile:
        """The platform tilt of the design scenario (starting at ``start`` if given)."""
        return PlatformProfile(math.radians(self.tilt_deg), self.start if start is None else start,
                               self.ramp, self.hold)


@dataclass(frozen=True)
class ObjectiveConfig:
    tilt_weight: float
    robust_weight: float
    effort_weight: float
    noise_weight: float
    noise_theta: float
    noise_omega: float
    disturbance_torque: float
    max_sensitivity: float | tuple[float, ...]  # one bound, or one per luggage level (grid order)
    frequency_min: float
    frequency_max: float
    frequency_points: int
    scale: float
    service_max_sensitivity: float = 2.0  # the Ms every scheduled gain must keep, between grid points too

    def frequencies(self) -> np.ndarray:
        """The log-spaced frequencies (rad/s) at which the Ms constraint is imposed."""
        return np.logspace(np.log10(self.frequency_min), np.log10(self.frequency_max), self.frequency_points)


@dataclass(frozen=True)
class GainBounds:
    """Bounds of one gain; ``fixed`` set means the gain is not optimised. ``typical`` is the
    gain's order of magnitude: the optimiser works on gain / typical."""

    lower: float = 0.0
    upper: float = 0.0
    fixed: float | None = None
    typical: float = 1.0

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.fixed, self.fixed) if self.fixed is not None else (self.lower, self.upper)


@dataclass(frozen=True)
class SolverConfig:
    ipopt: dict = field(default_factory=dict)
    starts: tuple[tuple[float, float, float], ...] = ()
    max_wall_time: float = 30.0
    jit: bool = True


@dataclass(frozen=True)
class ExperimentConfig:
    """Table 2 runs (paper §4): settle with the luggage loaded, then the platform motion."""

    settle: float
    after: float
    band_fraction: float


@dataclass(frozen=True)
class StairsConfig:
    """The stair-climbing profile about this axis (:class:`design.model.scenario.StairProfile`),
    after ``experiment.settle`` s with the luggage loaded, simulated ``after`` s beyond it."""

    tilt_deg: float
    amplitude_deg: float
    frequency: float
    ramp: float
    climb: float
    fade: float
    after: float


@dataclass(frozen=True)
class MonteCarloConfig:
    """Random luggage for the Monte Carlo of the whole chain (:mod:`design.studies.montecarlo`):
    ``runs`` boxes from ``seed``, the luggage's mass (kg) and its centre of gravity's depth
    below the axis (m) uniform in their ranges, its holding torque a share of the domain's
    largest at that load uniform in ``offset``; X1 from the physical table, X3 from the
    grid's levels (J linear in the luggage mass between them). ``change_mass``: the mass
    added (or, when the box carries more, removed) mid-climb in the load-change runs (kg)."""

    runs: int
    seed: int
    mass: tuple[float, float]
    cg_depth: tuple[float, float]
    offset: tuple[float, float]
    change_mass: float


@dataclass(frozen=True)
class Case:
    """One experiment case (paper §4, Table 2) as physical properties of this axis."""

    name: str
    mass: float
    cp: float
    ch: float
    inertia: float

    @property
    def x(self) -> np.ndarray:
        return x_from_physical(PendulumParams(self.mass, self.cp, self.ch, self.inertia))


@dataclass(frozen=True)
class AxisConfig:
    axis: str
    grid: Grid
    physical: Physical
    plant: PlantConfig
    controller: ControllerConfig
    estimator: EstimatorConfig
    scenario: ScenarioConfig
    objective: ObjectiveConfig
    gains: dict[str, GainBounds]
    surfaces: dict[str, str]
    solver: SolverConfig
    experiment: ExperimentConfig
    stairs: StairsConfig
    montecarlo: MonteCarloConfig
    cases: tuple[Case, ...]
    coordinate: str = "x3"   # the scheduling coordinate of every surface: "x3" or "inverse_x3"

    @property
    def x_empty(self) -> np.ndarray:
        """X of the empty box: level 0 of the grid with X2 = 0."""
        return self.point(0, 0.0)

    @property
    def x1_levels(self) -> np.ndarray:
        """X1 of every luggage level, in grid order (:meth:`Physical.x1`)."""
        return self.physical.x1(self.grid.x3)

    @property
    def loop_constants(self) -> LoopConstants:
        """Dm, current-loop lag, derivative filter and dead time of the linearised loop."""
        return LoopConstants(self.plant.damping, self.plant.torque_lag, self.controller.d_filter,
                             self.controller.loop_delay)

    def design_profile(self) -> PlatformProfile:
        """The platform motion of the design scenario."""
        return self.scenario.profile()

    def experiment_profile(self) -> PlatformProfile:
        """The platform motion of the Table 2 runs: the design tilt after ``experiment.settle``."""
        return self.scenario.profile(start=self.experiment.settle)

    def stairs_profile(self) -> StairProfile:
        """The stair-climbing motion about this axis, after ``experiment.settle``."""
        st = self.stairs
        return StairProfile(math.radians(st.tilt_deg), math.radians(st.amplitude_deg), st.frequency,
                            self.experiment.settle, st.ramp, st.climb, st.fade)

    def point(self, level: int, x2: float) -> np.ndarray:
        """X = [X1, X2, X3] of the plant at luggage level ``level`` with this X2."""
        return np.array([self.x1_levels[level], x2, self.grid.x3[level]])

    def identifier_settings(self) -> dict:
        """The identifying estimator's settings (``estimator.identifying`` of the surface
        document, design.runtime.identifier.IdentifierSettings): the configured memory, filter and noise; a
        prior centred on the empty box whose spread is ``prior_spread`` times the grid's
        (the largest |X - X_empty| over the levels, X2 the largest half-width); X1 <= 0 (the
        centre of gravity below the axis) and X3 >= half the smallest level."""
        es, x1, x3 = self.estimator, self.x1_levels, np.asarray(self.grid.x3)
        spread = (np.max(np.abs(x1 - x1[0])), max(self.grid.x2_halfwidth), np.max(np.abs(x3 - x3[0])))
        return {"memory": es.memory, "filter": es.filter, "prior_std": [float(es.prior_spread * v) for v in spread],
                "noise": es.noise, "x1_max": 0.0, "x3_min": 0.5 * float(x3.min()),
                "change_window": es.change_window, "change_threshold": es.change_threshold}

    def max_sensitivity_at(self, x3: float) -> float:
        """The Ms bound of a plant with this X3: ``objective.max_sensitivity``, or, given one
        per luggage level, linear in X3 between the levels (constant beyond them)."""
        ms = self.objective.max_sensitivity
        if not isinstance(ms, tuple):
            return float(ms)
        order = np.argsort(self.grid.x3)
        return float(np.interp(x3, np.asarray(self.grid.x3)[order], np.asarray(ms, dtype=float)[order]))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def digest(self) -> str:
        """SHA-256 of the configuration's canonical JSON: the cache and provenance key."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def replace(self, **changes) -> "AxisConfig":
        return dataclasses.replace(self, **changes)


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
}
_GAINS = GAIN_NAMES
MAX_DEGREE = 5
"""Surface models: MATLAB's polyIJ with I, J <= 5 (the paper's poly51, poly45, poly43 among them), or fixed."""


def _known(data: dict, names: set, prefix: str) -> None:
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key")


def _build(cls, data: Any, where: str):
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table")
    _known(data, {f.name for f in dataclasses.fields(cls)}, f"{where}.")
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


def _number(value, key: str, *, positive=False, nonneg=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{key}: must be a finite number, got {value!r}")
    if positive and not value > 0:
        raise ConfigError(f"{key}: must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise ConfigError(f"{key}: must be >= 0, got {value!r}")
    return float(value)


def _integer(value, key: str, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{key}: must be an integer >= {minimum}, got {value!r}")


def _levels(values, key: str, levels: int, **checks) -> None:
    """One finite number per luggage level under ``key``."""
    if len(values) != levels:
        raise ConfigError(f"{key}: {len(values)} values for {levels} levels")
    for k, v in enumerate(values):
        _number(v, f"{key}[{k}]", **checks)


def _check_grid(g: Grid) -> None:
    if len(g.x3) < 2:
        raise ConfigError(f"grid.x3: needs at least two levels, got {len(g.x3)}")
    if len(g.x2_halfwidth) != len(g.x3):
        raise ConfigError(f"grid.x2_halfwidth: {len(g.x2_halfwidth)} values for {len(g.x3)} levels of grid.x3")
    _levels(g.x3, "grid.x3", len(g.x3), positive=True)
    _levels(g.x2_halfwidth, "grid.x2_halfwidth", len(g.x3), positive=True)
    _integer(g.x2_points, "grid.x2_points", 2)


def _per_level(value, key: str, levels: int) -> tuple[tuple[str, Any], ...]:
    """(key, value) of a setting given once or once per luggage level."""
    if not isinstance(value, tuple):
        return ((key, value),)
    if len(value) != levels:
        raise ConfigError(f"{key}: {len(value)} values for {levels} levels")
    return tuple((f"{key}[{k}]", v) for k, v in enumerate(value))


def _check_physical(ph: Physical, g: Grid) -> None:
    _number(ph.empty_mass, "physical.empty_mass", positive=True)
    _number(ph.empty_cp, "physical.empty_cp")
    for key, v in _per_level(ph.luggage_cg_depth, "physical.luggage_cg_depth", len(g.x3)):
        _number(v, key)
    _levels(ph.luggage_mass, "physical.luggage_mass", len(g.x3), nonneg=True)
    if np.any(ph.x1(g.x3) >= 0):
        raise ConfigError("physical: X1 must be negative at every level (centre of gravity below the axis)")


_SIGNED = {"scenario.tilt_deg", "plant.pivot_height"}                           # any finite number
_NONNEG = {"scenario.start", "scenario.hold", "controller.loop_delay"}          # >= 0; the rest > 0


def _check_numbers(cfg: AxisConfig) -> None:
    for section, obj in (("plant", cfg.plant), ("controller", cfg.controller), ("scenario", cfg.scenario)):
        for f in dataclasses.fields(obj):
            key = f"{section}.{f.name}"
            _number(getattr(obj, f.name), key, positive=key not in _SIGNED | _NONNEG, nonneg=key in _NONNEG)
    hold = cfg.grid.holding_torque_max
    if cfg.plant.torque_limit <= hold:
        raise ConfigError(f"plant.torque_limit: {cfg.plant.torque_limit} N m is not above the grid's largest "
                          f"holding torque {hold:.3f} N m (max x2_halfwidth / x3)")
    sc = cfg.scenario
    if sc.start + 2 * sc.ramp + sc.hold >= sc.duration:
        raise ConfigError("scenario.duration: must be longer than start + 2 ramp + hold")
    if sc.step > sc.duration / 10:
        raise ConfigError("scenario.step: too coarse for scenario.duration")


def _check_objective(ob: ObjectiveConfig, levels: int) -> None:
    for f in dataclasses.fields(ob):
        key = f"objective.{f.name}"
        v = getattr(ob, f.name)
        if f.name == "frequency_points":
            _integer(v, key, 2)
        elif f.name == "max_sensitivity":
            for where, m in _per_level(v, key, levels):
                if _number(m, where) <= 1:
                    raise ConfigError(f"{where}: must be > 1, got {m!r}")
        else:
            _number(v, key, positive=f.name in ("frequency_min", "frequency_max", "scale"), nonneg=True)
    if ob.robust_weight > 1:
        raise ConfigError(f"objective.robust_weight: must be in [0, 1], got {ob.robust_weight!r}")
    if ob.frequency_max <= ob.frequency_min:
        raise ConfigError("objective.frequency_max: must be above objective.frequency_min")


def _check_estimator(es: EstimatorConfig) -> None:
    for key, pair in (("estimator.w1", es.w1), ("estimator.w3", es.w3)):
        if len(pair) != 2:
            raise ConfigError(f"{key}: expected [coefficient, torque scale]")
        _number(pair[0], key)
        _number(pair[1], key, positive=True)
    _number(es.w2_cos_factor, "estimator.w2_cos_factor")
    for key in ("smoothing_time_constant", "memory", "filter", "noise", "prior_spread", "change_window",
                "change_threshold"):
        _number(getattr(es, key), f"estimator.{key}", positive=True)


def _check_gains(cfg: AxisConfig) -> None:
    for name in _GAINS:
        b = cfg.gains[name]
        _number(b.typical, f"gains.{name}.typical", positive=True)
        if b.fixed is not None:
            _number(b.fixed, f"gains.{name}.fixed", nonneg=True)
        else:
            _number(b.lower, f"gains.{name}.lower", nonneg=True)
            _number(b.upper, f"gains.{name}.upper", positive=True)
            if b.upper <= b.lower:
                raise ConfigError(f"gains.{name}.upper: must be above gains.{name}.lower")
        model = cfg.surfaces[name]
        if model not in ("fixed", "auto", "lut") and not (
                isinstance(model, str) and re.fullmatch(f"poly[0-{MAX_DEGREE}][0-{MAX_DEGREE}]", model)):
            raise ConfigError(f"surfaces.{name}: unknown model {model!r}, expected 'fixed', 'auto' (chosen by "
                              f"cross-validation), 'lut' or polyIJ with I, J <= {MAX_DEGREE}")
        if (model == "fixed") != (b.fixed is not None):
            raise ConfigError(f"surfaces.{name}: 'fixed' goes with gains.{name}.fixed and only with it")


def _check_solver(so: SolverConfig) -> None:
    if not so.starts:
        raise ConfigError("solver.starts: needs at least one starting point [kp, ki, kd]")
    for k, s in enumerate(so.starts):
        if len(s) != 3:
            raise ConfigError(f"solver.starts[{k}]: expected [kp, ki, kd]")
    _number(so.max_wall_time, "solver.max_wall_time", positive=True)
    if not isinstance(so.jit, bool):
        raise ConfigError(f"solver.jit: must be true or false, got {so.jit!r}")
    if not isinstance(so.ipopt, dict):
        raise ConfigError("solver.ipopt: expected a table of IPOPT options")


def _check_experiment(ex: ExperimentConfig, cases: tuple[Case, ...]) -> None:
    _number(ex.settle, "experiment.settle", nonneg=True)
    _number(ex.after, "experiment.after", positive=True)
    _number(ex.band_fraction, "experiment.band_fraction", positive=True)
    for c in cases:
        for f in ("mass", "inertia"):
            _number(getattr(c, f), f"cases.{c.name}.{f}", positive=True)
        for f in ("cp", "ch"):
            _number(getattr(c, f), f"cases.{c.name}.{f}")


def _check_montecarlo(mc: MonteCarloConfig, st: StairsConfig) -> None:
    _integer(mc.runs, "montecarlo.runs", 1)
    _integer(mc.seed, "montecarlo.seed", 0)
    for key, lo_min in (("mass", 0.0), ("cg_depth", None), ("offset", -1.0)):
        pair = getattr(mc, key)
        if len(pair) != 2 or not _number(pair[0], f"montecarlo.{key}") <= _number(pair[1], f"montecarlo.{key}"):
            raise ConfigError(f"montecarlo.{key}: expected [low, high] with low <= high, got {pair!r}")
        if lo_min is not None and pair[0] < lo_min:
            raise ConfigError(f"montecarlo.{key}: must be >= {lo_min}, got {pair!r}")
    if mc.offset[1] > 1.0:
        raise ConfigError(f"montecarlo.offset: a share of the domain's holding torque, within [-1, 1], got {mc.offset!r}")
    _number(mc.change_mass, "montecarlo.change_mass", positive=True)
    for f in dataclasses.fields(st):
        _number(getattr(st, f.name), f"stairs.{f.name}", positive=f.name not in ("tilt_deg", "amplitude_deg"))
    if 2 * st.fade > st.climb:
        raise ConfigError("stairs.fade: twice the fade must fit in stairs.climb")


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


def config_from_dict(data: dict) -> AxisConfig:
    """Build and validate an :class:`AxisConfig` from a parsed TOML document."""
    if not isinstance(data, dict):
        raise ConfigError("configuration: expected a table")
    top = {"axis", "gains", "surfaces", "cases", *_SECTIONS}
    _known(data, top, "")
    for key in sorted(top - {"cases"}):
        if key not in data:
            raise ConfigError(f"{key}: missing")
    if data["axis"] not in AXES:
        raise ConfigError(f"axis: must be one of {AXES}, got {data['axis']!r}")
    sections = {name: _build(cls, data[name], name) for name, cls in _SECTIONS.items()}
    for name in ("gains", "surfaces"):
        if not isinstance(data[name], dict):
            raise ConfigError(f"{name}: expected a table")
        _known(data[name], set(_GAINS) | ({"coordinate"} if name == "surfaces" else set()), f"{name}.")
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


def load_axis(axis_or_path: str | Path) -> AxisConfig:
    """Load ``design/axes/<axis>.toml`` (or a TOML file by path) and validate it."""
    path = Path(axis_or_path)
    if str(axis_or_path) in AXES:
        path = CONFIG_DIR / f"{axis_or_path}.toml"
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such configuration file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    try:
        return config_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
