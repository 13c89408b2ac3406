"""Reproduction of the paper's Table 1 (estimator check) and Table 2 (experiments).

``python -m design reproduce table1 [--json]`` and ``... table2 [--json]``.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..config import PlantConfig
from ..fit.paper import PAPER_FIXED_PID
from ..model import plant
from ..model.scenario import PlatformProfile
from ..runtime.estimator import estimate_batch, regressor
from .simulate import FixedGainController, PlantSetup, simulate

__all__ = ["TABLE1", "PAPER_TABLE1", "table1", "main"]

# Paper §2.4 and Table 1 (docs/method.md §4): roll axis, loaded box, fixed PID, 15 deg robot step.
TABLE1 = {
    "empty": plant.PendulumParams(mass=0.718, cp=0.0642, ch=0.0, inertia=0.0102),
    "loaded": plant.PendulumParams(mass=5.718, cp=0.0683, ch=0.007, inertia=0.0588),
    "pid": PAPER_FIXED_PID,
    "damping": 0.02,
    "step_deg": 15.0,
    "weights": (1.5, 0.5, 6.0),   # the simulation's fixed null-space weights (docs/method.md §3)
    # Our reading: the paper's printed plain estimate is passed at about t = 220 s with the PID
    # on the angle in radians (docs/method.md §4); the steady state differs in the fifth digit.
    "duration": 220.0,
    "sample_time": 0.001,
    "step_ramp": 0.01,             # the robot's step, as a 10 ms quintic ramp
}


def table1(duration: float | None = None, series: bool = False):
    """Simulate paper §2.4 and estimate X with both estimator forms; Table 1's columns.

    With ``series`` also returns the time series (every 100th sample) for Figure 3."""
    c = TABLE1
    duration = c["duration"] if duration is None else duration
    x_empty = plant.x_from_physical(c["empty"])
    x_loaded = plant.x_from_physical(c["loaded"])
    # the paper's model simulation: no pivot offset, no torque lag, no saturation
    setup = PlantSetup(tuple(x_loaded), PlantConfig(c["damping"], torque_limit=1e3, torque_lag=0.0, pivot_height=0.0))
    profile = PlatformProfile(math.radians(c["step_deg"]), start=0.0, ramp=c["step_ramp"], hold=1e9)
    ctrl = FixedGainController(*c["pid"], sample_time=c["sample_time"], d_filter=0.0, torque_limit=1e3,
                               integrator_limit=1e3)
    log = simulate(setup, ctrl, profile, duration, c["sample_time"])
    n = np.column_stack(regressor(log["theta"].to_numpy(), log["torque"].to_numpy(), log["alpha_dot"].to_numpy(),
                                        c["damping"]))
    acc = log["theta_ddot"].to_numpy()
    out = {"time_s": duration, "x_empty": x_empty.tolist(), "x_loaded": x_loaded.tolist()}
    keep = log.iloc[::100, :][["time", "theta", "platform", "torque"]].reset_index(drop=True)
    for name, w in (("plain", None), ("nss", np.broadcast_to(c["weights"], n.shape))):
        est = estimate_batch(x_empty, n, acc, w)
        for k in range(3):
            keep[f"{name}_x{k + 1}"] = est[::100, k]
        model = np.sum(n * est, axis=1)
        x = est[-1]
        out[name] = {
            "x": x.tolist(),
            "error_pct": (100 * np.abs(x - x_loaded) / np.abs(x_loaded)).tolist(),
            "rmse": float(np.sqrt(np.mean((acc - model) ** 2))),
        }
    return (out, keep) if series else out


PAPER_TABLE1 = {  # Table 1 as printed (docs/method.md §4)
    "plain": {"x": [-44.333, -33.351, 84.945], "error_pct": [31.960, 399.427, 399.479], "rmse": 4.378e-13},
    "nss": {"x": [-64.552, -6.740, 17.164], "error_pct": [0.928, 0.925, 0.925], "rmse": 8.438e-13},
}


def _print_table1(r: dict) -> None:
    print(f"Table 1 (roll, section 2.4 simulation, values at t = {r['time_s']:g} s)")
    print(f"{'':14s}{'X1':>12s}{'X2':>12s}{'X3':>12s}")
    for label, key in (("X_empty", "x_empty"), ("X_loaded", "x_loaded")):
        print(f"{label:14s}" + "".join(f"{v + 0.0:12.3f}" for v in r[key]))
    for name in ("plain", "nss"):
        tag = "X_est" if name == "plain" else "X_est NSS"
        print(f"{tag:14s}" + "".join(f"{v:12.3f}" for v in r[name]["x"]) + "   ours")
        print(f"{'':14s}" + "".join(f"{v:12.3f}" for v in PAPER_TABLE1[name]["x"]) + "   paper")
        print(f"{'  error %':14s}" + "".join(f"{v:12.3f}" for v in r[name]["error_pct"]) + "   ours")
        print(f"{'':14s}" + "".join(f"{v:12.3f}" for v in PAPER_TABLE1[name]["error_pct"]) + "   paper")
        print(f"{'  RMS error':14s}{r[name]['rmse']:12.3e}   (paper {PAPER_TABLE1[name]['rmse']:.3e})")


def main(which: str, as_json: bool = False) -> int:
    if which == "table1":
        r = table1()
        if as_json:
            print(json.dumps(r, indent=2))
        else:
            _print_table1(r)
        return 0
    from .table2 import main as table2_main

    return table2_main(as_json)
