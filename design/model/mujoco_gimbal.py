"""The coupled gimbal built in MuJoCo from the same bodies: an engine no one here wrote, as an outside oracle.

:func:`gimbal_mjcf` writes the MJCF of one box on the coupled gimbal (:mod:`design.model.coupled`'s
geometry): the platform's pitch then roll hinge about the platform's rotation centre, the outer
(pitch) frame's hinge about its y axis and the inner (roll) body's about the outer frame's x axis,
both through the gimbal centre ``pivot_height`` above; each body's mass, centre of gravity and
inertia from the box's parameters (:data:`design.model.coupled.N_PARAMS`, inertias moved from
the gimbal centre to the body's CG, as MJCF wants them); the joints' viscous damping; a motor on
each gimbal joint. :class:`MujocoGimbal` has :class:`design.model.coupled.CoupledPlant`'s
``accelerations`` and ``sense``, computed by MuJoCo (its joint-space mass matrix, bias, passive and
actuator forces; the box's attitude from its frame, the rates from a gyro sensor, accelerations
from its recursive Newton-Euler pass), so :func:`design.studies.coupled_sim.simulate_coupled`
runs the runtime on it as on the project's own model.

MuJoCo is an optional dependency (``pip install -e '.[sim]'``); importing this module without it
raises ImportError naming the extra.
"""

from __future__ import annotations

import numpy as np

try:
    import mujoco
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError("design.model.mujoco_gimbal needs MuJoCo: pip install -e '.[sim]'") from exc

from .coupled import N_PARAMS
from .plant import GRAVITY

__all__ = ["gimbal_mjcf", "MujocoGimbal", "central_inertia"]

PLATFORM_BODY = (1.0, 1.0)
"""Mass (kg) and moments (kg m^2) of each platform body: MuJoCo needs moving bodies to have them;
the platform's motion is prescribed, and a body's own inertia enters only the mass-matrix rows of
its joint and those above it, never the gimbal joints' rows."""


def central_inertia(mass: float, cg, tensor6) -> np.ndarray:
    """The inertia tensor entries xx, yy, zz, xy, xz, yz about the body's CG from those about the
    gimbal centre (parallel axes: I_c = I_o - m (|c|^2 E - c c^T))."""
    c = np.asarray(cg, dtype=float)
    xx, yy, zz, xy, xz, yz = np.asarray(tensor6, dtype=float)
    i_o = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    i_c = i_o - mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    return np.array([i_c[0, 0], i_c[1, 1], i_c[2, 2], i_c[0, 1], i_c[0, 2], i_c[1, 2]])


def _nums(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def gimbal_mjcf(params, gravity: float = GRAVITY) -> str:
    """The MJCF of one box on the coupled gimbal, ``params`` (23,) (:data:`N_PARAMS`)."""
    p = np.asarray(params, dtype=float).reshape(N_PARAMS)
    bodies = []
    for k in (0, 10):
        m, cg = p[k], p[k + 1:k + 4]
        bodies.append(f'<inertial pos="{_nums(cg)}" mass="{float(m)!r}" '
                      f'fullinertia="{_nums(central_inertia(m, cg, p[k + 4:k + 10]))}"/>')
    mass, moment = PLATFORM_BODY
    platform = f'<inertial pos="0 0 0" mass="{mass!r}" diaginertia="{moment!r} {moment!r} {moment!r}"/>'
    return f"""<mujoco model="gimbal">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 {-float(gravity)!r}" integrator="RK4"/>
  <worldbody>
    <body name="platform_pitch">
      <joint name="platform_pitch" type="hinge" axis="0 1 0"/>
      {platform}
      <body name="platform_roll">
        <joint name="platform_roll" type="hinge" axis="1 0 0"/>
        {platform}
        <body name="outer" pos="0 0 {float(p[20])!r}">
          <joint name="pitch" type="hinge" axis="0 1 0" damping="{float(p[21])!r}"/>
          {bodies[0]}
          <body name="inner">
            <joint name="roll" type="hinge" axis="1 0 0" damping="{float(p[22])!r}"/>
            {bodies[1]}
            <site name="imu"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="pitch" joint="pitch"/>
    <motor name="roll" joint="roll"/>
  </actuator>
  <sensor>
    <gyro name="gyro" site="imu"/>
  </sensor>
</mujoco>
"""


class MujocoGimbal:
    """Boxes on the coupled gimbal in MuJoCo, one model per box (``params`` (23, n)), with the
    interface of :class:`design.model.coupled.CoupledPlant` that the coupled simulation uses.
    Arrays as there: state ``z`` (6, n) = alpha_p, alpha_r, alpha_p', alpha_r', Tm_p, Tm_r;
    platform sample ``pl`` (6,) = phi_p, phi_r, phi_p', phi_r', phi_p'', phi_r''."""

    def __init__(self, params, gravity: float = GRAVITY):
        p = np.asarray(params, dtype=float).reshape(N_PARAMS, -1)
        self.models = [mujoco.MjModel.from_xml_string(gimbal_mjcf(col, gravity)) for col in p.T]
        self.data = [mujoco.MjData(m) for m in self.models]
        self._box = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "inner") for m in self.models]
        self._outer = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "outer") for m in self.models]
        self._platform = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform_roll") for m in self.models]

    @property
    def n(self) -> int:
        return len(self.models)

    def _forward(self, j: int, z, pl) -> tuple:
        """MuJoCo's forward pass of box j: (M (4, 4), bias (4,), passive + actuator forces (4,))."""
        m, d = self.models[j], self.data[j]
        d.qpos[:] = [pl[0], pl[1], z[0], z[1]]
        d.qvel[:] = [pl[2], pl[3], z[2], z[3]]
        d.ctrl[:] = [z[4], z[5]]
        mujoco.mj_forward(m, d)
        full = np.zeros((4, 4))
        mujoco.mj_fullM(m, d, full)
        return full, d.qfrc_bias.copy(), d.qfrc_passive + d.qfrc_actuator

    def mass_bias(self, z, pl, j: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The joint-space mass matrix (4, 4) and bias forces (4,) (Coriolis, centrifugal and
        gravity: MuJoCo's ``qfrc_bias``) of box j in the extended coordinates phi_p, phi_r, alpha_p,
        alpha_r."""
        full, bias, _ = self._forward(j, np.ravel(z), np.ravel(pl))
        return full, bias

    def accelerations(self, z, pl, params=None, lock: str | None = None) -> np.ndarray:
        """alpha_p'', alpha_r'' (2, n) with the platform's accelerations prescribed: the gimbal rows
        of M q'' = forces - bias solved for the joints (``lock`` holds a joint as the project's
        model does). ``params`` is ignored: the bodies are the models'."""
        z = np.asarray(z, dtype=float).reshape(6, -1)
        out = np.empty((2, z.shape[1]))
        for j in range(z.shape[1]):
            full, bias, forces = self._forward(j, z[:, j], pl)
            rhs = forces[2:] - bias[2:] - full[2:, :2] @ np.asarray(pl[4:6], dtype=float)
            if lock is None:
                out[:, j] = np.linalg.solve(full[2:, 2:], rhs)
            else:
                k = 1 if lock == "pitch" else 0
                out[:, j] = 0.0
                out[k, j] = rhs[k] / full[2 + k, 2 + k]
        return out

    def sense(self, z, pl, acc) -> np.ndarray:
        """(8, n) as :meth:`design.model.coupled.CoupledPlant.sense`: the box's pitch and roll (Euler
        ZYX of MuJoCo's box frame), the gyro's y and x, their rates, the platform's angular
        acceleration about its y and the outer frame's about its x (MuJoCo's body accelerations
        at the joint accelerations ``acc``)."""
        z = np.asarray(z, dtype=float).reshape(6, -1)
        acc = np.asarray(acc, dtype=float).reshape(2, -1)
        out = np.empty((8, z.shape[1]))
        for j in range(z.shape[1]):
            m, d = self.models[j], self.data[j]
            self._forward(j, z[:, j], pl)
            d.qacc[:] = [pl[4], pl[5], acc[0, j], acc[1, j]]
            mujoco.mj_rnePostConstraint(m, d)
            r = d.xmat[self._box[j]].reshape(3, 3)
            gyro = d.sensordata[:3]
            w_dot = r.T @ d.cacc[self._box[j], :3]          # the box's angular acceleration in its own axes
            p_dot = d.xmat[self._platform[j]].reshape(3, 3).T @ d.cacc[self._platform[j], :3]
            o_dot = d.xmat[self._outer[j]].reshape(3, 3).T @ d.cacc[self._outer[j], :3]
            out[:, j] = [np.arcsin(np.clip(-r[2, 0], -1, 1)), np.arctan2(r[2, 1], r[2, 2]), gyro[1], gyro[0],
                         w_dot[1], w_dot[0], p_dot[1], o_dot[0]]
        return out
