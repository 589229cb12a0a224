"""Watch one run of the proposed controller live in meshcat, through the Python API.

    python demos/watch_live.py [--robot NAME] [--duration S] [--realtime-factor X] [--html FILE]

Prints the URL to open, then simulates at wall-clock pace (the robot, the
translucent ghost at the reference, and the two end-effector paths), and
can write a standalone HTML replay. Without --robot it uses the paper's arm.
"""

import argparse
import sys

import framework
from framework.studies.reproduce import PAPER_CONFIG
from framework.viz import ViewerSession

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--robot", help="a robot's name, a URDF or MJCF path, or a config file (default: the paper's arm)")
parser.add_argument("--duration", type=float, default=10.0, help="run length [s]")
parser.add_argument("--realtime-factor", type=float, default=1.0, help="0: as fast as possible")
parser.add_argument("--html", help="also write a standalone HTML replay here")
args = parser.parse_args()

config = framework.robot_config(args.robot or PAPER_CONFIG, duration=args.duration)
scenario = framework.Scenario.from_config(config)

# The viewer starts (and fails, if it must) before anything is simulated.
with ViewerSession(scenario.true_model, realtime_factor=args.realtime_factor, html=args.html,
                   title=f"{config.name}: proposed + TOSM") as session:
    if sys.stdin.isatty():
        input("open the URL above, then press Enter to start ")
    log = framework.run(scenario, "proposed", "tosm", monitor=session.monitor)

print("tracking RMS [rad]:", framework.tracking_metrics(log)["rms"])
