"""What the motor can carry: the torque that keeps each box level through Table 2's platform test and the
stairs (:mod:`design.model.levelling`) against the motor's, over the Monte Carlo's boxes and the design
grid, in the nominal gimbal and the weakest of ``[uncertainty]``. Where the peak exceeds the motor's
limit no gain keeps the box in place: the robot must move slower with that box (the stair limits,
:mod:`design.fit.stairs`), or the motor must be larger.
"""

from __future__ import annotations

import numpy as np

from ..config import AxisConfig
from ..model.levelling import SAMPLE, gimbals, levelling_torque, peak_torque
from ..model.luggage import Draws, changed_luggage

__all__ = ["capacity", "service_peaks", "climbed_peaks", "draws_of", "RUNS"]


def _domain_nodes(cfg: AxisConfig) -> np.ndarray:
    """X (3, n) at every point of the design grid."""
    g = cfg.grid
    return np.array([cfg.point(k, u * g.x2_halfwidth[k]) for k in range(len(g.x3))
                     for u in np.linspace(-1, 1, g.x2_points)]).T


def capacity(cfg: AxisConfig, boxes) -> dict:
    """The capacity study of one axis for the Monte Carlo's boxes (X, (3, n)) and the design grid: per
    scenario ("table2": the platform test at its tilt and ramp; "stairs") and gimbal (:func:`gimbals`)
    the peak levelling torque per box and over the grid, the share of boxes beyond the motor, and
    the torque a motor needs to carry every box of the domain."""
    boxes, nodes = np.asarray(boxes, dtype=float), _domain_nodes(cfg)
    limit = cfg.plant.torque_limit
    profiles = {"table2": (cfg.experiment_profile(), cfg.experiment_profile().end),
                "stairs": (cfg.stairs_profile(), cfg.stairs_profile().end)}
    holding = np.abs(boxes[1] / boxes[2])
    out = {"torque_limit": limit, "holding_nm": holding.tolist(), "scenarios": {}}
    for name, (prof, duration) in profiles.items():
        rows = {}
        for g in gimbals(cfg):
            peak, grid = peak_torque(boxes, prof, duration, g), peak_torque(nodes, prof, duration, g)
            rows[g.name] = {"peak_nm": peak.tolist(), "beyond_share": float(np.mean(peak > limit)),
                            "peak_max_nm": float(peak.max()), "domain_peak_nm": float(grid.max()),
                            "domain_beyond_share": float(np.mean(grid > limit))}
        out["scenarios"][name] = rows
    out["motor_for_domain_nm"] = max(r["domain_peak_nm"] for s in out["scenarios"].values() for r in s.values())
    out["motor_for_domain_nominal_nm"] = max(s["nominal"]["domain_peak_nm"] for s in out["scenarios"].values())
    return out


def draws_of(draws: dict) -> Draws:
    """The Monte Carlo's luggage draws as reports/montecarlo.json stores them."""
    return Draws(*(np.asarray(draws[k], dtype=float) for k in ("mass", "cg_depth", "offset")),
                 np.asarray(draws["x"], dtype=float).T)


def service_peaks(cfg: AxisConfig, draws: dict, frequency=None) -> dict:
    """Per service run of the Monte Carlo ("stairs", "load-change": the climb with the luggage changed
    mid-way, the larger of the two boxes' needs) the peak levelling torque (N m) of each of its boxes
    (``draws``: the Monte Carlo's, :func:`draws_of`) in the nominal gimbal, the one the Monte Carlo's
    service runs simulate; ``frequency``: per run the step frequency (Hz, (n,)) each box climbed at
    (default: the configured one)."""
    d = draws_of(draws)
    prof, nominal = cfg.stairs_profile(), gimbals(cfg)[0]
    t = np.arange(prof.start, prof.end + SAMPLE / 2, SAMPLE)[:, None]   # before it, the holding torque alone
    out = {}
    for run, boxes in zip(RUNS, ((d.x,), (d.x, changed_luggage(cfg, d)))):
        f = prof.frequency if frequency is None else np.asarray(frequency[run], dtype=float)[None, :]
        platform = prof(t, f)
        out[run] = np.max([np.abs(levelling_torque(x, platform, nominal)).max(axis=0) for x in boxes], axis=0)
    return out


RUNS = ("stairs", "load-change")
"""The Monte Carlo's service runs :func:`service_peaks` covers."""


def climbed_peaks(cfg: AxisConfig, montecarlo, sensors: str) -> dict:
    """:func:`service_peaks` of a Monte Carlo's runs with ``sensors`` at the step frequency each box climbed
    (``step_frequency_hz``; the configured one for a study made before the stair limits)."""
    climbed = {run: montecarlo.figures(run, sensors).get("step_frequency_hz") for run in RUNS}
    return service_peaks(cfg, montecarlo.draws, None if any(v is None for v in climbed.values()) else climbed)
