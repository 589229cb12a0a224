"""Run a study (framework/studies/study.py) in batches, in this process or on a Dask cluster, streaming its rows.

    framework sweep --config STUDY.toml [--scheduler local:N | tcp://HOST:PORT] --out DIR
    framework sweep --resume DIR [--scheduler ...]

One task is a batch of scenarios for one controller and observer
(``Study.batch_size`` scenarios, run in lockstep by ``simulate_batch``, so
a batch's speed is kept on every worker). Backends:

* in process (the default): the tasks one after the other;
* ``local:N``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes, in a process of its own
  outside the command's process group (framework/studies/local_cluster.py);
* ``tcp://HOST:PORT``: an existing Dask scheduler (``dask scheduler``, then ``dask worker`` on each machine).

Nothing is lost: each task's rows are appended to ``DIR/sweep.csv`` as the task
ends; a killed sweep leaves the rows of the tasks that ended, and ``--resume
DIR`` runs only the rest. A worker that dies costs its task, which Dask runs
again elsewhere. When every task is in, ``sweep.csv`` is rewritten in scenario
order, so the file is the same whatever the backend, the order of completion
or the interruptions; ``sweep.json`` (the study, the backend, the summary) and
``sweep.png`` (proposed / CTC per joint and grid point) are written beside it.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import json
import math
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import endings
from ..exceptions import InputError
from ..json_files import read_json, write_json
from ..metrics import finite_difference_metrics, tracking_metrics, velocity_metrics
from ..scenario import Scenario
from ..simulation import simulate_scenarios
from .study import Study, load_study

#: A task: (scenario indices, controller, observer).
Task = tuple[tuple[int, ...], str, str]
#: The per-joint columns of a row: tracking RMS and max [rad or m], the velocity estimate's RMS error, and the
#: finite difference's on the run's own samples (metrics.finite_difference_metrics) [rad/s or m/s]; peak |q̇|
#: and |τ| over the joint's limits (framework/limits.py; nan where none is stated).
QUANTITIES = ("tracking_rms", "tracking_max", "velocity_rms", "fd_velocity_rms", "peak_velocity_ratio",
              "peak_torque_ratio")


# -- one task, wherever it runs -------------------------------------------------------------

def run_task(study: Study, task: Task, threads: int = 1) -> list[dict[str, Any]]:
    """The rows of one task: each scenario's parameters and metrics, in index order. Its scenarios run on the
    plant their config names, in one batch where they share the reference and the time grid."""
    indices, controller, observer = task
    configs = [study.config(i) for i in indices]
    scenarios = [Scenario.from_config(config) for config in configs]
    logs = simulate_scenarios(scenarios, controller, observer, threads=threads)
    rows = []
    for index, config, scenario, log in zip(indices, configs, scenarios, logs, strict=True):
        start = config.simulation.metrics_start
        tracking, velocity = tracking_metrics(log, start), velocity_metrics(log, start)
        fd = finite_difference_metrics(log, scenario.nominal_model, config.observers.finite_difference.cutoff_frequency,
                                       start)
        limits = log.meta["limits"]
        rows.append({"scenario": index, "controller": controller, "observer": observer,
                     **study.parameters(index), "tracking_rms": tracking["rms"], "tracking_max": tracking["max"],
                     "velocity_rms": velocity["rms"], "fd_velocity_rms": fd["rms"],
                     "peak_velocity_ratio": [math.nan if x is None else x for x in limits["peak_velocity_ratio"]],
                     "peak_torque_ratio": [math.nan if x is None else x for x in limits["peak_torque_ratio"]],
                     "limits": "; ".join(limits["left"]), "diverged": str(log.diverged) if log.diverged else ""})
    return rows


def _cost(study: Study, task: Task, nv: int) -> float:
    """A task's work, roughly: scenarios × joints × (plant steps + control ticks) of its runs."""
    sim = study.base.simulation
    return len(task[0]) * nv * (sim.duration / sim.plant_step + sim.duration / sim.control_period)


def tasks_of(study: Study) -> list[Task]:
    """Every task of a study: batches of consecutive scenarios, per controller and observer."""
    batches = [tuple(range(i, min(i + study.batch_size, study.size))) for i in range(0, study.size, study.batch_size)]
    return [(batch, c, o) for c in study.controllers for o in study.observers for batch in batches]


# -- backends ---------------------------------------------------------------------------------

class Backend:
    """Where tasks run; ``run`` yields each task's rows as it ends (in any order).

    Args:
        threads: OpenMP threads of a batch's parallel Pinocchio calls, in this process.
    """

    name = "in process"
    dashboard: str | None = None

    def __init__(self, threads: int = 1):
        self.threads = threads

    def run(self, items: Sequence[tuple[Any, Study, Task]]) -> Iterator[tuple[Any, list[dict[str, Any]]]]:
        """Each (key, study, task)'s rows as the task ends, with its key."""
        for key, study, task in items:
            with endings.raising():  # a signal ends the task where it is (its rows are not written)
                rows = run_task(study, task, self.threads)
            yield key, rows

    def close(self) -> None:
        """Stop what the backend started."""


class DaskBackend(Backend):
    """A Dask cluster: a LocalCluster of ``workers`` processes (framework/studies/local_cluster.py), or the
    scheduler at ``address``."""

    def __init__(self, scheduler: str):
        try:
            from dask.distributed import Client
        except ImportError:
            raise InputError("--scheduler needs dask.distributed: pip install 'dask[distributed]'") from None
        import argparse

        from ..cli_types import scheduler as checked
        from .local_cluster import LocalClusterProcess

        try:
            scheduler = checked(scheduler)
        except argparse.ArgumentTypeError as err:
            raise InputError(f'--scheduler "{scheduler}": {err}') from None
        self.cluster: LocalClusterProcess | None = None
        with endings.deferred():  # a signal while the cluster starts ends the wait, not a lock inside it
            if scheduler.startswith("local:"):
                self.cluster = LocalClusterProcess(int(scheduler.split(":", 1)[1]), endings.stop_requested)
                address, timeout = self.cluster.address, 30
            else:
                address, timeout = scheduler, 10
            try:
                self.client = Client(address, timeout=timeout)
            except (OSError, TimeoutError) as err:
                if self.cluster is not None:
                    self.cluster.close()
                raise InputError(f'--scheduler "{scheduler}": no Dask scheduler answers there ({err}); start one '
                                 "with `dask scheduler` and workers with `dask worker ADDRESS`") from None
        self.name = scheduler
        self.dashboard = self.cluster.dashboard if self.cluster is not None else self.client.dashboard_link

    def run(self, items: Sequence[tuple[Any, Study, Task]]) -> Iterator[tuple[Any, list[dict[str, Any]]]]:
        """As the tasks end; a stopping signal (framework/endings.py) is acted on between polls, with the tasks
        not finished cancelled: never inside the client's locks."""
        from dask.distributed import wait

        with endings.deferred():
            keys = {self.client.submit(run_task, study, task, pure=False): key for key, study, task in items}
            pending = set(keys)
            while pending:
                if endings.stop_requested():
                    raise endings.Stopped(endings.received or signal.SIGINT)
                try:
                    done, pending = wait(list(pending), timeout=0.1, return_when="FIRST_COMPLETED")
                except TimeoutError:  # none finished within the poll
                    continue
                for future in done:
                    yield keys[future], future.result()

    def close(self) -> None:
        stopping = endings.stop_requested()
        with contextlib.suppress(Exception):
            self.client.close(timeout=0.5 if stopping else 10)
        if self.cluster is not None:
            self.cluster.close(wait=0.0 if stopping else 30.0)


def backend_for(scheduler: str | None, threads: int = 1) -> Backend:
    """The backend ``--scheduler`` names (None: in process, with ``threads`` OpenMP threads per batch)."""
    return Backend(threads) if scheduler is None else DaskBackend(scheduler)


# -- the sweep --------------------------------------------------------------------------------

def run_study(study_path: Path | None, out: Path, *, scheduler: str | None = None, resume: bool = False,
              show_progress: bool = True, on_rows: Callable[[int], None] | None = None,
              backend: Backend | None = None, threads: int = 1) -> dict[str, Any]:
    """Run (or, with ``resume``, finish) a study into ``out``; returns what ``sweep.json`` holds.

    ``on_rows(done)`` is called after each task's rows are written (``done``: scenario runs so far).
    ``backend``: one already started (then left running), instead of the one ``scheduler`` names.
    """
    return run_studies([(study_path, Path(out), resume)], scheduler=scheduler, show_progress=show_progress,
                       on_rows=on_rows, backend=backend, threads=threads)[0]


def run_studies(entries: Sequence[tuple[Path | None, Path, bool]], *, scheduler: str | None = None,
                show_progress: bool = True, on_rows: Callable[[int], None] | None = None,
                backend: Backend | None = None, threads: int = 1, description: str | None = None,
                figures: bool = True) -> list[dict[str, Any]]:
    """Run several studies on one backend, their tasks together (so a cluster stays busy from the first to the
    last): each entry (study file, output directory, resume) as :func:`run_study` runs one, rows streamed to
    its own ``sweep.csv``. Returns each study's ``sweep.json``, in the order of ``entries``. ``figures``: draw each
    study's ``sweep.png`` (a caller that draws its own figure of them all leaves them out)."""
    from tqdm import tqdm

    sweeps = [_Sweep.open(path, Path(out), resume) for path, out, resume in entries]
    items = [(i, sweep.study, task) for i, sweep in enumerate(sweeps) for task in sweep.tasks]
    # The longest tasks first (a cluster's last minutes are then spent on short ones, not on one long one alone).
    items.sort(key=lambda item: -_cost(item[1], item[2], len(sweeps[item[0]].joints)))
    total = sum(sweep.total for sweep in sweeps)
    own_backend = backend is None
    backend = backend_for(scheduler, threads) if backend is None else backend
    if backend.dashboard:
        print(f"Dask dashboard: {backend.dashboard}", flush=True)
    name = description or f"sweep {sweeps[0].study.path.stem if sweeps[0].study.path else ''}"
    bar = tqdm(total=total, initial=sum(len(sweep.keys) for sweep in sweeps), desc=name, unit="run",
               disable=not show_progress, leave=False)
    try:
        for i, rows in backend.run(items):
            with endings.deferred():  # a task's rows are written whole, whatever signal comes meanwhile
                bar.update(sweeps[i].write(rows))
            if on_rows is not None:
                on_rows(sum(len(sweep.keys) for sweep in sweeps))
    finally:
        bar.close()
        for sweep in sweeps:
            sweep.stream.close()
        if own_backend:
            backend.close()
    with endings.deferred():  # every task is in: the results are written whole, a signal waits for them
        return [sweep.finish(backend, figure=figures and not endings.stop_requested()) for sweep in sweeps]


class _Sweep:
    """One study's files while it runs: its ``sweep.json``, the rows in its ``sweep.csv``, the tasks left."""

    def __init__(self, study: Study, out: Path, meta: dict[str, Any]):
        self.study, self.out, self.meta = study, out, meta
        self.meta_path, self.csv_path = out / "sweep.json", out / "sweep.csv"
        self.joints = list(Scenario.from_config(study.config(0)).nominal_model.dof_names)
        self.header = _header(study, self.joints)
        self.done = _read_rows(self.csv_path, self.header, study, self.joints)
        if self.csv_path.is_file():  # only the whole rows stay: a row cut short by a kill is run again
            _write_sorted(self.csv_path, self.header, self.done, study, self.joints)
        self.keys = {(r["scenario"], r["controller"], r["observer"]) for r in self.done}
        self.tasks = [t for t in tasks_of(study) if not all((i, t[1], t[2]) in self.keys for i in t[0])]
        self.total = study.size * len(study.controllers) * len(study.observers)
        self.stream = self.csv_path.open("a", newline="")
        self.writer = csv.writer(self.stream)
        if self.stream.tell() == 0:
            self.writer.writerow(self.header)

    @classmethod
    def open(cls, study_path: Path | None, out: Path, resume: bool) -> _Sweep:
        meta_path, csv_path = out / "sweep.json", out / "sweep.csv"
        if resume:
            if not meta_path.is_file():
                raise InputError(f"{out}: nothing to resume (no sweep.json)")
            meta = _read_meta(meta_path)
            study = load_study(meta["study_file"])
            if _fingerprint(study) != meta["fingerprint"]:
                raise InputError(f"{meta['study_file']} changed since the sweep in {out} started; start a new sweep")
        else:
            if study_path is None:
                raise InputError("give a study file (--config) or --resume DIR")
            study = load_study(study_path)
            out.mkdir(parents=True, exist_ok=True)
            csv_path.unlink(missing_ok=True)
            meta = {"study_file": str(Path(study_path).resolve()), "fingerprint": _fingerprint(study),
                    "complete": False}
            write_json(meta_path, meta)
        return cls(study, out, meta)

    def write(self, rows: list[dict[str, Any]]) -> int:
        """Append a task's new rows to sweep.csv, on disk before this returns; how many were new."""
        new = [r for r in rows if (r["scenario"], r["controller"], r["observer"]) not in self.keys]
        self.writer.writerows(_flat(r, self.study, self.joints) for r in new)
        self.stream.flush()
        os.fsync(self.stream.fileno())
        self.keys.update((r["scenario"], r["controller"], r["observer"]) for r in new)
        self.done.extend(new)
        return len(new)

    def finish(self, backend: Backend, figure: bool = True) -> dict[str, Any]:
        """sweep.csv in scenario order, sweep.json complete with the summary, sweep.png (if ``figure``); returns
        the meta."""
        study, meta = self.study, self.meta
        rows = sorted(self.done, key=lambda r: (r["scenario"], study.controllers.index(r["controller"]),
                                                study.observers.index(r["observer"])))
        _write_sorted(self.csv_path, self.header, rows, study, self.joints)
        if self.tasks or "backend" not in meta:  # a resume with nothing left to run keeps the backend that ran it
            meta.update(backend=backend.name, dashboard=backend.dashboard)
        meta.update(complete=True, scenarios=study.size, diverged=sum(1 for r in rows if r["diverged"]),
                    limits_left=sum(1 for r in rows if r["limits"]), runs=len(rows), joints=self.joints,
                    controllers=list(study.controllers), observers=list(study.observers),
                    grid={k: list(v) for k, v in study.grid.items()},
                    draw={k: list(v) for k, v in study.draw.items()}, n=study.n, seed=study.seed,
                    summary=summary(rows, study, self.joints))
        write_json(self.meta_path, meta)
        if figure:
            _figure(rows, study, self.joints, self.out / "sweep.png")
        self.rows = rows
        return meta


def read_rows(out: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """A study's joints and the rows its directory holds (all of them once it is complete)."""
    meta_path = Path(out) / "sweep.json"
    if not meta_path.is_file():
        raise InputError(f"{out}: not a study's directory (no sweep.json)")
    meta = _read_meta(meta_path)
    study = load_study(meta["study_file"])
    joints = meta.get("joints") or list(Scenario.from_config(study.config(0)).nominal_model.dof_names)
    return joints, _read_rows(Path(out) / "sweep.csv", _header(study, joints), study, joints)


def _read_meta(path: Path) -> dict[str, Any]:
    """A study's sweep.json, refused by name where it is damaged (empty, not JSON, keys missing)."""
    meta = read_json(path, "study's sweep.json")
    if not isinstance(meta, dict):
        raise InputError(f"{path}: the study's sweep.json is damaged (not a JSON object); start again with a new "
                         "--out")
    for key in ("study_file", "fingerprint"):
        if not isinstance(meta.get(key), str):
            raise InputError(f"{path}: the study's sweep.json is damaged (no '{key}'); start again with a new --out")
    for key, kinds, expected in (("complete", (bool,), "true or false"), ("backend", (str,), "a name"),
                                 ("dashboard", (str, type(None)), "an address or null")):
        if key in meta and not isinstance(meta[key], kinds):
            raise InputError(f"{path}: key '{key}': expected {expected}, got {json.dumps(meta[key])}; the study's "
                             "sweep.json is damaged: start again with a new --out")
    if not Path(meta["study_file"]).is_file():
        raise InputError(f"{path}: its study file {meta['study_file']} is gone; start again with a new --out")
    return meta


def _fingerprint(study: Study) -> str:
    return hashlib.sha256(repr(dataclasses.replace(study, path=None)).encode()).hexdigest()[:16]


def _parameter_columns(study: Study, joints: list[str]) -> list[tuple[str, str, int | None]]:
    """(column, key, joint index or None) of each varied key's columns: one per joint for a per-joint draw."""
    columns: list[tuple[str, str, int | None]] = [(key, key, None) for key in study.grid]
    for key, spec in study.draw.items():
        columns += [(f"{key}_{joint}", key, j) for j, joint in enumerate(joints)] if spec[3] else [(key, key, None)]
    return columns


def _header(study: Study, joints: list[str]) -> list[str]:
    return (["scenario", "controller", "observer"] + [c for c, _, _ in _parameter_columns(study, joints)]
            + [f"{q}_{j}" for q in QUANTITIES for j in joints] + ["limits", "diverged"])


def _flat(row: dict[str, Any], study: Study, joints: list[str]) -> list[Any]:
    values = [row["scenario"], row["controller"], row["observer"]]
    values += [repr(float(row[key] if j is None else row[key][j])) for _, key, j in _parameter_columns(study, joints)]
    values += [repr(float(x)) for q in QUANTITIES for x in row[q]]
    return values + [row["limits"], row["diverged"]]


def _read_rows(path: Path, header: list[str], study: Study, joints: list[str]) -> list[dict[str, Any]]:
    """The whole rows of an existing sweep.csv: a row cut short by a kill (even inside a number), or damaged
    otherwise, is left out, and its task runs again; an empty file, or one with only its header (whole or cut
    short), holds no finished row."""
    if not path.is_file():
        return []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a study's sweep.csv (not UTF-8 text); start again with a new --out") from None
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]
    if not lines:  # empty, or its header cut short: what a kill leaves before the first task's rows are in
        return []
    reader = csv.reader(lines)
    if next(reader, None) != header:
        raise InputError(f"{path}: its header is not this study's; start again with a new --out")
    rows = []
    for values in reader:
        if len(values) != len(header):
            continue
        try:
            row = _row(dict(zip(header, values, strict=True)), study, joints)
        except ValueError:
            continue
        if 0 <= row["scenario"] < study.size and row["controller"] in study.controllers \
                and row["observer"] in study.observers:
            rows.append(row)
    return rows


def _row(record: dict[str, str], study: Study, joints: list[str]) -> dict[str, Any]:
    row: dict[str, Any] = {"scenario": int(record["scenario"]), "controller": record["controller"],
                           "observer": record["observer"], "limits": record["limits"], "diverged": record["diverged"]}
    for column, key, j in _parameter_columns(study, joints):
        if j is None:
            row[key] = float(record[column])
        else:
            row[key] = (*row.get(key, ()), float(record[column]))
    for quantity in QUANTITIES:
        row[quantity] = [float(record[f"{quantity}_{joint}"]) for joint in joints]
    return row


def _write_sorted(path: Path, header: list[str], rows: list[dict[str, Any]], study: Study, joints: list[str]) -> None:
    temporary = path.with_suffix(".csv.tmp")
    with temporary.open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows(_flat(r, study, joints) for r in rows)
    temporary.replace(path)


def summary(rows: list[dict[str, Any]], study: Study, joints: list[str]) -> list[dict[str, Any]]:
    """Per grid point: the last controller's tracking RMS over the first's (with the first observer), per
    joint: median, 10th and 90th percentile, and the share of scenarios where it is below 1 on every joint,
    over the scenarios where neither diverged; and the diverged runs per controller."""
    if len(study.controllers) < 2:
        return []
    first, last, observer = study.controllers[0], study.controllers[-1], study.observers[0]
    by = {(r["scenario"], r["controller"]): np.array(r["tracking_rms"]) for r in rows
          if r["observer"] == observer and not r["diverged"]}
    result = []
    for g, point in enumerate(study.grid_points):
        indices = range(g * study.n, (g + 1) * study.n)
        diverged = {c: sum(1 for r in rows if r["controller"] == c and r["diverged"] and r["scenario"] in indices)
                    for c in study.controllers}
        ratios = np.array([by[(i, last)] / by[(i, first)] for i in indices if (i, last) in by and (i, first) in by])
        if not len(ratios):
            result.append({"grid": point, "ratio": f"{last}/{first}", "scenarios": 0, "diverged": diverged,
                           "median": [], "p10": [], "p90": [], "better_on_every_joint": 0.0})
            continue
        finite = np.where(np.isfinite(ratios), ratios, np.nan)
        result.append({"grid": point, "ratio": f"{last}/{first}", "scenarios": len(ratios), "diverged": diverged,
                       "median": _clean(np.nanmedian(finite, axis=0)), "p10": _clean(np.nanpercentile(finite, 10, 0)),
                       "p90": _clean(np.nanpercentile(finite, 90, axis=0)),
                       "better_on_every_joint": float(np.mean(np.all(ratios < 1, axis=1)))})
    return result


def _clean(values: np.ndarray) -> list[float | None]:
    return [None if not math.isfinite(x) else float(x) for x in values]


def _figure(rows: list[dict[str, Any]], study: Study, joints: list[str], path: Path) -> None:
    """Box plots of the last / first controller's tracking RMS per joint, one box per grid point."""
    from ..plots import _pyplot

    table = summary(rows, study, joints)
    if not table:
        return
    plt = _pyplot()
    first, last, observer = study.controllers[0], study.controllers[-1], study.observers[0]
    by = {(r["scenario"], r["controller"]): np.array(r["tracking_rms"]) for r in rows if r["observer"] == observer}
    fig, axes = plt.subplots(1, len(joints), figsize=(2.4 * len(joints) + 1.5, 4.2), squeeze=False)
    fig.suptitle(f"{last} / {first} tracking RMS ({observer} observer), {study.n} scenarios per grid point")
    labels = [", ".join(f"{k.split('.')[-1]}={v:g}" for k, v in point.items()) or "all"
              for point in study.grid_points]
    for j, ax in enumerate(axes[0]):
        data = []
        for g in range(study.grid_size):
            values = [by[(i, last)][j] / by[(i, first)][j] for i in range(g * study.n, (g + 1) * study.n)
                      if (i, last) in by and (i, first) in by]
            data.append([v for v in values if math.isfinite(v)])
        ax.boxplot(data, widths=0.5, showfliers=True)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=45, ha="right", fontsize="x-small")
        ax.set_title(joints[j], fontsize="small")
        ax.set_yscale("log")
    axes[0, 0].set_ylabel(f"{last} / {first}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
