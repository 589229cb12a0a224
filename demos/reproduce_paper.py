"""Reproduce the paper's simulation through the Python API and print the key numbers.

    python demos/reproduce_paper.py [OUT_DIR]
"""

import sys
from pathlib import Path

from framework.studies.reproduce import reproduce

out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/reproduce")
metrics = reproduce(out)
for run in ("ctc", "proposed"):
    print(f"{run:>9} tracking RMS [rad]: {metrics['tracking'][run]['rms']}")
for observer in ("tosm", "sosm"):
    v = metrics["velocity"][observer]
    print(f"{observer:>9} velocity RMS [rad/s]: {v['rms']}, chattering: {v['chattering']}")
print(f"figures and time series in {out}/")
