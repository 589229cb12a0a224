"""How much the ONN helps as a function of Γ (s = ė + Γ e), which the paper leaves open.

Runs the proposed controller with the TOSM observer on the paper config for
each Γ, plus CTC once as the baseline, and writes ``gamma_sweep.json``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..config import load_config
from ..json_files import write_json
from ..metrics import tracking_metrics
from .reproduce import PAPER_CONFIG
from .runner import Job, run_jobs


def gamma_sweep(out: Path, gammas: Sequence[float], config_path: Path = PAPER_CONFIG,
                workers: int | None = None) -> list[dict]:
    """Tracking RMS per joint of CTC and of the proposed controller for each Γ [1/s]."""
    config = load_config(config_path)
    jobs = [Job("ctc", config, "ctc", "tosm")]
    for gamma in gammas:
        varied = dataclasses.replace(config, onn=dataclasses.replace(config.onn, sliding_gain=float(gamma)))
        jobs.append(Job(f"gamma={gamma:g}", varied, "proposed", "tosm"))
    logs = run_jobs(jobs, workers=workers, description="gamma sweep")
    start = config.simulation.metrics_start
    ctc = tracking_metrics(logs["ctc"], start)["rms"]
    rows: list[dict[str, Any]] = [{"gamma": None, "controller": "ctc", "rms": ctc, "ratio_to_ctc": [1.0] * len(ctc),
             "diverged": logs["ctc"].diverged is not None}]
    for gamma in gammas:
        log = logs[f"gamma={gamma:g}"]
        rms = tracking_metrics(log, start)["rms"]
        rows.append({"gamma": float(gamma), "controller": "proposed", "rms": rms,
                     "ratio_to_ctc": [p / c for p, c in zip(rms, ctc)], "diverged": log.diverged is not None})
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "gamma_sweep.json", rows)
    return rows
