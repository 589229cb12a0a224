"""Track a named robot with the defaults, CTC against the proposed controller, through the Python API.

    python demos/track_robot.py [NAME] [--duration S]

NAME is a robot's name (default ``ur5``, an example-robot-data arm;
``python -m framework list-robots`` lists them), a URDF or MJCF path, or a
config file. The defaults derive the reference, the uncertainty and the
gains from the description (README "Any fixed-base robot").
"""

import argparse
import sys

import numpy as np

import framework

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("robot", nargs="?", default="ur5", help="a robot's name, a URDF or MJCF path, or a config file")
parser.add_argument("--duration", type=float, default=5.0, help="run length [s]")
args = parser.parse_args()

try:  # a bad name or robot description is a FrameworkError that says what is wrong
    config = framework.robot_config(args.robot, duration=args.duration)
    scenario = framework.Scenario.from_config(config)  # the robot loaded once, for both runs
except framework.FrameworkError as error:
    print(f"error: {error}", file=sys.stderr)
    raise SystemExit(error.exit_code) from None
print(f"{config.name}: {scenario.true_model.nv} joints {list(scenario.true_model.dof_names)}")

rms = {}
for controller in ("ctc", "proposed"):
    log = framework.run(scenario, controller, "tosm")  # the observer sees positions only
    if log.diverged:
        raise SystemExit(f"{controller}: {log.diverged}")
    rms[controller] = np.array(framework.tracking_metrics(log)["rms"])
    print(f"{controller:>9} + TOSM tracking RMS [rad]: {np.array2string(rms[controller], precision=4)}"
          f"  (on the {log.meta['plant']} plant)")
print(f"proposed / CTC per joint: {np.array2string(rms['proposed'] / rms['ctc'], precision=2)}")
