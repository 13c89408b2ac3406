"""Table 2: the paper's three experiments in simulation, five controllers, both axes.

The motion platform tilts pitch and roll at the same time (paper §4); the axes are
independent pendulums (the paper's main assumption), so each axis runs on its own. Every
run starts with the box level and the integrator empty as the luggage is loaded, settles
for ``experiment.settle`` s, then the platform tilts and returns.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..artefacts import SURFACES, Artefacts
from ..config import AxisConfig, load_axis
from ..fit.paper import PAPER_FIXED_PID, PAPER_TABLE2, TABLE2_ENVELOPE
from ..model.scenario import band_status, response_metrics
from ..runtime.contract import AXES
from ..runtime.controller import AdaptiveController
from .simulate import EXACT, NOISY, FixedGainController, PlantSetup, simulate

__all__ = ["CONTROLLERS", "RUNS", "Table2Result", "run_case", "estimation_errors", "oracle_gains", "table2",
           "table2_case",
           "table2_cases", "settling_text", "main"]

CONTROLLERS = ("adaptive", "adaptive-paper-estimator", "paper", "fixed", "oracle")
"""adaptive: our surfaces with the identifying estimator (the product); adaptive-paper-estimator:
our surfaces with the paper's estimator; paper: the paper's surfaces and estimator; fixed: the
paper's fixed PID; oracle: the design NLP's gains for the case's true plant."""


def _controller(cfg: AxisConfig, name: str, surfaces: Path, oracle_gains=None):
    dt, c = cfg.controller.sample_time, cfg.controller
    if name == "adaptive":
        return AdaptiveController.from_json(Artefacts(surfaces).surface(cfg.axis), dt)
    if name == "adaptive-paper-estimator":
        return AdaptiveController.from_json(Artefacts(surfaces).surface(cfg.axis), dt, estimator="paper")
    if name == "paper":
        return AdaptiveController.from_json(Artefacts(surfaces).surface(cfg.axis, "paper"), dt, estimator="paper")
    gains = PAPER_FIXED_PID if name == "fixed" else oracle_gains
    return FixedGainController(*gains, sample_time=dt, d_filter=c.d_filter, torque_limit=cfg.plant.torque_limit,
                               integrator_limit=c.integrator_limit)


def oracle_gains(cfg: AxisConfig, x_true, problem=None) -> tuple[float, float, float]:
    """Gains optimised by the design NLP (``problem``, built here if None) for the true plant."""
    from ..tuning.problem import TuningProblem

    return tuple((problem or TuningProblem(cfg)).solve_point(x_true).gains)


def estimation_errors(cfg: AxisConfig, log: pd.DataFrame, profile) -> dict:
    """How well the controller knew its load (filtered estimate, the scheduler's input):
    |X3 error| / X3 at the end of the loading (the platform about to move), its largest
    during the platform's motion, at the end of the first motion and at the end of the run;
    |X2 error| over the level's half-width, largest from the end of the loading on."""
    t = log["time"].to_numpy()
    e3 = np.abs(log["x3_f"].to_numpy() / log["x3_true"].to_numpy() - 1)
    a = np.array([cfg.grid.domain.halfwidth(v) for v in log["x3_true"].to_numpy()])
    e2 = np.abs(log["x2_f"].to_numpy() - log["x2_true"].to_numpy()) / a
    moving = (t >= profile.start) & (t < profile.end)
    at = lambda time: float(e3[np.searchsorted(t, time) - 1])  # noqa: E731
    return {"x3_error_end_of_loading": at(profile.start), "x3_error_motion_max": float(e3[moving].max()),
            "x3_error_end_of_first_motion": at(profile.start + profile.ramp), "x3_error_end": float(e3[-1]),
            "x2_error_max": float(e2[t >= profile.start].max())}


def run_case(cfg: AxisConfig, case, controller: str, surfaces: Path = SURFACES, oracle=None,
             **sim_options) -> tuple[dict, pd.DataFrame]:
    """Simulate one case with one controller; (metrics row, time series). The row's ``sag_deg`` is the
    largest |theta| before the platform starts: the box's sag while its luggage is loaded."""
    x_true = case.x
    profile = cfg.experiment_profile()
    ctrl = _controller(cfg, controller, surfaces, oracle)
    duration = profile.end + cfg.experiment.after
    log = simulate(PlantSetup.from_config(cfg, x_true), ctrl, profile, duration, cfg.controller.sample_time,
                   **sim_options)
    t, th = log["time"].to_numpy(), log["theta"].to_numpy()
    overshoot, settling = response_metrics(t, th, profile, cfg.experiment.band_fraction)
    left, settled = band_status(t, th, profile, cfg.experiment.band_fraction)
    after = t >= profile.start
    ise = float(np.sum(th[after] ** 2) * cfg.controller.sample_time)
    row = {"axis": cfg.axis, "case": case.name, "controller": controller, "overshoot_deg": overshoot,
           "settling_s": settling, "left_band": left, "settled": settled, "ise": ise,
           "max_torque": float(np.max(np.abs(log["torque"]))), "finite": bool(np.all(np.isfinite(log["command"]))),
           "sag_deg": float(np.degrees(np.max(np.abs(th[~after]))))}   # while the luggage is loaded, before the motion
    if controller.startswith("adaptive"):
        row.update(estimation_errors(cfg, log, profile))
    return row, log


RUNS = [(name, EXACT) for name in CONTROLLERS] + [("adaptive", NOISY)]
"""Every controller with exact sensors, and the product with the validation's noisy ones."""


def table2_case(axis: str, case_name: str, surfaces: Path = SURFACES, keep_log: bool = False):
    """Every run of :data:`RUNS` on one case of Table 2: (rows, ISE ratio row, the adaptive
    run's time series with exact sensors, every 5th sample, if ``keep_log``; else None)."""
    from ..tuning.problem import TuningProblem

    cfg = load_axis(axis)
    case = next(c for c in cfg.cases if c.name == case_name)
    oracle = oracle_gains(cfg, case.x, TuningProblem(cfg))
    rows, by_run, kept = [], {}, None
    for name, sensors in RUNS:
        row, log = run_case(cfg, case, name, surfaces, oracle, sensors=sensors)
        row["sensors"] = "exact" if sensors is EXACT else "noisy"
        if keep_log and name == "adaptive" and sensors is EXACT:
            kept = log.iloc[::5].reset_index(drop=True)
        if name == "oracle":
            row["gains"] = list(oracle)
        rows.append(row)
        by_run[name, row["sensors"]] = row
    ratio = {"axis": axis, "case": case.name, "ise_adaptive_over_oracle":
             by_run["adaptive", "exact"]["ise"] / by_run["oracle", "exact"]["ise"],
             "overshoot_adaptive_minus_oracle_deg": by_run["adaptive", "exact"]["overshoot_deg"]
             - by_run["oracle", "exact"]["overshoot_deg"]}
    return rows, ratio, kept


def table2_cases(axes=AXES) -> list[tuple[str, str]]:
    """The (axis, case) pairs of Table 2, in its order."""
    return [(axis, case.name) for axis in axes for case in load_axis(axis).cases]


def table2(axes=AXES, surfaces: Path = SURFACES, logs: dict | None = None, parts=None) -> "Table2Result":
    """All cases, axes and controllers. ``logs``, if given, receives the adaptive runs' time
    series as ``logs[axis][case]`` (the reproduction report's Figures 9-11). ``parts``: the
    results of :func:`table2_case` for :func:`table2_cases` (computed elsewhere, e.g. on a pool
    of workers), in that order; computed here if None."""
    cases = table2_cases(axes)
    if parts is None:
        parts = [table2_case(axis, name, surfaces, logs is not None) for axis, name in cases]
    rows, ratios = [], []
    for (axis, name), (case_rows, ratio, log) in zip(cases, parts, strict=True):
        rows += case_rows
        ratios.append(ratio)
        if logs is not None and log is not None:
            logs.setdefault(axis, {})[name] = log
    return Table2Result(rows, ratios, _definitions(axes), dict(TABLE2_ENVELOPE),
                        {a: {c: {"overshoot_deg": v[0], "settling_s": v[1]} for c, v in PAPER_TABLE2[a].items()}
                         for a in axes})


@dataclass
class Table2Result:
    """Table 2 in simulation (:func:`table2`).

    ``rows``: one per (axis, case, controller, sensors) with overshoot (deg), settling (s), ISE
    (rad^2 s), whether the box left the band and settled, the largest torque and, for the adaptive
    controllers, the X estimate's errors (:func:`run_case`); ``ise_ratio``: per (axis, case) the
    adaptive controller's ISE over the oracle's; ``definitions``: the platform motion, band and
    metrics per axis; ``envelope``: the paper's; ``paper``: its measured Table 2."""

    rows: list
    ise_ratio: list
    definitions: dict
    envelope: dict
    paper: dict

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Table2Result":
        return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls)})

    def to_frame(self) -> pd.DataFrame:
        """The rows as a table: axis, case, controller, sensors, overshoot_deg, settling_s, ise, ..."""
        return pd.DataFrame(self.rows)

    def select(self, axis: str, controller: str | None = None, sensors: str | None = None) -> list[dict]:
        """The rows of one axis (one controller, one sensor set, if given), in Table 2's order."""
        return [r for r in self.rows if r["axis"] == axis and controller in (None, r["controller"])
                and sensors in (None, r.get("sensors", "exact"))]


def _definitions(axes) -> dict:
    cfgs = {a: load_axis(a) for a in axes}
    return {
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


def settling_text(row: dict) -> str:
    """Settling as a reader should take it: a time, "none" (never left the band) or "not settled"."""
    if not row["left_band"]:
        return "none"
    return f"{row['settling_s']:.2f}" if row["settled"] else "not settled"


def main(as_json: bool = False) -> int:
    r = table2()
    if as_json:
        print(json.dumps(r.to_dict(), indent=2))
        return 0
    env = r.envelope
    print(f"Table 2 (simulation; paper envelope: overshoot <= {env['overshoot_deg']:g} deg, "
          f"settling <= {env['settling_s']:g} s; settling 'none': the box never left the band)")
    print(f"{'axis':6s} {'case':11s} {'controller':25s} {'overshoot deg':>14s} {'settling s':>12s} {'ISE rad^2 s':>12s}"
          f"   X3 error end of loading / motion max / end")
    for row in r.rows:
        name = row["controller"] + (" (noisy)" if row["sensors"] == "noisy" else "")
        est = (f"   {100 * row['x3_error_end_of_loading']:5.1f} / {100 * row['x3_error_motion_max']:5.1f} / "
               f"{100 * row['x3_error_end']:5.1f} %") if "x3_error_end" in row else ""
        print(f"{row['axis']:6s} {row['case']:11s} {name:25s} {row['overshoot_deg']:14.2f} {settling_text(row):>12s} "
              f"{row['ise']:12.3e}{est}")
        if row["controller"] == "oracle":
            paper = r.paper[row["axis"]][row["case"]]
            print(f"{row['axis']:6s} {row['case']:11s} {'paper (measured)':25s} {paper['overshoot_deg']:14.2f} "
                  f"{paper['settling_s']:12.2f}")
    print("ISE adaptive / oracle: " + ", ".join(f"{q['axis']} {q['case']} {q['ise_adaptive_over_oracle']:.2f}"
                                               for q in r.ise_ratio))
    d = r.definitions["pitch"]
    print(f"Platform: pitch {r.definitions['pitch']['platform_tilt_deg']:g} deg and roll "
          f"{r.definitions['roll']['platform_tilt_deg']:g} deg, {d['ramp_s']:g} s quintic ramps, "
          f"{d['hold_s']:g} s hold, after {d['settle_before_s']:g} s settling with the luggage loaded. "
          f"Band {d['band']}; settling {d['settling']}. Noisy: IMU angle 0.05 deg and gyro 0.25 deg/s (1 sigma), "
          "no measured angular acceleration on box or robot.")
    return 0
