"""Write urdf/ur5_mujoco_plant.xml: a MuJoCo model of the UR5 that is not the controller's model.

The controller knows the UR5 of example-robot-data. This plant differs from it
as a real arm differs from its URDF:

* every link's mass and inertia 15 % above the URDF's;
* rotor inertia reflected through the gearboxes (armature): 0.4 kg·m² on the
  three large joints, 0.1 kg·m² on the wrist;
* viscous damping 1 N·m·s/rad and dry friction (friction loss) 0.5 N·m on every joint;
* its own joint names, joint1 … joint6, so that a run needs ``--joint-map``;
* its own time step (0.1 ms) and integrator (``implicitfast``).

    python demos/make_mujoco_plant.py [--out FILE]
    MAP=shoulder_pan_joint=joint1,shoulder_lift_joint=joint2,elbow_joint=joint3
    MAP=$MAP,wrist_1_joint=joint4,wrist_2_joint=joint5,wrist_3_joint=joint6
    python -m framework track --robot ur5 --plant-model urdf/ur5_mujoco_plant.xml --joint-map $MAP
"""

from __future__ import annotations

import argparse
import re
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from framework.plants.mujoco import dynamics_only_urdf, set_inertias
from framework.robots import load_example_robot

OUT = Path(__file__).resolve().parents[1] / "urdf" / "ur5_mujoco_plant.xml"
ARMATURE = [0.4, 0.4, 0.4, 0.1, 0.1, 0.1]  # [kg·m²]
DAMPING, FRICTION_LOSS, INERTIA_SCALE = 1.0, 0.5, 1.15  # [N·m·s/rad], [N·m], [-]


def main(out: Path = OUT) -> None:
    robot = load_example_robot("ur5")
    heavier = robot.with_scaled_inertias(np.full(robot.model.njoints - 1, INERTIA_SCALE))
    model = mujoco.MjModel.from_xml_string(dynamics_only_urdf(robot.source.urdf, {}))
    set_inertias(model, heavier)
    model.dof_armature[:] = ARMATURE
    model.dof_damping[:] = DAMPING
    model.dof_frictionloss[:] = FRICTION_LOSS
    model.opt.timestep = 1e-4  # [s]: divides 1 kHz and 10 kHz control periods
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # MuJoCo's choice for damped joints
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "plant.xml"
        mujoco.mj_saveLastXML(str(path), model)
        text = path.read_text()
    for i, name in enumerate(robot.dof_names, start=1):
        text = re.sub(rf'name="{name}"', f'name="joint{i}"', text)
    out.write_text(f"<!-- Written by demos/make_mujoco_plant.py from the UR5 of example-robot-data: links 15 % "
                   f"heavier, armature {ARMATURE} kg m2, damping {DAMPING} N m s/rad, friction loss "
                   f"{FRICTION_LOSS} N m, joints renamed joint1..joint6. -->\n" + text)
    print(f"wrote {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="where to write it (default: %(default)s)")
    main(parser.parse_args().out)
