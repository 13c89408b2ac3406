"""Per-point PID tuning: one CasADi NLP per axis, solved by IPOPT at every grid point.

The problem at a plant X = [X1, X2, X3] (docs/method.md §11)::

    min_K  J(K) = error + effort_weight * effort + noise      (design.model.closedloop)
    s.t.   |1 + L(jw_i)|^2 >= 1 / Ms^2   on a log grid of w_i   (design.model.loop)
           K_lower <= K <= K_upper        (roll: Kp fixed at 1.2, paper §3.1)

The error and effort integrals come from the six channels of :mod:`design.model.closedloop`
integrated over the design scenario; the noise term is the torque variance that IMU noise
causes through Kp and Kd. Without effort and noise the optimum runs to the gain bounds; the
Ms constraint is the robustness that MATLAB's looptune / systune enforce with margin goals.

The whole trajectory is one CasADi ``mapaccum`` over a fixed-step RK4 step, so the NLP is
built once per axis with the plant as parameter ``p`` and solved many times, warm-started
from the neighbouring point (single shooting, three decision variables).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from ..config import GAIN_NAMES, AxisConfig
from ..model.closedloop import (
    CASADI_OPS,
    LAYOUT,
    STATES,
    closed_loop_rhs,
    initial_state,
    objective_terms,
    scenario_params,
)
from ..model.integrate import rk4_step
from ..model.loop import is_stable, loop_response, margins, sensitivity_peak
from ..model.scenario import response_metrics
from .jit import compiled

__all__ = ["TuningProblem", "PointResult", "SolveFailure", "SolveInterrupted", "SUCCESS_STATUSES", "IPOPT_DEFAULTS",
           "fingerprint",
           "merged_options", "platform_samples"]

SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
FEASIBILITY = 1e-6
"""How far below the Ms bound (in |1 + L|^2) a solution may sit: IPOPT's constraint tolerance."""

IPOPT_DEFAULTS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": 0,
    "ipopt.hessian_approximation": "limited-memory",
    "ipopt.tol": 1e-8,
    "ipopt.max_iter": 500,
    # a fixed gain (lbx = ubx, roll's Kp) as an equality constraint instead of IPOPT's default
    # "make_parameter": the same iterates with half the objective-gradient evaluations
    "ipopt.fixed_variable_treatment": "make_constraint",
    "calc_lam_p": False,  # the multipliers of the parameters are never used
}
"""Quiet IPOPT defaults; the axis configuration and the caller override them, in that order."""


class SolveFailure(RuntimeError):
    """A grid point could not be solved from any starting gains."""


class SolveInterrupted(RuntimeError):
    """The caller's ``stop`` asked a solve to end before its result was known."""


@dataclass(frozen=True)
class PointResult:
    """Everything recorded about one grid point (one row of surfaces/<axis>_points.csv)."""

    level: int
    x1: float
    x2: float
    x3: float
    kp: float
    ki: float
    kd: float
    objective: float
    status: str
    success: bool
    iterations: int
    seconds: float
    retries: int
    at_bound: str
    ms: float
    phase_margin_deg: float
    stable: bool
    overshoot_deg: float
    settling_s: float

    def to_row(self) -> dict:
        return asdict(self)

    @property
    def gains(self) -> np.ndarray:
        return np.array([self.kp, self.ki, self.kd])


def merged_options(cfg: AxisConfig, overrides: dict | None = None) -> dict:
    """IPOPT options: ``{**IPOPT_DEFAULTS, max_wall_time, **cfg.solver.ipopt, **overrides}``."""
    return {**IPOPT_DEFAULTS, "ipopt.max_wall_time": cfg.solver.max_wall_time, **cfg.solver.ipopt, **(overrides or {})}


def platform_samples(cfg: AxisConfig) -> np.ndarray:
    """(phi, phi', phi'') of the design scenario at t, t + h/2 and t + h of every RK4 step (9 x n)."""
    h = cfg.scenario.step
    t = np.arange(int(round(cfg.scenario.duration / h))) * h
    profile = cfg.design_profile()
    return np.vstack([np.vstack(profile(tt)) for tt in (t, t + h / 2, t + h)])


def fingerprint(cfg: AxisConfig, ipopt_options: dict | None = None) -> str:
    """Digest of every number the NLP of ``cfg`` is built from: the resolved platform
    samples, frequencies, gain bounds and scaling, loop constants, objective, plant,
    controller and scenario settings, the merged solver options, and the CasADi version and
    JIT setting that evaluate it."""
    gains = [[cfg.gains[n].bounds[0], cfg.gains[n].bounds[1], cfg.gains[n].typical] for n in GAIN_NAMES]
    data = {"casadi": ca.__version__, "jit": cfg.solver.jit,
            "options": {k: repr(v) for k, v in merged_options(cfg, ipopt_options).items()},
            "platform": hashlib.sha256(platform_samples(cfg).tobytes()).hexdigest(),
            "frequencies": cfg.objective.frequencies().tolist(), "gains": gains,
            "constants": cfg.loop_constants._asdict(), "objective": asdict(cfg.objective),
            "plant": asdict(cfg.plant), "controller": asdict(cfg.controller), "scenario": asdict(cfg.scenario)}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


class TuningProblem:
    """The NLP of one axis, built once; :meth:`solve_point` runs it at one plant X.

    Parameters
    ----------
    cfg : AxisConfig
        The axis configuration (scenario, objective, bounds, solver options).
    ipopt_options : dict, optional
        Overrides merged over the configuration's options, which are merged over the quiet
        defaults (:func:`merged_options`).
    """

    def __init__(self, cfg: AxisConfig, ipopt_options: dict | None = None):
        self.cfg = cfg
        self.options = merged_options(cfg, ipopt_options)
        self.fingerprint = fingerprint(cfg, ipopt_options)
        self.dt = cfg.scenario.step
        self.n_steps = int(round(cfg.scenario.duration / self.dt))
        self.time = np.arange(self.n_steps + 1) * self.dt
        self.profile = cfg.design_profile()
        self.constants = cfg.loop_constants
        self.frequencies = cfg.objective.frequencies()
        self._platform = platform_samples(cfg)
        self.typical = np.array([cfg.gains[n].typical for n in GAIN_NAMES])
        bounds = [cfg.gains[n].bounds for n in GAIN_NAMES]
        self.lbx = np.array([b[0] for b in bounds])
        self.ubx = np.array([b[1] for b in bounds])
        self.fixed = np.array([cfg.gains[n].fixed is not None for n in GAIN_NAMES])
        self._build()

    def _build(self) -> None:
        cfg, h = self.cfg, self.dt
        k = ca.SX.sym("K", 3)
        x = ca.SX.sym("p", 6)  # plant X and the companion plant's X
        z = ca.SX.sym("z", len(LAYOUT))
        u = ca.SX.sym("u", 9)  # (phi, phi', phi'') at t, t + h/2, t + h
        d0 = cfg.objective.disturbance_torque

        def f(zz, pl):
            return ca.vertcat(*closed_loop_rhs(zz, pl, k, x[0:3], x[3:6], d0, cfg, CASADI_OPS))

        step = ca.Function("rk4", [z, u, k, x], [rk4_step(f, z, h, u[0:3], u[3:6], u[6:9])])
        kk, xx = ca.MX.sym("K", 3), ca.MX.sym("p", 6)
        kn = ca.MX.sym("k", 3)  # decision variable K / typical: IPOPT sees gains of order 1
        z0 = initial_state(xx, lambda n: ca.MX.zeros(n, 1))
        traj = step.mapaccum("trajectory", self.n_steps)(
            z0, ca.DM(self._platform), ca.repmat(kk, 1, self.n_steps), ca.repmat(xx, 1, self.n_steps))
        jit = cfg.solver.jit
        terms = ca.vertcat(*objective_terms(cfg, traj[:, -1], kk))
        terms_of = ca.Function("terms", [kk, xx], [terms])
        # the trajectory and the parts of J at given gains (response metrics, validation)
        self._evaluate = compiled(lambda o: ca.Function("evaluate", [kk, xx], [traj, terms], o), jit, "evaluate")
        gains = kn * self.typical
        # the constraint is built on the gains directly, apart from the trajectory, so that
        # evaluating g or its Jacobian never integrates the scenario
        re, im = loop_response(gains[0], gains[1], gains[2], xx[0], xx[2], ca.DM(self.frequencies),
                               self.constants, ops=ca)
        nlp = {"x": kn, "p": xx, "f": cfg.objective.scale * ca.sum1(terms_of(gains, xx)), "g": (1 + re) ** 2 + im**2}
        self.solver = compiled(lambda o: ca.nlpsol("tune", "ipopt", nlp, {**self.options, **o}), jit, "tune")

    # ----------------------------------------------------------------------------------
    def companion(self, x) -> np.ndarray:
        """The companion plant of X (:func:`design.model.closedloop.companion`)."""
        return scenario_params(self.cfg, x)[3:]

    def objective_terms(self, gains, x) -> np.ndarray:
        """The three parts of J (error, effort, noise) for gains [Kp, Ki, Kd] at plant X."""
        return np.array(self._evaluate(gains, scenario_params(self.cfg, x))[1]).ravel()

    def objective(self, gains, x) -> float:
        """J(K) at plant X, unscaled."""
        return float(self.objective_terms(gains, x).sum())

    def g_min(self, x) -> float:
        """Lower bound of |1 + L(jw)|^2: 1 / Ms^2 with the Ms bound of plant X."""
        return 1.0 / self.cfg.max_sensitivity_at(x[2]) ** 2

    def constraint_margin(self, gains, x) -> float:
        """min_i |1 + L(jw_i)|^2 - 1/Ms^2: >= 0 when the Ms constraint holds on the grid."""
        re, im = loop_response(*gains, x[0], x[2], self.frequencies, self.constants)
        return float(np.min((1 + re) ** 2 + im**2) - self.g_min(x))

    def meets_constraint(self, gains, x) -> bool:
        """Whether gains meet the Ms constraint of plant X, to IPOPT's feasibility."""
        return self.constraint_margin(gains, x) >= -FEASIBILITY

    def trajectory(self, gains, x) -> dict[str, np.ndarray]:
        """Closed-loop states over the design scenario (time from 0, including the start)."""
        p = scenario_params(self.cfg, x)
        z = np.hstack([initial_state(p)[:, None], np.array(self._evaluate(gains, p)[0])])
        out = {name: z[i] for i, name in enumerate(STATES)}
        out["time"] = self.time
        out["platform"] = self.profile(self.time)[0]
        return out

    def response_metrics(self, gains, x) -> tuple[float, float]:
        """Overshoot (deg) and settling time (s) under the platform tilt, the worse of the two
        directions (:func:`design.model.scenario.response_metrics`)."""
        tr = self.trajectory(gains, x)
        theta = np.maximum(np.abs(tr["theta_a"]), np.abs(tr["theta_b"]))
        return response_metrics(tr["time"], theta, self.profile)

    # ----------------------------------------------------------------------------------
    def starts(self, warm_start=None) -> list[np.ndarray]:
        """The starting gains a solve tries, in order: the warm start, then the configured ones."""
        return ([np.asarray(warm_start, float)] if warm_start is not None else []) + \
            [np.asarray(s, float) for s in self.cfg.solver.starts]

    def _solve_once(self, x, start) -> tuple[np.ndarray, str, int]:
        start = np.where(self.fixed, self.lbx, np.clip(start, self.lbx, self.ubx))
        t = self.typical
        sol = self.solver(x0=start / t, p=scenario_params(self.cfg, x), lbx=self.lbx / t, ubx=self.ubx / t,
                          lbg=self.g_min(x), ubg=np.inf)
        stats = self.solver.stats()
        # IPOPT may end up to ~1e-8 outside a bound (bound_relax_factor): a Ki of -5e-8 would be
        # an unstable integrator, so the solution is put back onto its bounds
        gains = np.clip(np.array(sol["x"]).ravel() * t, self.lbx, self.ubx)
        return gains, stats["return_status"], int(stats["iter_count"])

    def _acceptable(self, gains, status, x) -> bool:
        return (status in SUCCESS_STATUSES and bool(np.all(np.isfinite(gains)))
                and self.meets_constraint(gains, x)
                and is_stable(*gains, x[0], x[2], self.constants))

    def solve_point(self, x, warm_start=None, level: int = -1, explore: bool = False, stop=None) -> PointResult:
        """Solve at plant X = [X1, X2, X3], first from ``warm_start``, then from the
        configured starts until one succeeds. Raises :class:`SolveFailure` naming the point
        if none does.

        ``explore`` solves from every start and keeps the lowest objective (the seed of a
        row: the problem has more than one local optimum). ``stop()``, if given, is asked
        after every attempt; True raises :class:`SolveInterrupted` (an attempt a signal broke
        off must not pass for a failed start).
        """
        x = np.asarray(x, dtype=float)
        starts = self.starts(warm_start)
        t0 = time.perf_counter()
        iterations, attempts, best = 0, [], None
        for n, start in enumerate(starts):
            gains, status, its = self._solve_once(x, start)
            if stop is not None and stop():
                raise SolveInterrupted(f"{self.cfg.axis}: solve at X2 = {x[1]:.6g}, X3 = {x[2]:.6g} stopped")
            iterations += its
            attempts.append(status)
            if not self._acceptable(gains, status, x):
                continue
            j = self.objective(gains, x)
            if best is None or j < best[0]:
                best = (j, gains, status, n)
            if not explore:
                break
        if best is None:
            raise SolveFailure(f"{self.cfg.axis}: grid point X2 = {x[1]:.6g}, X3 = {x[2]:.6g} (level {level}) "
                               f"failed from {len(starts)} starts: {', '.join(attempts)}")
        objective, gains, status, n = best
        seconds = time.perf_counter() - t0
        return self._result(x, gains, level, objective=objective, status=status, iterations=iterations,
                            seconds=seconds, retries=0 if explore else n)

    def _result(self, x, gains, level, **solve) -> PointResult:
        overshoot, settling = self.response_metrics(gains, x)
        c = self.constants
        return PointResult(
            level=level, x1=float(x[0]), x2=float(x[1]), x3=float(x[2]),
            kp=float(gains[0]), ki=float(gains[1]), kd=float(gains[2]), success=True,
            at_bound=self.active_bounds(gains), ms=sensitivity_peak(*gains, x[0], x[2], c),
            phase_margin_deg=abs(margins(*gains, x[0], x[2], c).phase_margin_deg), stable=True,
            overshoot_deg=overshoot, settling_s=settling, **solve)

    def active_bounds(self, gains, rtol=1e-4) -> str:
        """Names of the optimised gains sitting at a bound, e.g. ``"ki_lower"``; "" if none."""
        names = []
        for name, g, lo, hi, fixed in zip(GAIN_NAMES, gains, self.lbx, self.ubx, self.fixed):
            if fixed:
                continue
            tol = rtol * max(1.0, hi - lo)
            if g <= lo + tol:
                names.append(f"{name}_lower")
            elif g >= hi - tol:
                names.append(f"{name}_upper")
        return ";".join(names)
