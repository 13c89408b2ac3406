"""Closed-loop simulation of both axes on the coupled gimbal, the tilt each joint cancels, and the one-axis
plant on a joint's base as the coupled gimbal moves it (the one-axis figure for the same disturbance)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import plant
from ..model.bodies import GimbalBoxes
from ..model.coupled import AXES, CoupledPlant, rot_x, rot_y
from ..model.scenario import PlatformProfile
from .simulate import EXACT, BatchLog, PlantSetup, sampled_loop, without_lag


@dataclass
class CoupledLog:
    """What :func:`simulate_coupled` keeps: ``time`` (steps,); the box's attitude ``theta``, the
    joints ``alpha`` and the motor torques ``torque``, (steps, 2, n) in :data:`AXES` order; every
    ``every``-th sample of each controller's filtered estimate ``x_filtered`` (coarse, 2, 3, n)."""

    time: np.ndarray
    theta: np.ndarray
    alpha: np.ndarray
    torque: np.ndarray
    time_coarse: np.ndarray
    x_filtered: np.ndarray


def _platform(profiles: dict, n: int, dt: float) -> np.ndarray:
    """(2n + 1, 6) samples phi_p, phi_r, phi_p', phi_r', phi_p'', phi_r'' at every half period."""
    t = np.arange(2 * n + 1) * (dt / 2)
    (pp, dp, ddp), (pr, dr, ddr) = (profiles[a](t) for a in AXES)
    return np.column_stack([pp, pr, dp, dr, ddp, ddr])


ROBOT_NOISE_SEED = 1000
"""The robot IMU's gyro noise (axis i) is run j's rate noise of seed + ROBOT_NOISE_SEED + i."""


def robot_rates(pl) -> np.ndarray:
    """The robot's body rates (x, y, z) for R_P = Ry(phi_p) Rx(phi_r): what its own IMU's gyro reads."""
    _, phi_r, dphi_p, dphi_r = pl[:4]
    return np.array([dphi_r, np.cos(phi_r) * dphi_p, -np.sin(phi_r) * dphi_p])


def simulate_coupled(model: CoupledPlant, boxes: GimbalBoxes, cfgs: dict, controllers, profiles: dict,
                     duration: float, *, sensors=EXACT, seed: int = 0, runs=None, lock: str | None = None,
                     every: int = 10) -> CoupledLog:
    """Simulate ``boxes`` on the coupled gimbal for ``duration`` s, both axes at once.

    Parameters
    ----------
    model : CoupledPlant
    boxes : GimbalBoxes
    cfgs, profiles : dict
        Per axis name: its :class:`AxisConfig` (torque limit and lag, controller period), its
        platform motion ``profile(t) -> (phi, phi', phi'')``.
    controllers : dict or GimbalController
        Per axis name its one-axis batch controller (``step`` on arrays (n,)), or one
        :class:`design.runtime.pair.GimbalController` of ``n`` gimbals for both (given the box IMU,
        the encoders and the robot IMU's gyro, noisy like the box's).
    sensors : design.studies.simulate.Sensors
        What each controller is given; axis ``a``'s noise of run ``runs[j]`` is the one its
        one-axis run draws (``sensors.noise(steps, seed, runs)``).
    lock : str, optional
        Hold that joint at its start (0) throughout: the other axis alone.

    Like :func:`design.studies.simulate.simulate_batch`: the box starts level and at rest with the
    motors off, the command is held over each period (zero-order hold), RK4 in between.
    """
    n_box = boxes.n
    runs = list(range(n_box)) if runs is None else list(runs)
    dt = cfgs["pitch"].controller.sample_time
    steps = int(round(duration / dt))
    noise = {a: sensors.noise(steps, seed, runs) for a in AXES}
    pair = not isinstance(controllers, dict)
    if pair:
        robot_noise = np.stack([sensors.noise(steps, seed + ROBOT_NOISE_SEED + i, runs)[1] for i in range(3)], 1)
    pl = _platform(profiles, steps, dt)
    limit = np.array([[cfgs[a].plant.torque_limit] for a in AXES])
    lag = np.array([[cfgs[a].plant.torque_lag] for a in AXES])
    lagged = bool(np.all(lag > 0))
    params = boxes.params
    coarse = range(0, steps, every)
    log = CoupledLog(np.arange(steps) * dt, np.empty((steps, 2, n_box)), np.empty((steps, 2, n_box)),
                     np.empty((steps, 2, n_box)), np.arange(0, steps, every) * dt,
                     np.empty((len(coarse), 2, 3, n_box)))
    first: dict = {}

    def sample(k, state):
        acc = model.accelerations(state, pl[2 * k], params, lock)
        first.update(state=state, acc=acc)  # RK4's first stage is this sample: its accelerations are reused
        s = model.sense(state, pl[2 * k], acc)
        if pair:
            command = _step_pair(controllers, s, state, [noise[a][0][k] for a in AXES], [noise[a][1][k] for a in AXES],
                                 robot_rates(pl[2 * k])[:, None] + robot_noise[k], sensors)
        else:
            command = _step_axes(controllers, s, state, k, noise, sensors)
        log.theta[k], log.alpha[k], log.torque[k] = s[:2], state[:2], state[4:]
        if k % every == 0:
            for j, a in enumerate(AXES):
                log.x_filtered[k // every, j] = controllers[a].x_filtered if not pair else controllers.x_filtered[a]
        return command

    def rates(k, z, u, command):
        dd = first["acc"] if z is first["state"] else model.accelerations(z, u, params, lock)
        dtm = plant.torque_rate(z[4:], command, limit, lag, ops=plant.NUMPY_OPS) if lagged else 0.0 * z[4:]
        return np.vstack([z[2:4], dd, dtm])

    def after_step(state, command):
        if not lagged:
            state[4:] = plant.saturate(command, limit, ops=plant.NUMPY_OPS)
        if lock is not None:
            j = AXES.index(lock)
            state[[j, 2 + j]] = 0.0
        return state

    sampled_loop(np.zeros((6, n_box)), steps, dt, pl, sample, rates, after_step)
    return log


def _step_pair(pair, s, state, noise_theta, noise_rate, robot_rate, sensors) -> np.ndarray:
    """One period of a pair controller (:class:`design.runtime.pair.GimbalController`): the box
    IMU's angles and rates with their noise, the encoders, the robot's gyro; the torques (2, n)."""
    theta = [s[j] + noise_theta[j] for j in range(2)]
    rate = [s[2 + j] + noise_rate[j] for j in range(2)]
    return np.array(pair.step(theta, rate, state[:2], state[2:4], robot_rate,
                              torque=tuple(state[4:]) if sensors.torque else (None, None)))


def _step_axes(controllers: dict, s, state, k, noise, sensors) -> np.ndarray:
    """One period of each axis's one-axis controller; the torques (2, n)."""
    command = np.empty((2, state.shape[1]))
    for j, a in enumerate(AXES):
        nt, no = noise[a][0][k], noise[a][1][k]
        command[j] = controllers[a].step(
            s[j] + nt, s[2 + j] + no, s[4 + j] if sensors.theta_ddot else None, state[2 + j],
            torque=state[4 + j] if sensors.torque else None, alpha=state[j] if sensors.alpha else None,
            platform_accel=s[6 + j] if sensors.platform_accel else None)
    return command


@functools.cache
def _tilt_function(axis: str) -> ca.Function:
    """(phi_p, phi_r) -> the tilt the joint cancels, its gradient and Hessian (:class:`JointTilt`)."""
    uv = ca.SX.sym("uv", 2)
    u, v = uv[0], uv[1]
    f = ca.atan2(ca.sin(u), ca.cos(v) * ca.cos(u)) if axis == "pitch" else ca.asin(ca.sin(v) * ca.cos(u))
    g, h = ca.gradient(f, uv), ca.hessian(f, uv)[0]
    return ca.Function(f"tilt_{axis}", [uv], [ca.vertcat(f, g, h[0, 0], h[0, 1], h[1, 1])])


@dataclass(frozen=True)
class JointTilt:
    """The platform angle a joint must cancel to keep the box level while the platform pitches
    and rolls at once (R_P = Ry(phi_p) Rx(phi_r)): pitch atan2(sin phi_p, cos phi_r cos phi_p),
    roll asin(sin phi_r cos phi_p), with its rate and acceleration by the chain rule. The one-axis
    plant under it has the coupled gimbal's geometry without its dynamics. A profile like
    :class:`design.model.scenario.PlatformProfile`: ``tilt(t) -> (phi, phi', phi'')``."""

    axis: str
    pitch: PlatformProfile
    roll: PlatformProfile

    def __call__(self, t):
        (u, v), (du, dv), (ddu, ddv) = q, qd, qdd = self.platform(t)
        f, fu, fv, fuu, fuv, fvv = _tilt_function(self.axis).map(q.shape[1])(q).full()
        return f, fu * du + fv * dv, fuu * du**2 + 2 * fuv * du * dv + fvv * dv**2 + fu * ddu + fv * ddv

    def platform(self, t) -> tuple:
        """The platform's (phi_p, phi_r), their rates and accelerations at the times ``t``: three (2, n)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return tuple(np.vstack(pair) for pair in zip(self.pitch(t), self.roll(t)))

    def held(self) -> float:
        """The tilt (rad) while the platform holds its motion."""
        return float(self(self.pitch.start + self.pitch.ramp + 0.5 * self.pitch.hold)[0][0])


@functools.cache
def _base_function(axis: str) -> ca.Function:
    """(phi, phi', phi'' of (pitch, roll), each (2,); pivot height) -> the joint's base (:class:`JointBase`)."""
    q, qd, qdd, h = ca.SX.sym("q", 2), ca.SX.sym("qd", 2), ca.SX.sym("qdd", 2), ca.SX.sym("h")
    d = lambda e: ca.jtimes(e, ca.vertcat(q, qd), ca.vertcat(qd, qdd))  # noqa: E731  d/dt along the motion
    r_p = rot_y(q[0]) @ rot_x(q[1])
    base = r_p if axis == "pitch" else r_p @ rot_y(-_tilt_function("pitch")(q)[0])  # the outer frame held level
    centre = r_p @ ca.vertcat(0, 0, h)
    force = base.T @ (d(ca.jtimes(centre, q, qd)) + ca.vertcat(0, 0, plant.GRAVITY)) / plant.GRAVITY
    w = base.T @ ca.reshape(ca.jtimes(ca.vec(base), q, qd), 3, 3)
    spin = w[0, 2] if axis == "pitch" else w[2, 1]  # the base's rate about the joint's axis: its y (pitch), x (roll)
    across = -force[0] if axis == "pitch" else force[1]  # the specific force across the joint, in its sense
    tilt = _tilt_function(axis)(q)[0]
    rate = d(tilt)
    # what the box IMU reads of a tilt about the joint's axis: pitch's axis lies in the robot's roll, the box's y axis
    # (its Euler pitch, its gyro) at the roll joint's tilt to it; roll's axis, in the level outer frame, is horizontal
    reads = ca.cos(_tilt_function("roll")(q)[0]) if axis == "pitch" else 1
    return ca.Function(f"base_{axis}", [q, qd, qdd, h],
                       [ca.vertcat(tilt, rate, d(rate), ca.hypot(across, force[2]), ca.atan2(across, force[2]) - tilt,
                                   d(spin) - d(rate), reads)])


def base_rows(axis: str, q, qd, qdd, pivot_height: float) -> np.ndarray:
    """The seven rows of :class:`JointBase` (7, n) at platform states ``q``, ``qd``, ``qdd`` (2, n): phi_p, phi_r,
    their rates and accelerations."""
    q = np.asarray(q, dtype=float).reshape(2, -1)
    return _base_function(axis).map(q.shape[1])(q, np.reshape(qd, (2, -1)), np.reshape(qdd, (2, -1)),
                                                 pivot_height).full()


@dataclass(frozen=True)
class JointBase(JointTilt):
    """How the base of one joint moves on the coupled gimbal while the platform pitches and rolls at once,
    the other joint holding its frame level: pitch's base is the robot, roll's the outer frame. The base
    carries the gimbal centre (``pivot_height`` above the platform's rotation centre) and turns about the
    joint's axis. ``base(t)`` gives seven rows (n,): the tilt the joint cancels (:class:`JointTilt`), its
    rate and acceleration; the specific force across the joint (gravity less the centre's acceleration,
    in g) as its magnitude and its angle from the tilt; the base's angular acceleration about the
    joint's axis less the tilt's; and what the box IMU reads of a tilt about the joint's axis (its angle
    asin(reads sin theta), its gyro reads x theta'; pitch's axis is tilted by the roll joint's tilt). On one
    platform axis alone this is the one-axis plant's motion (:func:`design.model.plant.box_acceleration`):
    :func:`base_acceleration` equals it there, and the IMU reads theta. A :class:`JointTilt` (its :meth:`held`
    the tilt) whose call gives these rows."""

    pivot_height: float = 0.0

    def __call__(self, t):
        return tuple(base_rows(self.axis, *self.platform(t), self.pivot_height))


def base_acceleration(x, theta, omega, torque, sample, damping, ops=plant.NUMPY_OPS):
    """theta'' of the one-axis box on a :class:`JointBase` (``sample``: its six rows at one time), theta the
    box's tilt from level in the joint's plane: the pendulum of paper eq. 4 in the specific force across the
    joint, the joint's rate theta' - tilt', less the base's extra angular acceleration."""
    _, rate, _, scale, offset, excess, _ = sample
    return plant.model_acceleration((scale * x[0], scale * x[1], x[2]), theta + offset, torque, omega - rate, damping,
                                    ops) - excess


def simulate_base(setup: PlantSetup, controller, base: JointBase, duration: float, sample_time: float,
                  every: int = 10) -> BatchLog:
    """Simulate the batch of one-axis boxes ``setup.x`` (3, n) on the joint's base ``base``, exact sensors,
    like :func:`design.studies.simulate.simulate_batch` (the design's plant: its damping, torque lag and limit;
    zero-order hold, RK4): the one-axis figure for the disturbance the coupled gimbal's joint really meets.
    The controller is given, and ``theta`` logs, what the box IMU reads (:class:`JointBase`'s last row)."""
    x, p = np.asarray(setup.x, dtype=float), setup.plant
    steps, dt = int(round(duration / sample_time)), sample_time
    u = np.column_stack(base(np.arange(2 * steps + 1) * (dt / 2))).tolist()
    log = BatchLog(np.arange(steps) * dt, np.empty((steps, x.shape[1])), np.empty((steps, x.shape[1])),
                   np.arange(0, steps, every) * dt, np.empty((len(range(0, steps, every)), 3, x.shape[1])))

    def sample(k, z):
        th, om, tm = z
        tilt, rate, accel, reads = u[2 * k][0], u[2 * k][1], u[2 * k][2], u[2 * k][6]
        seen = np.arcsin(reads * np.sin(th))
        command = controller.step(seen, reads * om, reads * base_acceleration(x, th, om, tm, u[2 * k], p.damping),
                                  om - rate, torque=tm, alpha=th - tilt, platform_accel=accel + 0 * th)
        log.theta[k], log.torque[k] = seen, tm
        if k % every == 0:
            log.x_filtered[k // every] = controller.x_filtered
        return command

    def rates(k, z, row, command):
        dtm = plant.torque_rate(z[2], command, p.torque_limit, p.torque_lag) if p.torque_lag > 0 else 0.0 * z[2]
        return np.array([z[1], base_acceleration(x, z[0], z[1], z[2], row, p.damping), dtm])

    sampled_loop(np.zeros((3, x.shape[1])), steps, dt, u, sample, rates, without_lag(p, plant.NUMPY_OPS))
    return log
