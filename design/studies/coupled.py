"""The coupled gimbal: both axes on one 2-DOF rigid-body model, to test the decoupling assumption.

The paper designs each axis as an independent pendulum (docs/method.md §1) and tests both at once
(method §4). Here the outer (pitch) frame turns on the robot about the robot's y axis, the inner
(roll) frame turns in it about the outer frame's x axis, the box with its luggage sits in the
inner frame; both joint axes pass through the gimbal centre, ``pivot_height`` above the
platform's rotation centre. Attitudes (rotation matrices, body axes x fore-aft, y lateral, z up)::

    platform  R_P = Ry(phi_p) Rx(phi_r)      outer  R_O = R_P Ry(alpha_p)      box  R_B = R_O Rx(alpha_r)

The equations of motion are derived once from the Lagrangian of the two rigid bodies (outer
frame; inner frame + box + luggage), with CasADi: angular velocities from R^T dR/dt, the mass
matrix as the Hessian of the kinetic energy in the rates, Coriolis, centrifugal, platform and
gravity terms by differentiation, for the extended coordinates (phi_p, phi_r, alpha_p, alpha_r)
whose platform part is prescribed. Each joint has its motor (first-order torque lag, limit:
:func:`design.model.plant.torque_rate`) and damping Dm on its rate: generalised forces Tm - Dm alpha'.

Locking one joint (held at 0, its platform axis still) leaves the one-axis plant of
:func:`design.model.plant.box_acceleration`, whose X = [X1, X2, X3] (paper eq. 4) the bodies are
built to reproduce for every luggage level, Table 2 case and Monte Carlo draw
(:func:`design.model.bodies.gimbal_boxes`; design/axes/coupled.toml). The product on this gimbal is
the controller of the pair (:class:`design.runtime.pair.GimbalController`: each axis its own surfaces,
the pair estimator whose regressor has both of the robot's rotations), given the box IMU, both
encoders and the robot IMU's gyro (noisy like the box's); ``coupled-one-axis`` runs each axis's
one-axis controller (:class:`design.runtime.BatchController`) on it instead, with the sensors it
has in service (:data:`design.studies.simulate.EXACT`, ``NOISY``):

============== =================================================================================
theta          the box's attitude from its IMU: pitch = asin(-R_B[2, 0]), roll = atan2(R_B[2, 1],
               R_B[2, 2]) (ZYX Euler angles), plus that axis's angle noise
theta_dot      the box's gyro about its own y (pitch) and x (roll) axis, plus the rate noise
theta_ddot     d/dt of that gyro component (exact sensors only)
alpha, alpha'  the joint's encoder: alpha_p, alpha_r and their rates, exact
platform_accel the angular acceleration of the body the joint sits on, about the joint's axis:
               the robot about its y (pitch), the outer frame about its x (roll); exact sensors only
torque         the joint's motor torque, exact; not measured with noisy sensors (the commands through
               the motor's lag)
============== =================================================================================

Each axis's noise is the one its one-axis run draws (seed, run), so that coupled and one-axis
runs differ by the plant only. :func:`run` compares Table 2 (both platform motions at once)
and the Monte Carlo of :mod:`design.studies.montecarlo` on both plants; ``python -m design coupled``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..artefacts import SURFACES, Artefacts
from ..atomic import atomic_write_text, study_json
from ..config import AxisConfig, load_axis
from ..config.coupled import load_coupled
from ..fit.paper import TABLE2_ENVELOPE
from ..model.bodies import GimbalBoxes, locked_x, montecarlo_boxes, table2_boxes
from ..model.coupled import AXES, PIVOT_ROW, PRODUCT_ROWS, coupled_plant
from ..model.scenario import PlatformProfile, band_status, response_metrics
from ..parallel import workers
from ..runtime.controller import BatchController
from ..runtime.pair import GimbalController
from ..runtime.schedule import GainSchedule
from .coupled_result import PARTS, CoupledResult, explain, table2_row
from .coupled_sim import JointBase, JointTilt, simulate_base, simulate_coupled
from .simulate import EXACT, NOISY, GivenGainsBatch, PlantSetup, simulate_batch

__all__ = ["run", "main"]

SENSORS = {"exact": EXACT, "noisy": NOISY}
GAIN_FACTORS = (0.5, 2.0)
"""The factors the schedule's gains are scaled by in the runs that ask whether another gain changes the
coupled gimbal's ISE over the one-axis plant's (true X, exact sensors; at the joint's tilt the Table 2
cases, on the same base motion every box)."""
_FACTOR_TAGS = sorted([(1.0, "")] + [(f, f"-gains-x{f:g}") for f in GAIN_FACTORS])
"""(factor, the variants' name suffix) in order, the schedule's own gains (1) among them."""


def _metrics(cfg: AxisConfig, t, theta, profile) -> dict:
    """Per run (columns of ``theta``): Table 2's overshoot (deg), settling (s), ISE (rad^2 s)
    (:func:`design.model.scenario.response_metrics`, as :func:`design.studies.table2.run_case`)."""
    band, dt = cfg.experiment.band_fraction, cfg.controller.sample_time
    after = t >= profile.start
    cols = [response_metrics(t, theta[:, j], profile, band) for j in range(theta.shape[1])]
    status = [band_status(t, theta[:, j], profile, band) for j in range(theta.shape[1])]
    return {"overshoot_deg": [c[0] for c in cols], "settling_s": [c[1] for c in cols],
            "ise": (np.sum(theta[after] ** 2, axis=0) * dt).tolist(),
            "left_band": [s[0] for s in status], "settled": [s[1] for s in status]}


def _x3_errors(time_coarse, x3_filtered, x3_true, start: float) -> dict:
    """The filtered X3 estimate's relative error (coarse, n): at the end of the run and its largest
    magnitude (signed) from the platform's start on."""
    e = np.asarray(x3_filtered) / np.asarray(x3_true) - 1
    moving = e[np.asarray(time_coarse) >= start]
    worst = moving[np.argmax(np.abs(moving), axis=0), np.arange(e.shape[1])]
    return {"x3_error_end": e[-1].tolist(), "x3_error_max": worst.tolist()}


def _profiles(cfgs: dict, platform: str) -> dict:
    """Each axis's Table 2 platform motion; ``platform`` "both" (the paper's experiment) or one
    axis name (the other still)."""
    out = {}
    for a, cfg in cfgs.items():
        prof = cfg.experiment_profile()
        out[a] = prof if platform in ("both", a) else PlatformProfile(0.0, prof.start, prof.ramp, prof.hold)
    return out


def _duration(cfgs: dict) -> float:
    return max(c.experiment_profile().end + c.experiment.after for c in cfgs.values())


def _true_x_batch(schedule: GainSchedule, x, dt: float, gain_factor: float | None) -> GivenGainsBatch:
    """The schedule at the true X (``x`` (3, n)), its gains times ``gain_factor`` if given."""
    if gain_factor is None:
        return GivenGainsBatch(schedule, x.shape[1], dt, x=x)
    return GivenGainsBatch(schedule, x.shape[1], dt, gains=gain_factor * schedule.gains_array(*np.asarray(x)[1:]))


def _one_axis_task(cfg: AxisConfig, doc: dict, x, sensors: str, seed: int, runs, variant: str = "adaptive",
                   tilt: JointTilt | None = None, pivot: float | None = None, series: int | None = None,
                   base: JointBase | None = None, gain_factor: float | None = None) -> dict:
    """The one-axis plant of ``x`` (3, n) under Table 2's platform motion (or ``tilt``; the pivot
    at ``pivot`` m if given; or on the coupled joint's ``base``, exact sensors), the batch controller
    (``variant`` "true-x": the schedule at the true X, its gains times ``gain_factor`` if given); the
    per-run figures (and run ``series``'s theta every 10 ms)."""
    if pivot is not None:
        cfg = cfg.replace(plant=dataclasses.replace(cfg.plant, pivot_height=pivot))
    dt = cfg.controller.sample_time
    schedule = GainSchedule(doc)
    ctrl = _true_x_batch(schedule, x, dt, gain_factor) if variant == "true-x" else \
        BatchController(schedule, x.shape[1], dt)
    prof = cfg.experiment_profile()
    setup, duration = PlantSetup.from_config(cfg, x), prof.end + cfg.experiment.after
    log = simulate_base(setup, ctrl, base, duration, dt) if base is not None else \
        simulate_batch(setup, ctrl, tilt or prof, duration, dt, sensors=SENSORS[sensors], seed=seed, runs=runs)
    out = {**_metrics(cfg, log.time, log.theta, prof), **_x3_errors(log.time_coarse, log.x_filtered[:, 2], x[2],
                                                                    prof.start)}
    if series is not None:
        out["series"] = {"time": log.time[::10].tolist(), "theta": log.theta[::10, series].tolist()}
    return out


def _coupled_task(boxes: GimbalBoxes, cfgs: dict, docs: dict, sensors: str, seed: int, runs, platform: str = "both",
                  variant: str = "adaptive", pivot: float | None = None, estimator_pivot: bool = False,
                  series: int | None = None, model=None, gain_factor: float | None = None,
                  products: bool = True, feedforward: bool = True) -> dict:
    """Both axes on the coupled plant (the pivot at ``pivot`` m if given, and in the estimators'
    model too if ``estimator_pivot``; ``gain_factor`` as :func:`_one_axis_task`'s; without ``products``
    both bodies' products of inertia zeroed, which leaves every X as it is; without ``feedforward`` the
    pair controller's products feed-forward off); per axis the
    per-run figures (and run ``series``'s time series every 10 ms). ``model``: another engine of the
    same boxes with CoupledPlant's ``accelerations`` and ``sense``
    (:class:`design.model.mujoco_gimbal.MujocoGimbal`)."""
    rows = {} if products else dict.fromkeys(PRODUCT_ROWS, 0.0)
    if pivot is not None:
        rows[PIVOT_ROW] = pivot
    if rows:
        params = boxes.params.copy()
        params[list(rows)] = np.array(list(rows.values()))[:, None]
        boxes = dataclasses.replace(boxes, params=params)
    if pivot is not None and estimator_pivot:
        docs = {a: {**d, "plant": {**d["plant"], "pivot_height": pivot}} for a, d in docs.items()}
    model = model or coupled_plant(cfgs["pitch"].solver.jit)
    dt = cfgs["pitch"].controller.sample_time
    truth = dict(zip(AXES, locked_x(boxes.params)))
    schedules = [GainSchedule(docs[a]) for a in AXES]
    if variant == "true-x":
        ctrls = {a: _true_x_batch(s, truth[a], dt, gain_factor) for a, s in zip(AXES, schedules)}
    elif variant == "one-axis":  # each axis's one-axis controller, as a single-axis gimbal has it
        ctrls = {a: BatchController(s, boxes.n, dt) for a, s in zip(AXES, schedules)}
    else:  # the product on the 2-axis gimbal: both axes as one controller, the pair estimator
        ctrls = GimbalController(schedules, dt, n=boxes.n, feedforward=feedforward)
    profiles = _profiles(cfgs, platform)
    log = simulate_coupled(model, boxes, cfgs, ctrls, profiles, _duration(cfgs), sensors=SENSORS[sensors], seed=seed,
                           runs=runs)
    out = {a: {**_metrics(cfgs[a], log.time, log.theta[:, j], profiles[a]),
               **_x3_errors(log.time_coarse, log.x_filtered[:, j, 2], truth[a][2], profiles[a].start)}
           for j, a in enumerate(AXES)}
    if series is not None:
        out["series"] = {"time": log.time[::10].tolist(), "theta": log.theta[::10, :, series].T.tolist(),
                         "alpha": log.alpha[::10, :, series].T.tolist()}
    return out


def _pct(v, q) -> float:
    return float(np.percentile(np.asarray(v, dtype=float), q))


_VARIANTS = {
    # name: (plant, keyword arguments of its task, sensor sets, boxes: "all" = cases and draws, "cases")
    "coupled": ("coupled", {}, ("exact", "noisy"), "all"),
    "one": ("one", {}, ("exact", "noisy"), "all"),
    "coupled-one-axis": ("coupled", {"variant": "one-axis"}, ("exact", "noisy"), "all"),
    "coupled-own-pitch": ("coupled", {"platform": "pitch"}, ("exact",), "cases"),
    "coupled-own-roll": ("coupled", {"platform": "roll"}, ("exact",), "cases"),
    "one-tilt": ("one", {"tilt": True}, ("exact",), "all"),
    "one-tilt-true-x": ("one", {"tilt": True, "variant": "true-x"}, ("exact",), "all"),
    "coupled-true-x": ("coupled", {"variant": "true-x"}, ("exact",), "all"),
    "one-tilt-true-x-h0": ("one", {"tilt": True, "variant": "true-x", "pivot": 0.0}, ("exact",), "cases"),
    "coupled-true-x-h0": ("coupled", {"variant": "true-x", "pivot": 0.0}, ("exact",), "cases"),
    "coupled-h0": ("coupled", {"pivot": 0.0, "estimator_pivot": True}, ("exact",), "cases"),
    "one-base-true-x": ("one", {"base": True, "variant": "true-x"}, ("exact",), "all"),
    "coupled-true-x-no-products": ("coupled", {"variant": "true-x", "products": False}, ("exact",), "all"),
    "coupled-no-feedforward": ("coupled", {"feedforward": False}, ("exact",), "all"),
    **{f"{kind}-true-x-gains-x{f:g}": (plant, {**kw, "variant": "true-x", "gain_factor": f}, ("exact",), which)
       for f in GAIN_FACTORS for kind, plant, kw, which in (("coupled", "coupled", {}, "all"),
                                                           ("one-tilt", "one", {"tilt": True}, "cases"),
                                                           ("one-base", "one", {"base": True}, "all"))},
}
"""Every simulation of the comparison: Table 2 and the Monte Carlo on both plants, and the runs
that split the coupled plant's excess ISE (:data:`PARTS`): the one-axis plant under the tilt the
joint cancels (geometry), both with the true X (estimation), without the pivot height; the one-axis
plant on the joint's base as the coupled gimbal moves it (:class:`JointBase`: tilt, the centre's
acceleration, the base's turning), the coupled plant without the bodies' products of inertia (the
same X), the pair controller without its products feed-forward, and both plants with the schedule's
gains scaled by :data:`GAIN_FACTORS` (does another gain change the excess?)."""


def _concat(a: GimbalBoxes, b: GimbalBoxes) -> GimbalBoxes:
    cat = lambda u, v: np.concatenate([u, v], axis=-1)  # noqa: E731
    return GimbalBoxes(a.names + b.names, cat(a.params, b.params), cat(a.luggage_mass, b.luggage_mass),
                       cat(a.central, b.central), cat(a.height_cut, b.height_cut),
                       cat(a.luggage_moments, b.luggage_moments), cat(a.x_pitch, b.x_pitch), cat(a.x_roll, b.x_roll))


def _batches(cases: GimbalBoxes, mc: GimbalBoxes | None, which: str, sensors: str, mc_seed: int, chunk: int):
    """(boxes, seed, runs) of each batch. The cases carry run_case's noise (seed 0, run 0), the
    draws the Monte Carlo's (its seed, run = draw); with exact sensors there is no noise, so cases
    and draws share batches."""
    if which == "cases" or mc is None:
        return [(cases, 0, [0] * cases.n)]
    if sensors == "exact":
        both = _concat(cases, mc)
        runs = [0] * cases.n + list(range(mc.n))
        return [(both.select(range(lo, min(lo + chunk, both.n))), 0, runs[lo:lo + chunk]) for lo in range(0, both.n,
                                                                                                          chunk)]
    return [(cases, 0, [0] * cases.n)] + [(mc.select(range(lo, min(lo + chunk, mc.n))), mc_seed,
                                           list(range(lo, min(lo + chunk, mc.n)))) for lo in range(0, mc.n, chunk)]


def _tasks(cc, cfgs, docs, cases: GimbalBoxes, mc: GimbalBoxes | None, mc_seed: int, series: int) -> list:
    """(key, delayed call) of every simulation of :data:`_VARIANTS`; key (variant, sensors, axis or
    None, batch number); the first batch records case ``series``'s time series."""
    from joblib import delayed

    tilts = {a: JointTilt(a, cfgs["pitch"].experiment_profile(), cfgs["roll"].experiment_profile()) for a in AXES}
    bases = {a: JointBase(a, tilts[a].pitch, tilts[a].roll, cfgs[a].plant.pivot_height) for a in AXES}
    tasks = []
    for name, (kind, kwargs, sensor_sets, which) in _VARIANTS.items():
        for sensors in sensor_sets:
            for k, (boxes, seed, runs) in enumerate(_batches(cases, mc, which, sensors, mc_seed, cc.chunk)):
                extra = {"series": series} if k == 0 and sensors == "exact" and name in ("coupled", "one") else {}
                if kind == "coupled":
                    tasks.append(((name, sensors, None, k), delayed(_coupled_task)(boxes, cfgs, docs, sensors, seed,
                                                                                   runs,
                                                                                    **kwargs, **extra)))
                    continue
                x = dict(zip(AXES, locked_x(boxes.params)))
                for a in AXES:
                    kw = {**kwargs, "tilt": tilts[a] if kwargs.get("tilt") else None,
                          "base": bases[a] if kwargs.get("base") else None}
                    tasks.append(((name, sensors, a, k), delayed(_one_axis_task)(cfgs[a], docs[a], x[a], sensors, seed,
                                                                                 runs, **kw, **extra)))
    return tasks


def _execute(tasks, n_jobs: int) -> dict:
    results = workers.parallel((t for _, t in tasks), n_jobs=n_jobs, return_as="generator", batch_size=1)
    return {key: r for (key, _), r in zip(tasks, results)}


def _gather(res: dict, name: str, sensors: str, axis: str, n_cases: int) -> tuple[dict, dict]:
    """The per-run figures of one variant, sensors and axis over its batches: (cases, draws)."""
    parts = sorted(((k, r) for (v, s, a, k), r in res.items() if v == name and s == sensors and a in (None, axis)),
                   key=lambda kr: kr[0])
    out = {}
    for _, r in parts:
        for key, v in (r[axis] if _VARIANTS[name][0] == "coupled" else r).items():
            if key != "series":
                out.setdefault(key, []).extend(v)
    return {k: v[:n_cases] for k, v in out.items()}, {k: v[n_cases:] for k, v in out.items()}


def _decompose(fig: dict, names, tilts: dict, cfgs: dict) -> list:
    """Per (case, axis): the excess ISE of the coupled plant (exact sensors) split into PARTS,
    each / the one-axis ISE (``fig[variant, axis]``: the cases' figures of :data:`_VARIANTS`)."""
    out = []
    for j, case in enumerate(names):
        for a in AXES:
            ise = {v: fig[v, a]["ise"][j] for v in _VARIANTS if v not in ("coupled-own-pitch", "coupled-own-roll")}
            one, cpl = ise["one"], ise["coupled"]
            parts = {"geometry": ise["one-tilt"] - one,
                     "estimation": (cpl - ise["one-tilt"]) - (ise["coupled-true-x"] - ise["one-tilt-true-x"]),
                     "pivot": (ise["coupled-true-x"] - ise["one-tilt-true-x"])
                     - (ise["coupled-true-x-h0"] - ise["one-tilt-true-x-h0"]),
                     "rest": ise["coupled-true-x-h0"] - ise["one-tilt-true-x-h0"]}
            sign = 1 if cpl >= one else -1
            main_part = max(PARTS, key=lambda k: sign * parts[k])
            fmt = {"tilt": math.degrees(tilts[a].held()), "own": cfgs[a].scenario.tilt_deg}
            x3 = {"one_axis": fig["one", a]["x3_error_end"][j], "coupled": fig["coupled", a]["x3_error_end"][j],
                  "coupled_without_pivot": fig["coupled-h0", a]["x3_error_end"][j]}
            scaled = {ref: {f"{f:g}": ise["coupled-true-x" + tag] / ise[f"one-{ref}-true-x" + tag]
                            for f, tag in _FACTOR_TAGS} for ref in ("tilt", "base")}
            out.append({"case": case, "axis": a, "ise_ratio": cpl / one, "parts": {k: v / one for k,
                                                                                   v in parts.items()},
                        "base_motion_ratio": cpl / ise["one-base-true-x"],
                        "base_motion_ratio_true_x": ise["coupled-true-x"] / ise["one-base-true-x"],
                        "base_motion_ratio_true_x_without_products": ise["coupled-true-x-no-products"]
                        / ise["one-base-true-x"],
                        "base_motion_ratio_without_feedforward": ise["coupled-no-feedforward"] / ise["one-base-true-x"],
                        "true_x_ratio_by_gain_factor": scaled["tilt"],
                        "base_motion_ratio_true_x_by_gain_factor": scaled["base"],
                        "x3_error_end": x3, "own_platform_ratio": fig[f"coupled-own-{a}", a]["ise"][j] / one,
                        "joint_tilt_deg": fmt["tilt"], "cause": main_part, **explain(main_part, sign, fmt)})
    return out


def _mc_summary(draws: dict, mc: GimbalBoxes, tol: float) -> dict:
    """Per sensors and axis the Monte Carlo's figures on both plants (``draws[variant, sensors,
    axis]``: the per-run figures), the coupled ISE against the one-axis one at the tilt the joint
    cancels and with both estimators replaced by the true X (exact sensors)."""
    env = TABLE2_ENVELOPE
    inside = lambda d: (np.asarray(d["overshoot_deg"]) <= env["overshoot_deg"]) & \
        (np.asarray(d["settling_s"]) <= env["settling_s"])  # noqa: E731
    arr = lambda d, k: np.asarray(d[k], dtype=float)  # noqa: E731
    summary, per_run, split = {}, {}, {}
    phys = mc.physical
    for sensors in SENSORS:
        both = {"one": True, "coupled": True}
        for a in AXES:
            one, cpl = draws["one", sensors, a], draws["coupled", sensors, a]
            ins = {"one": inside(one), "coupled": inside(cpl)}
            both = {w: both[w] & ins[w] for w in both}
            ratio = arr(cpl, "ise") / arr(one, "ise")
            rise = arr(cpl, "overshoot_deg") - arr(one, "overshoot_deg")
            side = np.sign(getattr(mc, f"x_{a}")[1])
            summary[f"{sensors}/{a}"] = {
                "inside_one_axis": float(ins["one"].mean()), "inside_coupled": float(ins["coupled"].mean()),
                "overshoot_p95_one_axis_deg": _pct(one["overshoot_deg"], 95),
                "overshoot_p95_coupled_deg": _pct(cpl["overshoot_deg"], 95),
                "overshoot_max_one_axis_deg": float(np.max(one["overshoot_deg"])),
                "overshoot_max_coupled_deg": float(np.max(cpl["overshoot_deg"])),
                "overshoot_increase_p95_deg": _pct(rise, 95), "overshoot_increase_max_deg": float(rise.max()),
                "settling_p95_one_axis_s": _pct(one["settling_s"], 95),
                    "settling_p95_coupled_s": _pct(cpl["settling_s"], 95),
                "ise_ratio_median": _pct(ratio, 50), "ise_ratio_p95": _pct(ratio, 95),
                    "ise_ratio_max": float(ratio.max()),
                "ise_ratio_min": float(ratio.min()),
                    "ise_ratio_within_tolerance": float(np.mean(np.abs(ratio - 1) <= tol)),
                "ise_ratio_median_by_offset_side": {"positive_x2": _pct(ratio[side > 0],
                                                                        50) if np.any(side > 0) else None,
                                                    "negative_x2": _pct(ratio[side < 0],
                                                                        50) if np.any(side < 0) else None},
                "x3_error_end_p95_one_axis": _pct(np.abs(one["x3_error_end"]), 95),
                "x3_error_end_p95_coupled": _pct(np.abs(cpl["x3_error_end"]), 95),
                "x3_error_end_p95_coupled_physical": _pct(np.abs(arr(cpl, "x3_error_end"))[phys], 95),
                "x3_error_end_p95_coupled_one_axis_estimator": _pct(
                    np.abs(draws["coupled-one-axis", sensors, a]["x3_error_end"]), 95),
                "physical_only": {"runs": int(phys.sum()), "inside_one_axis": float(ins["one"][phys].mean()),
                                  "inside_coupled": float(ins["coupled"][phys].mean()),
                                  "overshoot_p95_one_axis_deg": _pct(arr(one, "overshoot_deg")[phys], 95),
                                  "overshoot_p95_coupled_deg": _pct(arr(cpl, "overshoot_deg")[phys], 95),
                                  "ise_ratio_median": _pct(ratio[phys], 50), "ise_ratio_p95": _pct(ratio[phys], 95)}}
            per_run[f"{sensors}/{a}"] = {"one_axis": one, "coupled": cpl}
            if sensors == "exact":
                ise = lambda v: arr(draws[v, sensors, a], "ise")  # noqa: E731  a variant's ISE per box
                base = ise("one-base-true-x")
                ratios = {"after_geometry": ratio * arr(one, "ise") / ise("one-tilt"),
                          "after_geometry_and_estimation": ise("coupled-true-x") / ise("one-tilt-true-x"),
                          "base_motion": arr(cpl, "ise") / base,
                          "base_motion_without_feedforward": ise("coupled-no-feedforward") / base,
                          "base_motion_true_x": ise("coupled-true-x") / base,
                          "base_motion_true_x_without_products": ise("coupled-true-x-no-products") / base}
                by_gain = {f"{f:g}": ise("coupled-true-x" + tag) / ise("one-base-true-x" + tag)
                           for f, tag in _FACTOR_TAGS}
                stats = lambda r: {"median": _pct(r, 50), "p95": _pct(r, 95), "max": float(r.max()),  # noqa: E731
                                   "min": float(r.min()), "within_tolerance": float(np.mean(np.abs(r - 1) <= tol))}
                split[a] = {k: stats(r) for k, r in ratios.items()}
                split[a]["base_motion_true_x_by_gain_factor"] = {  # and how far each box's ratio moves with the gains
                    f: {**stats(r), "largest_change": float(np.max(np.abs(r - by_gain["1"])))}
                    for f, r in by_gain.items()}
        summary[f"{sensors}/both"] = {"inside_both_one_axis": float(np.mean(both["one"])),
                                      "inside_both_coupled": float(np.mean(both["coupled"]))}
    return {"summary": summary, "split": split, "per_run": per_run}


def _bodies(b: GimbalBoxes) -> dict:
    xp, xr = locked_x(b.params)
    return {"params": b.params.T.tolist(), "luggage_mass": b.luggage_mass.tolist(),
            "central_moments": b.central.T.tolist(),
            "height_cut": b.height_cut.tolist(), "luggage_moments": b.luggage_moments.T.tolist(),
            "physical": b.physical.tolist(), "x_pitch_axis": b.x_pitch.T.tolist(), "x_roll_axis": b.x_roll.T.tolist(),
            "x_pitch_locked": xp.T.tolist(), "x_roll_locked": xr.T.tolist()}


def run(runs: int | None = None, seed: int | None = None, n_jobs: int = -1, montecarlo: bool = True,
        surfaces: Path = SURFACES, progress: bool = True) -> CoupledResult:
    """Table 2 and (if ``montecarlo``) the Monte Carlo on the coupled and the one-axis plants,
    the same controllers, luggage and noise on both; the excess ISE decomposed."""
    t0 = time.perf_counter()
    cc = load_coupled()
    cfgs = {a: load_axis(a) for a in AXES}
    docs = {a: GainSchedule.load(Artefacts(surfaces).surface(a)).document for a in AXES}
    cases = table2_boxes(cc, cfgs["pitch"], cfgs["roll"])
    mc = montecarlo_boxes(cc, cfgs["pitch"], cfgs["roll"], runs, seed) if montecarlo else None
    mc_seed = cfgs["pitch"].montecarlo.seed if seed is None else seed
    j = cases.names.index("3kg-offset") if "3kg-offset" in cases.names else 0
    res = _execute(_tasks(cc, cfgs, docs, cases, mc, mc_seed, j), n_jobs)
    fig, draws = {}, {}
    for name, (_, _, sensor_sets, which) in _VARIANTS.items():
        for s in sensor_sets:
            for a in AXES:
                fig[name, s, a], draws[name, s, a] = _gather(res, name, s, a, cases.n)
    rows = [table2_row(case, a, s, fig["one", s, a], fig["coupled", s, a], k, cc.ise_tolerance)
            for s in SENSORS for k, case in enumerate(cases.names) for a in AXES]
    for r in rows:  # the one-axis estimators on the coupled gimbal, for comparison
        r["x3_error_end_one_axis_estimator"] = float(
            fig["coupled-one-axis", r["sensors"], r["axis"]]["x3_error_end"][cases.names.index(r["case"])])
    for r in rows:
        for side in ("one_axis", "coupled"):
            r[side] = {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v)) for k, v in r[side].items()}
    tilts = {a: JointTilt(a, cfgs["pitch"].experiment_profile(), cfgs["roll"].experiment_profile()) for a in AXES}
    decomposition = _decompose({(v, a): fig[v, "exact", a] for v in _VARIANTS for a in AXES}, cases.names, tilts, cfgs)
    mc_out = {}
    if mc is not None:
        mc_out = {"runs": mc.n, "seed": mc_seed, "non_physical": int(np.sum(~mc.physical)),
                  "luggage_not_realizable": int(np.sum(~mc.luggage_realizable)),
                      "height_cut": int(np.sum(mc.height_cut)),
                  **_mc_summary({k: v for k, v in draws.items() if _VARIANTS[k[0]][3] == "all"}, mc, cc.ise_tolerance),
                  "bodies": _bodies(mc)}
    cs = res["coupled", "exact", None, 0]["series"]
    series = {"case": cases.names[j], "time": cs["time"], "coupled": dict(zip(AXES, cs["theta"])),
              "coupled_alpha": dict(zip(AXES, cs["alpha"])),
              "one_axis": {a: res["one", "exact", a, 0]["series"]["theta"] for a in AXES}}
    settings = {"ise_tolerance": cc.ise_tolerance, "envelope": dict(TABLE2_ENVELOPE),
                "tilt_deg": {a: cfgs[a].scenario.tilt_deg for a in AXES},
                "joint_tilt_deg": {a: math.degrees(tilts[a].held()) for a in AXES},
                "motion_s": [min(c.experiment_profile().start for c in cfgs.values()),
                             max(c.experiment_profile().end for c in cfgs.values())],
                "coupled": dataclasses.asdict(cc), "sensors": {k: dataclasses.asdict(v) for k, v in SENSORS.items()},
                "surfaces_sha256": {a: hashlib.sha256(Artefacts(surfaces).surface(a).read_bytes()).hexdigest()
                                    for a in AXES}}
    result = CoupledResult(rows, decomposition, mc_out, {"cases": dict(zip(cases.names, _case_bodies(cases)))},
                           settings, series, time.perf_counter() - t0, _on_mujoco(cases, cfgs, docs, fig))
    if progress:
        print(f"coupled: {len(rows)} Table 2 rows, {mc.n if mc is not None else 0} Monte Carlo boxes in "
              f"{result.seconds:.1f} s", file=sys.stderr)
    return result


def _on_mujoco(cases: GimbalBoxes, cfgs: dict, docs: dict, fig: dict) -> dict:
    """Table 2 with both motions on the same gimbal built in MuJoCo, through the runtime: per
    (sensors, case, axis) the figures on MuJoCo beside the project's coupled plant's (``fig``)."""
    try:
        from ..model.mujoco_gimbal import MujocoGimbal
    except ImportError as exc:
        return {"skipped": str(exc)}
    rows = []
    for sensors in SENSORS:
        res = _coupled_task(cases, cfgs, docs, sensors, 0, [0] * cases.n, model=MujocoGimbal(cases.params))
        for k, case in enumerate(cases.names):
            for a in AXES:
                ours = fig["coupled", sensors, a]
                rows.append({"case": case, "axis": a, "sensors": sensors,
                             **{f"{key}_{side}": float(src[key][k]) for key in ("overshoot_deg", "settling_s", "ise",
                                                                                "x3_error_end")
                                for side, src in (("mujoco", res[a]), ("coupled", ours))}})
    env = TABLE2_ENVELOPE
    inside = all(r["overshoot_deg_mujoco"] <= env["overshoot_deg"] and r["settling_s_mujoco"] <= env["settling_s"]
                 for r in rows)
    return {"engine": f"MuJoCo {__import__('mujoco').__version__}", "table2": rows, "inside": inside,
            "overshoot_difference_max_deg": max(abs(r["overshoot_deg_mujoco"] - r["overshoot_deg_coupled"])
                                                for r in rows)}


def _case_bodies(b: GimbalBoxes) -> list:
    d = _bodies(b)
    return [{k: v[j] for k, v in d.items()} for j in range(b.n)]


def main(out: Path | None = Artefacts().coupled, runs: int | None = None, seed: int | None = None,
         n_jobs: int = -1, montecarlo: bool = True) -> int:
    result = run(runs, seed, n_jobs, montecarlo)
    if out is not None:  # the study first: nothing printed after it can lose it
        atomic_write_text(Path(out), study_json(result.to_dict()))
        print(f"wrote {out}", file=sys.stderr)
    print(result.table())
    return 0
