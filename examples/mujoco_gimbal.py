"""Both axes' exported surfaces on the 2-axis gimbal built in MuJoCo, the robot pitching and rolling at once.

    .venv/bin/python examples/mujoco_gimbal.py [--noisy]     (from any folder; about a minute)

The gimbal's bodies are the coupled study's Table 2 boxes (design/axes/coupled.toml); MuJoCo (the
optional extra: pip install -e '.[sim]') gives the dynamics and what the box IMU sees, the
controller is the runtime's pair controller reading surfaces/pitch.json and surfaces/roll.json.
Prints each axis's overshoot, settling (0 s: the box never left the 5 % band) and the X3 the
estimator found against the box's.
"""

import argparse
import sys
import time
from pathlib import Path

from design.config import load_axis
from design.config.coupled import load_coupled
from design.model.bodies import locked_x, table2_boxes
from design.model.mujoco_gimbal import MujocoGimbal
from design.model.scenario import response_metrics
from design.runtime.pair import GimbalController
from design.studies.coupled_sim import simulate_coupled
from design.studies.simulate import EXACT, NOISY

ROOT = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--noisy", action="store_true", help="the box IMU and the robot's gyro with their noise "
                                                         "(default: exact sensors)")
args = parser.parse_args()
try:
    import mujoco  # noqa: F401
except ImportError:
    sys.exit("MuJoCo is not installed: .venv/bin/pip install -e '.[sim]' (make test installs it)")

axes = ("pitch", "roll")
cfgs = {a: load_axis(a) for a in axes}
boxes = table2_boxes(load_coupled(), cfgs["pitch"], cfgs["roll"])           # empty, 3 kg offset, 5 kg
engine = MujocoGimbal(boxes.params)                                         # one MuJoCo model per box
controller = GimbalController.from_json(ROOT / "surfaces" / "pitch.json", ROOT / "surfaces" / "roll.json", 0.001,
                                       n=boxes.n)
motion = {a: cfgs[a].experiment_profile() for a in axes}                    # Table 2's tilt, both at once
duration = max(p.end + cfgs[a].experiment.after for a, p in motion.items())
print(f"simulating {boxes.n} boxes ({', '.join(boxes.names)}) for {duration:g} s in MuJoCo, "
      f"{'noisy' if args.noisy else 'exact'} sensors ...", flush=True)
t0 = time.perf_counter()
log = simulate_coupled(engine, boxes, cfgs, controller, motion, duration, sensors=NOISY if args.noisy else EXACT)
print(f"done in {time.perf_counter() - t0:.0f} s")

truth = dict(zip(axes, locked_x(boxes.params)))
for j, a in enumerate(axes):
    for k, case in enumerate(boxes.names):
        overshoot, settling = response_metrics(log.time, log.theta[:, j, k], motion[a],
                                               cfgs[a].experiment.band_fraction)[:2]
        x3 = log.x_filtered[-1, j, 2, k]
        settled = f"settling {settling:.2f} s" if settling > 0 else "never left the 5 % band"
        print(f"{a:5s} {case:10s} overshoot {overshoot:.2f} deg, {settled}, "
              f"X3 {x3:.2f} (box {truth[a][2, k]:.2f}, {100 * (x3 / truth[a][2, k] - 1):+.1f} %)")
