"""The paper's simulation (section VI): CTC vs the proposed controller, TOSM vs SOSM.

Four runs on ``robots/paper_2dof.toml``: {CTC, proposed} × {TOSM, SOSM}.
Tracking metrics compare the controllers under the TOSM observer (Fig. 5);
velocity metrics compare the observers under the proposed controller
(Fig. 4), the loop the paper proposes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..config import Config, as_dict, load_config
from ..exceptions import InputError
from ..metrics import tracking_metrics, velocity_metrics, window_start
from ..plots import decimate, tracking_error_figure, velocity_error_figure, velocity_figure
from ..resources import ROBOTS_DIR
from .runner import (
    Job,
    Monitor,
    blocks_used,
    diverged_runs,
    draw_figures,
    limits_left,
    limits_of,
    mark_interrupted,
    run_jobs,
    write_results,
)

PAPER_CONFIG = ROBOTS_DIR / "paper_2dof.toml"

#: The run a monitor (live viewer) watches: the paper's proposed loop.
LIVE_RUN = "proposed_tosm"

#: Figures draw every this-many-th tick (10 kHz logs are too dense to draw).
FIGURE_DECIMATION = 20


def settings_of(config: Config) -> dict:
    """Every value of a config, JSON-ready."""
    return as_dict(config)


def reproduce(out: Path, config_path: Path = PAPER_CONFIG, *, duration: float | None = None,
              workers: int | None = None, show_progress: bool = True,
              monitor: Monitor | None = None, series: str = "decimated") -> dict:
    """Run the reproduction, write metrics, figures and time series into ``out``.

    Args:
        out: Output directory (created).
        config_path: The paper config.
        duration: Override of ``simulation.duration`` [s] (for quick checks).
        workers: Processes (default: all cores).
        show_progress: Draw a progress bar.
        monitor: Per-tick hook of the run :data:`LIVE_RUN` (the proposed
            controller with the TOSM observer), which then runs in this
            process; the other three run in workers meanwhile.
        series: Which rows of the time series to write (``write_results``).

    A Ctrl-C ends the runs where they are: what they finished is written,
    ``metrics["interrupted"]`` set.

    Returns:
        The metrics dictionary written to ``out/metrics.json``.
    """
    config = load_config(config_path)
    if duration is not None:
        if not duration > 0:
            raise InputError(f"--duration must be positive [s], got {duration}")
        config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=duration))
    jobs = [Job(f"{c}_{o}", config, c, o) for c in ("ctc", "proposed") for o in ("tosm", "sosm")]
    logs = run_jobs(jobs, workers=workers, show_progress=show_progress, description="reproduce",
                    monitors={LIVE_RUN: monitor} if monitor is not None else None, keep_interrupted=True)
    start = config.simulation.metrics_start
    runs = {"ctc": "ctc_tosm", "proposed": "proposed_tosm", "ctc_sosm": "ctc_sosm", "proposed_sosm": "proposed_sosm"}
    metrics = {
        "tracking": {key: tracking_metrics(logs[label], start) for key, label in runs.items() if label in logs},
        "velocity": {o: velocity_metrics(logs[f"proposed_{o}"], start) for o in ("tosm", "sosm")
                     if f"proposed_{o}" in logs},
        "joints": list(next(iter(logs.values())).joint_names) if logs else [],
        "metrics_from_s": window_start(start, config.simulation.duration),
        "diverged": diverged_runs(logs),
        "limits": limits_of(logs),
        "limits_left": limits_left(logs),
        "blocks": blocks_used(logs),
        "settings": settings_of(config),
    }
    mark_interrupted(metrics, logs, [job.label for job in jobs])
    write_results(out, metrics, logs, series)
    light = {label: decimate(log, FIGURE_DECIMATION) for label, log in logs.items()}
    figures: list = []
    if {"proposed_tosm", "proposed_sosm"} <= set(light):
        observers = {"TOSM": light["proposed_tosm"], "SOSM": light["proposed_sosm"]}
        figures += [(velocity_figure, (light["proposed_tosm"], observers, out / "velocity.png"), out / "velocity.png"),
                    (velocity_error_figure, (observers, out / "velocity_error.png"), out / "velocity_error.png")]
    if {"ctc_tosm", "proposed_tosm"} <= set(light):
        controllers = {"CTC": light["ctc_tosm"], "proposed (CTC + ONN)": light["proposed_tosm"]}
        figures.append((tracking_error_figure, (controllers, out / "tracking_error.png"), out / "tracking_error.png"))
    metrics["figures_left_out"] = [path.name for path in draw_figures(figures)]  # (after a stop, past its budget)
    return metrics
