"""Closed-loop simulation of one axis on the validation plant, one box or many at once.

The plant is :func:`design.model.plant.box_acceleration` with the motor's first-order torque lag
and saturation (the same functions the optimiser integrates). The controller is sampled:
at every period it reads the sensors (:class:`Sensors`: the IMU's angle, rate and maybe
acceleration, the encoder's angle and rate, maybe the robot's own IMU) and its torque
command is held until the next sample (zero-order hold); between samples the plant is
integrated with RK4. The box's luggage may change at a given time (:class:`Luggage`).

:func:`simulate` runs one box with any controller (``step(...) -> torque``) and logs every
sample; :func:`simulate_batch` runs many boxes with a
:class:`design.runtime.BatchController`, on numpy arrays, and logs what a Monte Carlo needs.
The two share the physics, the RK4 step and the sensor model. Numpy only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..config import PlantConfig
from ..model import plant
from ..model.integrate import rk4_step
from ..model.scenario import PlatformProfile
from ..model.variant import PlantVariant
from ..runtime.controller import controller_constants
from ..runtime.estimator import MATH_OPS
from ..runtime.ops import ARRAY
from ..runtime.pid import PID, PidState, pid_update

__all__ = ["without_lag", "PlantSetup", "Luggage", "Sensors", "EXACT", "NOISY", "COLOURED", "FixedGainController",
           "GivenGainsBatch", "Faults", "simulate", "simulate_batch", "sampled_loop", "BatchLog", "PlannedRamp",
           "PlannedStairs"]


@dataclass(frozen=True)
class Luggage:
    """A change of the box's load during a run: from ``time`` (s) the plant is ``x``."""

    time: float
    x: tuple[float, float, float]


@dataclass(frozen=True)
class PlantSetup:
    """The simulated device of one axis (docs/method.md §9):
    the true X (one box: 3 floats; a batch: an array (3, n)), the plant's damping, torque
    limit and lag, and pivot height, and a load change if any."""

    x: tuple
    plant: PlantConfig
    change: Luggage | None = None
    variant: PlantVariant | None = None
    """The gimbal of each box within the uncertainty box (a batch only; None: the design's plant)."""

    @classmethod
    def from_config(cls, cfg, x, change: Luggage | None = None, variant: PlantVariant | None = None) -> "PlantSetup":
        x = tuple(float(v) for v in x) if np.ndim(x) == 1 else np.asarray(x, dtype=float)
        return cls(x, cfg.plant, change, variant)

    def x_at(self, t: float):
        """X at time t (after a load change, the new one)."""
        return self.change.x if self.change is not None and t >= self.change.time else self.x

    def rates(self, x, state, command, phi, phi_dot, phi_ddot, ops=MATH_OPS):
        """d/dt of (theta, omega, Tm) under a held torque command; one box on floats
        (``MATH_OPS``) or a batch on arrays (``plant.NUMPY_OPS``)."""
        th, om, tm = state.tolist() if ops is MATH_OPS else state
        p, v = self.plant, self.variant
        if v is not None:
            dtm = plant.torque_rate(tm, command, p.torque_limit, v.torque_lag, ops=ops)
            acc = plant.box_acceleration(x, th, om, tm, phi, phi_dot, phi_ddot, v.damping, v.pivot_height, ops=ops,
                                         torque_constant=v.torque_constant, friction=v.friction)
            return np.array([om, acc, dtm])
        dtm = plant.torque_rate(tm, command, p.torque_limit, p.torque_lag, ops=ops) if p.torque_lag > 0 else 0.0 * tm
        acc = plant.box_acceleration(x, th, om, tm, phi, phi_dot, phi_ddot, p.damping, p.pivot_height, ops=ops)
        return np.array([om, acc, dtm])

    def acceleration(self, x, th, om, tm, phi, dphi, ddphi):
        """theta'' of a batch (arrays), the variant's plant where given."""
        p, v = self.plant, self.variant
        if v is None:
            return plant.box_acceleration(x, th, om, tm, phi, dphi, ddphi, p.damping, p.pivot_height,
                                          ops=plant.NUMPY_OPS)
        return plant.box_acceleration(x, th, om, tm, phi, dphi, ddphi, v.damping, v.pivot_height, ops=plant.NUMPY_OPS,
                                      torque_constant=v.torque_constant, friction=v.friction)


@dataclass(frozen=True)
class Sensors:
    """What the controller is given at each sample.

    Gaussian noise on the IMU's angle (rad) and rate (rad/s), 1 sigma: white, or coloured
    (``correlation`` > 0: first-order Gauss-Markov with that correlation time in samples and
    the same stationary sigma, as an IMU's own attitude filter leaves it), plus constant biases
    (rad, rad/s); whether the IMU gives theta'' (else the controller gets None), whether the
    robot's IMU gives phi'', whether the encoder gives its angle alpha and whether the motor's
    torque is measured (else None: the controller models it from its commands). The encoder's
    rate, and the torque where measured, are exact.
    """

    noise_theta: float = 0.0
    noise_omega: float = 0.0
    theta_ddot: bool = True
    platform_accel: bool = True
    alpha: bool = True
    torque: bool = True
    correlation: float = 0.0
    bias_theta: float = 0.0
    bias_omega: float = 0.0

    def noise(self, steps: int, seed: int, runs=(0,)) -> tuple[np.ndarray, np.ndarray]:
        """The noise of ``runs`` over ``steps`` samples, shape (steps, len(runs)): each run's
        own generator (seed, run), so a run's noise is the same alone or in a batch."""
        th, om = np.zeros((steps, len(runs))), np.zeros((steps, len(runs)))
        if self.noise_theta or self.noise_omega:
            for j, run in enumerate(runs):
                rng = np.random.default_rng([seed, run])
                th[:, j], om[:, j] = rng.normal(0, self.noise_theta, steps), rng.normal(0, self.noise_omega, steps)
            if self.correlation > 0:
                th, om = _gauss_markov(th, self.correlation), _gauss_markov(om, self.correlation)
        if self.bias_theta or self.bias_omega:
            th, om = th + self.bias_theta, om + self.bias_omega
        return th, om


def _gauss_markov(white: np.ndarray, samples: float) -> np.ndarray:
    """White noise (steps, n) made first-order Gauss-Markov with correlation time ``samples``:
    y_k = a y_(k-1) + sqrt(1 - a^2) w_k, a = exp(-1 / samples), from y_0 = w_0 (stationary:
    the same sigma)."""
    from scipy.signal import lfilter

    a = math.exp(-1.0 / samples)
    b = math.sqrt(1.0 - a * a)
    return lfilter([b], [1.0, -a], white, axis=0, zi=((1.0 - b) * white[:1]))[0]


EXACT = Sensors()
"""Every signal, exact: the IMU's theta'', the robot's phi'', the encoder's angle, the motor's torque."""
NOISY = Sensors(noise_theta=math.radians(0.05), noise_omega=math.radians(0.25), theta_ddot=False,
                platform_accel=False, alpha=True, torque=False)
"""What a robot has: a MEMS IMU, angle 0.05 deg and gyro 0.25 deg/s (1 sigma, white), no angular
acceleration; no IMU on the robot; the encoder's angle and rate; the torque command, not the torque."""
COLOURED = dataclasses.replace(NOISY, correlation=20.0, bias_theta=math.radians(0.1), bias_omega=math.radians(0.2))
"""The robot's sensors with the IMU's noise coloured and biased: its attitude filter correlates the
angle's and the rate's noise over 20 samples (20 ms at 1 ms), and it reads 0.1 deg and 0.2 deg/s
off (mounting, uncompensated gyro bias)."""


class FixedGainController:
    """A fixed-gain PID with the adaptive controller's step signature (``fixed``, ``oracle``)."""

    def __init__(self, kp, ki, kd, sample_time, d_filter, torque_limit, integrator_limit=None):
        self.pid = PID(kp, ki, kd, sample_time, d_filter, torque_limit, integrator_limit)
        self.gains = (kp, ki, kd)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, **sensors):
        return self.pid.step(theta, theta_dot)


class GivenGainsBatch:
    """n PIDs of one axis with :class:`design.runtime.BatchController`'s interface whose gains are
    given, not estimated: fixed per box (``gains`` (3, n): the oracle's), or read off the schedule
    at a given X (``x`` (3, n): the schedule with a perfect estimator). The runtime's PID kernel and
    constants; ``x_filtered`` is the given X (or the empty box's, with fixed gains)."""

    def __init__(self, schedule, n: int, sample_time: float, *, gains=None, x=None):
        if (gains is None) == (x is None):
            raise ValueError("GivenGainsBatch: give the gains or the X, one of them")
        self.schedule, self.n = schedule, int(n)
        self._pid = controller_constants(schedule, sample_time, "paper").pid
        empty = np.asarray(schedule.x_empty, dtype=float)[:, None] * np.ones(self.n)
        self.x_filtered = empty if x is None else np.broadcast_to(np.asarray(x, float), (3, self.n)).copy()
        self.gains = (np.broadcast_to(np.asarray(gains, float), (3, self.n)).copy() if gains is not None
                      else schedule.gains_array(*self.x_filtered[1:]))
        zero = np.zeros(self.n)
        self._state = PidState(zero, zero, zero, zero != zero, zero != zero)

    def step(self, theta, theta_dot, theta_ddot, alpha_dot, torque=None, **sensors):
        self._state, out, _, _ = pid_update(self._state, theta, theta_dot, *self.gains, self._pid, ops=ARRAY)
        return out


class PlannedRamp:
    """The platform test of a batch whose ramp time the robot's planner sets per box when the motion
    starts: tilt ``amplitude`` (rad, (n,)) from ``start`` s, held ``hold`` s, and back, each ramp
    ``max(requested, limit(x_filtered))`` s, ``limit`` the planner's rule on the controller's
    estimate at that moment (``GainSchedule.motion_limit_array``; None: the requested ramp).
    ``ramp`` holds the ramps once planned; ``PlatformProfile`` per box by :meth:`box`.
    ``refused`` marks the boxes the limit gave no safe motion (``inf``): the robot would not move
    them; the study moves them at ``refused_ramp`` s all the same, to show what that would do."""

    def __init__(self, amplitude, start: float, hold: float, requested, limit=None, refused_ramp: float = math.inf):
        self.amplitude, self.requested = np.asarray(amplitude, float), np.asarray(requested, float)
        self.start, self.hold, self.limit, self.refused_ramp = float(start), float(hold), limit, float(refused_ramp)
        self.ramp = self.requested.copy()
        self.refused = np.zeros(len(self.requested), dtype=bool)

    def plan(self, x_filtered) -> None:
        if self.limit is not None:
            limit = self.limit(x_filtered[1], x_filtered[2])
            self.refused = np.isinf(limit)
            if self.refused.any() and not math.isfinite(self.refused_ramp):
                raise ValueError("PlannedRamp: the limit gives no safe motion for some boxes and no refused_ramp "
                                 "is set to move them with")
            self.ramp = np.maximum(self.requested, np.where(self.refused, self.refused_ramp, limit))

    __call__ = PlatformProfile.__call__  # the same tilt and return, on arrays of amplitudes and ramps

    def box(self, j: int) -> PlatformProfile:
        return PlatformProfile(float(self.amplitude[j]), self.start, float(self.ramp[j]), self.hold)


class PlannedStairs:
    """The stair profile of a batch whose step frequency the robot's planner sets per box when the motion
    starts: ``min(profile.frequency, limit(x_filtered))`` Hz, ``limit`` the planner's rule on the
    controller's estimate at ``profile.start`` (``GainSchedule.stair_limit_array``). ``frequency``
    holds the frequencies once planned; ``refused`` the boxes the limit gave no safe climb (0 Hz): the
    robot would not climb with them; the study climbs at the configured frequency all the same, to show
    what that would do."""

    def __init__(self, profile, n: int, limit):
        self.profile, self.limit = profile, limit
        self.frequency = np.full(n, float(profile.frequency))
        self.refused = np.zeros(n, dtype=bool)

    def __getattr__(self, name):          # start, ramp, climb, tilt, end: the profile's
        if name == "profile":
            raise AttributeError(name)
        return getattr(self.profile, name)

    def plan(self, x_filtered) -> None:
        limit = np.asarray(self.limit(x_filtered[1], x_filtered[2]), dtype=float)
        self.refused = limit <= 0.0
        self.frequency = np.where(self.refused, self.profile.frequency, np.minimum(self.profile.frequency, limit))

    def __call__(self, t):
        return self.profile(t, self.frequency)


class _LazyPlatform:
    """A planned profile's (phi, phi', phi'') at half periods, evaluated when the loop asks."""

    def __init__(self, profile: PlannedRamp, dt: float):
        self.profile, self.dt = profile, dt

    def __getitem__(self, i):
        return self.profile(i * self.dt / 2)


@dataclass
class Faults:
    """Sensor faults injected into the simulation: time windows [t0, t1) in seconds."""

    imu_nan: list = field(default_factory=list)
    encoder_stuck: list = field(default_factory=list)

    @staticmethod
    def _inside(t, windows):
        return any(t0 <= t < t1 for t0, t1 in windows)


class _Readings:
    """The sensor model of one run: noise, what is given, and faults (``simulate``)."""

    def __init__(self, sensors: Sensors, noise, faults: Faults | None):
        self.sensors, self.faults = sensors, faults or Faults()
        self.noise_theta, self.noise_omega = (a.tolist() for a in noise)  # floats: the controller's fast path
        self.noisy = bool(sensors.noise_theta or sensors.noise_omega)
        self._stuck_alpha = 0.0

    def read(self, k, t, th, om, acc, phi, dphi, ddphi) -> tuple:
        s = self.sensors
        m_th, m_om = (th + self.noise_theta[k], om + self.noise_omega[k]) if self.noisy else (th, om)
        m_acc = acc if s.theta_ddot else None
        alpha, alpha_dot = th - phi, om - dphi
        if Faults._inside(t, self.faults.imu_nan):
            m_th = m_om = math.nan
            m_acc = None if m_acc is None else math.nan
        if Faults._inside(t, self.faults.encoder_stuck):
            alpha_dot = self._stuck_alpha
        else:
            self._stuck_alpha = alpha_dot
        return m_th, m_om, m_acc, alpha_dot, (alpha if s.alpha else None), (ddphi if s.platform_accel else None)

    def torque(self, tm):
        return tm if self.sensors.torque else None


_COLUMNS = ("time", "theta", "theta_dot", "platform", "alpha_dot", "torque", "command", "theta_ddot",
            "theta_ddot_model", "x1_est", "x2_est", "x3_est", "x1_f", "x2_f", "x3_f", "kp", "ki", "kd",
            "x1_true", "x2_true", "x3_true")


class _Log:
    """One row per controller sample (columns :data:`_COLUMNS`)."""

    def __init__(self, n: int, controller, damping: float):
        self.cols = {k: np.empty(n) for k in _COLUMNS}
        self.controller, self.damping = controller, damping
        self.has_state = hasattr(controller, "state")

    def record(self, k, t, x, th, om, tm, phi, dphi, acc, command, alpha_seen):
        c = self.cols
        c["time"][k], c["theta"][k], c["theta_dot"][k], c["platform"][k] = t, th, om, phi
        c["alpha_dot"][k] = om - dphi  # true encoder rate (the controller may have seen it stuck)
        c["torque"][k], c["command"][k], c["theta_ddot"][k] = tm, command, acc
        c["x1_true"][k], c["x2_true"][k], c["x3_true"][k] = x
        if self.has_state:
            s = self.controller.state
            xe, xf = s.x_estimate, s.x_filtered
            c["theta_ddot_model"][k] = float(plant.model_acceleration(xe, th, tm, alpha_seen, self.damping))
            c["x1_est"][k], c["x2_est"][k], c["x3_est"][k] = xe
            c["x1_f"][k], c["x2_f"][k], c["x3_f"][k] = xf
            c["kp"][k], c["ki"][k], c["kd"][k] = s.gains
        else:
            for name in ("theta_ddot_model", "x1_est", "x2_est", "x3_est", "x1_f", "x2_f", "x3_f"):
                c[name][k] = math.nan
            c["kp"][k], c["ki"][k], c["kd"][k] = getattr(self.controller, "gains", (math.nan,) * 3)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.cols)


def _platform_samples(profile, n: int, dt: float) -> list:
    """(phi, phi', phi'') at every sample and midpoint, as lists of floats."""
    return np.column_stack(profile(np.arange(2 * n + 1) * (dt / 2))).tolist()


def simulate(setup: PlantSetup, controller, profile, duration: float, sample_time: float,
             *, theta0: float = 0.0, torque0: float = 0.0, sensors: Sensors = EXACT, faults: Faults | None = None,
             seed: int = 0, run: int = 0) -> pd.DataFrame:
    """Simulate one box for ``duration`` s; one row per controller sample.

    Parameters
    ----------
    setup : PlantSetup
        The true plant (X as three floats).
    controller
        Anything with ``step(theta, theta_dot, theta_ddot, alpha_dot, torque=None, *, alpha,
        platform_accel) -> torque``; if it has a ``state`` (the adaptive controller) its X
        estimates and gains are logged.
    profile
        The platform (robot) tilt over time: ``profile(t) -> (phi, phi', phi'')``.
    sensors : Sensors
        What the controller is given; its noise is run ``run``'s of ``seed``.
    faults : Faults, optional
        IMU samples replaced by NaN, encoder rate stuck at its last value.

    Returns
    -------
    pandas.DataFrame
        time, theta, theta_dot, platform, alpha_dot (true), torque (applied), command, theta_ddot (real),
        theta_ddot_model (N^T X_estimate), x1_est..x3_est, x1_f..x3_f, kp, ki, kd, x1_true..x3_true.
    """
    n, dt = int(round(duration / sample_time)), sample_time
    p = setup.plant
    noise = tuple(a[:, 0] for a in sensors.noise(n, seed, (run,)))
    readings, log = _Readings(sensors, noise, faults), _Log(n, controller, p.damping)
    platform = _platform_samples(profile, n, dt)

    def sample(k, state):
        t = k * dt
        x = setup.x_at(t)
        phi, dphi, ddphi = platform[2 * k]
        th, om, tm = state.tolist()
        acc = plant.box_acceleration(x, th, om, tm, phi, dphi, ddphi, p.damping, p.pivot_height, ops=MATH_OPS)
        m_th, m_om, m_acc, alpha_dot, alpha, pacc = readings.read(k, t, th, om, acc, phi, dphi, ddphi)
        command = controller.step(m_th, m_om, m_acc, alpha_dot, torque=readings.torque(tm), alpha=alpha,
                                  platform_accel=pacc)
        log.record(k, t, x, th, om, tm, phi, dphi, acc, command, alpha_dot)
        return command

    sampled_loop(np.array([theta0, 0.0, torque0]), n, dt, platform, sample,
                 lambda k, z, pl, command: setup.rates(setup.x_at(k * dt), z, command, *pl), without_lag(p))
    return log.frame()


def without_lag(p: PlantConfig, ops=MATH_OPS):
    """With no torque lag the motor's torque is the saturated command: the step after each period."""
    if p.torque_lag > 0:
        return None

    def hold(state, command):
        state[2] = plant.saturate(command, p.torque_limit, ops=ops)
        return state

    return hold


def sampled_loop(state, steps: int, dt: float, platform, sample, rates, after_step=None):
    """The loop of every simulation here. At each controller period k, ``sample(k, state)`` reads
    the sensors, steps the controller(s), logs, and returns the torque command; the command is held
    over the period (zero-order hold) while one RK4 step integrates the plant, ``rates(k, z, u,
    command)`` with the platform ``u`` at the period's start, middle and end (``platform``: its
    samples at every half period); ``after_step(state, command)``, if given, returns the state after
    the step (the torque without a lag, a locked joint). Returns the final state."""
    for k in range(steps):
        command = sample(k, state)
        state = rk4_step(lambda z, u: rates(k, z, u, command), state, dt,
                         platform[2 * k], platform[2 * k + 1], platform[2 * k + 2])
        if after_step is not None:
            state = after_step(state, command)
    return state


@dataclass
class BatchLog:
    """What :func:`simulate_batch` keeps: ``time`` (steps,), ``theta`` and ``torque`` (steps, n)
    at every sample, and every ``every``-th sample of the controller's filtered estimate
    ``x_filtered`` (steps // every, 3, n) with its times ``time_coarse``."""

    time: np.ndarray
    theta: np.ndarray
    torque: np.ndarray
    time_coarse: np.ndarray
    x_filtered: np.ndarray


def simulate_batch(setup: PlantSetup, controller, profile, duration: float, sample_time: float, *,
                   sensors: Sensors = EXACT, seed: int = 0, runs=None, every: int = 10, state0=None) -> BatchLog:
    """Simulate n boxes at once (``setup.x``: (3, n)) with a batch controller (``step`` on
    arrays (n,)); run j's noise is run ``runs[j]``'s of ``seed`` (default: 0..n-1).

    With ``setup.variant`` each box's gimbal is its own (torque lag and constant, damping, friction,
    pivot height) and its IMU reads ``delay`` samples late with its biases. ``profile`` is one motion
    for all boxes, a :class:`PlannedRamp` or a :class:`PlannedStairs` (planned from the controller's
    estimate at its start).
    ``state0``: the plant's (theta, omega, torque) at t = 0, (3, n) (default: at rest, level, no torque)."""
    x_all = np.asarray(setup.x, dtype=float)
    m = x_all.shape[1]
    runs = list(range(m)) if runs is None else list(runs)
    n, dt = int(round(duration / sample_time)), sample_time
    noise_theta, noise_omega = sensors.noise(n, seed, runs)
    planned = isinstance(profile, (PlannedRamp, PlannedStairs))
    platform = _LazyPlatform(profile, dt) if planned else _platform_samples(profile, n, dt)
    k_plan = int(math.ceil(profile.start / dt - 1e-9)) if planned else -1
    out = BatchLog(np.arange(n) * dt, np.empty((n, m)), np.empty((n, m)), np.arange(0, n, every) * dt,
                   np.empty((len(range(0, n, every)), 3, m)))
    x_at = lambda k: np.asarray(setup.x_at(k * dt), dtype=float)  # noqa: E731
    v = setup.variant
    delay = np.zeros(m, int) if v is None else np.asarray(v.delay, int)
    bias = (0.0, 0.0) if v is None else (np.asarray(v.imu_bias, float), np.asarray(v.gyro_bias, float))
    history = np.zeros((int(delay.max()) + 1, 2, m))  # the IMU's last readings, newest first
    cols = np.arange(m)

    def sample(k, state):
        x = x_at(k)
        phi, dphi, ddphi = platform[2 * k]
        th, om, tm = state
        if k == k_plan:
            profile.plan(controller.x_filtered)
        acc = setup.acceleration(x, th, om, tm, phi, dphi, ddphi)
        history[1:] = history[:-1]
        history[0] = th + noise_theta[k], om + noise_omega[k]
        m_th = history[np.minimum(delay, k), 0, cols] + bias[0]
        m_om = history[np.minimum(delay, k), 1, cols] + bias[1]
        command = controller.step(m_th, m_om, acc if sensors.theta_ddot else None,
                                  om - dphi, torque=tm if sensors.torque else None,
                                  alpha=(th - phi) if sensors.alpha else None,
                                  platform_accel=(ddphi + 0 * th) if sensors.platform_accel else None)
        out.theta[k], out.torque[k] = th, tm
        if k % every == 0:
            out.x_filtered[k // every] = controller.x_filtered
        return command

    start = np.zeros((3, m)) if state0 is None else np.array(state0, dtype=float).reshape(3, m)
    sampled_loop(start, n, dt, platform, sample,
                 lambda k, z, u, command: setup.rates(x_at(k), z, command, *u, ops=plant.NUMPY_OPS),
                 without_lag(setup.plant, plant.NUMPY_OPS) if v is None else None)
    return out
