"""Do the n-DOF defaults work? CTC against the proposed controller on every arm.

For each robot (default: all that ``list-robots`` shows), a run of CTC and
one of the proposed controller with the TOSM observer under the default
uncertainty; the ratio of their RMS errors per joint (below 1: the ONN
helps) goes to ``check_defaults.json``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..metrics import tracking_metrics
from .runner import Job, run_jobs
from .track import config_for, with_overrides


def check_defaults(robots: Sequence[str], out: Path, duration: float = 5.0, workers: int | None = None,
                   show_progress: bool = True) -> list[dict]:
    """One row per robot: CTC's RMS per joint, proposed / CTC per joint, the worst ratio."""
    configs = {robot: with_overrides(config_for(robot=robot), duration) for robot in robots}
    jobs = [Job(f"{robot}|{c}", config, c, "tosm") for robot, config in configs.items() for c in ("ctc", "proposed")]
    logs = run_jobs(jobs, workers=workers, show_progress=show_progress, description="check defaults")
    rows = []
    for robot, config in configs.items():
        start = config.simulation.metrics_start
        ctc = np.array(tracking_metrics(logs[f"{robot}|ctc"], start)["rms"])
        proposed = np.array(tracking_metrics(logs[f"{robot}|proposed"], start)["rms"])
        ratio = proposed / ctc
        rows.append({"robot": robot, "joints": list(logs[f"{robot}|ctc"].joint_names), "ctc_rms": ctc.tolist(),
                     "proposed_rms": proposed.tolist(), "ratio": ratio.tolist(), "worst_ratio": float(ratio.max()),
                     "diverged": [label for label in (f"{robot}|ctc", f"{robot}|proposed") if logs[label].diverged]})
    out.mkdir(parents=True, exist_ok=True)
    (out / "check_defaults.json").write_text(json.dumps(rows, indent=2) + "\n")
    return rows
