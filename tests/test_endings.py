"""The ways runs really end, on the real command: SIGINT to the group or to the command alone, SIGTERM, SIGHUP,
SIGKILL; what each keeps, how fast, and that no process of the run is left."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def _children(pid: int) -> set[int]:
    """Every descendant process of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stream:
                    parents[int(entry)] = int(stream.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as stream:
                if stream.read().rsplit(")", 1)[1].split()[0] != "Z":
                    alive.add(pid)
        except OSError:
            continue
    return alive


def _track(tmp_path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "framework", "track", "--robot", "panda", "--duration", "60",
                             "--out", str(tmp_path), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


class _Stderr:
    """A command's stderr, read as it comes (a thread), so that a test can wait for what it says."""

    def __init__(self, process: subprocess.Popen):
        self.text = ""
        self.thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self.thread.start()

    def _read(self, process: subprocess.Popen) -> None:
        while chunk := process.stderr.read(1):
            self.text += chunk

    def wait_for(self, pattern: str, timeout: float = 120.0) -> None:
        end = time.monotonic() + timeout
        while not re.search(pattern, self.text):
            assert time.monotonic() < end, f"never printed {pattern!r}: {self.text[-2000:]}"
            time.sleep(0.05)

    def all(self) -> str:
        self.thread.join(timeout=30)
        return self.text


@contextlib.contextmanager
def cpu_load(processes: int = 2):
    """Busy processes, one per core by default: the machine the signalled commands end on is loaded."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(processes)]
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def _wait_for_workers(process: subprocess.Popen, count: int = 2, timeout: float = 60.0) -> set[int]:
    """The command's worker processes, once they are running."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        workers = _children(process.pid)
        if len(workers) >= count:
            return workers
        time.sleep(0.05)
    raise AssertionError("the command started no workers")


#: A track run's progress bar once its runs have ticked (tqdm: "track panda:   3%|").
TICKING = r"track panda: +[1-9]\d*%"
#: How long a signalled command takes to end, at most [s]: the 3 s asked, and a half second for this test's own
#: view of the exit on a machine it loads itself.
ENDING = 3.0 + 0.5


@pytest.mark.parametrize("how,code", [("SIGTERM", 143), ("SIGINT", 130), ("SIGHUP", 129), ("group SIGINT", 130)])
def test_a_signal_stops_the_runs_writes_the_finished_part_and_leaves_no_process(tmp_path, how, code):
    """To the command alone (what SLURM, systemd, docker stop, timeout, kill -INT and a notebook do) or, for a
    terminal's Ctrl-C, to its whole group, on a machine loaded with a busy process per core: the runs stop at
    the tick they are in, the finished part is written marked interrupted, within 3 s, with the signal's exit
    code, and no worker is left. The figures are drawn in what is left of the 3 s, or named as left out."""
    process = _track(tmp_path)
    stderr = _Stderr(process)
    stderr.wait_for(TICKING)  # the runs are ticking (a signal before that is the next test's case)
    workers = _children(process.pid)
    with cpu_load():  # the machine is loaded from here on: the command ends on a busy machine
        start = time.monotonic()
        if how == "group SIGINT":
            os.killpg(process.pid, signal.SIGINT)
        else:
            os.kill(process.pid, getattr(signal, how))
        process.wait(timeout=60)
        elapsed = time.monotonic() - start
        err = stderr.all()
    assert process.returncode == code, err
    assert "interrupted (" in err and "Traceback" not in err, err
    assert elapsed < ENDING, elapsed
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    _check_finished_part(tmp_path, metrics)
    assert metrics["interrupted_runs"]  # the bar showed ticks: at least one run was cut where it was
    for figure in ("tracking_error.png", "velocity_error.png", "torque.png"):
        assert (tmp_path / figure).is_file() and (tmp_path / figure).stat().st_size > 0 or (
            re.search(rf"note: .*{figure}.* not drawn", err)), err
    assert not (tmp_path / ".framework.lock").exists()
    time.sleep(0.5)
    assert not _alive(workers), _alive(workers)


def _check_finished_part(out, metrics: dict) -> None:
    """metrics.json of a stopped track run: each run is cut short (its metrics and series written, ending
    before the 60 s asked) or not started (nothing of it written); a loaded machine may start one worker's run
    seconds after the other's."""
    assert metrics["interrupted"] is True
    cut, not_started = metrics["interrupted_runs"], metrics["runs_not_started"]
    assert sorted(cut + not_started) == ["ctc_tosm", "proposed_tosm"], metrics
    for label in cut:
        assert metrics["tracking"][label]["rms"] and label in metrics["limits"]
        series = np.load(out / f"{label}.npz")
        assert 0 < series["time"][-1] < 59 and np.all(np.isfinite(series["position"]))
    for label in not_started:
        assert label not in metrics["tracking"] and not (out / f"{label}.npz").exists()


def test_a_signal_before_the_first_tick_still_writes_what_the_command_has(tmp_path):
    """The race a loaded machine exposes: the signal reaches the workers while they still build their runs.
    The command writes metrics.json all the same, naming each run as interrupted or not started, and says so
    (never "interrupted" with nothing written), within the same 3 s."""
    with cpu_load():
        for attempt in range(3):
            out = tmp_path / str(attempt)
            process = _track(out)
            stderr = _Stderr(process)
            _wait_for_workers(process)
            start = time.monotonic()
            os.kill(process.pid, signal.SIGHUP)
            process.wait(timeout=60)
            elapsed = time.monotonic() - start
            err = stderr.all()
            assert process.returncode == 129 and "Traceback" not in err, err
            assert elapsed < ENDING, elapsed
            assert f"wrote the finished part of the runs to {out}" in err, err
            _check_finished_part(out, json.loads((out / "metrics.json").read_text()))


def test_a_killed_command_takes_its_workers_with_it(tmp_path):
    """SIGKILL to the command (nothing can be written then): its workers notice and exit within a second."""
    process = _track(tmp_path)
    workers = _wait_for_workers(process)
    process.kill()
    process.communicate(timeout=30)
    end = time.monotonic() + 3.0
    while _alive(workers) and time.monotonic() < end:
        time.sleep(0.1)
    assert not _alive(workers), _alive(workers)


def _sweep(out, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "framework", "sweep", "--robot", "ur5", "--n", "40",
                             "--duration", "0.5", "--out", str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for_rows(out, process: subprocess.Popen, timeout: float = 180.0) -> None:
    """Until the first task's rows are in sweep.csv."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        csv = out / "sweep.csv"
        if csv.is_file() and len(csv.read_text().splitlines()) > 1:
            return
        assert process.poll() is None, process.communicate()
        time.sleep(0.1)
    raise AssertionError("no row was written")


def _semaphores() -> set[str]:
    """The named POSIX semaphores on this machine (multiprocessing's live in /dev/shm as sem.mp-*)."""
    return {name for name in os.listdir("/dev/shm") if name.startswith("sem.")} if os.path.isdir("/dev/shm") else set()


def _gone(pids: set[int], timeout: float) -> bool:
    end = time.monotonic() + timeout
    while _alive(pids) and time.monotonic() < end:
        time.sleep(0.2)
    return not _alive(pids)


@pytest.mark.parametrize("how,code,where", [("SIGTERM", 143, "in process"), ("group SIGINT", 130, "local:2")])
def test_a_stopped_study_keeps_its_rows_and_says_how_to_resume(tmp_path, how, code, where):
    """A study in this process or on a local cluster, stopped under load: the rows of the finished tasks are
    kept, the command says how to finish, within 3 s; a terminal's Ctrl-C (to the group) reaches no Dask worker
    (no traceback), and the cluster's processes end after the command."""
    out = tmp_path / "out"
    process = _sweep(out, *(["--scheduler", where] if where != "in process" else []))
    _wait_for_rows(out, process)
    family = _children(process.pid)
    with cpu_load():  # the machine is loaded from here on: the study ends on a busy machine
        start = time.monotonic()
        if how == "group SIGINT":
            os.killpg(process.pid, signal.SIGINT)
        else:
            os.kill(process.pid, getattr(signal, how))
        _, err = process.communicate(timeout=60)
        elapsed = time.monotonic() - start
    assert process.returncode == code, err
    assert f"finish with python -m framework sweep --resume {out}" in err and "Traceback" not in err, err
    assert err.count("interrupted (") == 1, err
    assert elapsed < ENDING, (where, elapsed)
    assert len((out / "sweep.csv").read_text().splitlines()) > 1
    assert json.loads((out / "sweep.json").read_text())["complete"] is False
    assert _gone(family, 20.0), _alive(family)


def test_a_signal_while_the_local_cluster_starts_ends_the_command_at_once(tmp_path):
    """SIGTERM while the local cluster is still starting its workers: the command ends within 3 s without a
    traceback, and the cluster, once started, closes on its own."""
    with cpu_load():
        process = _sweep(tmp_path, "--scheduler", "local:4")
        end = time.monotonic() + 60
        while not any("local_cluster" in _command_line(pid) for pid in _children(process.pid)):
            assert time.monotonic() < end and process.poll() is None, "the cluster's process never started"
            time.sleep(0.05)
        family = _children(process.pid)
        start = time.monotonic()
        os.kill(process.pid, signal.SIGTERM)
        _, err = process.communicate(timeout=60)
        elapsed = time.monotonic() - start
    assert process.returncode == 143 and "Traceback" not in err, err
    assert elapsed < ENDING, elapsed
    assert _gone(family, 60.0), _alive(family)


def _command_line(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as stream:
            return stream.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def test_a_killed_study_leaves_no_worker_and_no_semaphore(tmp_path):
    """SIGKILL of a study's command (nothing can run in it then): its local cluster notices, closes in order,
    and neither a process nor a semaphore of it is left."""
    before = _semaphores()
    process = _sweep(tmp_path, "--scheduler", "local:2")
    _wait_for_rows(tmp_path, process)
    family = _children(process.pid)
    ours = _semaphores() - before
    assert ours, "the cluster's queues hold named semaphores while it runs"
    process.kill()
    _, err = process.communicate(timeout=30)
    assert _gone(family, 20.0), _alive(family)
    assert not ours & _semaphores(), ours & _semaphores()
    assert "leaked" not in err and "Traceback" not in err, err


def test_a_stopped_benchmark_ends_within_3_s_under_load(tmp_path):
    """robustness on a local cluster, SIGTERM under load: within 3 s, the resume line printed, no traceback, and
    the cluster's processes gone after the command."""
    out = tmp_path / "bench"
    process = subprocess.Popen([sys.executable, "-m", "framework", "robustness", "--robots", "ur5",
                                "--draws", "4", "--modes", "quantised-1k", "--duration", "3", "--scheduler",
                                "local:2", "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    stderr = _Stderr(process)
    stderr.wait_for(r"robustness: +\d+%")
    with cpu_load():  # the machine is loaded from here on: the benchmark ends on a busy machine
        time.sleep(2.0)  # into the first task
        family = _children(process.pid)
        start = time.monotonic()
        os.kill(process.pid, signal.SIGTERM)
        process.wait(timeout=60)
        elapsed = time.monotonic() - start
    err = stderr.all()
    assert process.returncode == 143, err
    assert f"finish with python -m framework robustness --resume {out}" in err and "Traceback" not in err, err
    assert elapsed < ENDING, elapsed
    assert json.loads((out / "settings.json").read_text())["robots"] == ["ur5"]
    assert len(family) > 2 and _gone(family, 20.0), _alive(family)  # the cluster, its workers, and gone


def test_one_out_one_command_and_a_dead_ones_lock_is_taken_over(tmp_path, capsys):
    """A second command into a directory a live one writes is refused, naming the first by its process id; once
    the first is killed (its lock file left behind), the next command takes the lock over and says whose it was."""
    from framework.cli import main

    process = _track(tmp_path)
    lock = tmp_path / ".framework.lock"
    end = time.monotonic() + 60
    while not (lock.is_file() and lock.read_text().strip()) and time.monotonic() < end:
        time.sleep(0.05)
    quick = ["track", "--robot", "double_pendulum", "--duration", "0.02", "--workers", "1", "--out", str(tmp_path)]
    assert main(quick) == 2
    err = capsys.readouterr().err
    assert f"--out {tmp_path}: another command is writing there: process {process.pid} (framework track" in err, err
    process.kill()
    process.communicate(timeout=30)
    assert lock.is_file()  # SIGKILL left it
    assert main(quick) == 0
    err = capsys.readouterr().err
    assert f"note: --out {tmp_path}: took over the lock of process {process.pid}" in err, err
    assert not lock.exists() and (tmp_path / "metrics.json").is_file()
