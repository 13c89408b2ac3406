"""Benchmarks (``make bench``): the per-point solve against a SciPy baseline, the sweep, its
scaling, and the runtime in Python and in C (``design/runtime/c``). Writes
``reports/bench.json`` and prints a table.

The baseline solves the same problem as :class:`design.tuning.problem.TuningProblem` the way a
Python user would without CasADi: the same closed loop (:func:`design.model.closedloop.closed_loop_rhs`
on numpy), integrated by ``scipy.integrate.solve_ivp`` (RK45) inside
``scipy.optimize.minimize`` with SLSQP, finite-difference gradients, the same Ms constraint
at the same frequencies, the same bounds and the same scaling of the gains. Both solvers
start from the same gains; their optima are compared with one evaluator (the SciPy
objective, so that the fixed-step RK4 of the CasADi graph is not what decides).

Benchmarks are not tests: CI runs ``make test``; the figures in docs/results.md come from here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from .artefacts import SURFACES, Artefacts
from .atomic import atomic_write_text
from .config import GAIN_NAMES, AxisConfig, load_axis
from .model import plant
from .model.closedloop import closed_loop_rhs, initial_state, objective_terms, scenario_params
from .model.loop import loop_response
from .model.variant import loop_corners
from .parallel.workers import parallel
from .runtime.contract import AXES
from .tuning.problem import TuningProblem, start_slots

__all__ = ["ScipyProblem", "bench_points", "run_bench", "main"]

class ScipyProblem:
    """The tuning problem of one axis in numpy/SciPy: solve_ivp for J, SLSQP for the optimum.

    Parameters
    ----------
    cfg : AxisConfig
    rtol, atol : float
        solve_ivp tolerances. The default 1e-8 / 1e-10 keeps the integration noise in J near
        1e-8 relative, below what the finite-difference step ``fd_step`` resolves.
    fd_step : float
        SLSQP's finite-difference step on the scaled gains K / typical (``eps``).
    """

    def __init__(self, cfg: AxisConfig, rtol: float = 1e-8, atol: float = 1e-10, fd_step: float = 1e-4):
        self.cfg = cfg
        self.rtol, self.atol, self.fd_step = rtol, atol, fd_step
        self.profile = cfg.design_profile()
        self.constants = cfg.loop_constants
        self.frequencies = cfg.objective.frequencies()
        self.typical = np.array([cfg.gains[g].typical for g in GAIN_NAMES])
        self.lbx = np.array([cfg.gains[g].bounds[0] for g in GAIN_NAMES])
        self.ubx = np.array([cfg.gains[g].bounds[1] for g in GAIN_NAMES])
        self.simulations = 0
        corners = loop_corners(cfg)
        self.corners = [corners[j] for j in start_slots(corners)]  # the CasADi NLP's slots from its start

    def objective(self, gains, x) -> float:
        """J(K) at plant X: the design scenario integrated by solve_ivp."""
        from scipy.integrate import solve_ivp

        cfg = self.cfg
        p = scenario_params(cfg, x)
        k, pp = [float(v) for v in gains], [float(v) for v in p]
        d0 = cfg.objective.disturbance_torque

        def rhs(t, z):
            phi = self.profile(t)
            return closed_loop_rhs(z.tolist(), [float(v) for v in phi], k, pp, d0, cfg, plant.NUMPY_OPS)

        sol = solve_ivp(rhs, (0.0, cfg.scenario.duration), initial_state(p), method="RK45",
                        rtol=self.rtol, atol=self.atol)
        self.simulations += 1
        if not sol.success:
            return math.inf
        return float(sum(objective_terms(cfg, sol.y[:, -1], k)))

    def constraint(self, gains, x) -> np.ndarray:
        """|1 + L(jw_i)|^2 - 1/Ms^2 >= 0 at every frequency of the grid, on the nominal loop and on
        the corners the CasADi NLP constrains from its start (``corners``)."""
        re, im = loop_response(*gains, x[0], x[2], self.frequencies, self.constants)
        out = [(1 + re) ** 2 + im**2 - 1.0 / self.cfg.max_sensitivity_at(x[2]) ** 2]
        corner = 1.0 / self.cfg.objective.corner_max_sensitivity ** 2
        for c, kt in self.corners:
            re, im = loop_response(*(kt * np.asarray(gains)), x[0], x[2], self.frequencies, c)
            out.append((1 + re) ** 2 + im**2 - corner)
        return np.concatenate(out)

    def solve(self, x, start, maxiter: int = 100) -> dict:
        """SLSQP from ``start``; returns gains, J, constraint margin, iterations, simulations."""
        from scipy.optimize import minimize

        x = np.asarray(x, dtype=float)
        t, scale = self.typical, self.cfg.objective.scale
        fixed = self.lbx == self.ubx
        free = ~fixed
        base = np.where(fixed, self.lbx, np.clip(start, self.lbx, self.ubx))

        def gains_of(v):
            g = base.copy()
            g[free] = v * t[free]
            return g

        self.simulations = 0
        t0 = time.perf_counter()
        res = minimize(lambda v: scale * self.objective(gains_of(v), x), base[free] / t[free], method="SLSQP",
                       bounds=list(zip(self.lbx[free] / t[free], self.ubx[free] / t[free])),
                       constraints=[{"type": "ineq", "fun": lambda v: self.constraint(gains_of(v), x)}],
                       options={"maxiter": maxiter, "ftol": 1e-9, "eps": self.fd_step})
        gains = np.clip(gains_of(res.x), self.lbx, self.ubx)
        return {"gains": gains, "objective": self.objective(gains, x), "seconds": time.perf_counter() - t0,
                "margin": float(np.min(self.constraint(gains, x))), "iterations": int(res.nit),
                "simulations": self.simulations, "success": bool(res.success), "message": str(res.message)}


def bench_points(cfg: AxisConfig) -> list[np.ndarray]:
    """Four grid points of an axis: the heaviest and the empty level, at X2 = 0 and at half
    the level's X2 range."""
    order = np.argsort(cfg.grid.x3)
    return [cfg.point(level, frac * cfg.grid.x2_halfwidth[level])
            for level in (int(order[0]), int(order[-1])) for frac in (0.0, 0.5)]


def _scipy_point(cfg, x, start):
    return ScipyProblem(cfg).solve(x, start)


def _per_point(cfgs, n_jobs, progress) -> list[dict]:
    """Ours (fast options, compiled), the plain CasADi solve (no JIT, IPOPT's own handling
    of fixed gains) and the SciPy baseline at the same points from the same start."""
    from joblib import delayed

    rows, scipy_jobs = [], []
    for cfg in cfgs:
        start = np.asarray(cfg.solver.starts[0], float)
        t0 = time.perf_counter()
        fast = TuningProblem(cfg)
        build_fast = time.perf_counter() - t0
        # the plain solve: CasADi's virtual machine, IPOPT's own handling of fixed gains
        plain = TuningProblem(cfg.replace(solver=dataclasses.replace(cfg.solver, jit=False)),
                              {"ipopt.fixed_variable_treatment": "make_parameter", "calc_lam_p": True})
        evaluator = ScipyProblem(cfg)
        for x in bench_points(cfg):
            # one NLP each (the variant and corner slots of the start, no worst-case search): the problem
            # the SciPy baseline solves
            t0 = time.perf_counter()
            ours = fast.solve_once(x, start)[0]
            seconds = time.perf_counter() - t0
            t0 = time.perf_counter()
            reference = plain.solve_once(x, start)[0]
            plain_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            robust = fast.solve_point(x, start)
            rows.append({"axis": cfg.axis, "x": [float(v) for v in x], "casadi_s": seconds,
                         "casadi_build_s": build_fast, "casadi_gains": ours.tolist(),
                         "casadi_objective": fast.objective(ours, x), "plain_objective": plain.objective(reference, x),
                         "plain_s": plain_s, "robust_s": time.perf_counter() - t0, "robust_rounds": robust.rounds,
                         "casadi_objective_scipy_eval": evaluator.objective(ours, x)})
            scipy_jobs.append(delayed(_scipy_point)(cfg, x, start))
    if progress:
        print(f"bench: {len(scipy_jobs)} SciPy baseline solves on {n_jobs} workers ...", file=sys.stderr, flush=True)
    for row, res in zip(rows, parallel(scipy_jobs, n_jobs=n_jobs)):
        row.update(scipy_s=res["seconds"], scipy_gains=res["gains"].tolist(), scipy_objective=res["objective"],
                   scipy_margin=res["margin"], scipy_iterations=res["iterations"],
                   scipy_simulations=res["simulations"], scipy_success=res["success"])
        row["objective_ratio"] = row["casadi_objective_scipy_eval"] / row["scipy_objective"]
        row["plain_ratio"] = row["casadi_objective"] / row["plain_objective"]
    return rows


def _scaled(cfg: AxisConfig, x2_points: int | None = None, density: int | None = None) -> AxisConfig:
    from .studies.validation import dense_config

    if density:
        return dense_config(cfg, density)
    return cfg.replace(grid=dataclasses.replace(cfg.grid, x2_points=x2_points))


def _timed_sweep(cfgs, n_jobs, cache) -> tuple[float, int]:
    """Wall time of one sweep from fresh worker processes (start-up and NLP compilation
    included, as in `make surfaces`), and its number of points."""
    from joblib.externals.loky import get_reusable_executor

    from .tuning.sweep import sweep_axes

    get_reusable_executor().shutdown(wait=True)  # no worker keeps a compiled NLP from a previous run
    t0 = time.perf_counter()
    tables = sweep_axes(cfgs, n_jobs=n_jobs, cache=cache, progress=False)
    return time.perf_counter() - t0, sum(len(t) for t in tables.values())


NOMINAL_STAGE_S = 121.0
"""The `surfaces` stage of the nominal design (one plant, one motion; before the robust design and
the motion limits), cold, both axes, on the 2-core CI machine kind: 2 min 1 s, of which the sweep
68 s. Kept as the reference the robust stage is measured against."""


def _surfaces_stage(cfgs, progress) -> dict:
    """The whole `surfaces` stage cold (empty cache, fresh workers): sweep, selection, motion limits
    and export of both axes, as `make surfaces` runs it."""
    from joblib.externals.loky import get_reusable_executor

    from .fit.pipeline import run_surfaces

    get_reusable_executor().shutdown(wait=True)
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        results = run_surfaces(cfgs, Path(out), cache=Path(cache), progress=False)
        total = time.perf_counter() - t0
    sweep_s = next(iter(results.values()))["table"].attrs["seconds"]
    out = {"surfaces_cold_s": total, "surfaces_sweep_s": sweep_s, "surfaces_export_s": total - sweep_s,
           "surfaces_nominal_reference_s": NOMINAL_STAGE_S,
           "limit_runs": {c.axis: int(results[c.axis]["limits"].runs) for c in cfgs}}
    if progress:
        print(f"bench: surfaces stage cold {total:.1f} s (sweep {sweep_s:.1f} s)", file=sys.stderr)
    return out


def _sweeps(cfgs, progress) -> dict:
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        out["sweep_cold_s"], out["sweep_points"] = _timed_sweep(cfgs, -1, Path(cache))
        out["sweep_warm_s"], _ = _timed_sweep(cfgs, -1, Path(cache))
    if progress:
        print(f"bench: sweep cold {out['sweep_cold_s']:.1f} s, warm {out['sweep_warm_s']:.2f} s", file=sys.stderr)
    scaling = []
    for label, kwargs in (("quarter", {"x2_points": 11}), ("half", {"x2_points": 21}), ("full", {}),
                          ("4x denser", {"density": 2})):
        grid = [_scaled(c, **kwargs) if kwargs else c for c in cfgs]
        for workers in ((1, 2) if label == "full" else (2,)):
            seconds, points = _timed_sweep(grid, workers, None)
            scaling.append({"grid": label, "workers": workers, "points": points, "seconds": seconds,
                            "s_per_point": seconds / points})
            if progress:
                print(f"bench: {label} grid, {workers} worker(s): {points} points in {seconds:.1f} s",
                      file=sys.stderr, flush=True)
    out["scaling"] = scaling
    # time against points, 2 workers: a straight line (the intercept is start-up and compilation)
    two = [r for r in scaling if r["workers"] == 2]
    n, t = np.array([r["points"] for r in two], float), np.array([r["seconds"] for r in two])
    slope, intercept = np.polyfit(n, t, 1)
    r2 = 1 - np.sum((t - (intercept + slope * n)) ** 2) / np.sum((t - t.mean()) ** 2)
    out["scaling_fit"] = {"intercept_s": float(intercept), "s_per_point": float(slope), "r2": float(r2)}
    one = next(r for r in scaling if r["grid"] == "full" and r["workers"] == 1)
    full = next(r for r in two if r["grid"] == "full")
    out["two_worker_speedup"] = one["seconds"] / full["seconds"]
    return out


def _runtime(surfaces: Path) -> dict:
    """Per-sample cost of the runtime in floats: the controller with each estimator and
    sensor set, the scheduler alone, and the scheduler vectorised over 1e6 points."""
    from .runtime.controller import AdaptiveController
    from .runtime.schedule import GainSchedule

    rng = np.random.default_rng(0)
    path = surfaces / "pitch.json"
    n = 20000
    samples = rng.normal(0, [0.02, 0.1, 1.0, 0.2, 0.02], (n, 5)).tolist()

    def per_step(estimator, call):
        ctrl = AdaptiveController.from_json(path, 0.001, estimator=estimator)
        it = iter(samples * 3)
        return min(timeit.repeat(lambda: call(ctrl, next(it)), number=n, repeat=3)) / n * 1e6

    out = {"step_us": per_step("identifying", lambda c, s: c.step(s[0], s[1], s[2], s[3], platform_accel=s[4])),
           "step_gyro_only_us": per_step("identifying", lambda c, s: c.step(s[0], s[1], None, s[3], alpha=s[4])),
           "step_paper_estimator_us": per_step("paper", lambda c, s: c.step(s[0], s[1], s[2], s[3]))}
    schedule = GainSchedule.load(path)
    pts = rng.uniform([-4.0, 3.0], [4.0, 8.0], (n, 2)).tolist()
    it2 = iter(pts * 3)
    out["gains_us"] = min(timeit.repeat(lambda: schedule.gains(*next(it2)), number=n, repeat=3)) / n * 1e6
    x2 = rng.uniform(-5, 5, 10**6)
    x3 = rng.uniform(2, 9, 10**6)
    t0 = time.perf_counter()
    schedule.gains_array(x2, x3)
    out["gains_1e6_vectorised_s"] = time.perf_counter() - t0
    return out


def _c_runtime(surfaces: Path) -> dict:
    """Per-sample cost of the C port in double (design/runtime/c, -O2): one controller stepped
    through the samples of :func:`_runtime` in one C loop, with the same sensor sets, and the
    identifying estimator's direct form (theta'' and phi'' given) besides."""
    from .firmware.driver import CController
    from .runtime.schedule import GainSchedule

    rng = np.random.default_rng(0)
    n = 20000
    theta, rate, acc, alpha_dot, alpha = rng.normal(0, [0.02, 0.1, 1.0, 0.2, 0.02], (n, 5)).T
    nan = np.full(n, np.nan)  # not given; the torque: the last command
    schedule = GainSchedule.load(surfaces / "pitch.json")

    def per_step(estimator, *columns):
        ctrl = CController(schedule, 0.001, estimator)
        samples = np.column_stack(columns)  # the columns of gimbal_inputs
        return min(timeit.repeat(lambda: ctrl.run(samples), number=1, repeat=5)) / n * 1e9

    return {"c_step_ns": per_step("identifying", theta, rate, acc, alpha_dot, nan, nan, nan),
            "c_step_direct_ns": per_step("identifying", theta, rate, acc, alpha_dot, nan, nan, rng.normal(0, 1.0, n)),
            "c_step_gyro_only_ns": per_step("identifying", theta, rate, nan, alpha_dot, nan, alpha, nan),
            "c_step_paper_estimator_ns": per_step("paper", theta, rate, acc, alpha_dot, nan, nan, nan)}


def _c_montecarlo(surfaces: Path, n_jobs: int, progress: bool) -> dict:
    """The Monte Carlo's runs of the product (:func:`design.studies.montecarlo.run_adaptive`: Table 2
    and the stairs with both sensor sets, and the load change, at the configured number of
    boxes) with the C controllers stepped by ``gimbal_controller_step_many``, timed; the
    library is compiled in every worker, inside the time."""
    from .firmware.driver import CBatchController
    from .studies import montecarlo

    result = montecarlo.run_adaptive(surfaces=Path(surfaces), n_jobs=n_jobs, batch=CBatchController)
    simulated = {axis: sum(len(next(iter(figures.values()))) for figures in r.per_run.values())
                 for axis, r in result.axes.items()}
    if progress:
        print(f"bench: C Monte Carlo {sum(simulated.values())} runs in {result.seconds:.1f} s", file=sys.stderr)
    return {"c_montecarlo": {"seconds": result.seconds, "boxes_per_axis": {a: r.runs for a, r in result.axes.items()},
                             "simulated_runs_per_axis": simulated}}


def _montecarlo(surfaces: Path, n_jobs: int, progress: bool) -> dict:
    """The whole Monte Carlo (``python -m design montecarlo``) at its configured size, timed."""
    from .studies import montecarlo

    t0 = time.perf_counter()
    result = montecarlo.run(surfaces=Path(surfaces), n_jobs=n_jobs, progress=progress)
    seconds = time.perf_counter() - t0
    runs = {axis: r.runs for axis, r in result.axes.items()}
    simulated = sum(len(next(iter(figures.values()))) for r in result.axes.values() for figures in r.per_run.values())
    return {"montecarlo": {"seconds": seconds, "runs_per_axis": runs, "simulated_runs": simulated}}


def _machine() -> dict:
    import casadi

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "casadi": casadi.__version__,
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def run_bench(axes=AXES, surfaces: Path = SURFACES, n_jobs: int = -1,
              progress: bool = True) -> dict:
    """Every measurement of the bench; see the module docstring."""
    cfgs = [load_axis(a) for a in axes]
    workers = n_jobs if n_jobs > 0 else (os.cpu_count() or 1)
    points = _per_point(cfgs, workers, progress)
    casadi_s = float(np.mean([r["casadi_s"] for r in points]))
    scipy_s = float(np.mean([r["scipy_s"] for r in points]))
    out = {
        "machine": _machine(),
        "casadi_s_per_point": casadi_s,
        "scipy_s_per_point": scipy_s,
        "speedup": scipy_s / casadi_s,
        "objective_ratio_max": float(max(r["objective_ratio"] for r in points)),
        "plain_objective_ratio_max_deviation": float(max(abs(r["plain_ratio"] - 1) for r in points)),
        "points": points,
    }
    out.update(_surfaces_stage(cfgs, progress))
    out.update(_sweeps(cfgs, progress))
    out.update(_montecarlo(Path(surfaces), n_jobs, progress))
    out.update(_c_montecarlo(Path(surfaces), n_jobs, progress))
    out.update(_runtime(Path(surfaces)))
    out.update(_c_runtime(Path(surfaces)))
    return out


def table(result: dict) -> str:
    """The human table of a bench result."""
    m = result["machine"]
    lines = [f"Bench on {m['cpu']} ({m['cores']} cores), Python {m['python']}, CasADi {m['casadi']}, {m['date']}",
             "",
             "Per point (same points, same start)      CasADi/IPOPT   SciPy SLSQP+solve_ivp",
             f"  seconds per point                      {result['casadi_s_per_point']:12.3f}   "
             f"{result['scipy_s_per_point']:12.1f}",
             f"  speed-up                               {result['speedup']:12.0f}x",
             f"  objective ratio ours / SciPy (max)     {result['objective_ratio_max']:12.5f}",
             f"  fast vs plain CasADi solve (max dev.)  {result['plain_objective_ratio_max_deviation']:12.2e}",
             "",
             "  axis   X2       X3      ours s   SciPy s  sims  J ours/SciPy"]
    for r in result["points"]:
        lines.append(f"  {r['axis']:<6} {r['x'][1]:7.3f} {r['x'][2]:7.3f} {r['casadi_s']:8.3f} "
                     f"{r['scipy_s']:9.1f} {r['scipy_simulations']:5d}  {r['objective_ratio']:.5f}")
    lines += ["", f"`surfaces` stage, both axes, cold: {result['surfaces_cold_s']:.0f} s (sweep "
                  f"{result['surfaces_sweep_s']:.0f} s, selection, motion limits and export "
                  f"{result['surfaces_export_s']:.0f} s); the nominal design's: "
                  f"{result['surfaces_nominal_reference_s']:.0f} s"]
    lines += ["", f"Sweep, both axes ({result['sweep_points']} points): cold {result['sweep_cold_s']:.1f} s, "
                  f"warm {result['sweep_warm_s']:.2f} s", "", "  grid        workers  points  seconds  s/point"]
    for s in result["scaling"]:
        lines.append(f"  {s['grid']:<11} {s['workers']:7d} {s['points']:7d} {s['seconds']:8.1f} "
                     f"{s['s_per_point']:8.4f}")
    fit = result["scaling_fit"]
    mc = result["montecarlo"]
    mc_runs = ", ".join(f"{n} boxes {axis}" for axis, n in mc["runs_per_axis"].items())
    cmc = result["c_montecarlo"]
    c_boxes = ", ".join(f"{n} boxes {axis}" for axis, n in cmc["boxes_per_axis"].items())
    c_runs = " + ".join(f"{n} {axis}" for axis, n in cmc["simulated_runs_per_axis"].items()) + " simulated runs"
    lines += [f"  2 workers: seconds = {fit['intercept_s']:.1f} + {fit['s_per_point']:.4f} x points "
              f"(R2 {fit['r2']:.4f})",
              f"  2 workers against 1: {result['two_worker_speedup']:.2f}x faster", "",
              f"Monte Carlo ({mc_runs}): {mc['seconds']:.0f} s for {mc['simulated_runs']} simulated runs", "",
              f"Runtime, per sample: AdaptiveController.step {result['step_us']:.1f} us (identifying estimator, "
              f"theta'' and phi'' given), {result['step_gyro_only_us']:.1f} us (gyro only, filtered regressor), "
              f"{result['step_paper_estimator_us']:.1f} us (paper's estimator)",
              f"  GainSchedule.gains {result['gains_us']:.1f} us, 1e6 gains vectorised "
              f"{result['gains_1e6_vectorised_s']:.2f} s",
              f"C runtime (double, -O2), gimbal_controller_step per sample: {result['c_step_ns']:.0f} ns (the inputs "
              f"of AdaptiveController.step above),",
              f"  {result['c_step_direct_ns']:.0f} ns (theta'' and phi'' given: direct form), "
              f"{result['c_step_gyro_only_ns']:.0f} ns (gyro only), {result['c_step_paper_estimator_ns']:.0f} ns "
              "(paper's estimator)",
              f"  Monte Carlo through it ({c_boxes}; Table 2 and stairs, exact and noisy, load change): "
              f"{cmc['seconds']:.0f} s for {c_runs}"]
    return "\n".join(lines)


def main(out: Path = Artefacts().bench, n_jobs: int = -1, only: str | None = None) -> int:
    if only == "surfaces":  # the stage alone: its figures replace those of the last full bench
        stage = _surfaces_stage([load_axis(a) for a in AXES], True)
        result = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        result.update(stage, surfaces_machine=_machine())
        atomic_write_text(Path(out), json.dumps(result, indent=2, sort_keys=True) + "\n")
        print(f"`surfaces` stage cold: {stage['surfaces_cold_s']:.1f} s (sweep {stage['surfaces_sweep_s']:.1f} s); "
              f"wrote {out}")
        return 0
    result = run_bench(n_jobs=n_jobs)
    atomic_write_text(Path(out), json.dumps(result, indent=2, sort_keys=True) + "\n")
    print(table(result))
    print(f"\nwrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
