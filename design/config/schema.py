"""The axis configuration as frozen dataclasses: one section of design/axes/<axis>.toml each.

Every value that does not come from the paper is marked in the TOML file as an assumption,
with its reason; :mod:`design.config.load` reads and checks a file into these.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.loop import LoopConstants
from ..model.plant import GRAVITY, PendulumParams, x_from_physical
from ..model.scenario import PlatformProfile, StairProfile
from ..runtime.contract import AXES
from ..runtime.domain import Domain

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
    "UncertaintyConfig",
    "MotionLimitsConfig",
    "AXES",
    "CONFIG_DIR",
    "FIT_MAX_DEGREE",
]

CONFIG_DIR = Path(__file__).resolve().parent.parent / "axes"


FIT_MAX_DEGREE = 5
"""The design fits MATLAB's polyIJ with I, J <= 5 (the paper's poly51, poly45, poly43 among them); the
surface file may carry up to :data:`design.runtime.contract.MAX_DEGREE`."""


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range; the message names the key."""


@dataclass(frozen=True)
class Grid:
    """The paper's scheduling grid (paper eq. 16 and 21, docs/method.md §5)."""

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
        """The largest holding torque in the grid, max a / X3 (N m; docs/method.md §5)."""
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
    variant_weight: float          # the platform test in the worst gimbal of the uncertainty box, a share of w_tilt
    corner_max_sensitivity: float  # the Ms bound at every corner of the uncertainty box (lag, delay, Kt, damping)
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
class UncertaintyConfig:
    """What the design does not know exactly about the gimbal that ships, and the robot's motion:
    each a [low, high] range (``[uncertainty]`` of the axis configuration, every one with its reason
    there). The design's nominal plant lies inside each range.

    torque_lag (s): the current loop's time constant; loop_delay (s): extra measurement-to-torque
    delay beyond ``controller.loop_delay``, whole samples in simulation; torque_constant: the torque
    the motor gives per N m commanded; damping: a factor on ``plant.damping``; friction (N m): the
    joint's Coulomb friction; pivot_height (m); imu_bias (deg) and gyro_bias (deg/s): +- offsets of
    the box IMU; ramp (s): the robot's ramp times, on the platform test and onto the stairs; tilt: a
    factor on the nominal tilt."""

    torque_lag: tuple[float, float]
    loop_delay: tuple[float, float]
    torque_constant: tuple[float, float]
    damping: tuple[float, float]
    friction: tuple[float, float]
    pivot_height: tuple[float, float]
    imu_bias: float
    gyro_bias: float
    ramp: tuple[float, float]
    tilt: tuple[float, float]

    RANGES = ("torque_lag", "loop_delay", "torque_constant", "damping", "friction", "pivot_height", "ramp", "tilt")


@dataclass(frozen=True)
class MotionLimitsConfig:
    """How the safe motion limits are searched (``[motion_limits]``, :mod:`design.fit.limits`).

    columns: points per level at u = X2 / a(X3) = linspace(-1, 1, columns) where the limit is
    computed (the exported table's); slowest (s): the slowest ramp considered; overshoot_margin
    (deg) and settling_margin (s): how far inside the envelope the limit keeps a grid point, for
    the boxes between; resolution: the relative precision of the ramp found; stairs_torque_share:
    the share of ``plant.torque_limit`` the torque that holds a box level on the stairs may take at
    the stair limits' points (:mod:`design.fit.stairs`)."""

    columns: int
    slowest: float
    overshoot_margin: float
    settling_margin: float
    resolution: float
    stairs_torque_share: float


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
    uncertainty: UncertaintyConfig
    motion_limits: MotionLimitsConfig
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


