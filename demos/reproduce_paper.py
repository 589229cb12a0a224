"""Reproduce the paper's simulation through the Python API and print the key numbers.

    python demos/reproduce_paper.py [OUT_DIR] [--duration S]

Without --duration, the paper's 20 s (robots/paper_2dof.toml).
"""

import argparse
from pathlib import Path

from framework.studies.reproduce import reproduce

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("out", nargs="?", default="results/reproduce", help="output directory")
parser.add_argument("--duration", type=float, help="run length [s] (default: the config's)")
args = parser.parse_args()

out = Path(args.out)
metrics = reproduce(out, duration=args.duration)
for run in ("ctc", "proposed"):
    print(f"{run:>9} tracking RMS [rad]: {metrics['tracking'][run]['rms']}")
for observer in ("tosm", "sosm"):
    v = metrics["velocity"][observer]
    print(f"{observer:>9} velocity RMS [rad/s]: {v['rms']}, chattering: {v['chattering']}")
print(f"figures and time series in {out}/")
