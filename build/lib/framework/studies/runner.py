"""Run several independent simulations, on all cores, under one progress bar.

A run with a monitor (a live viewer) runs in this process, because its
viewer connection lives here; the other runs go to worker processes
meanwhile.
"""

from __future__ import annotations

import json
import os
import queue as queue_module
from pathlib import Path
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import multiprocessing

import numpy as np

from ..config import Config
from ..exceptions import InputError
from ..scenario import Scenario
from ..log import SimulationLog


@dataclass(frozen=True)
class Job:
    """One run: a label, the config it comes from, and the blocks to use."""

    label: str
    config: Config
    controller: str
    observer: str


ScenarioFactory = Callable[[Config], Scenario]
#: Called every control tick with (t [s], q, q_desired); see ``simulate``.
Monitor = Callable[[float, np.ndarray, np.ndarray], None]


def _ticks(config: Config) -> int:
    return int(config.simulation.duration / config.simulation.control_period + 1e-9) + 1


def _run_in_worker(job: Job, factory: ScenarioFactory, progress_queue, summarise=None):
    log = factory(job.config).run(job.controller, job.observer, progress=progress_queue.put)
    return summarise(log) if summarise is not None else log


def run_jobs(jobs: Sequence[Job], factory: ScenarioFactory = Scenario.from_config,
             workers: int | None = None, show_progress: bool = True,
             description: str = "simulating", monitors: Mapping[str, Monitor] | None = None,
             summarise: Callable[[SimulationLog], object] | None = None) -> dict[str, SimulationLog]:
    """Run every job and return label → log, in the order of ``jobs``.

    Args:
        jobs: The runs.
        factory: Builds a scenario from a config (in the worker process).
        workers: Processes to use, this one included (default: the number of
            cores, at most len(jobs)).
        show_progress: Draw a tqdm bar over all ticks of all runs.
        description: The bar's label.
        monitors: Label → per-tick monitor. These runs run in this process,
            one after the other, while the others run in ``workers − 1``
            worker processes (at least one).
        summarise: If given, applied to each log where it was run (a
            picklable function): the result maps labels to what it returns,
            and no log crosses a process boundary or stays in memory (many runs).
    """
    from tqdm import tqdm

    monitors = dict(monitors or {})
    unknown = set(monitors) - {job.label for job in jobs}
    if unknown:
        raise InputError(f"monitors given for runs that are not jobs: {sorted(unknown)}")
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    total = sum(_ticks(job.config) for job in jobs)
    bar = tqdm(total=total, desc=description, unit="tick", unit_scale=True, disable=not show_progress,
               leave=False, mininterval=0.5)
    here = [job for job in jobs if job.label in monitors]
    pooled = [job for job in jobs if job.label not in monitors]
    results: dict[str, SimulationLog] = {}

    def run_here(job: Job, progress: Callable[[int], None]) -> None:
        log = factory(job.config).run(job.controller, job.observer, progress=progress,
                                      monitor=monitors.get(job.label))
        results[job.label] = summarise(log) if summarise is not None else log

    if workers == 1 or not pooled:
        for job in here + pooled:
            run_here(job, bar.update)
        bar.close()
        return {job.label: results[job.label] for job in jobs}
    pool_size = max(1, min(workers - len(here) if here else workers, len(pooled)))
    context = multiprocessing.get_context("fork")
    with context.Manager() as manager:
        progress_queue = manager.Queue()

        def drain() -> None:
            while True:
                try:
                    bar.update(progress_queue.get_nowait())
                except queue_module.Empty:
                    return

        with ProcessPoolExecutor(max_workers=pool_size, mp_context=context) as pool:
            futures = {job.label: pool.submit(_run_in_worker, job, factory, progress_queue, summarise)
                       for job in pooled}
            for job in here:
                run_here(job, lambda ticks: (bar.update(ticks), drain()))
            while not all(f.done() for f in futures.values()):
                try:
                    bar.update(progress_queue.get(timeout=0.2))
                except queue_module.Empty:
                    pass
            results.update({label: future.result() for label, future in futures.items()})
    bar.close()
    return {job.label: results[job.label] for job in jobs}


def diverged_runs(logs: dict[str, SimulationLog]) -> dict[str, str]:
    """Label → divergence message of every run that diverged."""
    return {label: str(log.diverged) for label, log in logs.items() if log.diverged}


def engines_used(logs: dict[str, SimulationLog]) -> dict[str, str]:
    """Label → the engine that ran it ("kernels", or which blocks ran in Python)."""
    return {label: log.meta["engine"]
            for label, log in logs.items()}


def write_results(out: Path, metrics: dict, logs: dict[str, SimulationLog]) -> None:
    """Write ``metrics.json`` and one ``LABEL.npz`` time series per run into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    for label, log in logs.items():
        log.save_npz(out / f"{label}.npz")
