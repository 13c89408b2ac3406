"""The closed loop of the design scenario: six channels of one grid point's objective.

Each channel is one closed loop of the axis under a PID with filtered derivative on the
gyro, with the loop state (theta, omega, Tm, integral, omega_f) (docs/method.md §11):

======= ============== ========== ========================= ==============================
channel  plant          platform   model                     starts with
======= ============== ========== ========================= ==============================
a        X              +tilt      nonlinear (plant.py)      the luggage's torque held
b        X              -tilt      nonlinear                 the luggage's torque held
c        X              still      nonlinear                 integrator and motor empty
d        X              still      linear, constant d0       at rest
e        companion      +tilt      nonlinear                 the companion's torque held
f        companion      -tilt      nonlinear                 the companion's torque held
======= ============== ========== ========================= ==============================

* a, b: the platform test of the paper's experiment in both directions (stairs up and
  down); the equations are odd in (theta, phi, X2), so the pair makes the cost symmetric
  in X2. c: the luggage's offset torque appears with the integrator empty (just loaded).
  d: the linearised loop under an unmodelled constant torque d0 of unknown sign; by
  superposition it is what averaging the scenario over +d0 and -d0 adds, and it keeps
  integral action where the luggage holds no offset (X2 = 0).
* e, f: the platform test on the companion plant (:func:`companion`), weighted by
  ``objective.robust_weight`` against a, b.

The state is the channels' loop states in table order, then the two cost integrals
(:data:`LAYOUT`). Everything here is written once for numpy and CasADi (``ops``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ..config import AxisConfig
from . import plant

__all__ = ["CASADI_OPS", "Channel", "CHANNELS", "LOOP_STATES", "StateLayout", "LAYOUT", "STATES",
           "closed_loop_rhs", "objective_terms", "companion", "scenario_params", "initial_state"]

CASADI_OPS = SimpleNamespace(sin=ca.sin, cos=ca.cos, fmin=ca.fmin, fmax=ca.fmax)
"""Elementary operations for CasADi symbols, the counterpart of ``plant.NUMPY_OPS``."""


@dataclass(frozen=True)
class Channel:
    """One closed loop of the design scenario (see the module's table)."""

    name: str
    plant: str          # "x": the grid point's plant; "companion": :func:`companion`
    platform: int       # +1, -1: the design tilt in that direction; 0: still
    linear: bool        # the linearised loop under the constant torque d0
    holds_luggage: bool  # starts with integrator and motor holding the plant's torque


CHANNELS = (
    Channel("a", "x", +1, False, True),
    Channel("b", "x", -1, False, True),
    Channel("c", "x", 0, False, False),
    Channel("d", "x", 0, True, False),
    Channel("e", "companion", +1, False, True),
    Channel("f", "companion", -1, False, True),
)
LOOP_STATES = ("theta", "omega", "torque", "integral", "omega_f")
COSTS = ("cost_theta", "cost_effort")


class StateLayout:
    """Named access to the design scenario's state vector: ``index("theta", "a")``,
    ``channel(z, "b")`` (the five loop states of a channel), ``index("cost_theta")``."""

    def __init__(self, channels=CHANNELS, loop=LOOP_STATES, costs=COSTS):
        self.channels = tuple(c.name for c in channels)
        self.names = tuple(f"{v}_{c}" for c in self.channels for v in loop) + tuple(costs)
        self._loop = len(loop)
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self):
        return len(self.names)

    def index(self, variable: str, channel: str | None = None) -> int:
        return self._index[variable if channel is None else f"{variable}_{channel}"]

    def channel(self, z, name: str) -> list:
        start = self.channels.index(name) * self._loop
        return [z[i] for i in range(start, start + self._loop)]


LAYOUT = StateLayout()
STATES = LAYOUT.names


def _nonlinear(z, pl, k, x, cfg: AxisConfig, ops):
    """One nonlinear closed loop: loop state -> derivatives, theta^2, and the squared
    normalised effort beyond the holding torque."""
    th, om, tm, integ, wf = z
    limit, lag, tf = cfg.plant.torque_limit, cfg.plant.torque_lag, cfg.controller.d_filter
    command = k[0] * (-th) + integ - k[2] * wf
    dom = plant.box_acceleration(x, th, om, tm, pl[0], pl[1], pl[2], cfg.plant.damping,
                                 cfg.plant.pivot_height, ops=ops)
    effort = (plant.saturate(command, limit, ops) - plant.holding_torque(x[1], x[2])) / limit
    rates = [om, dom, plant.torque_rate(tm, command, limit, lag, ops), k[1] * (-th), (om - wf) / tf]
    return rates, th**2, effort**2


def _linear(z, k, x, d0, cfg: AxisConfig):
    """The linearised loop under the constant torque d0:
    theta'' = X1 theta + X3 (Tm - Dm omega + d0), no saturation."""
    th, om, tm, integ, wf = z
    command = k[0] * (-th) + integ - k[2] * wf
    dom = x[0] * th + x[2] * (tm - cfg.plant.damping * om + d0)
    return [om, dom, (command - tm) / cfg.plant.torque_lag, k[1] * (-th), (om - wf) / cfg.controller.d_filter]


def closed_loop_rhs(z, pl, k, x, xh, d0, cfg: AxisConfig, ops):
    """d/dt of the design scenario's state (layout :data:`LAYOUT`) for the platform
    ``pl`` = (phi, phi', phi''), gains ``k``, plant ``x``, companion ``xh`` and torque ``d0``.

    The cost integrands::

        theta:  w_tilt [(1 - r)(theta_a^2 + theta_b^2) + r (theta_e^2 + theta_f^2)] / 2
                + theta_c^2 + theta_d^2
        effort: [(1 - r)(e_a^2 + e_b^2) + r (e_e^2 + e_f^2)] / 2,  e = (Tc - T_hold) / T_max

    Effort counts only where the torque starts and ends at the holding torque (the tilt
    channels): in c and d the command must rise from 0 to the offset, and penalising that
    would reward integral action for speed rather than penalise effort.
    """
    ob = cfg.objective
    r = ob.robust_weight
    platforms = {+1: pl, -1: [-pl[i] for i in range(3)], 0: [0.0, 0.0, 0.0]}
    plants = {"x": x, "companion": xh}
    rates, err, eff = [], {}, {}
    for ch in CHANNELS:
        zc = LAYOUT.channel(z, ch.name)
        if ch.linear:
            rates += _linear(zc, k, plants[ch.plant], d0, cfg)
            err[ch.name] = zc[0] ** 2
        elif ch.plant == "companion" and not r > 0:
            rates += [0.0] * len(LOOP_STATES)  # companion channels off: their state stays as it started
            err[ch.name] = eff[ch.name] = 0.0
        else:
            rc, err[ch.name], eff[ch.name] = _nonlinear(zc, platforms[ch.platform], k, plants[ch.plant], cfg, ops)
            rates += rc
    cost_theta = ob.tilt_weight * ((1 - r) * (err["a"] + err["b"]) + r * (err["e"] + err["f"])) / 2 \
        + err["c"] + err["d"]
    cost_effort = ((1 - r) * (eff["a"] + eff["b"]) + r * (eff["e"] + eff["f"])) / 2
    return rates + [cost_theta, cost_effort]


def objective_terms(cfg: AxisConfig, z_end, gains):
    """The three parts of J (error, effort, noise) from the state at the end of the design
    scenario (cost integrals included) and the gains [Kp, Ki, Kd]::

        error + effort_weight * effort + noise_weight T (Kp^2 s_theta^2 + Kd^2 s_omega^2) / T_max^2
    """
    ob, sc = cfg.objective, cfg.scenario
    noise = sc.duration * (gains[0] ** 2 * ob.noise_theta**2 + gains[2] ** 2 * ob.noise_omega**2)
    return (z_end[LAYOUT.index("cost_theta")], ob.effort_weight * z_end[LAYOUT.index("cost_effort")],
            ob.noise_weight * noise / cfg.plant.torque_limit**2)


def companion(cfg: AxisConfig, x) -> np.ndarray:
    """The heaviest luggage level's plant with the same holding torque -X2/X3 as plant X.

    At rest the estimator sees only the holding torque (theta'' = 0 gives X2 + X3 Tm = 0),
    so in service the gains of grid point X also drive every plant with that torque; the
    heaviest one has the least authority per unit torque. Its X2 is clamped into the
    level's range.
    """
    heavy = int(np.argmin(cfg.grid.x3))
    x1h, x3h = float(cfg.x1_levels[heavy]), float(cfg.grid.x3[heavy])
    ah = float(cfg.grid.x2_halfwidth[heavy])
    x2h = float(np.clip(-plant.holding_torque(x[1], x[2]) * x3h, -ah, ah))
    return np.array([x1h, x2h, x3h])


def scenario_params(cfg: AxisConfig, x) -> np.ndarray:
    """Parameters p = [X, X_companion] of the design scenario at plant X."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([x[:3], companion(cfg, x)])


def initial_state(p, zeros=np.zeros):
    """Start of the design scenario for parameters p = [X, X_companion]: everything at rest
    and level; the channels that hold their luggage start with its torque in the integrator
    and the motor. ``zeros(n)`` makes the state (numpy, or CasADi symbols)."""
    z0 = zeros(len(LAYOUT))
    hold = {"x": plant.holding_torque(p[1], p[2]), "companion": plant.holding_torque(p[4], p[5])}
    for ch in CHANNELS:
        if ch.holds_luggage:
            z0[LAYOUT.index("torque", ch.name)] = hold[ch.plant]
            z0[LAYOUT.index("integral", ch.name)] = hold[ch.plant]
    return z0
