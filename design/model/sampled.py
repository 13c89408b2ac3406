"""The sampled closed loop of one axis in CasADi, compiled: the runtime's PID (its own kernel,
:func:`design.runtime.pid.pid_update`) at the controller's period on a plant of the uncertainty box
(:class:`design.model.variant.PlantVariant`), through the platform's tilt and return. It gives
Table 2's overshoot and settling (:func:`design.model.scenario.response_metrics`) of many plants,
gains and motions in one call; the motion limits are searched with it (:mod:`design.fit.limits`).

Per controller period: the measurements ``delay`` samples old plus the IMU's biases, the PID, the
command held over the period while one RK4 step integrates the plant (the simulator's zero-order
hold, :func:`design.studies.simulate.sampled_loop`). Each run starts as the Monte Carlo's: the box
level and at rest, the luggage just loaded, the PID and the motor at zero; it settles for
``experiment.settle`` s (friction, the IMU's biases and a slow integrator may leave it off level
then, as on the gimbal) before the platform moves.
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

from ..config import AxisConfig
from ..runtime.pid import PidState, pid_constants, pid_update
from ..tuning.jit import compiled
from . import plant
from .closedloop import CASADI_OPS
from .integrate import rk4_step
from .scenario import quintic

__all__ = ["SX_OPS", "SampledLoop", "N_PARAMS"]

SX_OPS = SimpleNamespace(sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, isfinite=lambda v: True, minimum=ca.fmin,
                         maximum=ca.fmax, where=ca.if_else, both=ca.logic_and, either=ca.logic_or)
"""The runtime kernels' operations for CasADi symbols (every value of the simulation is finite)."""
N_PARAMS = 16
"""Per run: gains (3), X (3), the variant (torque lag, torque constant, damping, friction, pivot height,
delay in samples, IMU angle bias, gyro bias), the ramp (s) and the signed tilt (rad)."""
_STATE = ("theta", "omega", "torque", "integral", "rate_f", "output", "saturated", "started",
          "theta_1", "omega_1", "theta_2", "omega_2", "peak", "last_1", "last_2")


def _platform(t, ramp, tilt, hold, lead):
    """(phi, phi', phi'') of the tilt and return at time t (CasADi), the motion starting at ``lead``."""
    up = quintic((t - lead) / ramp, CASADI_OPS)
    down = quintic((t - lead - ramp - hold) / ramp, CASADI_OPS)
    return [tilt * (up[0] - down[0]), tilt * (up[1] - down[1]) / ramp, tilt * (up[2] - down[2]) / ramp ** 2]


class SampledLoop:
    """The compiled closed loop of ``cfg``'s axis for ramps up to ``ramp_max`` s, the return watched
    for ``window`` s from its start (default: its ramp and ``experiment.after``; a settling time
    beyond the window is not seen).

    :meth:`evaluate` takes a (16, n) array of runs (:data:`N_PARAMS`) and returns overshoot (deg)
    and settling (s) of each, measured as Table 2 measures them (``experiment.band_fraction`` of the
    tilt, from the start of each motion)."""

    def __init__(self, cfg: AxisConfig, ramp_max: float, window: float | None = None, jit: bool = True):
        self.cfg, self.ramp_max = cfg, float(ramp_max)
        self.dt = dt = cfg.controller.sample_time
        hold = cfg.scenario.hold
        # the return is watched for ``window`` s from its start (at least its own ramp)
        window = self.ramp_max + cfg.experiment.after if window is None else max(float(window), self.ramp_max)
        self.lead = lead = cfg.experiment.settle
        self.duration = lead + self.ramp_max + hold + window
        self.steps = int(round(self.duration / dt))
        p, z, t = ca.SX.sym("p", N_PARAMS), ca.SX.sym("z", len(_STATE)), ca.SX.sym("t")
        k, x, (lag, kt, dm, fc, h, delay, b_th, b_om, ramp, tilt) = p[0:3], p[3:6], [p[6 + j] for j in range(10)]
        s = dict(zip(_STATE, [z[j] for j in range(len(_STATE))]))
        c = pid_constants(dt, cfg.controller.d_filter, cfg.plant.torque_limit, cfg.controller.integrator_limit)
        measured = [ca.if_else(delay < 0.5, s["theta"], ca.if_else(delay < 1.5, s["theta_1"], s["theta_2"])) + b_th,
                    ca.if_else(delay < 0.5, s["omega"], ca.if_else(delay < 1.5, s["omega_1"], s["omega_2"])) + b_om]
        pid, command, _, _ = pid_update(PidState(s["integral"], s["rate_f"], s["output"], s["saturated"], s["started"]),
                                        *measured, k[0], k[1], k[2], c, ops=SX_OPS)
        limit = cfg.plant.torque_limit

        def rates(zz, u):
            acc = plant.box_acceleration(x, zz[0], zz[1], zz[2], u[0], u[1], u[2], dm, h, ops=CASADI_OPS,
                                         torque_constant=kt, friction=fc)
            return ca.vertcat(zz[1], acc, plant.torque_rate(zz[2], command, limit, lag, CASADI_OPS))

        plant_next = rk4_step(rates, ca.vertcat(s["theta"], s["omega"], s["torque"]), dt,
                              *(_platform(t + f * dt, ramp, tilt, hold, lead) for f in (0.0, 0.5, 1.0)))
        # the settling band: a share of the tilt, never narrower than the design tilt's (docs/method.md §14)
        band = cfg.experiment.band_fraction * ca.fmax(ca.fabs(tilt), np.radians(cfg.scenario.tilt_deg))
        moving = t >= lead
        outside = ca.logic_and(moving, ca.fabs(s["theta"]) > band)
        first = t < lead + ramp + hold
        nxt = [plant_next[0], plant_next[1], plant_next[2], pid.integral, pid.rate_f, pid.output, pid.saturated,
               pid.started, s["theta"], s["omega"], s["theta_1"], s["omega_1"],
               ca.if_else(moving, ca.fmax(s["peak"], ca.fabs(s["theta"])), s["peak"]),
               ca.if_else(ca.logic_and(outside, first), t, s["last_1"]),
               ca.if_else(ca.logic_and(outside, ca.logic_not(first)), t, s["last_2"])]
        step = ca.Function("sampled_step", [z, t, p], [ca.vertcat(*nxt)])
        z0 = ca.MX.sym("z0", len(_STATE))
        pp = ca.MX.sym("p", N_PARAMS)
        times = ca.DM(np.arange(self.steps) * dt).T
        traj = step.mapaccum("sampled_run", self.steps)(z0, times, ca.repmat(pp, 1, self.steps))
        end = traj[:, -1]
        ix = {n: j for j, n in enumerate(_STATE)}
        t1 = lead + pp[14] + hold
        settling = ca.fmax(ca.fmax(end[ix["last_1"]] - lead, 0), ca.fmax(end[ix["last_2"]] - t1, 0))
        out = ca.vertcat(end[ix["peak"]] * 180 / np.pi, settling)
        self._run = compiled(lambda o: ca.Function("sampled_metrics", [z0, pp], [out], o), jit, "sampled_metrics")
        self._maps: dict = {}

    def _initial(self, runs: np.ndarray) -> np.ndarray:
        """The Monte Carlo's start: level, at rest, the luggage just loaded, the PID and motor at zero."""
        return np.zeros((len(_STATE), runs.shape[1]))

    def evaluate(self, runs) -> tuple[np.ndarray, np.ndarray]:
        """(overshoot deg, settling s) of each run (columns of ``runs``, :data:`N_PARAMS` rows)."""
        runs = np.asarray(runs, dtype=float).reshape(N_PARAMS, -1)
        if np.any(runs[14] > self.ramp_max * (1 + 1e-12)) or np.any(runs[14] <= 0):
            raise ValueError(f"SampledLoop: ramps must lie in (0, {self.ramp_max:g}] s")
        n = runs.shape[1]
        if n not in self._maps:
            self._maps[n] = self._run.map(n, "thread", 1) if n > 1 else self._run
        out = np.array(self._maps[n](self._initial(runs), runs)).reshape(2, n)
        return out[0], out[1]
