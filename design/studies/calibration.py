"""Calibration: the plant parameters the paper does not give, fitted to its measured Table 2.

The paper measured its hardware once in closed loop: Table 2, its own controller (its surfaces,
its estimator) under a motion platform, three boxes per axis, an overshoot and a settling time
each (twelve figures). This study runs that controller on the simulated plant and fits the
plant's unknowns so that the simulation gives those twelve figures.

What is fitted (each within the range :data:`RANGES` states with its reason):

* per axis: the motor's torque lag, the measurement's extra delay (the IMU's own filtering and
  the bus: whole controller samples), the joint's Coulomb friction and viscous damping, and the
  pivot height above the platform's rotation axis;
* shared by the axes (one platform, one experiment): the platform's ramp time, how long the box
  rested with its luggage before the platform moved, the share of a trapezoidal ramp spent
  accelerating, and three discrete choices: the angle unit of the paper's gains (:data:`UNITS`), how
  a run starts (:data:`STARTS`) and the ramp's profile (:data:`PROFILES`).

The fit: least squares over the twelve figures, each residual in units of :data:`TOLERANCE`
(0.3 deg, 0.3 s: the acceptance of the fit, so a figure off by the tolerance costs 1 whatever its
kind). Settling times jump where a peak crosses the band's edge, so the cost is searched, not
differentiated: Latin-hypercube samples over the ranges, then rounds of samples in a box shrunk
about the best so far (several starts: the best few of each round are kept), then a
finite-difference Gauss-Newton polish. Identifiability: the Jacobian of the residuals at the
optimum (its singular values and the parameters of its weakest direction) and profiles of the
cost (per parameter, the lowest cost among the samples with that value, in bins). Run by
``python -m design calibrate`` (``make reports`` writes reports/calibration.json).
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..artefacts import SURFACES, Artefacts
from ..config import AxisConfig, load_axis
from ..fit.paper import PAPER_TABLE2
from ..model.scenario import response_metrics
from ..model.variant import PlantVariant
from ..parallel import workers
from ..runtime.contract import AXES
from ..runtime.controller import BatchController
from ..runtime.schedule import GainSchedule
from .calibration_model import (
    BLEND,
    NAMES,
    PROFILES,
    RAMP,
    RANGES,
    REST,
    SHARED,
    STARTS,
    TOLERANCE,
    UNITS,
    Hypothesis,
    Trapezoids,
    bounds,
    trapezoid,
)
from .calibration_result import CalibrationResult, conflicts, identifiability, plausible, profiles, summary_lines, write
from .simulate import EXACT, PlannedRamp, PlantSetup, simulate_batch

__all__ = ["RANGES", "RAMP", "REST", "BLEND", "PROFILES", "UNITS", "STARTS", "TOLERANCE", "NAMES", "Hypothesis",
           "CalibrationResult", "trapezoid", "figures", "residuals", "conflicts", "constrained", "ours_on", "calibrate",
           "main"]

LEAD = 2.0
"""s simulated before the platform moves in a rested run: at rest the paper's estimator drifts from the
true X towards the empty box's and moves the gains (pitch's 3 kg box: the sag 4.7 -> 5.1 deg with the
integrator empty); 2 s let it settle, as it had during the rest."""
DELAY_STEP = 0.001
"""s: the controller's sample, the delay's resolution (the axes' sample_time; checked in :func:`figures`)."""
PLAUSIBLE_MARGIN = 12.0
"""The plausible set: the plants tried whose cost is within this of the best (about one tolerance more per
figure over the twelve)."""
PLAUSIBLE_MS = 200
"""At most this many of the plausible set's lowest-cost plants, our gains' Ms checked on each."""
CHUNK = 600
"""Boxes per simulation call (memory: a run's theta and torque at every sample)."""


def _schedule(axis: str, unit: str, surfaces: Path) -> GainSchedule:
    """The paper's surfaces of one axis with its gains in ``unit``."""
    doc = json.loads(Path(Artefacts(surfaces).surface(axis, "paper")).read_text())
    f = UNITS[unit]
    for gain in doc["gains"].values():
        if "terms" in gain:
            gain["terms"] = [[i, j, c * f] for i, j, c in gain["terms"]]
        else:
            gain["fixed"] *= f
    doc["controller"]["gain_bounds"] = {k: [lo * f, hi * f] for k, (lo, hi) in doc["controller"]["gain_bounds"].items()}
    return GainSchedule(doc, source=f"paper surfaces of {axis}, {unit}")


def _simulate(cfg: AxisConfig, doc: dict, hypothesis: Hypothesis, params: np.ndarray,
              estimator: str = "paper") -> np.ndarray:
    """(n, cases, 2): overshoot (deg) and settling (s) of the paper's controller on Table 2's boxes,
    one plant per row of ``params`` ((n, 8): :data:`SHARED`, then :data:`RANGES`' parameters)."""
    n, cases = len(params), cfg.cases
    m = n * len(cases)
    col = lambda j: np.tile(params[:, j], len(cases))  # noqa: E731  # box order: case-major
    x = np.repeat(np.array([c.x for c in cases], dtype=float).T, n, axis=1)
    dt = cfg.controller.sample_time
    lag, delay, friction, damping, pivot = (col(len(SHARED) + j) for j in range(len(RANGES)))
    variant = PlantVariant(lag, np.ones(m), damping, friction, pivot, np.rint(delay / dt).astype(int),
                           np.zeros(m), np.zeros(m))
    schedule = GainSchedule(doc)
    ctrl = BatchController(schedule, m, dt, estimator=estimator)
    state0 = None
    if hypothesis.start == "rested":
        start = LEAD
        theta, torque = ctrl.settle(x, rested_integral(schedule, x, col(1)))
        state0 = np.vstack([theta, np.zeros(m), torque])
    else:
        start = cfg.experiment.settle
    ramp, tilt = col(0), np.full(m, math.radians(cfg.scenario.tilt_deg))
    profile = (PlannedRamp(tilt, start, cfg.scenario.hold, ramp) if hypothesis.profile == "quintic"
               else Trapezoids(tilt, start, cfg.scenario.hold, ramp, col(2)))
    duration = start + 2 * float(ramp.max()) + cfg.scenario.hold + cfg.experiment.after
    log = simulate_batch(PlantSetup.from_config(cfg, x, variant=variant), ctrl, profile, duration, dt,
                         sensors=EXACT, state0=state0, every=1000)
    out = np.array([response_metrics(log.time, log.theta[:, j], profile.box(j), cfg.experiment.band_fraction)
                    for j in range(m)])
    return out.reshape(len(cases), n, 2).transpose(1, 0, 2)


def rested_integral(schedule: GainSchedule, x, rest) -> np.ndarray:
    """The integrator (N m) of boxes ``x`` (3, n) ``rest`` s after their luggage was loaded with it empty, on the
    loop's slow mode: h (1 - exp(-rest / tau)), h = -X2 / X3 the holding torque, tau = (Kp + kg) / Ki with the
    gravity stiffness kg = -X1 / X3 (frictionless, the gains at X)."""
    x = np.asarray(x, dtype=float)
    kp, ki, _ = schedule.gains_array(x[1], x[2])
    return -x[1] / x[2] * -np.expm1(-np.asarray(rest, dtype=float) * ki / (kp - x[0] / x[2]))


def rest_angles(hypothesis: Hypothesis, vector, surfaces: Path = SURFACES) -> dict:
    """{axis: [deg per case]}: where each of Table 2's boxes rests when the platform starts, a rested run of
    ``vector`` (the sag the integrator has not yet taken over; before the estimator's drift in the lead)."""
    out = {}
    for a in AXES:
        cfg, schedule = load_axis(a), _schedule(a, hypothesis.unit, surfaces)
        x = np.array([c.x for c in cfg.cases], dtype=float).T
        kp = schedule.gains_array(x[1], x[2])[0]
        i0 = rested_integral(schedule, x, vector[NAMES.index("rest")])
        out[a] = np.degrees((i0 + x[1] / x[2]) / (kp - x[0] / x[2])).tolist()
    return out


def figures(hypothesis: Hypothesis, vectors, surfaces: Path = SURFACES, n_jobs: int = -1, ours: bool = False) -> dict:
    """{axis: (n, cases, 2)}: Table 2's figures of the paper's controller (``ours``: our surfaces with the
    identifying estimator, the product) on the plants ``vectors`` ((n, len(NAMES)))."""
    from joblib import delayed, parallel_config

    vectors = np.atleast_2d(np.asarray(vectors, dtype=float))
    cfgs = {a: load_axis(a) for a in AXES}
    if any(c.controller.sample_time != DELAY_STEP for c in cfgs.values()):
        raise ValueError(f"calibration: the delay's resolution is a {DELAY_STEP * 1e3:g} ms sample; an axis samples "
                         f"at {[c.controller.sample_time for c in cfgs.values()]} s")
    docs = {a: (GainSchedule.load(Artefacts(surfaces).surface(a)) if ours else _schedule(a, hypothesis.unit, surfaces))
            .document for a in AXES}
    k = len(RANGES)
    tasks, keys = [], []
    for i, axis in enumerate(AXES):
        lead = len(SHARED)
        params = np.column_stack([vectors[:, :lead], vectors[:, lead + i * k: lead + (i + 1) * k]])
        for lo in range(0, len(params), CHUNK // len(cfgs[axis].cases)):
            part = params[lo: lo + CHUNK // len(cfgs[axis].cases)]
            tasks.append(delayed(_simulate)(cfgs[axis], docs[axis], hypothesis, part,
                                            "identifying" if ours else "paper"))
            keys.append(axis)
    with parallel_config(n_jobs=n_jobs):
        results = workers.parallel(tasks)
    return {a: np.concatenate([r for key, r in zip(keys, results) if key == a]) for a in AXES}


def paper_figures() -> dict:
    """{axis: (cases, 2)} of the paper's Table 2, in the configurations' case order."""
    return {a: np.array([PAPER_TABLE2[a][c.name] for c in load_axis(a).cases], dtype=float) for a in AXES}


def residuals(figs: dict) -> np.ndarray:
    """(n, 12): (simulated - measured) / TOLERANCE, pitch's then roll's, each case's overshoot then settling."""
    paper = paper_figures()
    return np.concatenate([((figs[a] - paper[a]) / np.array(TOLERANCE)).reshape(len(figs[a]), -1) for a in AXES],
                          axis=1)


@dataclass
class Fit:
    """One hypothesis's fit: the best vector, its figures and residuals, its cost (sum of squares),
    every sample with its cost (for the profiles) and residuals (n, 12), the Jacobian at the best, and
    the run time (s)."""

    hypothesis: Hypothesis
    best: np.ndarray
    figures: dict
    residual: np.ndarray
    cost: float
    samples: np.ndarray
    costs: np.ndarray
    sample_residuals: np.ndarray
    jacobian: np.ndarray | None
    seconds: float


def _lhs(n: int, lo, hi, rng) -> np.ndarray:
    from scipy.stats import qmc

    return lo + qmc.LatinHypercube(d=len(lo), seed=rng).random(n) * (hi - lo)


def _jacobian(hypothesis, best, surfaces, n_jobs) -> np.ndarray:
    """d residual / d parameter (per unit of the parameter's range), central differences of 5 % of
    each range: wide enough to step over the settling times' small jumps."""
    lo, hi = bounds()
    h = 0.05 * (hi - lo)
    delays = [j for j, n in enumerate(NAMES) if n.endswith(".delay")]
    h[delays] = np.maximum(h[delays], 1.5 * DELAY_STEP)  # whole samples: a step that changes one
    points = [best]
    for j in range(len(best)):
        for s in (1, -1):
            p = best.copy()
            p[j] = np.clip(p[j] + s * h[j], lo[j], hi[j])
            points.append(p)
    r = residuals(figures(hypothesis, np.array(points), surfaces, n_jobs))
    steps = np.array([(points[1 + 2 * j][j] - points[2 + 2 * j][j]) / (hi[j] - lo[j]) for j in range(len(best))])
    return np.column_stack([(r[1 + 2 * j] - r[2 + 2 * j]) / steps[j] for j in range(len(best))])


def fit(hypothesis: Hypothesis, samples: int = 1200, rounds: int = 3, keep: int = 4, seed: int = 20221012,
        surfaces: Path = SURFACES, n_jobs: int = -1, polish: bool = True, progress=None) -> Fit:
    """Least squares of the twelve figures over :data:`NAMES` for one hypothesis (see the module)."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    lo, hi = bounds()
    pts = _lhs(samples, lo, hi, rng)
    all_p, all_c, all_r = [], [], []
    for r in range(rounds + 1):
        res = residuals(figures(hypothesis, pts, surfaces, n_jobs))
        all_p.append(pts)
        all_r.append(res)
        all_c.append(np.sum(res ** 2, axis=1))
        if progress:
            progress(f"{hypothesis.name}: round {r}, best cost {np.concatenate(all_c).min():.2f}")
        if r == rounds:
            break
        p, c = np.concatenate(all_p), np.concatenate(all_c)
        starts = p[np.argsort(c)[:keep]]
        half = (hi - lo) / 4 ** (r + 1) / 2
        per = max(1, samples // keep)
        pts = np.concatenate([np.clip(_lhs(per, s - half, s + half, rng), lo, hi) for s in starts])
    p, c = np.concatenate(all_p), np.concatenate(all_c)
    best = p[np.argmin(c)]
    jac = None
    if polish:
        best, jac = _polish(hypothesis, best, float(c.min()), surfaces, n_jobs)
    figs = figures(hypothesis, best[None], surfaces, n_jobs)
    res = residuals(figs)[0]
    p, c, rs = np.vstack([p, best]), np.append(c, res @ res), np.vstack(all_r + [res])
    return Fit(hypothesis, best, {a: v[0] for a, v in figs.items()}, res, float(res @ res), p, c, rs, jac,
               time.perf_counter() - t0)


def _penalised(res: np.ndarray, index: int) -> np.ndarray:
    """The other figures' cost, plus 100 per squared tolerance that figure ``index`` lies beyond its own."""
    others = np.sum(np.delete(res, index, axis=1) ** 2, axis=1)
    return others + 100.0 * np.maximum(np.abs(res[:, index]) - 1.0, 0.0) ** 2


def constrained(f: Fit, index: int, samples: int = 400, rounds: int = 2, keep: int = 4, seed: int = 20221012,
                surfaces: Path = SURFACES, n_jobs: int = -1) -> dict:
    """The best the other eleven figures can do with figure ``index`` held within its tolerance: rounds of
    samples in boxes shrunk about the best plants so far under that condition (a penalty), starting from the
    fit's own samples. Whether it was held, the others' cost then, and which of them are then off."""
    rng = np.random.default_rng([seed, index])
    lo, hi = bounds()
    p, r = f.samples, f.sample_residuals
    c = _penalised(r, index)
    for k in range(rounds):
        starts = p[np.argsort(c)[:keep]]
        half = (hi - lo) / 4 ** (k + 1) / 2
        pts = np.concatenate([np.clip(_lhs(max(1, samples // keep), s - half, s + half, rng), lo, hi)
                              for s in starts])
        res = residuals(figures(f.hypothesis, pts, surfaces, n_jobs))
        p, r, c = np.vstack([p, pts]), np.vstack([r, res]), np.append(c, _penalised(res, index))
    j = int(np.argmin(c))
    held = bool(abs(r[j, index]) <= 1.0)
    others = float(np.sum(np.delete(r[j], index) ** 2))
    return {"figure": index, "held": held, "others_cost": others,
            "off": [int(i) for i in np.nonzero(np.abs(r[j]) > 1.0)[0] if i != index],
            "residual": r[j].tolist(), "vector": p[j].tolist()}


def _polish(hypothesis, best, cost, surfaces, n_jobs, iterations: int = 4):
    """Gauss-Newton steps (Levenberg-damped, in units of the ranges) from ``best`` while the cost falls;
    the last Jacobian."""
    lo, hi = bounds()
    span = hi - lo
    jac, at = None, None
    for _ in range(iterations):
        jac, at = _jacobian(hypothesis, best, surfaces, n_jobs), best
        r = residuals(figures(hypothesis, best[None], surfaces, n_jobs))[0]
        trials = []
        for mu in (1e-2, 1e-1, 1.0, 10.0):
            step = np.linalg.solve(jac.T @ jac + mu * np.eye(len(best)), -jac.T @ r)
            trials.append(np.clip(best + step * span, lo, hi))
        rt = residuals(figures(hypothesis, np.array(trials), surfaces, n_jobs))
        ct = np.sum(rt ** 2, axis=1)
        if ct.min() >= cost:
            break
        best, cost = trials[int(np.argmin(ct))], float(ct.min())
    if at is not best:
        jac = _jacobian(hypothesis, best, surfaces, n_jobs)
    return best, jac


def today(cfgs=None) -> np.ndarray:
    """The vector of the design's own plant (``[plant]``, ``[scenario]``: no extra delay, no friction; its
    Table 2 runs load the box ``experiment.settle`` s before the platform moves)."""
    cfgs = cfgs or {a: load_axis(a) for a in AXES}
    ramp = {cfgs[a].scenario.ramp for a in AXES}
    if len(ramp) != 1:
        raise ValueError(f"the axes' platform ramps differ ({sorted(ramp)}): one platform moves both")
    v = [ramp.pop(), cfgs[AXES[0]].experiment.settle, BLEND[1]]
    for a in AXES:
        p = cfgs[a].plant
        v += [p.torque_lag, 0.0, 0.0, p.damping, p.pivot_height]
    return np.array(v)


def _entry(f: Fit) -> dict:
    return {"vector": f.best.tolist(), "cost": f.cost, "residual": f.residual.tolist(),
            "figures": {a: v.tolist() for a, v in f.figures.items()}, "evaluations": int(len(f.costs))}


def calibrate(samples: int = 800, rounds: int = 3, others: int = 400, seed: int = 20221012,
              surfaces: Path = SURFACES, n_jobs: int = -1, progress=None) -> CalibrationResult:
    """Fit the hypotheses: the paper's own reading of its gains (per radian, as printed) on runs that start
    rested, on either ramp profile, with ``samples`` per round over ``rounds`` and the polish; each other
    reading (per degree, loaded) on quintic ramps with ``others`` samples and one round, enough to tell how
    far it stays. Identifiability, profiles and the plausible set are the best hypothesis's. The search
    is seeded: the same arguments give the same result."""
    t0 = time.perf_counter()
    fits = {}
    main = [Hypothesis("per_radian", "rested", p) for p in PROFILES]
    rest = [Hypothesis(u, s) for u in UNITS for s in STARTS if (u, s) != ("per_radian", "rested")]
    for h in main + rest:
        full = h in main
        fits[h.name] = fit(h, samples if full else others, rounds if full else 1, seed=seed, surfaces=surfaces,
                           n_jobs=n_jobs, polish=full, progress=progress)
    best = min(fits, key=lambda k: fits[k].cost)
    f = fits[best]
    jac = f.jacobian if f.jacobian is not None else _jacobian(f.hypothesis, f.best, surfaces, n_jobs)
    figs_today = figures(Hypothesis("per_radian", "loaded", "quintic"), today()[None], surfaces, n_jobs)
    res_today = residuals(figs_today)[0]
    protocol = today()
    protocol[:len(SHARED)] = f.best[:len(SHARED)]   # today's plant in the best fit's experiment
    figs_protocol = figures(f.hypothesis, protocol[None], surfaces, n_jobs)
    res_protocol = residuals(figs_protocol)[0]
    forced = [constrained(f, int(i), others, seed=seed, surfaces=surfaces, n_jobs=n_jobs)
              for i in np.nonzero(np.abs(f.residual) > 1.0)[0]]
    near = f.samples[np.argsort(f.costs)[:PLAUSIBLE_MS]]
    near = near[np.sort(f.costs)[:PLAUSIBLE_MS] <= f.cost + PLAUSIBLE_MARGIN]
    lo, hi = bounds()
    return CalibrationResult(
        {k: _entry(v) for k, v in fits.items()}, best, identifiability(jac, NAMES),
        profiles(f.samples, f.costs, NAMES, lo, hi), plausible(f.samples, f.costs, f.cost, NAMES, PLAUSIBLE_MARGIN),
        conflicts(f.sample_residuals), forced,
        {**ours_on(f.best, f.hypothesis.profile, surfaces, n_jobs, near), "rest_deg": rest_angles(f.hypothesis, f.best,
                                                                                                  surfaces)},
        {"vector": today().tolist(), "figures": {a: v[0].tolist() for a, v in figs_today.items()},
         "residual": res_today.tolist(), "cost": float(res_today @ res_today),
         "best_protocol": {"figures": {a: v[0].tolist() for a, v in figs_protocol.items()},
                           "residual": res_protocol.tolist(), "cost": float(res_protocol @ res_protocol)}},
        {a: v.tolist() for a, v in paper_figures().items()}, list(NAMES),
        {n: [float(lo[j]), float(hi[j]), _reason(n)] for j, n in enumerate(NAMES)},
        list(TOLERANCE), {"per_round": samples, "rounds": rounds, "others": others, "seed": seed},
        time.perf_counter() - t0)


def _loop(cfg: AxisConfig, vector, i: int):
    """The linearised loop of axis ``i`` of the plant ``vector``: its damping, lag and delay (whole samples)
    on top of the design's."""
    from ..model.loop import LoopConstants

    k, dt = len(RANGES), cfg.controller.sample_time
    lag, delay, _, damping, _ = vector[len(SHARED) + i * k: len(SHARED) + (i + 1) * k]
    return LoopConstants(float(damping), float(lag), cfg.controller.d_filter,
                         cfg.controller.loop_delay + round(float(delay) / dt) * dt)


def _grid_peak(cfg: AxisConfig, sched: GainSchedule, loop) -> float:
    """The largest Ms of the scheduled gains over the design grid's points on ``loop``."""
    from ..model.loop import dense_grid, loop_response

    points = np.array([cfg.point(level, x2) for level, half in enumerate(cfg.grid.x2_halfwidth)
                       for x2 in np.linspace(-half, half, cfg.grid.x2_points)]).T
    kp, ki, kd = (g[:, None] for g in sched.gains_array(points[1], points[2]))
    re, im = loop_response(kp, ki, kd, points[0][:, None], points[2][:, None], dense_grid()[None, :], loop)
    return float(1 / np.sqrt(np.min((1 + re) ** 2 + im ** 2)))


def ours_on(vector, profile: str, surfaces: Path = SURFACES, n_jobs: int = -1, plausible_set=None) -> dict:
    """Our surfaces with the identifying estimator (the product) on the plant ``vector``: Table 2 in the
    design's own protocol (the luggage loaded, ``experiment.settle`` s, then the platform) on its ramps
    (``profile``), and Ms of our scheduled gains on its linearised loop at every point of the design grid,
    against the design's own loop; with ``plausible_set`` ((m, len(NAMES))) the grid's largest Ms on each of
    those plants too (lowest, median, highest, and the share above the design's service bound)."""

    vector = np.asarray(vector, dtype=float)
    figs = figures(Hypothesis("per_radian", "loaded", profile), vector[None], surfaces, n_jobs, ours=True)
    out = {"figures": {a: v[0].tolist() for a, v in figs.items()}, "ms": {}}
    for i, a in enumerate(AXES):
        cfg = load_axis(a)
        sched = GainSchedule.load(Artefacts(surfaces).surface(a))
        fitted = _loop(cfg, vector, i)
        out["ms"][a] = {"calibrated_max": _grid_peak(cfg, sched, fitted),
                        "design_max": _grid_peak(cfg, sched, cfg.loop_constants), "loop": fitted._asdict(),
                        "bound": cfg.objective.service_max_sensitivity}
        if plausible_set is not None and len(plausible_set):
            peaks = np.array([_grid_peak(cfg, sched, _loop(cfg, v, i)) for v in plausible_set])
            out["ms"][a]["plausible"] = {"plants": len(peaks), "min": float(peaks.min()),
                                         "median": float(np.median(peaks)), "max": float(peaks.max()),
                                         "above_bound": float(np.mean(peaks > out["ms"][a]["bound"]))}
    return out


def _reason(name: str) -> str:
    shared = {"ramp": RAMP, "rest": REST, "blend": BLEND}
    return (shared[name] if name in shared else RANGES[name.split(".")[-1]])[2]


def main(out: Path | None = None, samples: int = 800, rounds: int = 3, others: int = 400, n_jobs: int = -1) -> int:
    r = calibrate(samples, rounds, others, n_jobs=n_jobs, progress=lambda s: print(s, file=sys.stderr, flush=True))
    if out is not None:
        write(r, out)
    print("\n".join(summary_lines(r)))
    print(f"calibration: {r.seconds:.0f} s")
    return 0
