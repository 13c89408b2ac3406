"""Monte Carlo of the whole chain: random luggage, the estimator, the schedule, the PID, the plant.

``python -m design montecarlo`` draws ``montecarlo.runs`` boxes per axis (seeded, design/axes/
<axis>.toml [montecarlo]) and runs each through two profiles, the paper's platform test
(Table 2: loading, settling, the platform's tilt and return) and a flight of stairs
([stairs]), with exact and with noisy sensors (:data:`design.studies.simulate.EXACT`, ``NOISY``), and
three controllers:

* ``adaptive``: the product, the identifying estimator -> smoothing -> schedule -> PID;
* ``true-x``: the same schedule given the box's true X (a perfect estimator);
* ``oracle``: the design NLP's gains for the box's true X (Table 2 test, exact sensors).

Besides, ``load-change`` runs add (or, to a box carrying more, remove) ``change_mass`` kg
mid-climb and time how long the X3 estimate takes to settle within 5 % of the new truth.
Boxes run many at once (:class:`design.runtime.BatchController`), the work spread over all
cores through joblib (or a dask cluster). :func:`run` returns the summary and the per-run
figures; the JSON (``reports/montecarlo.json``) is written atomically. :func:`run_adaptive`
runs the product's runs alone, with any batch controller (the bench: the C port's).
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..artefacts import SURFACES, Artefacts
from ..atomic import atomic_write_text, study_json
from ..config import AxisConfig, load_axis
from ..model.luggage import Draws, changed_luggage, draw_luggage, outside_luggage
from ..model.scenario import response_metrics
from ..parallel import workers
from ..runtime.contract import AXES
from ..runtime.controller import BatchController
from ..runtime.schedule import GainSchedule
from .limit_check import check_limits
from .simulate import COLOURED, EXACT, NOISY, GivenGainsBatch, Luggage, PlannedStairs, PlantSetup, simulate_batch
from .uncertain import TORQUE_AT_LIMIT, draw_plants, simulate_uncertain
from .uncertain import inside as inside_envelope

__all__ = ["AxisMonteCarlo", "MonteCarloResult", "run", "run_adaptive", "summary", "summary_table", "main"]

SENSORS = {"exact": EXACT, "noisy": NOISY}
SENSOR_SETS = {**SENSORS, "coloured": COLOURED}
"""Besides the two sets every test runs with: the robot's sensors with coloured, biased IMU noise
(design.studies.simulate.COLOURED), on Table 2 and the stairs with the product."""
EXTRA_RUNS = (("table2", "coloured", "in"), ("stairs", "coloured", "in"), ("table2", "noisy", "outside"),
              ("stairs", "noisy", "outside"))
"""(scenario, sensors, boxes) of the product's runs beyond the main grid: coloured noise on the
study's boxes, and boxes outside the design domain (design.model.luggage.outside_luggage)."""
SETTLE_X3 = 0.05
"""A load change is found once the X3 estimate stays within 5 % of the new truth."""
UNCERTAIN_CONTROLLERS = ("adaptive", "true-x")
LIMIT_BOXES = 20
"""Random boxes per axis at which the exported motion limits are checked (design.studies.limit_check)."""


# --------------------------------------------------------------------------------------
# One batch of boxes (a joblib task)

def _profile(cfg: AxisConfig, scenario: str):
    if scenario == "table2":
        prof = cfg.experiment_profile()
        return prof, prof.end + cfg.experiment.after
    prof = cfg.stairs_profile()
    return prof, prof.end + cfg.stairs.after


def _simulate(cfg: AxisConfig, doc: dict, scenario: str, sensors: str, variant: str, x, gains, runs, seed,
              change=None, batch=BatchController) -> dict:
    """One batch: per-run figures of ``variant`` on ``scenario`` with ``sensors``, the
    controllers a ``batch`` (BatchController's interface)."""
    schedule = GainSchedule(doc)
    dt = cfg.controller.sample_time
    if variant == "oracle":
        ctrl = GivenGainsBatch(schedule, x.shape[1], dt, gains=gains)
    elif variant == "true-x":
        ctrl = GivenGainsBatch(schedule, x.shape[1], dt, x=x)
    else:
        ctrl = batch(schedule, x.shape[1], dt)
    prof, duration = _profile(cfg, scenario)
    if scenario == "stairs" and schedule.stair_limits is not None:  # the climb at the stair limit read off the estimate
        prof = PlannedStairs(prof, x.shape[1], schedule.stair_limit_array)
    setup = PlantSetup.from_config(cfg, x, None if change is None else Luggage(change[0], change[1]))
    log = simulate_batch(setup, ctrl, prof, duration, dt, sensors=SENSOR_SETS[sensors], seed=seed, runs=runs)
    after = log.time >= prof.start
    out = {"overshoot_deg": np.degrees(np.abs(log.theta[after]).max(axis=0)),
           "ise": np.sum(log.theta[after] ** 2, axis=0) * dt,
           "max_torque": np.abs(log.torque).max(axis=0),
           "torque_limit_share": np.mean(np.abs(log.torque[after]) >= cfg.plant.torque_limit * (1 - TORQUE_AT_LIMIT),
                                         axis=0)}
    if isinstance(prof, PlannedStairs):
        out["step_frequency_hz"], out["stairs_refused"] = prof.frequency, prof.refused
    if scenario == "table2":
        out["settling_s"] = np.array([response_metrics(log.time, log.theta[:, j], prof, cfg.experiment.band_fraction)[1]
                                      for j in range(x.shape[1])])
    truth = x if change is None else change[1]
    err = log.x_filtered[:, 2, :] / truth[2] - 1
    coarse = log.time_coarse
    for name, t in (("end_of_loading", prof.start), ("end_of_motion", _first_motion_end(prof)), ("end", np.inf)):
        k = np.searchsorted(coarse, t, side="left") - 1
        out[f"x3_error_{name}"] = err[min(max(k, 0), len(coarse) - 1)] if change is None or name == "end" else None
    if change is not None:
        since = coarse >= change[0]
        bad = np.abs(err[since]) > SETTLE_X3
        last_bad = np.where(bad.any(axis=0), bad.shape[0] - 1 - np.argmax(bad[::-1], axis=0), -1)
        out["x3_settle_s"] = np.where(last_bad >= 0, coarse[since][np.maximum(last_bad, 0)] - change[0], 0.0)
        out["x3_settled"] = ~bad[-1]
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in out.items() if v is not None}


def _first_motion_end(prof) -> float:
    """The end of the first motion the axis makes (the one instant the pages call "the end of the first
    motion"): the platform's tilt (Table 2's, or onto the flight); where the stairs do not tilt the axis
    (``tilt`` 0: roll sways), the end of the sway, before the robot leaves the flight."""
    if getattr(prof, "tilt", None) == 0.0:
        return prof.start + prof.ramp + prof.climb
    return prof.start + prof.ramp


def _oracle(cfg: AxisConfig, x) -> list:
    """The design NLP's gains (3, n) for each box."""
    from ..tuning.problem import TuningProblem

    problem = TuningProblem(cfg)
    return [problem.solve_point(x[:, j]).gains.tolist() for j in range(x.shape[1])]


# --------------------------------------------------------------------------------------
# The whole study

def _tasks(cfgs, docs, draws, seed, chunk, variants=("oracle", "adaptive", "true-x"), batch=BatchController,
           uncertain=True):
    """(key, callable, args) for every batch of ``variants``; the oracle's runs need the
    oracle's gains (a second pass). ``batch`` is the class of the adaptive controllers;
    ``uncertain``: with the uncertainty Monte Carlo's runs (design.studies.uncertain) and the
    motion limits' check at random boxes (design.studies.limit_check)."""
    from joblib import delayed

    tasks = []
    for cfg in cfgs:
        a, x = cfg.axis, draws[cfg.axis].x
        if uncertain:
            tasks.append(((a, "limit-check", 0), delayed(check_limits)(cfg, docs[a], LIMIT_BOXES)))
        for lo in range(0, x.shape[1], chunk):
            idx = list(range(lo, min(lo + chunk, x.shape[1])))
            part = x[:, idx]
            if "oracle" in variants:
                tasks.append(((a, "oracle-gains", lo), delayed(_oracle)(cfg, part)))
            for scenario in ("table2", "stairs"):
                for sensors in SENSORS:
                    for variant in ("adaptive", "true-x"):
                        if variant in variants:
                            tasks.append(((a, f"{scenario}/{sensors}/{variant}", lo), delayed(_simulate)(
                                cfg, docs[a], scenario, sensors, variant, part, None, idx, seed,
                                batch=batch)))
            plants = {k: v[..., idx] for k, v in draw_plants(cfg, x.shape[1], seed).items()}
            for sensors in SENSORS:
                for variant in UNCERTAIN_CONTROLLERS:
                    if variant in variants and uncertain:
                        tasks.append(((a, f"uncertain/{sensors}/{variant}", lo), delayed(simulate_uncertain)(
                            cfg, docs[a], SENSORS[sensors], variant, part, plants, idx, seed)))
            if "adaptive" in variants and uncertain:
                outside = outside_luggage(cfg, x.shape[1], seed).x[:, idx]
                for scenario, sensors, which in EXTRA_RUNS:
                    key = f"{scenario if which == 'in' else 'outside-' + scenario}/{sensors}/adaptive"
                    tasks.append(((a, key, lo), delayed(_simulate)(
                        cfg, docs[a], scenario, sensors, "adaptive", part if which == "in" else outside, None, idx,
                        seed, batch=batch)))
            if "adaptive" in variants:
                t_change = cfg.experiment.settle + cfg.stairs.ramp + cfg.stairs.climb / 2
                change = (t_change, changed_luggage(cfg, draws[a])[:, idx])
                for sensors in SENSORS:
                    tasks.append(((a, f"load-change/{sensors}/adaptive", lo), delayed(_simulate)(
                        cfg, docs[a], "stairs", sensors, "adaptive", part, None, idx, seed, change, batch=batch)))
    return tasks


def _execute(tasks, n_jobs, backend):
    from joblib import parallel_config

    with parallel_config(backend=backend, n_jobs=n_jobs):
        results = workers.parallel((t for _, t in tasks), return_as="generator", batch_size=1)
        return {key: r for (key, _), r in zip(tasks, results)}


def _merge(results: dict, axis: str, name: str) -> dict:
    """The per-run figures of one (axis, name) from its chunks, in run order."""
    parts = sorted((lo, r) for (a, n, lo), r in results.items() if a == axis and n == name)
    return {k: [v for _, r in parts for v in r[k]] for k in parts[0][1]}


def _study(axes, surfaces, runs, seed):
    """(configurations, documents, draws, seeds) of the axes' studies."""
    cfgs = [load_axis(a) for a in axes]
    docs = {c.axis: GainSchedule.load(Artefacts(surfaces).surface(c.axis)).document for c in cfgs}
    draws = {c.axis: draw_luggage(c, runs, seed) for c in cfgs}
    seeds = {c.axis: c.montecarlo.seed if seed is None else seed for c in cfgs}
    return cfgs, docs, draws, seeds


def run(axes=AXES, surfaces: Path = SURFACES, runs: int | None = None, seed: int | None = None,
        n_jobs: int = -1, backend: str = "loky", chunk: int = 200, progress: bool = True) -> "MonteCarloResult":
    """The Monte Carlo of every axis: per axis the draws, per-run figures and :func:`summary`."""
    t0 = time.perf_counter()
    cfgs, docs, draws, seeds = _study(axes, surfaces, runs, seed)
    tasks = _tasks(cfgs, docs, draws, seeds[cfgs[0].axis], chunk)
    results = _execute(tasks, n_jobs, backend)
    gains = {c.axis: np.array(sum((r for (a, n, _),
                                   r in sorted(results.items()) if a == c.axis and n == "oracle-gains"),
                                  [])).T for c in cfgs}
    oracle = [((c.axis, "table2/exact/oracle", lo), _oracle_task(c, docs[c.axis], draws[c.axis], gains[c.axis], lo,
                                                                 chunk,
                                                                 seeds[c.axis]))
              for c in cfgs for lo in range(0, draws[c.axis].x.shape[1], chunk)]
    results.update(_execute(oracle, n_jobs, backend))
    out = MonteCarloResult(time.perf_counter() - t0, {})
    for c in cfgs:
        names = sorted({n for a, n, _ in results if a == c.axis and n not in ("oracle-gains", "limit-check")})
        per_run = {n: _merge(results, c.axis, n) for n in names}
        d = draws[c.axis]
        surface_file = Artefacts(surfaces).surface(c.axis)
        out.axes[c.axis] = AxisMonteCarlo(
            runs=int(d.x.shape[1]), seed=seeds[c.axis],
            surfaces_sha256=hashlib.sha256(surface_file.read_bytes()).hexdigest(),
            settings=dataclasses.asdict(c.montecarlo), stairs=dataclasses.asdict(c.stairs),
            draws={"mass": d.mass.tolist(), "cg_depth": d.cg_depth.tolist(), "offset": d.offset.tolist(),
                   "x": d.x.T.tolist(), "outside": _draws(outside_luggage(c, d.x.shape[1], seeds[cfgs[0].axis]))},
            oracle_gains=gains[c.axis].T.tolist(), per_run=per_run, summary=summary(per_run, c),
            limit_check=results[(c.axis, "limit-check", 0)])
    if progress:
        print(f"montecarlo: {sum(a.runs for a in out.axes.values())} boxes in {out.seconds:.1f} s", file=sys.stderr)
    return out


def run_adaptive(axes=AXES, surfaces: Path = SURFACES, runs: int | None = None,
                 seed: int | None = None, n_jobs: int = -1, backend: str = "loky", chunk: int = 200,
                 batch=BatchController) -> "MonteCarloResult":
    """The study's runs of the product alone (``adaptive``: Table 2 and the stairs with both
    sensor sets, and the load-change runs; no oracle, no true X), its controllers a ``batch``
    class with BatchController's interface (``design.firmware.driver.CBatchController``: the C
    port). The same boxes and figures as :func:`run`: per axis ``runs`` and ``per_run``."""
    t0 = time.perf_counter()
    cfgs, docs, draws, seeds = _study(axes, surfaces, runs, seed)
    results = _execute(_tasks(cfgs, docs, draws, seeds[cfgs[0].axis], chunk, ("adaptive",), batch, uncertain=False),
                       n_jobs, backend)
    return MonteCarloResult(time.perf_counter() - t0, {
        c.axis: AxisMonteCarlo(runs=int(draws[c.axis].x.shape[1]), seed=seeds[c.axis],
                               per_run={n: _merge(results, c.axis, n)
                                        for n in sorted({n for a, n, _ in results if a == c.axis})})
        for c in cfgs})


def _draws(d: Draws) -> dict:
    return {"mass": d.mass.tolist(), "cg_depth": d.cg_depth.tolist(), "offset": d.offset.tolist(), "x": d.x.T.tolist()}


def _oracle_task(cfg, doc, d: Draws, gains, lo, chunk, seed):
    from joblib import delayed

    idx = list(range(lo, min(lo + chunk, d.x.shape[1])))
    return delayed(_simulate)(cfg, doc, "table2", "exact", "oracle", d.x[:, idx], gains[:, idx], idx, seed)


def _pct(v, q) -> float:
    return float(np.percentile(np.asarray(v, dtype=float), q))


def summary(per_run: dict, cfg: AxisConfig | None = None) -> dict:
    """The figures the release depends on, per (scenario, sensors) of the adaptive runs (and of the
    uncertainty Monte Carlo's where it ran)."""
    out = {}
    for scenario in ("table2", "stairs"):
        for sensors in SENSORS:
            r = per_run[f"{scenario}/{sensors}/adaptive"]
            t = per_run[f"{scenario}/{sensors}/true-x"]
            s = {"overshoot_p95_deg": _pct(r["overshoot_deg"], 95),
                 "overshoot_max_deg": float(np.max(r["overshoot_deg"])),
                 "overshoot_p95_true_x_deg": _pct(t["overshoot_deg"], 95),
                 "x3_error_end_median": _pct(np.abs(r["x3_error_end"]), 50),
                 "x3_error_end_p95": _pct(np.abs(r["x3_error_end"]), 95),
                 "x3_error_end_of_loading_p95": _pct(np.abs(r["x3_error_end_of_loading"]), 95),
                 "x3_error_end_of_motion_p95": _pct(np.abs(r["x3_error_end_of_motion"]), 95),
                 "ise_over_true_x_p95": _pct(np.asarray(r["ise"]) / np.asarray(t["ise"]), 95)}
            if scenario == "table2":
                inside = inside_envelope(r)
                s.update(inside_envelope=float(inside.mean()), settling_p95_s=_pct(r["settling_s"], 95),
                         settling_max_s=float(np.max(r["settling_s"])))
                if sensors == "exact":
                    ratio = np.asarray(r["ise"]) / np.asarray(per_run["table2/exact/oracle"]["ise"])
                    s.update(ise_over_oracle_median=_pct(ratio, 50), ise_over_oracle_p95=_pct(ratio, 95),
                             ise_over_oracle_max=float(ratio.max()))
            out[f"{scenario}/{sensors}"] = s
    for sensors in SENSORS:
        r = per_run[f"load-change/{sensors}/adaptive"]
        out[f"load-change/{sensors}"] = {"x3_settle_p95_s": _pct(r["x3_settle_s"], 95),
                                         "x3_settle_max_s": float(np.max(r["x3_settle_s"])),
                                         "settled_share": float(np.mean(r["x3_settled"]))}
        if "overshoot_deg" in r:
            out[f"load-change/{sensors}"]["overshoot_max_deg"] = float(np.max(r["overshoot_deg"]))
        for scenario in ("stairs", "load-change"):
            r = per_run[f"{scenario}/{sensors}/adaptive"]
            if "torque_limit_share" in r:  # the share of samples at the torque limit, per box
                out[f"{scenario}/{sensors}"].update(
                    torque_limit_share_max=float(np.max(r["torque_limit_share"])),
                    boxes_at_torque_limit=float(np.mean(np.asarray(r["torque_limit_share"]) > 0)))
        if f"uncertain/{sensors}/adaptive" in per_run:
            r, t = per_run[f"uncertain/{sensors}/adaptive"], per_run[f"uncertain/{sensors}/true-x"]
            # a box the limit gives no safe motion (GainSchedule.motion_limit): the robot refuses it
            kept, kept_t = ~np.asarray(r["refused"], bool), ~np.asarray(t["refused"], bool)
            out[f"uncertain/{sensors}"] = {
                "inside_envelope": float(inside_envelope(r)[kept].mean()) if kept.any() else 1.0,
                "inside_envelope_true_x": float(inside_envelope(t)[kept_t].mean()) if kept_t.any() else 1.0,
                "refused_share": float(1 - kept.mean()), "refused_share_true_x": float(1 - kept_t.mean()),
                # moved although its true X has no safe motion: the estimate put it where the limits have one
                "carried_without_safe_motion": float(np.mean(kept & ~kept_t)),
                "inside_envelope_all": float(inside_envelope(r).mean()),
                "overshoot_max_deg": float(np.max(r["overshoot_deg"])),
                "overshoot_p95_deg": _pct(r["overshoot_deg"], 95),
                "settling_max_s": float(np.max(r["settling_s"])),
                "overshoot_max_true_x_deg": float(np.max(t["overshoot_deg"])),
                "slower_than_nominal_share": float(np.mean(np.asarray(r["ramp_s"]) > cfg.scenario.ramp * (1 + 1e-9))),
                "limited_share": float(np.mean(np.asarray(r["ramp_s"]) > np.asarray(r["requested_ramp_s"]))),
                "torque_limit_share_max": float(np.max(r["torque_limit_share"]))}
            if "x3_error_end" in r:   # against the effective X3 (design.studies.uncertain.x3_errors)
                out[f"uncertain/{sensors}"].update(
                    x3_error_end_median=_pct(np.abs(r["x3_error_end"]), 50),
                    x3_error_end_p95=_pct(np.abs(r["x3_error_end"]), 95),
                    x3_error_end_of_loading_p95=_pct(np.abs(r["x3_error_end_of_loading"]), 95))
    for scenario, sensors, which in EXTRA_RUNS:
        name = f"{scenario}/{sensors}" if which == "in" else f"outside-{scenario}/{sensors}"
        if f"{name}/adaptive" in per_run:
            out[name] = _extra_summary(per_run[f"{name}/adaptive"], scenario)
    return out


def _extra_summary(r: dict, scenario: str) -> dict:
    """The product's figures on the runs beyond the main grid (:data:`EXTRA_RUNS`)."""
    s = {"overshoot_p95_deg": _pct(r["overshoot_deg"], 95), "overshoot_max_deg": float(np.max(r["overshoot_deg"])),
         "x3_error_end_median": _pct(np.abs(r["x3_error_end"]), 50),
         "x3_error_end_p95": _pct(np.abs(r["x3_error_end"]), 95),
         "x3_error_end_of_motion_p95": _pct(np.abs(r["x3_error_end_of_motion"]), 95),
         "max_torque": float(np.max(r["max_torque"])), "finite": bool(np.all(np.isfinite(r["overshoot_deg"]))),
         "boxes_at_torque_limit": float(np.mean(np.asarray(r["torque_limit_share"]) > 0))}
    if scenario == "table2":
        s.update(inside_envelope=float(inside_envelope(r).mean()), settling_p95_s=_pct(r["settling_s"], 95),
                 settling_max_s=float(np.max(r["settling_s"])))
    return s


@dataclass
class AxisMonteCarlo:
    """The Monte Carlo of one axis: ``runs`` boxes drawn from ``seed`` (``draws``: their luggage and
    X), the surfaces' SHA-256 it ran on, the settings and stair profile, the oracle's gains per box,
    ``per_run``: per "<scenario>/<sensors>/<controller>" the figures of every box (overshoot_deg, ise,
    max_torque, settling_s, the X3 estimate's errors), and ``summary``: :func:`summary` of them.
    A study of the product's runs alone (:func:`run_adaptive`) has ``runs``, ``seed``, ``per_run``."""

    runs: int
    seed: int
    per_run: dict
    summary: dict | None = None
    surfaces_sha256: str | None = None
    settings: dict | None = None
    stairs: dict | None = None
    draws: dict | None = None
    oracle_gains: list | None = None
    limit_check: dict | None = None

    def to_dict(self) -> dict:
        keys = ("runs", "seed", "surfaces_sha256", "settings", "stairs", "draws", "oracle_gains", "per_run", "summary",
                "limit_check")
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}

    @classmethod
    def from_dict(cls, d: dict) -> "AxisMonteCarlo":
        return cls(**{f.name: d.get(f.name) for f in dataclasses.fields(cls)})

    def figures(self, test: str = "table2", sensors: str = "exact", controller: str = "adaptive") -> dict:
        """The per-box figures of one run: ``test`` "table2", "stairs" or "load-change", ``sensors``
        "exact" or "noisy", ``controller`` "adaptive", "true-x" or "oracle"."""
        return self.per_run[f"{test}/{sensors}/{controller}"]

    def to_frame(self, run: str = "table2/exact/adaptive") -> pd.DataFrame:
        """One row per box of one run (``per_run``'s key), with the box's luggage beside its figures."""
        frame = pd.DataFrame(self.per_run[run])
        if self.draws is not None:
            frame.insert(0, "mass", self.draws["mass"])
            frame.insert(1, "cg_depth", self.draws["cg_depth"])
            frame.insert(2, "offset", self.draws["offset"])
        return frame


@dataclass
class MonteCarloResult:
    """The Monte Carlo of every axis (:func:`run`): ``axes`` maps an axis to its :class:`AxisMonteCarlo`;
    ``seconds`` the study's wall time (0 when read back). :meth:`to_dict` is reports/montecarlo.json
    (without the time: a regeneration writes the same bytes)."""

    seconds: float
    axes: dict

    def to_dict(self) -> dict:
        return {"axes": {a: m.to_dict() for a, m in self.axes.items()}}  # the wall time is printed, not kept

    @classmethod
    def from_dict(cls, d: dict) -> "MonteCarloResult":
        return cls(d.get("seconds", 0.0), {a: AxisMonteCarlo.from_dict(m) for a, m in d["axes"].items()})

    def to_frame(self) -> pd.DataFrame:
        """The summary: one row per (axis, test/sensors) with its figures as columns."""
        return pd.DataFrame([{"axis": a, "test": k, **v} for a, m in self.axes.items() for k, v in m.summary.items()])


def summary_table(result: MonteCarloResult) -> str:
    """The printed summary of :func:`run`."""
    lines = ["Monte Carlo of the whole chain" + (f" ({result.seconds:.0f} s)" if result.seconds else "")]
    for axis, a in result.axes.items():
        lines.append(f"\n{axis}: {a.runs} random boxes (seed {a.seed})")
        lines.append(f"  {'':18s}{'inside':>8s}{'P95 ovs':>9s}{'true X':>8s}{'max ovs':>9s}{'P95 set':>9s}"
                     f"{'X3 err med':>11s}{'P95':>7s}{'ISE/orc P95':>12s}")
        for key, s in a.summary.items():
            if key.startswith("uncertain"):
                lines.append(f"  {key:18s} inside {100 * s['inside_envelope']:.1f} % (true X "
                             f"{100 * s['inside_envelope_true_x']:.1f} %), "
                             f"max overshoot {s['overshoot_max_deg']:.2f} deg, "
                             f"max settling {s['settling_max_s']:.2f} s; moved slower than the nominal ramp: "
                             f"{100 * s['slower_than_nominal_share']:.0f} % of the boxes")
                continue
            if key.startswith("load-change"):
                lines.append(f"  {key:18s} X3 estimate within 5 % after the change: P95 {s['x3_settle_p95_s']:.2f} s, "
                             f"max {s['x3_settle_max_s']:.2f} s, settled {100 * s['settled_share']:.0f} %")
                continue
            inside = f"{100 * s['inside_envelope']:.1f}%" if "inside_envelope" in s else "-"
            settle = f"{s['settling_p95_s']:.2f}" if "settling_p95_s" in s else "-"
            orc = f"{s['ise_over_oracle_p95']:.2f}" if "ise_over_oracle_p95" in s else "-"
            true_x = f"{s['overshoot_p95_true_x_deg']:.2f}" if "overshoot_p95_true_x_deg" in s else "-"
            lines.append(f"  {key:18s}{inside:>8s}{s['overshoot_p95_deg']:9.2f}{true_x:>8s}"
                         f"{s['overshoot_max_deg']:9.2f}{settle:>9s}{100 * s['x3_error_end_median']:10.1f}%"
                         f"{100 * s['x3_error_end_p95']:6.1f}%{orc:>12s}")
        if a.limit_check:
            lc = a.limit_check["summary"]
            faster = "-" if lc["faster_outside_share"] is None else f"{100 * lc['faster_outside_share']:.0f} %"
            lines.append(f"  motion limits at {a.limit_check['boxes']} random boxes: inside at the limit over all "
                         f"cases {100 * lc['inside_share']:.0f} %; 10 % faster outside at some case: {faster}")
    return "\n".join(lines)


def main(out: Path | None = Artefacts().montecarlo, runs: int | None = None, seed: int | None = None,
         n_jobs: int = -1, axes=AXES, backend: str = "loky") -> int:
    result = run(axes, runs=runs, seed=seed, n_jobs=n_jobs, backend=backend)
    if out is not None:  # the study first: nothing printed after it can lose it
        atomic_write_text(Path(out), study_json(result.to_dict()))
        print(f"wrote {out}", file=sys.stderr)
    print(summary_table(result))
    return 0
