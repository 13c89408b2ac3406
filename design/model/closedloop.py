"""The closed loop of the design scenario: the eight channels of one grid point's objective.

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
g        X, variant     +tilt      nonlinear                 the luggage's torque held
h        X, variant     -tilt      nonlinear                 the luggage's torque held
======= ============== ========== ========================= ==============================

* a, b: the platform test of the paper's experiment in both directions (stairs up and
  down); the equations are odd in (theta, phi, X2), so the pair makes the cost symmetric
  in X2. c: the luggage's offset torque appears with the integrator empty (just loaded).
  d: the linearised loop under an unmodelled constant torque d0 of unknown sign; by
  superposition it is what averaging the scenario over +d0 and -d0 adds, and it keeps
  integral action where the luggage holds no offset (X2 = 0).
* e, f: the platform test on the companion plant (:func:`companion`), weighted by
  ``objective.robust_weight`` against a, b.
* g, h: the platform test on the same box in a gimbal of the uncertainty box (the variant:
  torque lag, torque constant, damping, friction, pivot height, :data:`VARIANT`), the worst one
  the point's search found (:mod:`design.tuning.problem`), weighted by ``objective.variant_weight``.

The state is the channels' loop states in table order, then the three cost integrals
(:data:`LAYOUT`). Everything here is written once for numpy and CasADi (``ops``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ..config import AxisConfig
from . import plant

__all__ = ["CASADI_OPS", "Channel", "CHANNELS", "VARIANT_CHANNELS", "VARIANT", "LOOP_STATES", "StateLayout", "LAYOUT",
           "VARIANT_LAYOUT", "STATES", "closed_loop_rhs", "objective_terms", "companion", "scenario_params",
           "initial_state", "worst_guess"]

CASADI_OPS = SimpleNamespace(sin=ca.sin, cos=ca.cos, tanh=ca.tanh, fmin=ca.fmin, fmax=ca.fmax)
"""Elementary operations for CasADi symbols, the counterpart of ``plant.NUMPY_OPS``."""

VARIANT = ("torque_lag", "torque_constant", "damping", "friction", "pivot_height")
"""The variant channels' plant, p[6:11]: lag (s), torque constant (x), damping (N m s/rad), Coulomb
friction (N m), pivot height (m)."""


@dataclass(frozen=True)
class Channel:
    """One closed loop of the design scenario (see the module's table)."""

    name: str
    plant: str          # "x": the point's plant; "companion": :func:`companion`; "variant": X, variant gimbal
    platform: int       # +1, -1: the design tilt in that direction; 0: still
    linear: bool        # the linearised loop under the constant torque d0
    holds_luggage: bool  # starts with integrator and motor holding the plant's torque


VARIANT_CHANNELS = (
    Channel("g", "variant", +1, False, True),
    Channel("h", "variant", -1, False, True),
)
CHANNELS = (
    Channel("a", "x", +1, False, True),
    Channel("b", "x", -1, False, True),
    Channel("c", "x", 0, False, False),
    Channel("d", "x", 0, True, False),
    Channel("e", "companion", +1, False, True),
    Channel("f", "companion", -1, False, True),
    *VARIANT_CHANNELS,
)
LOOP_STATES = ("theta", "omega", "torque", "integral", "omega_f")
COSTS = ("cost_theta", "cost_effort", "cost_variant")


class StateLayout:
    """Named access to the design scenario's state vector: ``index("theta", "a")``,
    ``channel(z, "b")`` (the five loop states of a channel), ``index("cost_theta")``."""

    def __init__(self, channels=CHANNELS, loop=LOOP_STATES, costs=COSTS):
        self.specs = tuple(channels)
        self.channels = tuple(c.name for c in channels)
        self.costs = tuple(costs)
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
VARIANT_LAYOUT = StateLayout(VARIANT_CHANNELS, costs=("cost_variant",))
"""The variant channels alone: the worst-case search evaluates them over many variants."""


def _plant_of(ch: Channel, p, cfg: AxisConfig):
    """(X, lag, torque constant, damping, friction, pivot height) of a channel's plant."""
    pl = cfg.plant
    if ch.plant == "variant":
        return p[0:3], p[6], p[7], p[8], p[9], p[10]
    return (p[0:3] if ch.plant == "x" else p[3:6]), pl.torque_lag, 1.0, pl.damping, 0.0, pl.pivot_height


def _nonlinear(z, pl, k, plant_of, cfg: AxisConfig, ops):
    """One nonlinear closed loop: loop state -> derivatives, theta^2, and the squared
    normalised effort beyond the holding torque."""
    th, om, tm, integ, wf = z
    x, lag, kt, damping, friction, pivot = plant_of
    limit, tf = cfg.plant.torque_limit, cfg.controller.d_filter
    command = k[0] * (-th) + integ - k[2] * wf
    dom = plant.box_acceleration(x, th, om, tm, pl[0], pl[1], pl[2], damping, pivot, ops=ops, torque_constant=kt,
                                 friction=friction)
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


def closed_loop_rhs(z, pl, k, p, d0, cfg: AxisConfig, ops, layout: StateLayout = LAYOUT):
    """d/dt of the design scenario's state (``layout``, :data:`LAYOUT` by default) for the platform
    ``pl`` = (phi, phi', phi''), gains ``k``, parameters ``p`` = [X, X_companion, variant]
    (:func:`scenario_params`) and the unmodelled torque ``d0``.

    The cost integrands::

        theta:   w_tilt [(1 - r)(theta_a^2 + theta_b^2) + r (theta_e^2 + theta_f^2)] / 2
                 + theta_c^2 + theta_d^2
        effort:  [(1 - r)(e_a^2 + e_b^2) + r (e_e^2 + e_f^2)] / 2,  e = (Tc - T_hold) / T_max
        variant: (theta_g^2 + theta_h^2) / 2

    Effort counts only where the torque starts and ends at the holding torque (the tilt
    channels): in c and d the command must rise from 0 to the offset, and penalising that
    would reward integral action for speed rather than penalise effort.
    """
    ob = cfg.objective
    r, v = ob.robust_weight, ob.variant_weight
    platforms = {+1: pl, -1: [-pl[i] for i in range(3)], 0: [0.0, 0.0, 0.0]}
    rates, err, eff = [], {}, {}
    for ch in layout.specs:
        zc = layout.channel(z, ch.name)
        off = (ch.plant == "companion" and not r > 0) or (ch.plant == "variant" and not v > 0 and layout is LAYOUT)
        if ch.linear:
            rates += _linear(zc, k, p[0:3], d0, cfg)
            err[ch.name] = zc[0] ** 2
        elif off:
            rates += [0.0] * len(LOOP_STATES)  # a channel switched off: its state stays as it started
            err[ch.name] = eff[ch.name] = 0.0
        else:
            rc, err[ch.name], eff[ch.name] = _nonlinear(zc, platforms[ch.platform], k, _plant_of(ch, p, cfg), cfg, ops)
            rates += rc
    costs = {}
    if "a" in err:
        costs["cost_theta"] = ob.tilt_weight * ((1 - r) * (err["a"] + err["b"]) + r * (err["e"] + err["f"])) / 2 \
            + err["c"] + err["d"]
        costs["cost_effort"] = ((1 - r) * (eff["a"] + eff["b"]) + r * (eff["e"] + eff["f"])) / 2
    if "g" in err:
        costs["cost_variant"] = (err["g"] + err["h"]) / 2
    return rates + [costs[c] for c in layout.costs]


def objective_terms(cfg: AxisConfig, z_end, gains, layout: StateLayout = LAYOUT):
    """The three parts of J (error, effort, noise) from the state at the end of the design
    scenario (cost integrals included) and the gains [Kp, Ki, Kd]::

        error + effort_weight * effort + noise_weight T (Kp^2 s_theta^2 + Kd^2 s_omega^2) / T_max^2

    with error = cost_theta + w_tilt variant_weight cost_variant."""
    ob, sc = cfg.objective, cfg.scenario
    noise = sc.duration * (gains[0] ** 2 * ob.noise_theta**2 + gains[2] ** 2 * ob.noise_omega**2)
    error = z_end[layout.index("cost_theta")] + ob.tilt_weight * ob.variant_weight * z_end[layout.index("cost_variant")]
    return (error, ob.effort_weight * z_end[layout.index("cost_effort")],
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


def worst_guess(cfg: AxisConfig) -> np.ndarray:
    """The variant the search starts from: the corner of the uncertainty box that is worst for the
    platform test on nearly every box (the slowest torque, the weakest motor, the highest pivot, the
    most damping and friction coupling the platform's motion into the box)."""
    un, pl = cfg.uncertainty, cfg.plant
    return np.array([un.torque_lag[1], un.torque_constant[0], un.damping[1] * pl.damping, un.friction[1],
                     un.pivot_height[1]])


def scenario_params(cfg: AxisConfig, x, variant=None) -> np.ndarray:
    """Parameters p = [X, X_companion, variant] of the design scenario at plant X (the variant
    :data:`VARIANT`, by default :func:`worst_guess`)."""
    x = np.asarray(x, dtype=float)
    variant = worst_guess(cfg) if variant is None else np.asarray(variant, dtype=float)
    return np.concatenate([x[:3], companion(cfg, x), variant])


def initial_state(p, zeros=np.zeros, layout: StateLayout = LAYOUT):
    """Start of the design scenario for parameters p (:func:`scenario_params`): everything at rest
    and level; the channels that hold their luggage start with its torque in the integrator
    and the motor (over the torque constant, in the variant gimbal). ``zeros(n)`` makes the state
    (numpy, or CasADi symbols)."""
    z0 = zeros(len(layout))
    held = plant.holding_torque(p[1], p[2])
    hold = {"x": held, "companion": plant.holding_torque(p[4], p[5]), "variant": held / p[7]}
    for ch in layout.specs:
        if ch.holds_luggage:
            z0[layout.index("torque", ch.name)] = hold[ch.plant]
            z0[layout.index("integral", ch.name)] = hold[ch.plant]
    return z0
