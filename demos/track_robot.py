"""Track a named robot with the defaults, CTC against the proposed controller, through the Python API.

    python demos/track_robot.py [NAME] [--duration S]

NAME is an example-robot-data arm (default ``ur5``; ``python -m framework
list-robots`` lists them). The defaults derive the reference, the
uncertainty and the gains from the URDF (README "Any fixed-base robot").
"""

import argparse
import dataclasses
import sys

import numpy as np

from framework.exceptions import FrameworkError
from framework.metrics import tracking_metrics
from framework.scenario import Scenario
from framework.simulation import run_scenario
from framework.studies.track import config_for

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("robot", nargs="?", default="ur5", help="example-robot-data name")
parser.add_argument("--duration", type=float, default=5.0, help="run length [s]")
args = parser.parse_args()

try:  # a bad name or robot description is a FrameworkError that says what is wrong
    config = config_for(robot=args.robot)
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=args.duration))
    scenario = Scenario.from_config(config)
except FrameworkError as error:
    print(f"error: {error}", file=sys.stderr)
    raise SystemExit(error.exit_code) from None
print(f"{config.name}: {scenario.true_model.nv} joints {list(scenario.true_model.dof_names)}")

rms = {}
for controller in ("ctc", "proposed"):
    log = run_scenario(scenario, controller, "tosm")  # the observer sees positions only
    if log.diverged:
        raise SystemExit(f"{controller}: {log.diverged}")
    rms[controller] = np.array(tracking_metrics(log, config.simulation.metrics_start)["rms"])
    print(f"{controller:>9} + TOSM tracking RMS [rad]: {np.array2string(rms[controller], precision=4)}"
          f"  (on the {log.meta['plant']} plant)")
print(f"proposed / CTC per joint: {np.array2string(rms['proposed'] / rms['ctc'], precision=2)}")
