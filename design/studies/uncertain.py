"""The uncertainty Monte Carlo: random luggage on random gimbals and robot motions (docs/method.md §14).

Each box of the Monte Carlo's luggage draws (:func:`design.model.luggage.draw_luggage`) gets a
gimbal drawn uniformly from ``[uncertainty]`` (torque lag and constant, damping, Coulomb friction,
pivot height, the IMU's measurement delay in whole samples and its biases) and a platform test:
the tilt a factor of the design's in either direction, the ramp time the robot asks for drawn
from the configured range. The robot's planner lengthens the ramp to the exported motion limit
read off the controller's estimate when the motion starts (:class:`PlannedRamp`), so the robot
moves at or below the limit; beside it the same draws with the schedule given the true X (and
the limit read off the true X). Sensors exact, or noisy with the drawn biases.
"""

from __future__ import annotations

import math

import numpy as np

from ..config import AxisConfig
from ..fit.paper import TABLE2_ENVELOPE
from ..model.scenario import response_metrics
from ..model.variant import PARAMETERS, PlantVariant, ranges
from ..runtime.controller import BatchController
from ..runtime.schedule import GainSchedule
from .simulate import GivenGainsBatch, PlannedRamp, PlantSetup, simulate_batch

__all__ = ["draw_plants", "simulate_uncertain", "x3_errors", "inside", "MOTION_SEED", "TORQUE_AT_LIMIT"]

TORQUE_AT_LIMIT = 1e-3
"""A sample is at the torque limit when |torque| is within this share of it."""
MOTION_SEED = 21
"""The plants' and motions' generator is (seed, MOTION_SEED): the luggage draws stay as they are."""


def draw_plants(cfg: AxisConfig, n: int, seed: int) -> dict:
    """n gimbals and platform tests, uniform in ``[uncertainty]``: {"variant": (8, n) rows of
    :data:`PARAMETERS`, "ramp": requested s, "tilt": signed rad}."""
    rng = np.random.default_rng([seed, MOTION_SEED])
    ends = ranges(cfg)
    rows = []
    for name in PARAMETERS:
        lo, hi = ends[name]
        rows.append(rng.integers(lo, hi + 1, n).astype(float) if name == "delay" else rng.uniform(lo, hi, n))
    un = cfg.uncertainty
    ramp = rng.uniform(*un.ramp, n)
    tilt = rng.uniform(*un.tilt, n) * rng.choice([-1.0, 1.0], n) * math.radians(cfg.scenario.tilt_deg)
    return {"variant": np.array(rows), "ramp": ramp, "tilt": tilt}


def simulate_uncertain(cfg: AxisConfig, doc: dict, sensors, controller: str, x, plants: dict, runs, seed) -> dict:
    """One batch of the uncertainty Monte Carlo: ``controller`` "adaptive" (the product, the limit
    read off its estimate) or "true-x" (the schedule and the limit at the true X); per box the
    overshoot (deg), settling (s), the ramp the robot moved with (s), the requested one, whether the
    torque reached its limit and the share of samples there, and whether the limit gave it no safe
    motion (refused: moved at the slowest ramp all the same)."""
    schedule = GainSchedule(doc)
    dt, n = cfg.controller.sample_time, x.shape[1]
    ctrl = BatchController(schedule, n, dt) if controller == "adaptive" else GivenGainsBatch(schedule, n, dt, x=x)
    start, hold = cfg.experiment.settle, cfg.scenario.hold
    # a box with no safe motion is moved at the slowest ramp all the same, and recorded as refused
    profile = PlannedRamp(plants["tilt"], start, hold, plants["ramp"], schedule.motion_limit_array,
                          refused_ramp=schedule.motion_limits.slowest)
    slowest = max(float(schedule.motion_limits.slowest), float(np.max(plants["ramp"])))
    duration = start + 2 * slowest + hold + cfg.experiment.after
    setup = PlantSetup.from_config(cfg, x, variant=PlantVariant.from_rows(plants["variant"]))
    log = simulate_batch(setup, ctrl, profile, duration, dt, sensors=sensors, seed=seed, runs=runs)
    after = log.time >= start
    design_tilt = math.radians(cfg.scenario.tilt_deg)
    settling = []
    for j in range(n):
        box = profile.box(j)
        # the band: a share of the tilt, never narrower than the design tilt's (docs/method.md §14)
        fraction = cfg.experiment.band_fraction * max(abs(box.amplitude), design_tilt) / abs(box.amplitude)
        settling.append(response_metrics(log.time, log.theta[:, j], box, fraction)[1])
    at_limit = np.abs(log.torque) >= cfg.plant.torque_limit * (1 - TORQUE_AT_LIMIT)
    out = {"overshoot_deg": np.degrees(np.abs(log.theta[after]).max(axis=0)).tolist(),
           "settling_s": settling, "ramp_s": profile.ramp.tolist(), "requested_ramp_s": plants["ramp"].tolist(),
           "refused": profile.refused.tolist(),
           "torque_limit_share": at_limit[after].mean(axis=0).tolist()}
    if controller == "adaptive":
        out.update(x3_errors(log, x, plants, start))
    return out


def x3_errors(log, x, plants: dict, loaded: float) -> dict:
    """The filtered X3 against the box's effective X3 (its X3 times its gimbal's torque constant factor:
    what the loop's torque does to the box), per box, signed: at the end of the loading (``loaded``, s)
    and at the end of the run."""
    effective = x[2] * plants["variant"][PARAMETERS.index("torque_constant")]
    err = log.x_filtered[:, 2, :] / effective - 1
    k = max(int(np.searchsorted(log.time_coarse, loaded, side="left")) - 1, 0)
    return {"x3_error_end_of_loading": err[k].tolist(), "x3_error_end": err[-1].tolist()}


def inside(per_run: dict) -> np.ndarray:
    """Per box: inside Table 2's envelope (overshoot <= 2 deg and settling <= 2.45 s)."""
    env = TABLE2_ENVELOPE
    return (np.asarray(per_run["overshoot_deg"]) <= env["overshoot_deg"]) & \
        (np.asarray(per_run["settling_s"]) <= env["settling_s"])
