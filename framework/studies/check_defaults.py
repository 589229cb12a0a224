"""Do the n-DOF defaults work? CTC against the proposed controller on every arm.

For each robot (default: all that ``list-robots`` shows), a run of CTC and
one of the proposed controller with the TOSM observer under the default
uncertainty; the ratio of their RMS errors per joint (below 1: the ONN
helps) goes to ``check_defaults.json``.

``mismatch="realistic"`` runs every arm against what a URDF leaves out and a
real arm has (``REALISTIC``): armature 0.1 kg·m² (0.1 kg on prismatic joints),
damping 1 N·m·s/rad and dry friction 1 N·m on every joint, at 1 kHz with a
2¹⁶ count-per-turn encoder and quarter-count noise; each row then also has
the worst joint's velocity-estimation error for both controllers, and the
median joint's beside the finite-difference observer's (run as well).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..json_files import write_json
from ..metrics import tracking_metrics, velocity_metrics
from ..registry import CONTROLLERS as REGISTERED
from .runner import Job, run_jobs
from .track import config_for, with_overrides, with_plant

MISMATCHES = ("none", "realistic")
#: What it compares: the commands' default controllers, CTC and the proposed one (framework/registry.py).
CONTROLLERS = REGISTERED.defaults()
#: The realistic mismatch's plant terms and sensing (module docstring).
REALISTIC = {"armature": 0.1, "damping": 1.0, "dry_friction": 1.0, "rate_hz": 1000.0, "counts": 2 ** 16}


def realistic(config: Config) -> Config:
    """``config`` with the realistic mismatch: the plant's terms, 1 kHz, a 2¹⁶-count encoder with noise."""
    config = with_overrides(config, rate_hz=REALISTIC["rate_hz"], counts_per_revolution=int(REALISTIC["counts"]),
                            noise=0.25 * 2 * math.pi / REALISTIC["counts"])
    terms: dict[str, Any] = {key: REALISTIC[key] for key in ("armature", "damping", "dry_friction")}
    return dataclasses.replace(config, uncertainty=dataclasses.replace(config.uncertainty, **terms))


def check_defaults(robots: Sequence[str], out: Path, duration: float = 5.0, workers: int | None = None,
                   show_progress: bool = True, mismatch: str = "none",
                   plant: tuple[str | None, str | None, str | None] = (None, None, None)) -> list[dict]:
    """One row per robot: CTC's RMS per joint, proposed / CTC per joint, the worst ratio, the velocity errors.
    ``plant``: the command line's (--plant, --plant-model, --joint-map), applied to every robot's config."""
    if mismatch not in MISMATCHES:
        raise ValueError(f"mismatch {mismatch!r} is not one of {MISMATCHES}")
    configs = {robot: with_plant(with_overrides(config_for(robot=robot), duration), *plant) for robot in robots}
    if mismatch == "realistic":
        configs = {robot: realistic(config) for robot, config in configs.items()}
    jobs = [Job(f"{robot}|{c}", config, c, "tosm") for robot, config in configs.items() for c in CONTROLLERS]
    if mismatch == "realistic":  # the finite difference, the baseline of the velocity estimate's target
        jobs += [Job(f"{robot}|{c}|fd", config, c, "fd") for robot, config in configs.items() for c in CONTROLLERS]
    logs = run_jobs(jobs, workers=workers, show_progress=show_progress, description="check defaults")
    rows = []
    for robot, config in configs.items():
        start = config.simulation.metrics_start
        ctc = np.array(tracking_metrics(logs[f"{robot}|ctc"], start)["rms"])
        proposed = np.array(tracking_metrics(logs[f"{robot}|proposed"], start)["rms"])
        ratio = proposed / ctc
        velocity = {c: velocity_metrics(logs[f"{robot}|{c}"], start)["rms"] for c in CONTROLLERS}
        rows.append({"robot": robot, "joints": list(logs[f"{robot}|ctc"].joint_names), "ctc_rms": ctc.tolist(),
                     "proposed_rms": proposed.tolist(), "ratio": ratio.tolist(),
                     "worst_ratio": float(np.nanmax(ratio)) if np.all(np.isfinite(ratio)) else math.inf,
                     "median_ratio": float(np.median(ratio)),
                     "velocity_rms": velocity, "worst_velocity_rms": {c: float(np.max(v)) for c, v in velocity.items()},
                     "diverged": [label for label in logs if label.startswith(f"{robot}|") and logs[label].diverged]})
        if mismatch == "realistic":
            fd = {c: velocity_metrics(logs[f"{robot}|{c}|fd"], start)["rms"] for c in CONTROLLERS}
            rows[-1]["fd_velocity_rms"] = fd
            rows[-1]["median_velocity_rms"] = {c: float(np.median(v)) for c, v in velocity.items()}
            rows[-1]["fd_median_velocity_rms"] = {c: float(np.median(v)) for c, v in fd.items()}
    out.mkdir(parents=True, exist_ok=True)
    name = "check_defaults.json" if mismatch == "none" else f"check_defaults_{mismatch}.json"
    write_json(out / name, {"mismatch": mismatch, "rows": rows} if mismatch != "none" else rows)
    return rows
