"""The runtime in a closed loop: a 3 kg box loaded off-centre onto the pitch axis, then the robot tilts.

    .venv/bin/python examples/closed_loop.py [--axis pitch|roll]

The controller is what a simulation or a robot runs (design.runtime, numpy only): the box IMU's angle
and rate and the encoder in, the motor torque out, the box's X found on the way. The plant around it
is the design's own (design.model.plant.box_acceleration: the pendulum theta'' = X1 sin(theta) +
X2 cos(theta) + X3 (torque - damping alpha') hung above the robot's rotation axis, docs/method.md §1)
on a robot that tilts 15 deg and back (Table 2's smooth ramps), integrated in 0.1 ms steps with the
motor's torque lag. Prints the box's tilt as it goes, then the X found and the limits the robot's
planner reads for that box.
"""

import argparse
import math
from pathlib import Path

from design.config import load_axis
from design.model.plant import box_acceleration
from design.model.scenario import PlatformProfile
from design.runtime import AdaptiveController, NoSafeMotion
from design.runtime.contract import AXES

ROOT = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--axis", choices=AXES, default="pitch", help="the axis (default: pitch)")
args = parser.parse_args()

dt, substeps = 0.001, 10
ctrl = AdaptiveController.from_json(ROOT / "surfaces" / f"{args.axis}.json", sample_time=dt)
s = ctrl.schedule
x1, x2, x3 = next(c for c in load_axis(args.axis).cases if c.name == "3kg-offset").x   # Table 2's 3 kg offset box
robot = PlatformProfile(math.radians(15.0), 3.0, 1.0, 1.0)   # from t = 3 s: 1 s up, 1 s held, 1 s down
for _ in range(500):                            # the robot switched on, the box empty, level and still
    ctrl.step(0.0, 0.0, None, 0.0, alpha=0.0)
theta = omega = torque = 0.0                    # t = 0: the luggage goes in, the box level and still
sag = 0.0
for k in range(7000):                           # 7 s at 1 kHz
    t = k * dt
    phi, phi_dot, _ = robot(t)                  # the robot's angle and rate
    alpha, alpha_dot = theta - phi, omega - phi_dot           # what the encoder reads
    command = ctrl.step(theta, omega, None, alpha_dot, alpha=alpha)   # None: the IMU gives no theta''
    for j in range(substeps):                   # the plant between two samples, the command held (Euler)
        h = dt / substeps
        phi, phi_dot, phi_ddot = robot(t + j * h)
        torque += (command - torque) * h / s.torque_lag
        omega += h * float(box_acceleration((x1, x2, x3), theta, omega, torque, phi, phi_dot, phi_ddot, s.damping,
                                            s.pivot_height, g=s.gravity))
        theta += omega * h
    if t < robot.start:
        sag = max(sag, abs(theta))
    if k % 500 == 0:
        print(f"t {t:4.1f} s  box {math.degrees(theta):+6.2f} deg  torque {command:+.3f} N m  "
              f"X3 found {ctrl.state.x_filtered[2]:6.2f}")

_, x2_found, x3_found = ctrl.state.x_filtered
print(f"sag while loaded {math.degrees(sag):.2f} deg; X2 found {x2_found:.2f} (box {x2:.2f}), "
      f"X3 {x3_found:.2f} (box {x3:.2f}); gains Kp, Ki, Kd = {', '.join(f'{g:.3g}' for g in ctrl.state.gains)}")
try:
    print(f"the planner tilts this box over {s.motion_limit(x2_found, x3_found):.2f} s or more "
          f"(to {s.motion_limits.tilt_deg:g} deg) and climbs at up to {s.stair_limit(x2_found, x3_found):.2f} Hz")
except NoSafeMotion as exc:
    print(f"no safe motion for this box: {exc}")
