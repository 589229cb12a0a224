"""Watch one run of the proposed controller live in meshcat, through the Python API.

    python demos/watch_live.py [--robot NAME] [--duration S] [--realtime-factor X] [--html FILE]

Prints the URL to open, then simulates at wall-clock pace (the robot, the
translucent ghost at the reference, and the two end-effector paths), and
can write a standalone HTML replay. Without --robot it uses the paper's arm.
"""

import argparse
import dataclasses
import sys

from framework.config import load_config
from framework.metrics import tracking_metrics
from framework.scenario import Scenario
from framework.simulation import run_scenario
from framework.studies.reproduce import PAPER_CONFIG
from framework.studies.track import config_for
from framework.viz import ViewerSession

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--robot", help="example-robot-data name (default: the paper's 2-DOF arm)")
parser.add_argument("--duration", type=float, default=10.0, help="run length [s]")
parser.add_argument("--realtime-factor", type=float, default=1.0, help="0: as fast as possible")
parser.add_argument("--html", help="also write a standalone HTML replay here")
args = parser.parse_args()

config = config_for(robot=args.robot) if args.robot else load_config(PAPER_CONFIG)
config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=args.duration))
scenario = Scenario.from_config(config)

# The viewer starts (and fails, if it must) before anything is simulated.
with ViewerSession(scenario.true_model, realtime_factor=args.realtime_factor, html=args.html,
                   title=f"{config.name}: proposed + TOSM") as session:
    if sys.stdin.isatty():
        input("open the URL above, then press Enter to start ")
    log = run_scenario(scenario, "proposed", "tosm", monitor=session.monitor)

print("tracking RMS [rad]:", tracking_metrics(log, min(1.0, args.duration / 2))["rms"])
