"""Per-point PID tuning: one CasADi NLP per axis, solved by IPOPT at every grid point.

The problem at a plant X = [X1, X2, X3] (DESIGN.md, "What each grid point optimises")::

    min_K  J(K) = w_tilt (int theta_a^2 + int theta_b^2) / 2 + int theta_c^2 + int theta_d^2
                  + rho (int e_a^2 + int e_b^2) / 2,   e = (Tc - T_hold) / T_max
                  + nu T (Kp^2 s_theta^2 + Kd^2 s_omega^2) / T_max^2
    s.t.   |1 + L(jw_i)|^2 >= 1 / Ms^2   on a log grid of w_i
           K_lower <= K <= K_upper        (roll: Kp fixed at 1.2, paper §3.1)

* ``theta_a``, ``theta_b`` are the box tilt while the platform tilts and returns, in either
  direction, from the level box holding its luggage (the paper's experiment); ``theta_c``
  is the sag when the luggage's offset torque appears with the integrator empty (luggage
  just loaded or shifted). All three run on the full nonlinear plant of :mod:`design.plant`
  (base excitation, torque lag and saturation) under a continuous PID with filtered
  derivative on the gyro. Together they are the paper's "sum of errors"; ``w_tilt`` says
  how much the platform test counts against the sag.
* ``theta_d`` is the response of the linearised loop to an unmodelled constant torque
  ``d0`` of unknown sign. By superposition, averaging the scenario over +d0 and -d0 adds
  exactly this term, so it keeps the problem symmetric in X2 while giving the integrator a
  reason to exist where the luggage holds no offset (X2 = 0): without it the optimum is
  Ki = 0 there, a schedule that can never remove friction or cable torque (DESIGN.md).
* The effort term penalises torque beyond the holding torque T_hold = -X2/X3 while the
  platform moves; the noise term is the torque variance that IMU noise causes through Kp
  and Kd. Without these two the
  optimum runs to the gain bounds; the Ms constraint is the robustness that MATLAB's
  looptune / systune enforce with margin goals.

The whole 5 s trajectory is one CasADi ``mapaccum`` over a fixed-step RK4 step, so the NLP is
built once per axis with the plant as parameter ``p`` and solved many times, warm-started
from the neighbouring point (single shooting, three decision variables).
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from . import plant
from .config import AxisConfig
from .loop import LoopConstants, is_stable, loop_response, phase_margin_deg, sensitivity_peak
from .scenario import PlatformProfile, response_metrics

__all__ = ["CASADI_OPS", "TuningProblem", "PointResult", "design_profile", "loop_constants",
           "SolveFailure", "SUCCESS_STATUSES", "STATES", "closed_loop_rhs", "objective_terms", "companion",
           "scenario_params", "frequency_grid", "initial_state"]

CASADI_OPS = SimpleNamespace(sin=ca.sin, cos=ca.cos, fmin=ca.fmin, fmax=ca.fmax)
"""Elementary operations for CasADi symbols, the counterpart of ``plant.NUMPY_OPS``."""

SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

_IPOPT_DEFAULTS = {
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

# Closed-loop state of the design simulation.
_LOOP = ("theta", "omega", "torque", "integral", "omega_f")
STATES = tuple(f"{v}_{c}" for c in "abcdef" for v in _LOOP) + ("cost_theta", "cost_effort")


class SolveFailure(RuntimeError):
    """A grid point could not be solved from any starting gains."""


def design_profile(cfg: AxisConfig) -> PlatformProfile:
    sc = cfg.scenario
    return PlatformProfile(math.radians(sc.tilt_deg), sc.start, sc.ramp, sc.hold)


def loop_constants(cfg: AxisConfig) -> LoopConstants:
    return LoopConstants(cfg.plant.damping, cfg.plant.torque_lag, cfg.controller.d_filter,
                         cfg.controller.loop_delay)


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


def _channel(z, pl, k, x, cfg: AxisConfig, ops):
    """One nonlinear closed loop: state (theta, omega, Tm, integral, omega_f) -> derivatives,
    plus theta^2 and the squared normalised effort beyond the holding torque."""
    th, om, tm, integ, wf = z
    limit, lag, tf = cfg.plant.torque_limit, cfg.plant.torque_lag, cfg.controller.d_filter
    command = k[0] * (-th) + integ - k[2] * wf
    dom = plant.box_acceleration(x, th, om, tm, pl[0], pl[1], pl[2], cfg.plant.damping,
                                 cfg.plant.pivot_height, ops=ops)
    effort = (plant.saturate(command, limit, ops) - plant.holding_torque(x[1], x[2])) / limit
    rates = [om, dom, plant.torque_rate(tm, command, limit, lag, ops), k[1] * (-th), (om - wf) / tf]
    return rates, th**2, effort**2


def closed_loop_rhs(z, pl, k, x, xh, d0, cfg: AxisConfig, ops):
    """Continuous closed loop of the design scenario (state layout: :data:`STATES`).

    * ``a``, ``b``: the platform tilts in opposite directions (stairs up and down) with the
      box level and the integrator holding the luggage's torque (the paper's experiment).
      The equations are odd in (theta, phi, X2), so the pair makes the cost symmetric in X2.
    * ``c``: the luggage's offset torque appears with the box level and the integrator
      empty (luggage just loaded or shifted), platform still.
    * ``d``: the linearised loop under the constant torque ``d0`` of unknown sign:
      theta_d'' = X1 theta_d + X3 (Tm_d - Dm omega_d + d0).
    * ``e``, ``f``: the platform test on the companion plant ``xh`` (:func:`companion`),
      weighted by ``robust_weight`` against ``a``, ``b``.
    """
    ob = cfg.objective
    still = [0.0, 0.0, 0.0]
    ra, ea, ua = _channel([z[i] for i in range(0, 5)], pl, k, x, cfg, ops)
    rb, eb, ub = _channel([z[i] for i in range(5, 10)], [-pl[i] for i in range(3)], k, x, cfg, ops)
    rc, ec, uc = _channel([z[i] for i in range(10, 15)], still, k, x, cfg, ops)
    thd, omd, tmd, intd, wfd = (z[i] for i in range(15, 20))
    command_d = k[0] * (-thd) + intd - k[2] * wfd
    domd = x[0] * thd + x[2] * (tmd - cfg.plant.damping * omd + d0)
    rd = [omd, domd, (command_d - tmd) / cfg.plant.torque_lag, k[1] * (-thd), (omd - wfd) / cfg.controller.d_filter]
    r = ob.robust_weight
    if r > 0:
        re_, ee, ue = _channel([z[i] for i in range(20, 25)], pl, k, xh, cfg, ops)
        rf, ef, uf = _channel([z[i] for i in range(25, 30)], [-pl[i] for i in range(3)], k, xh, cfg, ops)
    else:
        re_, rf, ee, ef, ue, uf = [0.0] * 5, [0.0] * 5, 0.0, 0.0, 0.0, 0.0
    cost_theta = ob.tilt_weight * ((1 - r) * (ea + eb) + r * (ee + ef)) / 2 + ec + thd**2
    # effort only where the torque starts and ends at the holding torque (the tilt channels):
    # in c and d the command must rise from 0 to the offset, and penalising that deficit would
    # reward integral action for speed, not penalise effort
    cost_effort = ((1 - r) * (ua + ub) + r * (ue + uf)) / 2
    return ra + rb + rc + rd + re_ + rf + [cost_theta, cost_effort]


def objective_terms(cfg: AxisConfig, z_end, gains):
    """The three parts of J (error, effort, noise) from the state at the end of the design
    scenario (layout :data:`STATES`, cost integrals included) and the gains [Kp, Ki, Kd]."""
    ob, sc = cfg.objective, cfg.scenario
    noise = sc.duration * (gains[0] ** 2 * ob.noise_theta**2 + gains[2] ** 2 * ob.noise_omega**2)
    return (z_end[STATES.index("cost_theta")], ob.effort_weight * z_end[STATES.index("cost_effort")],
            ob.noise_weight * noise / cfg.plant.torque_limit**2)


def companion(cfg: AxisConfig, x) -> np.ndarray:
    """The heaviest luggage level's plant with the same holding torque -X2/X3 as plant X.

    At rest the estimator sees only the holding torque (theta'' = 0 gives X2 + X3 Tm = 0),
    so in service the gains of grid point X also drive every plant with that torque; the
    heaviest one has the least authority per unit torque. Its X2 is clamped into the
    level's range.
    """
    heavy = int(np.argmin(cfg.grid.x3))
    x1h, x3h = float(cfg.physical.x1(cfg.grid.x3)[heavy]), float(cfg.grid.x3[heavy])
    ah = float(cfg.grid.x2_halfwidth[heavy])
    x2h = float(np.clip(-plant.holding_torque(x[1], x[2]) * x3h, -ah, ah))
    return np.array([x1h, x2h, x3h])


def frequency_grid(cfg: AxisConfig) -> np.ndarray:
    """The log-spaced frequencies (rad/s) at which the Ms constraint is imposed."""
    ob = cfg.objective
    return np.logspace(np.log10(ob.frequency_min), np.log10(ob.frequency_max), ob.frequency_points)


def scenario_params(cfg: AxisConfig, x) -> np.ndarray:
    """Parameters p = [X, X_companion] of the design scenario at plant X."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([x[:3], companion(cfg, x)])


def initial_state(p, zeros=np.zeros):
    """Start of the design scenario for parameters p = [X, X_companion]: everything at rest
    and level; the tilt channels hold their plant's luggage torque in the integrator and the
    motor, the others start empty. ``zeros(n)`` makes the state (numpy, or CasADi symbols)."""
    z0 = zeros(len(STATES))
    for channels, (x2, x3) in (("ab", (p[1], p[2])), ("ef", (p[4], p[5]))):
        hold = plant.holding_torque(x2, x3)
        for c in channels:
            z0[STATES.index(f"torque_{c}")] = hold
            z0[STATES.index(f"integral_{c}")] = hold
    return z0


def _jit_options() -> dict:
    """CasADi JIT through the system C compiler, its generated sources and objects in a
    private temporary folder (by default they land in the working directory)."""
    folder = os.path.join(tempfile.gettempdir(), "design-jit")  # CasADi names its files uniquely
    os.makedirs(folder, exist_ok=True)                             # and removes them when done
    return {"jit": True, "compiler": "shell", "jit_name": "jit_tmp",  # relative: CasADi prefixes the folder
            "jit_options": {"flags": ["-O2"], "verbose": False, "directory": folder + os.sep}}


def _compiled(build, jit: bool):
    """``build(options)`` with CasADi's JIT options when ``jit`` (compiled to C, about 5x
    faster per point); falls back to CasADi's virtual machine when no C compiler works here."""
    if jit:
        try:
            options = _jit_options()
            # some generated sources follow the working directory: compile inside the folder
            # (compilation happens here, in the constructor; each sweep worker is a process)
            with contextlib.chdir(options["jit_options"]["directory"]):
                return build(options)
        except RuntimeError as exc:
            warnings.warn(f"CasADi JIT compilation failed, solving without it: {exc}", RuntimeWarning)
    return build({})


class TuningProblem:
    """The NLP of one axis, built once; :meth:`solve_point` runs it at one plant X.

    Parameters
    ----------
    cfg : AxisConfig
        The axis configuration (scenario, objective, bounds, solver options).
    ipopt_options : dict, optional
        Overrides merged over the configuration's options, which are merged over the quiet
        defaults: ``{**defaults, **cfg.solver.ipopt, **ipopt_options}``.
    """

    def __init__(self, cfg: AxisConfig, ipopt_options: dict | None = None):
        self.cfg = cfg
        self.options = {**_IPOPT_DEFAULTS, "ipopt.max_wall_time": cfg.solver.max_wall_time,
                        **cfg.solver.ipopt, **(ipopt_options or {})}
        ob, sc = cfg.objective, cfg.scenario
        self.dt = sc.step
        self.n_steps = int(round(sc.duration / sc.step))
        self.time = np.arange(self.n_steps + 1) * self.dt
        self.profile = design_profile(cfg)
        self.constants = loop_constants(cfg)
        self.frequencies = frequency_grid(cfg)

        nz = len(STATES)
        k = ca.SX.sym("K", 3)
        x = ca.SX.sym("p", 6)  # plant X and the companion plant's X
        z = ca.SX.sym("z", nz)
        u = ca.SX.sym("u", 9)
        d0 = ob.disturbance_torque

        def f(zz, pl):
            return ca.vertcat(*closed_loop_rhs(zz, pl, k, x[0:3], x[3:6], d0, cfg, CASADI_OPS))

        h = self.dt
        k1 = f(z, u[0:3])
        k2 = f(z + h / 2 * k1, u[3:6])
        k3 = f(z + h / 2 * k2, u[3:6])
        k4 = f(z + h * k3, u[6:9])
        step = ca.Function("rk4", [z, u, k, x], [z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])

        t = self.time[:-1]
        pl = [np.vstack(self.profile(tt)) for tt in (t, t + h / 2, t + h)]
        self._platform = np.vstack(pl)  # 9 x n: (phi, phi', phi'') at t, t+h/2, t+h

        kk = ca.MX.sym("K", 3)
        xx = ca.MX.sym("p", 6)
        self.typical = np.array([cfg.gains[n].typical for n in ("kp", "ki", "kd")])
        kn = ca.MX.sym("k", 3)  # decision variable K / typical: IPOPT sees gains of order 1
        z0 = initial_state(xx, lambda n: ca.MX.zeros(n, 1))
        traj = step.mapaccum("trajectory", self.n_steps)(
            z0, ca.DM(self._platform), ca.repmat(kk, 1, self.n_steps), ca.repmat(xx, 1, self.n_steps))
        jit = cfg.solver.jit
        terms = ca.vertcat(*objective_terms(cfg, traj[:, -1], kk))
        terms_of = ca.Function("terms", [kk, xx], [terms])
        # the trajectory and the parts of J at given gains (response metrics, validation)
        self._evaluate = _compiled(lambda o: ca.Function("evaluate", [kk, xx], [traj, terms], o), jit)
        gains = kn * self.typical
        # the constraint is built on the gains directly, apart from the trajectory, so that
        # evaluating g or its Jacobian never integrates the scenario
        re, im = loop_response(gains[0], gains[1], gains[2], xx[0], xx[2], ca.DM(self.frequencies),
                               self.constants, ops=ca)
        nlp = {"x": kn, "p": xx, "f": ob.scale * ca.sum1(terms_of(gains, xx)), "g": (1 + re) ** 2 + im**2}
        self.solver = _compiled(lambda o: ca.nlpsol("tune", "ipopt", nlp, {**self.options, **o}), jit)
        bounds = [cfg.gains[n].bounds for n in ("kp", "ki", "kd")]
        self.lbx = np.array([b[0] for b in bounds])
        self.ubx = np.array([b[1] for b in bounds])
        self.fixed = np.array([cfg.gains[n].fixed is not None for n in ("kp", "ki", "kd")])

    def companion(self, x) -> np.ndarray:
        """:func:`companion` of this axis."""
        return companion(self.cfg, x)

    # ----------------------------------------------------------------------------------
    def objective_terms(self, gains, x) -> np.ndarray:
        """The three parts of J (error, effort, noise) for gains [Kp, Ki, Kd] at plant X."""
        return np.array(self._evaluate(gains, scenario_params(self.cfg, x))[1]).ravel()

    def objective(self, gains, x) -> float:
        """J(K) at plant X, unscaled."""
        return float(self.objective_terms(gains, x).sum())

    def _g_min(self, x) -> float:
        """Lower bound of |1 + L(jw)|^2: 1 / Ms^2 with the Ms bound of plant X."""
        return 1.0 / self.cfg.max_sensitivity_at(x[2]) ** 2

    def constraint_margin(self, gains, x) -> float:
        """min_i |1 + L(jw_i)|^2 - 1/Ms^2: >= 0 when the Ms constraint holds on the grid."""
        re, im = loop_response(*gains, x[0], x[2], self.frequencies, self.constants)
        return float(np.min((1 + re) ** 2 + im**2) - self._g_min(x))

    def meets_constraint(self, gains, x) -> bool:
        """Whether gains meet the Ms constraint of plant X, to IPOPT's feasibility (1e-6)."""
        return self.constraint_margin(gains, x) >= -1e-6

    def trajectory(self, gains, x) -> dict[str, np.ndarray]:
        """Closed-loop states over the design scenario (time from 0, including the start)."""
        p = scenario_params(self.cfg, x)
        z = np.array(self._evaluate(gains, p)[0])
        z = np.hstack([initial_state(p)[:, None], z])
        out = {name: z[i] for i, name in enumerate(STATES)}
        out["time"] = self.time
        out["platform"] = self.profile(self.time)[0]
        return out

    def response_metrics(self, gains, x) -> tuple[float, float]:
        """Overshoot (deg) and settling time (s) under the platform tilt, the worse of the two
        directions (:func:`design.scenario.response_metrics`)."""
        tr = self.trajectory(gains, x)
        theta = np.maximum(np.abs(tr["theta_a"]), np.abs(tr["theta_b"]))
        return response_metrics(tr["time"], theta, self.profile)

    # ----------------------------------------------------------------------------------
    def _solve_once(self, x, start):
        start = np.where(self.fixed, self.lbx, np.clip(start, self.lbx, self.ubx))
        t = self.typical
        sol = self.solver(x0=start / t, p=scenario_params(self.cfg, x), lbx=self.lbx / t, ubx=self.ubx / t,
                          lbg=self._g_min(x), ubg=np.inf)
        stats = self.solver.stats()
        # IPOPT may end up to ~1e-8 outside a bound (bound_relax_factor): a Ki of -5e-8 would be
        # an unstable integrator, so the solution is put back onto its bounds
        gains = np.clip(np.array(sol["x"]).ravel() * t, self.lbx, self.ubx)
        return gains, stats["return_status"], int(stats["iter_count"])

    def _acceptable(self, gains, status, x) -> bool:
        return (status in SUCCESS_STATUSES and bool(np.all(np.isfinite(gains)))
                and self.meets_constraint(gains, x)
                and is_stable(*gains, x[0], x[2], self.constants))

    def solve_point(self, x, warm_start=None, level: int = -1, inject_failure: bool = False,
                    explore: bool = False) -> PointResult:
        """Solve at plant X = [X1, X2, X3], first from ``warm_start``, then from the
        configured starts until one succeeds. Raises :class:`SolveFailure` naming the point
        if none does.

        ``explore`` solves from every start and keeps the lowest objective (the seed of a
        row: the problem has more than one local optimum). ``inject_failure`` makes every
        attempt count as failed (fault-injection tests).
        """
        x = np.asarray(x, dtype=float)
        starts = ([np.asarray(warm_start, float)] if warm_start is not None else []) + \
            [np.asarray(s, float) for s in self.cfg.solver.starts]
        t0 = time.perf_counter()
        iterations, attempts, best = 0, [], None
        for n, start in enumerate(starts):
            gains, status, its = self._solve_once(x, start)
            iterations += its
            attempts.append(status)
            if inject_failure or not self._acceptable(gains, status, x):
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
        overshoot, settling = self.response_metrics(gains, x)
        c = self.constants
        return PointResult(
            level=level, x1=float(x[0]), x2=float(x[1]), x3=float(x[2]),
            kp=float(gains[0]), ki=float(gains[1]), kd=float(gains[2]),
            objective=objective, status=status, success=True,
            iterations=iterations, seconds=seconds, retries=0 if explore else n, at_bound=self.active_bounds(gains),
            ms=sensitivity_peak(*gains, x[0], x[2], c), phase_margin_deg=phase_margin_deg(*gains, x[0], x[2], c),
            stable=True, overshoot_deg=overshoot, settling_s=settling)

    def active_bounds(self, gains, rtol=1e-4) -> str:
        """Names of the optimised gains sitting at a bound, e.g. ``"ki_lower"``; "" if none."""
        names = []
        for name, g, lo, hi, fixed in zip(("kp", "ki", "kd"), gains, self.lbx, self.ubx, self.fixed):
            if fixed:
                continue
            tol = rtol * max(1.0, hi - lo)
            if g <= lo + tol:
                names.append(f"{name}_lower")
            elif g >= hi - tol:
                names.append(f"{name}_upper")
        return ";".join(names)
