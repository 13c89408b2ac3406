"""Table 2: the paper's three experiments in simulation, four controllers, both axes.

The motion platform tilts pitch and roll at the same time (paper §4); the axes are
independent pendulums (the paper's main assumption), so each axis runs on its own. Every
run starts with the box level and the integrator empty as the luggage is loaded, settles
for ``experiment.settle`` s, then the platform tilts and returns.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .config import AxisConfig, load_axis
from .paper import PAPER_FIXED_PID, TABLE2_ENVELOPE
from .runtime.controller import AdaptiveController
from .scenario import response_metrics
from .simulate import FixedGainController, PlantSetup, simulate

__all__ = ["CONTROLLERS", "run_case", "oracle_gains", "table2", "main"]

CONTROLLERS = ("adaptive", "adaptive-paper", "fixed", "oracle")
SURFACES = Path("surfaces")


def _controller(cfg: AxisConfig, name: str, surfaces: Path, oracle_gains=None):
    dt, c = cfg.controller.sample_time, cfg.controller
    if name == "adaptive":
        return AdaptiveController.from_json(surfaces / f"{cfg.axis}.json", dt)
    if name == "adaptive-paper":
        return AdaptiveController.from_json(surfaces / "paper" / f"{cfg.axis}.json", dt)
    gains = PAPER_FIXED_PID if name == "fixed" else oracle_gains
    return FixedGainController(*gains, sample_time=dt, d_filter=c.d_filter, torque_limit=cfg.plant.torque_limit,
                               integrator_limit=c.integrator_limit)


def oracle_gains(cfg: AxisConfig, x_true, problem=None) -> tuple[float, float, float]:
    """Gains optimised by the design NLP (``problem``, built here if None) for the true plant."""
    from .tuning import TuningProblem

    return tuple((problem or TuningProblem(cfg)).solve_point(x_true).gains)


def run_case(cfg: AxisConfig, case, controller: str, surfaces: Path = SURFACES, oracle=None,
             **sim_options) -> tuple[dict, pd.DataFrame]:
    """Simulate one case with one controller; (metrics row, time series)."""
    x_true = case.x
    profile = cfg.experiment_profile()
    ctrl = _controller(cfg, controller, surfaces, oracle)
    duration = profile.end + cfg.experiment.after
    log = simulate(PlantSetup.from_config(cfg, x_true), ctrl, profile, duration, cfg.controller.sample_time,
                   **sim_options)
    t, th = log["time"].to_numpy(), log["theta"].to_numpy()
    overshoot, settling = response_metrics(t, th, profile, cfg.experiment.band_fraction)
    after = t >= profile.start
    ise = float(np.sum(th[after] ** 2) * cfg.controller.sample_time)
    row = {"axis": cfg.axis, "case": case.name, "controller": controller, "overshoot_deg": overshoot,
           "settling_s": settling, "ise": ise,
           "max_torque": float(np.max(np.abs(log["torque"]))), "finite": bool(np.all(np.isfinite(log["command"])))}
    return row, log


def table2(axes=("pitch", "roll"), surfaces: Path = SURFACES, logs: dict | None = None) -> dict:
    """All cases, axes and controllers. ``logs``, if given, receives the adaptive runs' time
    series as ``logs[axis][case]`` (the reproduction report's Figures 9-11)."""
    rows, ratios = [], []
    for axis in axes:
        from .tuning import TuningProblem

        cfg = load_axis(axis)
        problem = TuningProblem(cfg)  # one NLP per axis for every case's oracle
        for case in cfg.cases:
            oracle = oracle_gains(cfg, case.x, problem)
            case_rows = {}
            for name in CONTROLLERS:
                row, log = run_case(cfg, case, name, surfaces, oracle)
                if logs is not None and name == "adaptive":
                    logs.setdefault(axis, {})[case.name] = log.iloc[::5].reset_index(drop=True)
                if name == "oracle":
                    row["gains"] = list(oracle)
                rows.append(row)
                case_rows[name] = row
            ratios.append({"axis": axis, "case": case.name,
                           "ise_adaptive_over_oracle": case_rows["adaptive"]["ise"] / case_rows["oracle"]["ise"]})
    cfgs = {a: load_axis(a) for a in axes}
    definitions = {
        a: {"platform_tilt_deg": c.scenario.tilt_deg, "ramp_s": c.scenario.ramp, "hold_s": c.scenario.hold,
            "settle_before_s": c.experiment.settle,
            "band": f"{100 * c.experiment.band_fraction:g} % of the platform tilt",
            "settling": "from the start of each platform motion (tilt, return) to the last exit from the band; "
                        "the longer of the two",
            "overshoot": "largest |theta| from the start of the platform motion",
            "ise": "integral of theta^2 (rad^2 s) from the start of the platform motion",
            "cases": {k.name: {"mass": k.mass, "cp": k.cp, "ch": k.ch, "inertia": k.inertia,
                               "x": [float(v) for v in k.x]} for k in c.cases}}
        for a, c in cfgs.items()}
    return {"rows": rows, "ise_ratio": ratios, "definitions": definitions,
            "envelope": dict(TABLE2_ENVELOPE)}


def main(as_json: bool = False) -> int:
    r = table2()
    if as_json:
        print(json.dumps(r, indent=2))
        return 0
    env = r["envelope"]
    print(f"Table 2 (simulation; paper envelope: overshoot <= {env['overshoot_deg']:g} deg, "
          f"settling <= {env['settling_s']:g} s)")
    print(f"{'axis':6s} {'case':11s} {'controller':15s} {'overshoot deg':>14s} {'settling s':>11s} {'ISE rad^2 s':>12s}")
    for row in r["rows"]:
        print(f"{row['axis']:6s} {row['case']:11s} {row['controller']:15s} {row['overshoot_deg']:14.2f} "
              f"{row['settling_s']:11.2f} {row['ise']:12.3e}")
    print("ISE adaptive / oracle: " + ", ".join(f"{q['axis']} {q['case']} {q['ise_adaptive_over_oracle']:.2f}"
                                               for q in r["ise_ratio"]))
    d = r["definitions"]["pitch"]
    print(f"Platform: pitch {r['definitions']['pitch']['platform_tilt_deg']:g} deg and roll "
          f"{r['definitions']['roll']['platform_tilt_deg']:g} deg, {d['ramp_s']:g} s quintic ramps, "
          f"{d['hold_s']:g} s hold, after {d['settle_before_s']:g} s settling with the luggage loaded. "
          f"Band {d['band']}; settling {d['settling']}.")
    return 0
