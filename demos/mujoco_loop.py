"""Put the controller on a plant of your own: a MuJoCo loop that you write, with a ControlLoop in it.

    python demos/mujoco_loop.py [--duration S]

The plant is urdf/ur5_mujoco_plant.xml (a UR5 heavier than its URDF, with
armature, damping and friction; demos/make_mujoco_plant.py writes it); the
controller is the config's, on the URDF as given. Nothing of the framework's
simulator runs: MuJoCo steps itself, the ControlLoop turns positions into torques.
"""

import argparse

import mujoco
import numpy as np

from framework import ControlLoop
from framework.resources import ROBOTS_DIR, URDF_DIR

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--duration", type=float, default=2.0, help="run length [s]")
args = parser.parse_args()

loop = ControlLoop.from_config(ROBOTS_DIR / "ur5.toml", controller="proposed", observer="fd")
model = mujoco.MjModel.from_xml_path(str(URDF_DIR / "ur5_mujoco_plant.xml"))
data = mujoco.MjData(model)
# The plant's joints are joint1..joint6, in the controller's order.
dofs = [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"joint{i}")] for i in range(1, 7)]
steps = round(loop.control_period / model.opt.timestep)  # MuJoCo steps per control period

start = loop.trajectory.sample(np.array([0.0])).position[0]
data.qpos[dofs] = start
loop.reset(data.qpos[dofs].copy())
errors = []
for k in range(int(args.duration / loop.control_period)):
    tau = loop.step(data.qpos[dofs].copy())        # measured positions in, torques out
    data.qfrc_applied[dofs] = tau                   # held for one control period
    for _ in range(steps):
        mujoco.mj_step(model, data)
    desired = loop.trajectory.sample(np.array([(k + 1) * loop.control_period])).position[0]
    errors.append(desired - data.qpos[dofs])

rms = np.sqrt(np.mean(np.square(errors[len(errors) // 2:]), axis=0))
print("tracking RMS over the second half [rad]:", " ".join(f"{x:.3g}" for x in rms))
