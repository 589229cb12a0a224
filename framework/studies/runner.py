"""Run several independent simulations, on all cores, under one progress bar.

A run with a monitor (a live viewer) runs in this process, because its
viewer connection lives here; the other runs go to worker processes
meanwhile.
"""

from __future__ import annotations

import contextlib
import mmap
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import endings
from ..config import Config
from ..exceptions import InputError
from ..json_files import write_json
from ..log import SimulationLog
from ..scenario import Scenario
from ..simulation import preflight, run_scenario


@dataclass(frozen=True)
class Job:
    """One run: a label, the config it comes from, and the blocks to use."""

    label: str
    config: Config
    controller: str
    observer: str


#: Called every control tick with (t [s], q, q_desired); see ``simulate``.
Monitor = Callable[[float, np.ndarray, np.ndarray], None]


def _ticks(config: Config) -> int:
    return int(config.simulation.duration / config.simulation.control_period + 1e-9) + 1


#: The ticks each pooled job has run, in memory shared with the worker processes (set by _start_worker): a
#: worker adds to its job's slot and the parent reads the sum. No lock, pipe or thread is involved, so a signal
#: that ends a run at any point leaves nothing half done, and nothing the worker must flush before it exits.
_progress_counts: Any = None


class NotStarted:
    """What a worker returns for a job that a stopping signal reached before its first tick."""


#: The scenarios the parent built, one per distinct config, as the forked workers inherit them (set by
#: _start_worker): a job names its scenario by index, and no worker loads a robot or builds a block again.
_scenarios: Sequence[Scenario] = ()


def _start_worker(counts: Any, scenarios: Sequence[Scenario]) -> None:
    """A worker dies with the command that started it, and records the stopping signals between runs
    (framework/endings.py). Its arguments come through the fork, not a pickle."""
    global _progress_counts, _scenarios
    _progress_counts, _scenarios = counts, scenarios
    endings.die_with_parent()
    endings.worker_signals()


def _counter(slot: int) -> Callable[[int], None]:
    def add(ticks: int) -> None:
        _progress_counts[slot] += ticks

    return add


def _run_in_worker(job: Job, scenario: int, summarise: Callable[[SimulationLog], object] | None,
                   slot: int) -> object:
    """One job, on the parent's scenario number ``scenario``; a stopping signal during its run (its group's, or
    forwarded by the parent) ends the run there and returns the finished part; one before its first tick
    returns :class:`NotStarted`."""
    try:
        with endings.interruptible_run():
            log = run_scenario(_scenarios[scenario], job.controller, job.observer, progress=_counter(slot),
                               interruptible=True)
    except KeyboardInterrupt:  # before the loop's first tick (the loop itself returns the ticks it finished)
        return NotStarted()
    return summarise(log) if summarise is not None else log


#: How long a stopped command waits for its workers' finished parts [s] (docs/errors.md: every ending in 3 s).
STOP_WAIT = 1.5
#: How often the parent looks at its workers and at the signals while it waits [s].
POLL = 0.1


def _stop_workers(pool: ProcessPoolExecutor, futures: Mapping[str, Any]) -> None:
    """Stop every run where it is: drop the jobs not started, forward the stop to the workers (a signal to the
    parent alone does not reach them), wait for their finished parts, then end the workers with SIGKILL (a
    worker records the stopping signals, and one that has sent its part has nothing left to do)."""
    for future in futures.values():
        future.cancel()
    processes = list(getattr(pool, "_processes", {}).values())
    for process in processes:
        with contextlib.suppress(OSError):
            os.kill(process.pid, signal.SIGINT)
    wait(list(futures.values()), timeout=STOP_WAIT)
    for process in processes:  # their parts are in (or late): an exiting interpreter's teardown is not waited for
        with contextlib.suppress(OSError):
            process.kill()


def _shielded(progress: Callable[[int], None]) -> Callable[[int], None]:
    """``progress`` for a run in this process: the progress bar's locks are never cut by a signal; the signal
    then ends the run right after (the loop calls this between ticks)."""

    def call(ticks: int) -> None:
        with endings.deferred():
            progress(ticks)
        endings.check()

    return call


#: A stopped command's figures are drawn while this much of the ending's budget is left [s]: the exit after them.
EXIT_RESERVE = 0.4


def draw_figures(figures: Sequence[tuple[Callable[..., None], tuple, Path]]) -> list[Path]:
    """Draw each figure (a function, its arguments, the file it writes); returns the files left out.

    Normally one after the other, here. After a stopping signal, each in a process of its own (forked: the logs
    are shared, not copied), at once, for what is left of the ending's budget (``endings.time_left``): a figure
    not drawn by then is left out, its file removed rather than left half written."""
    if not endings.stop_requested():
        for draw, args, _ in figures:
            draw(*args)
        return []
    children: dict[int, Path] = {}
    for draw, args, path in figures:
        pid = os.fork()
        if pid == 0:  # pragma: no cover (a child process)
            code = 1
            try:
                endings.die_with_parent()
                draw(*args)
                code = 0
            finally:
                os._exit(code)
        children[pid] = path
    left_out = []
    deadline = time.monotonic() + endings.time_left() - EXIT_RESERVE
    while children and time.monotonic() < deadline:
        for pid in list(children):
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                if status != 0:
                    left_out.append(children[pid])
                del children[pid]
        time.sleep(0.02)
    for pid, path in children.items():
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        path.unlink(missing_ok=True)
        left_out.append(path)
    return left_out


def interrupted_runs(logs: Mapping[str, SimulationLog]) -> list[str]:
    """The labels of the runs a Ctrl-C cut short."""
    return [label for label, log in logs.items() if getattr(log, "meta", {}).get("interrupted")]


def run_jobs(jobs: Sequence[Job], scenarios: Sequence[Scenario] = (),
             workers: int | None = None, show_progress: bool = True,
             description: str = "simulating", monitors: Mapping[str, Monitor] | None = None,
             summarise: Callable[[SimulationLog], object] | None = None,
             keep_interrupted: bool = False) -> dict[str, Any]:
    """Run every job and return label → log, in the order of ``jobs``.

    A stopping signal (framework/endings.py) stops every run at the tick it
    is in (in this process and in the workers) and drops the jobs not
    started. With ``keep_interrupted`` the finished part of each started
    run comes back, its log marked ``meta["interrupted"]`` (the jobs not
    started, or stopped before their first tick, are missing from the
    result), and from then on a signal waits for the caller to write them
    (``endings.hold``); otherwise :class:`endings.Stopped` propagates once
    the workers have stopped.

    Args:
        jobs: The runs.
        scenarios: Scenarios already built (``Scenario.from_config``), used for the jobs whose config is
            theirs; the others' are built here, once per distinct config, before any run starts. Every run,
            here or in a worker, runs on these (a worker inherits them through the fork).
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
    built = list(scenarios)
    index: dict[str, int] = {}  # job label → its scenario in ``built``
    with endings.raising():
        for job in jobs:
            found = next((i for i, scenario in enumerate(built) if scenario.config == job.config), None)
            if found is None:
                built.append(Scenario.from_config(job.config))
                found = len(built) - 1
            index[job.label] = found
        for i, scenario in enumerate(built):  # each scenario's runs checked here, before any of them starts
            runs = list(dict.fromkeys((j.controller, j.observer) for j in jobs if index[j.label] == i))
            if runs:
                preflight(scenario, runs)
    if keep_interrupted:  # the caller writes what the runs finish: outside a run, a signal waits for that
        endings.hold()
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    total = sum(_ticks(job.config) for job in jobs)
    bar = tqdm(total=total, desc=description, unit="tick", unit_scale=True, disable=not show_progress,
               leave=False, mininterval=0.5)
    here = [job for job in jobs if job.label in monitors]
    pooled = [job for job in jobs if job.label not in monitors]
    results: dict[str, Any] = {}

    def run_here(job: Job, progress: Callable[[int], None]) -> None:
        try:
            with endings.raising():
                log = run_scenario(built[index[job.label]], job.controller, job.observer, progress=progress,
                                   monitor=monitors.get(job.label), interruptible=True)
        except KeyboardInterrupt:  # stopped before its first tick
            return
        except BaseException:
            bar.close()  # an error message then starts on a line of its own, not on the bar's
            raise
        results[job.label] = summarise(log) if summarise is not None else log

    def finished() -> dict[str, SimulationLog]:
        bar.close()
        complete = len(results) == len(jobs) and not interrupted_runs(results)
        if not complete and not keep_interrupted:
            raise endings.Stopped(endings.received or signal.SIGINT)
        return {job.label: results[job.label] for job in jobs if job.label in results}

    if workers == 1 or not pooled:
        for job in here + pooled:
            if endings.stop_requested():  # the others are not started
                break
            run_here(job, _shielded(bar.update))
        return finished()
    pool_size = max(1, min(workers - len(here) if here else workers, len(pooled)))
    context = multiprocessing.get_context("fork")
    # An anonymous shared mapping, inherited by the forked workers (_progress_counts).
    counts = np.frombuffer(mmap.mmap(-1, 8 * len(pooled)), dtype=np.int64)
    shown = 0

    def show_progress_now(ticks: int = 0) -> None:
        nonlocal shown
        done = int(counts.sum())
        bar.update(ticks + done - shown)
        shown = done

    stopped = False
    with endings.deferred():  # a signal is acted on between polls: never inside the pool's locks and pipes
        pool = ProcessPoolExecutor(max_workers=pool_size, mp_context=context, initializer=_start_worker,
                                   initargs=(counts, built))
        futures = {job.label: pool.submit(_run_in_worker, job, index[job.label], summarise, slot)
                   for slot, job in enumerate(pooled)}
        try:
            for job in here:
                if endings.stop_requested():
                    break
                run_here(job, _shielded(show_progress_now))
            while not endings.stop_requested() and not all(f.done() for f in futures.values()):
                wait(list(futures.values()), timeout=POLL)
                show_progress_now()
            stopped = endings.stop_requested()
            if stopped:
                _stop_workers(pool, futures)
        finally:
            pool.shutdown(wait=not stopped, cancel_futures=True)
        for label, future in futures.items():
            if not future.done() or future.cancelled():
                continue
            error = future.exception()
            if error is None:
                if not isinstance(future.result(), NotStarted):
                    results[label] = future.result()
            elif not (stopped and isinstance(error, (KeyboardInterrupt, BrokenProcessPool))):
                bar.close()
                raise error  # a run's own error (bad input, a bug): as if it had run here
    return finished()


def diverged_runs(logs: dict[str, SimulationLog]) -> dict[str, str]:
    """Label → divergence message of every run that diverged."""
    return {label: str(log.diverged) for label, log in logs.items() if log.diverged}


def limits_of(logs: Mapping[str, SimulationLog]) -> dict[str, dict]:
    """Label → what the run did against the robot's limits (framework/limits.py), per joint."""
    return {label: log.meta["limits"] for label, log in logs.items()}


def limits_left(logs: Mapping[str, SimulationLog]) -> dict[str, list[str]]:
    """Label → the limits each run that left some of them left (framework/limits.py), by joint."""
    return {label: log.meta["limits"]["left"] for label, log in logs.items() if log.meta["limits"]["left"]}


def blocks_used(logs: dict[str, SimulationLog]) -> dict[str, str]:
    """Label → how its blocks ran ("kernels", or which of them ran in Python)."""
    return {label: log.meta["blocks"] for label, log in logs.items()}


#: The time series are written at this rate at most by default [Hz]: a 60 s run of a 7-DOF arm is then
#: about 30 MB; the metrics always use every tick.
SERIES_RATE = 1000.0
SERIES = ("decimated", "every-tick", "none")


def mark_interrupted(metrics: dict, logs: Mapping[str, SimulationLog], labels: Sequence[str]) -> None:
    """``metrics["interrupted"]`` and the runs cut short or not started, where a Ctrl-C stopped them."""
    cut, missing = interrupted_runs(logs), [label for label in labels if label not in logs]
    if cut or missing:
        metrics.update(interrupted=True, interrupted_runs=cut, runs_not_started=missing)


def series_every(control_period: float, series: str) -> int:
    """Which n-th tick the written time series keep: ``decimated`` samples them at ``SERIES_RATE`` at most,
    ``every-tick`` and ``none`` keep every tick (``none`` writes none, but a figure still has them)."""
    if series not in SERIES:
        raise InputError(f'series "{series}" is not one of {list(SERIES)}')
    return max(1, int(round(1.0 / (SERIES_RATE * control_period)))) if series == "decimated" else 1


def write_results(out: Path, metrics: dict, logs: Mapping[str, SimulationLog], series: str = "decimated",
                  every: int | None = None) -> None:
    """Write ``metrics.json`` and one ``LABEL.npz`` time series per run into ``out``.

    ``series``: ``decimated`` (default) keeps every n-th row so that the
    series are sampled at ``SERIES_RATE`` at most, ``every-tick`` keeps every
    row, ``none`` writes no series. ``metrics["series"]`` says which.
    ``every``: the logs are already every ``every``-th tick of the runs (they
    were decimated where they ran) and are written as they are.
    """
    from ..plots import decimate

    out.mkdir(parents=True, exist_ok=True)
    step = 1
    if every is None and logs:
        log = next(iter(logs.values()))
        step = series_every(float(log.time[1] - log.time[0]) if len(log.time) > 1 else 1.0, series)
    elif series not in SERIES:
        raise InputError(f'series "{series}" is not one of {list(SERIES)}')
    metrics["series"] = {"written": series, "every_nth_tick": every or step}
    write_json(out / "metrics.json", metrics)
    if series == "none":
        return
    for label, log in logs.items():
        (decimate(log, step) if step > 1 else log).save_npz(out / f"{label}.npz")
