"""Per-point PID tuning: one CasADi NLP per axis, solved by IPOPT at every grid point.

The problem at a plant X = [X1, X2, X3] (docs/method.md §11)::

    min_K  J(K) = error + effort_weight * effort + noise      (design.model.closedloop)
    s.t.   |1 + L(jw_i)|^2 >= 1 / Ms^2   on a log grid of w_i   (design.model.loop)
           |1 + Kt L_c(jw_i)|^2 >= 1 / Ms_c^2   at every corner c of the uncertainty box
           K_lower <= K <= K_upper        (roll: Kp fixed at 1.2, paper §3.1)

The error and effort integrals come from the eight channels of :mod:`design.model.closedloop`
integrated over the design scenario; the noise term is the torque variance that IMU noise
causes through Kp and Kd. Without effort and noise the optimum runs to the gain bounds; the
Ms constraint is the robustness that MATLAB's looptune / systune enforce with margin goals, on
the nominal loop and on the 16 corners of the loop's uncertainty (torque lag, delay, damping,
torque constant: :func:`design.model.variant.loop_corners`).

Robust design in systune's manner: a point is solved with the variant channels in the worst
gimbal known so far (the row's neighbour's, or :func:`design.model.closedloop.worst_guess`); then
the uncertainty box's 32 corners in the variant's plant are searched at the optimum (one compiled
call); if one costs more than ``VARIANT_TOLERANCE`` above the variant solved for, the point is
solved again from its optimum with that corner, until the search finds nothing worse.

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
    VARIANT,
    VARIANT_LAYOUT,
    closed_loop_rhs,
    initial_state,
    objective_terms,
    scenario_params,
    worst_guess,
)
from ..model.integrate import rk4_step
from ..model.loop import (
    LoopConstants,
    corner_peaks,
    disk_margin,
    is_stable,
    loop_response,
    margins,
    sensitivity_peak,
    stacked,
)
from ..model.scenario import response_metrics
from ..model.variant import design_corners, loop_corners
from .jit import compiled

SLOTS = 2
"""Corners of the loop's uncertainty the NLP constrains at once (an active set; the others are checked)."""
SLOT = ("torque_lag", "delay", "damping", "torque_constant")
"""A slot's parameters: one corner of :func:`design.model.variant.loop_corners`."""
N_DESIGN = 6 + len(VARIANT)
"""The design scenario's parameters: plant X, the companion's X, the variant gimbal (scenario_params)."""
N_P = N_DESIGN + SLOTS * len(SLOT)
"""The NLP's parameters: the design scenario's, then the corner slots."""

__all__ = ["TuningProblem", "PointResult", "SolveFailure", "SolveInterrupted", "SUCCESS_STATUSES", "IPOPT_DEFAULTS",
           "fingerprint", "merged_options", "platform_samples", "variant_of", "VARIANT_COLUMNS",
           "start_slots"]

SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
FEASIBILITY = 1e-6
"""How far below the Ms bound (in |1 + L|^2) a solution may sit: IPOPT's constraint tolerance."""
VARIANT_TOLERANCE = 0.05
"""The worst-case search stops when no corner costs more than this share above the variant solved for."""
MAX_ROUNDS = 3
"""At most this many solves of one point with ever worse variants."""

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


VARIANT_COLUMNS = ("variant_lag", "variant_torque_constant", "variant_damping", "variant_friction",
                   "variant_pivot_height")
"""The points table's columns of the worst variant a point was solved for, in VARIANT order."""


def variant_of(row) -> np.ndarray:
    """The variant gimbal a point of the points table was solved for (a dict, a pandas row or a
    namedtuple of ``itertuples``): its objective is J in that variant."""
    get = row.get if hasattr(row, "get") else lambda name: getattr(row, name)
    return np.array([float(get(c)) for c in VARIANT_COLUMNS])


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
    ms_corners: float
    rounds: int
    variant_lag: float
    variant_torque_constant: float
    variant_damping: float
    variant_friction: float
    variant_pivot_height: float

    def to_row(self) -> dict:
        return asdict(self)

    @property
    def gains(self) -> np.ndarray:
        return np.array([self.kp, self.ki, self.kd])

    @property
    def variant(self) -> np.ndarray:
        """The worst gimbal the point was solved for (design.model.closedloop.VARIANT)."""
        return variant_of(self.to_row())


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
            "plant": asdict(cfg.plant), "controller": asdict(cfg.controller), "scenario": asdict(cfg.scenario),
            "uncertainty": asdict(cfg.uncertainty), "tolerance": [VARIANT_TOLERANCE, MAX_ROUNDS]}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def start_slots(corners) -> tuple[int, ...]:
    """Of :func:`design.model.variant.loop_corners`, the ones the NLP constrains first without a warm
    start: the slowest, most delayed, strongest and least damped loops (the least margin at nearly
    every point)."""
    order = sorted(range(len(corners)), key=lambda j: (-corners[j][0].torque_lag, -corners[j][0].delay,
                                                       -corners[j][1], corners[j][0].damping))
    return tuple(order[:SLOTS])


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
        self._loop_corners = loop_corners(cfg)
        self._corner_stack = stacked(self._loop_corners)
        self.typical = np.array([cfg.gains[n].typical for n in GAIN_NAMES])
        bounds = [cfg.gains[n].bounds for n in GAIN_NAMES]
        self.lbx = np.array([b[0] for b in bounds])
        self.ubx = np.array([b[1] for b in bounds])
        self.fixed = np.array([cfg.gains[n].fixed is not None for n in GAIN_NAMES])
        self._build()

    def _build(self) -> None:
        cfg, h = self.cfg, self.dt
        k = ca.SX.sym("K", 3)
        x = ca.SX.sym("p", N_DESIGN)  # plant X, the companion plant's X, the variant gimbal
        u = ca.SX.sym("u", 9)  # (phi, phi', phi'') at t, t + h/2, t + h
        d0 = cfg.objective.disturbance_torque

        def trajectory(layout, kk, xx, name):
            z = ca.SX.sym("z", len(layout))

            def f(zz, pl):
                return ca.vertcat(*closed_loop_rhs(zz, pl, k, x, d0, cfg, CASADI_OPS, layout))

            step = ca.Function(f"rk4_{name}", [z, u, k, x], [rk4_step(f, z, h, u[0:3], u[3:6], u[6:9])])
            z0 = initial_state(xx, lambda n: ca.MX.zeros(n, 1), layout)
            return step.mapaccum(name, self.n_steps)(z0, ca.DM(self._platform), ca.repmat(kk, 1, self.n_steps),
                                                      ca.repmat(xx, 1, self.n_steps))

        kk, xx, full = ca.MX.sym("K", 3), ca.MX.sym("p", N_DESIGN), ca.MX.sym("p", N_P)
        kn = ca.MX.sym("k", 3)  # decision variable K / typical: IPOPT sees gains of order 1
        traj = trajectory(LAYOUT, kk, xx, "trajectory")
        jit = cfg.solver.jit
        terms = ca.vertcat(*objective_terms(cfg, traj[:, -1], kk))
        terms_of = ca.Function("terms", [kk, xx], [terms])
        # the trajectory and the parts of J at given gains (response metrics, validation)
        self._evaluate = compiled(lambda o: ca.Function("evaluate", [kk, xx], [traj, terms], o), jit, "evaluate")
        # the variant channels alone, over every corner at once: the worst-case search
        variant_cost = trajectory(VARIANT_LAYOUT, kk, xx, "variant_trajectory")[-1, -1]
        one = ca.Function("variant_cost", [kk, xx], [variant_cost])
        self._corners = design_corners(cfg)
        n_candidates = self._corners.shape[1] + 1  # every corner, and the variant solved for
        pp = ca.MX.sym("P", N_DESIGN, n_candidates)
        self._variant_costs = compiled(lambda o: ca.Function(
            "variant_costs", [kk, pp], [one.map(n_candidates)(kk, pp)], o), jit, "variant_costs")
        gains = kn * self.typical
        # the constraints are built on the gains directly, apart from the trajectory, so that
        # evaluating g or its Jacobian never integrates the scenario
        c = self.constants
        slots = [full[N_DESIGN + len(SLOT) * j:N_DESIGN + len(SLOT) * (j + 1)] for j in range(SLOTS)]
        g = [self._loop_g(gains, full, c, 1.0, ca)] + [
            self._loop_g(gains, full, LoopConstants(q[2], q[0], c.d_filter, q[1]), q[3], ca) for q in slots]
        nlp = {"x": kn, "p": full, "f": cfg.objective.scale * ca.sum1(terms_of(gains, full[:N_DESIGN])),
               "g": ca.vertcat(*g)}
        self.solver = compiled(lambda o: ca.nlpsol("tune", "ipopt", nlp, {**self.options, **o}), jit, "tune")

    def _loop_g(self, gains, x, constants, kt, ops):
        """|1 + Kt L(jw)|^2 at the constraint's frequencies (the torque constant scales the loop)."""
        w = ca.DM(self.frequencies) if ops is ca else self.frequencies
        re, im = loop_response(kt * gains[0], kt * gains[1], kt * gains[2], x[0], x[2], w, constants, ops=ops)
        return (1 + re) ** 2 + im**2

    # ----------------------------------------------------------------------------------
    def params(self, x, variant=None) -> np.ndarray:
        """The NLP's parameters at plant X and a variant gimbal (default: the search's start)."""
        return scenario_params(self.cfg, x, variant)

    def companion(self, x) -> np.ndarray:
        """The companion plant of X (:func:`design.model.closedloop.companion`)."""
        return scenario_params(self.cfg, x)[3:6]

    def objective_terms(self, gains, x, variant=None) -> np.ndarray:
        """The three parts of J (error, effort, noise) for gains [Kp, Ki, Kd] at plant X."""
        return np.array(self._evaluate(gains, self.params(x, variant))[1]).ravel()

    def objective(self, gains, x, variant=None) -> float:
        """J(K) at plant X, unscaled."""
        return float(self.objective_terms(gains, x, variant).sum())

    def variant_costs(self, gains, x, variant=None) -> tuple[np.ndarray, float]:
        """The variant channels' cost at every corner of :func:`design.model.variant.design_corners`,
        and at ``variant`` (default: the search's start)."""
        p = self.params(x, variant)
        candidates = np.repeat(p[:, None], self._corners.shape[1] + 1, axis=1)
        candidates[6:, :-1] = self._corners
        costs = np.array(self._variant_costs(gains, candidates)).ravel()
        return costs[:-1], float(costs[-1])

    def g_min(self, x) -> np.ndarray:
        """Lower bounds of the NLP's constraint: 1 / Ms^2 with the Ms bound of plant X on the nominal
        loop, the corner bound on the slots'."""
        n = len(self.frequencies)
        corner = 1.0 / self.cfg.objective.corner_max_sensitivity ** 2
        return np.concatenate([np.full(n, 1.0 / self.cfg.max_sensitivity_at(x[2]) ** 2), np.full(n * SLOTS, corner)])

    def corner_margins(self, gains, x) -> np.ndarray:
        """Per corner of :func:`design.model.variant.loop_corners`: min |1 + Kt L(jw_i)|^2 - 1/Ms_c^2."""
        corner = 1.0 / self.cfg.objective.corner_max_sensitivity ** 2
        return np.array([np.min(self._loop_g(gains, x, c, kt, np)) - corner for c, kt in self._loop_corners])

    def constraint_margin(self, gains, x) -> float:
        """The smallest margin of every Ms bound, the nominal loop's and every corner's: >= 0 when all hold."""
        nominal = np.min(self._loop_g(gains, x, self.constants, 1.0, np)) - 1.0 / self.cfg.max_sensitivity_at(x[2]) ** 2
        return float(min(nominal, np.min(self.corner_margins(gains, x))))

    def meets_constraint(self, gains, x) -> bool:
        """Whether gains meet the Ms constraints of plant X, to IPOPT's feasibility."""
        return self.constraint_margin(gains, x) >= -FEASIBILITY

    def service_sensitivity(self, gains, x) -> float:
        """The largest Ms of the nominal loop and of every corner (a dense frequency grid): what the
        service bound ``objective.service_max_sensitivity`` holds gains between grid points to."""
        return max(sensitivity_peak(*gains, x[0], x[2], self.constants), self.corner_sensitivity(gains, x))

    def corner_sensitivity(self, gains, x) -> float:
        """The largest Ms over the loop's corners (a dense frequency grid)."""
        return float(np.max(corner_peaks(*gains, x[0], x[2], self._corner_stack)))

    def corner_disk_margin(self, gains, x) -> float:
        """The smallest balanced disk margin alpha over the loop's corners (a dense frequency grid)."""
        return min(disk_margin(kt * gains[0], kt * gains[1], kt * gains[2], x[0], x[2], c).alpha
                   for c, kt in self._loop_corners)

    def trajectory(self, gains, x, variant=None) -> dict[str, np.ndarray]:
        """Closed-loop states over the design scenario (time from 0, including the start)."""
        p = self.params(x, variant)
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

    def _slot_params(self, slots) -> np.ndarray:
        out = []
        for j in slots:
            c, kt = self._loop_corners[j]
            out += [c.torque_lag, c.delay, c.damping, kt]
        return np.array(out)

    def solve_once(self, x, start, variant=None, slots=None) -> tuple[np.ndarray, str, int]:
        """One IPOPT solve from ``start`` with the variant channels in ``variant`` (default
        :func:`design.model.closedloop.worst_guess`) and the corners ``slots`` constrained (default
        :meth:`start_slots`), no worst-case search: (gains, IPOPT's status, iterations)."""
        variant = worst_guess(self.cfg) if variant is None else np.asarray(variant, float)
        return self._solve_once(np.asarray(x, float), np.asarray(start, float), variant,
                                self.start_slots() if slots is None else slots)

    def _solve_once(self, x, start, variant, slots) -> tuple[np.ndarray, str, int]:
        start = np.where(self.fixed, self.lbx, np.clip(start, self.lbx, self.ubx))
        t = self.typical
        p = np.concatenate([self.params(x, variant), self._slot_params(slots)])
        sol = self.solver(x0=start / t, p=p, lbx=self.lbx / t, ubx=self.ubx / t, lbg=self.g_min(x), ubg=np.inf)
        stats = self.solver.stats()
        # IPOPT may end up to ~1e-8 outside a bound (bound_relax_factor): a Ki of -5e-8 would be
        # an unstable integrator, so the solution is put back onto its bounds
        gains = np.clip(np.array(sol["x"]).ravel() * t, self.lbx, self.ubx)
        return gains, stats["return_status"], int(stats["iter_count"])

    def _acceptable(self, gains, status, x, slots) -> bool:
        """Solved, finite, stable, and within the bounds the NLP imposed (the nominal loop's, the slots')."""
        nominal = np.min(self._loop_g(gains, x, self.constants, 1.0, np)) - 1.0 / self.cfg.max_sensitivity_at(x[2]) ** 2
        return (status in SUCCESS_STATUSES and bool(np.all(np.isfinite(gains))) and nominal >= -FEASIBILITY
                and bool(np.all(self.corner_margins(gains, x)[list(slots)] >= -FEASIBILITY))
                and is_stable(*gains, x[0], x[2], self.constants))

    def start_slots(self) -> tuple[int, ...]:
        """The corners the NLP constrains first without a warm start (:func:`start_slots`)."""
        return start_slots(self._loop_corners)

    def _solve_variant(self, x, variant, starts, explore, stop, level, slots):
        """The best acceptable optimum from ``starts`` in the variant gimbal ``variant``, the corners
        ``slots`` constrained: (objective, gains, status, the start's index, iterations)."""
        iterations, attempts, best = 0, [], None
        for n, start in enumerate(starts):
            gains, status, its = self._solve_once(x, start, variant, slots)
            if stop is not None and stop():
                raise SolveInterrupted(f"{self.cfg.axis}: solve at X2 = {x[1]:.6g}, X3 = {x[2]:.6g} stopped")
            iterations += its
            attempts.append(status)
            if not self._acceptable(gains, status, x, slots):
                continue
            j = self.objective(gains, x, variant)
            if best is None or j < best[0]:
                best = (j, gains, status, n)
            if not explore:
                break
        if best is None:
            raise SolveFailure(f"{self.cfg.axis}: grid point X2 = {x[1]:.6g}, X3 = {x[2]:.6g} (level {level}) "
                               f"failed from {len(starts)} starts: {', '.join(attempts)}")
        return (*best, iterations)

    def solve_point(self, x, warm_start=None, level: int = -1, explore: bool = False, stop=None,
                    variant=None) -> PointResult:
        """Solve at plant X = [X1, X2, X3], first from ``warm_start``, then from the
        configured starts until one succeeds; then search the uncertainty box for a worse variant
        gimbal and solve again from the optimum with it (the module's docstring), ``variant`` the
        first one (default :func:`design.model.closedloop.worst_guess`). Raises
        :class:`SolveFailure` naming the point if no start succeeds.

        ``explore`` solves from every start and keeps the lowest objective (the seed of a
        row: the problem has more than one local optimum). ``stop()``, if given, is asked
        after every attempt; True raises :class:`SolveInterrupted` (an attempt a signal broke
        off must not pass for a failed start).
        """
        x = np.asarray(x, dtype=float)
        variant = worst_guess(self.cfg) if variant is None else np.asarray(variant, dtype=float)
        slots = self._slots_at(warm_start, x)
        t0 = time.perf_counter()
        objective, gains, status, n, iterations = self._solve_variant(x, variant, self.starts(warm_start), explore,
                                                                     stop, level, slots)
        rounds = 1
        while rounds < MAX_ROUNDS:
            margins_ = self.corner_margins(gains, x)
            violated = [int(j) for j in np.argsort(margins_) if margins_[j] < -FEASIBILITY and j not in slots]
            costs, current = self.variant_costs(gains, x, variant)
            worst = int(np.argmax(costs))
            worse = costs[worst] > current * (1 + VARIANT_TOLERANCE)
            if not (violated or worse):
                break
            if violated:  # the most violated corner takes the slot of the one with the most margin
                keep = min(slots, key=lambda j: margins_[j])
                slots = (keep, violated[0]) if SLOTS == 2 else (*slots[:-1], violated[0])
            if worse:
                variant = self._corners[:, worst]
            objective, gains, status, _, its = self._solve_variant(x, variant, [gains], False, stop, level, slots)
            iterations += its
            rounds += 1
        return self._result(x, gains, level, variant, objective=objective, status=status, iterations=iterations,
                            seconds=time.perf_counter() - t0, retries=0 if explore else n, rounds=rounds)

    def _slots_at(self, warm_start, x) -> tuple[int, ...]:
        """The start's slots: the corners with the least margin at the warm start, or the default."""
        if warm_start is None:
            return self.start_slots()
        return tuple(int(j) for j in np.argsort(self.corner_margins(np.asarray(warm_start, float), x))[:SLOTS])

    def _result(self, x, gains, level, variant, **solve) -> PointResult:
        overshoot, settling = self.response_metrics(gains, x)
        c = self.constants
        return PointResult(
            level=level, x1=float(x[0]), x2=float(x[1]), x3=float(x[2]),
            kp=float(gains[0]), ki=float(gains[1]), kd=float(gains[2]), success=True,
            at_bound=self.active_bounds(gains), ms=sensitivity_peak(*gains, x[0], x[2], c),
            phase_margin_deg=abs(margins(*gains, x[0], x[2], c).phase_margin_deg), stable=True,
            overshoot_deg=overshoot, settling_s=settling, ms_corners=self.corner_sensitivity(gains, x),
            **dict(zip(VARIANT_COLUMNS, map(float, variant))), **solve)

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
