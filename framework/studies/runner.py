"""Run several independent simulations, on all cores, under one progress bar."""

from __future__ import annotations

import json
import os
import queue as queue_module
from pathlib import Path
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import multiprocessing

from ..config import Config
from ..scenario import Scenario
from ..simulation import SimulationLog


@dataclass(frozen=True)
class Job:
    """One run: a label, the config it comes from, and the blocks to use."""

    label: str
    config: Config
    controller: str
    observer: str


ScenarioFactory = Callable[[Config], Scenario]


def _ticks(config: Config) -> int:
    return int(config.simulation.duration / config.simulation.control_period + 1e-9) + 1


def _run_in_worker(job: Job, factory: ScenarioFactory, progress_queue) -> SimulationLog:
    scenario = factory(job.config)
    return scenario.run(job.controller, job.observer, progress=progress_queue.put)


def run_jobs(jobs: Sequence[Job], factory: ScenarioFactory = Scenario.from_config,
             workers: int | None = None, show_progress: bool = True,
             description: str = "simulating") -> dict[str, SimulationLog]:
    """Run every job and return label → log, in the order of ``jobs``.

    Args:
        jobs: The runs.
        factory: Builds a scenario from a config (in the worker process).
        workers: Processes to use (default: the number of cores, at most len(jobs)).
        show_progress: Draw a tqdm bar over all ticks of all runs.
        description: The bar's label.
    """
    from tqdm import tqdm

    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    total = sum(_ticks(job.config) for job in jobs)
    bar = tqdm(total=total, desc=description, unit="tick", unit_scale=True, disable=not show_progress,
               leave=False, mininterval=0.5)
    results: dict[str, SimulationLog] = {}
    if workers == 1:
        for job in jobs:
            results[job.label] = factory(job.config).run(job.controller, job.observer, progress=bar.update)
        bar.close()
        return results
    context = multiprocessing.get_context("fork")
    with context.Manager() as manager:
        progress_queue = manager.Queue()
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures = {job.label: pool.submit(_run_in_worker, job, factory, progress_queue) for job in jobs}
            while not all(f.done() for f in futures.values()):
                try:
                    bar.update(progress_queue.get(timeout=0.2))
                except queue_module.Empty:
                    pass
            results = {label: future.result() for label, future in futures.items()}
    bar.close()
    return results


def diverged_runs(logs: dict[str, SimulationLog]) -> dict[str, str]:
    """Label → divergence message of every run that diverged."""
    return {label: str(log.diverged) for label, log in logs.items() if log.diverged}


def write_results(out: Path, metrics: dict, logs: dict[str, SimulationLog]) -> None:
    """Write ``metrics.json`` and one ``LABEL.npz`` time series per run into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    for label, log in logs.items():
        log.save_npz(out / f"{label}.npz")
