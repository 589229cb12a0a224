"""The ways runs really end, on the real command: SIGINT to the group or to the command alone, SIGTERM, SIGHUP,
SIGKILL; what each keeps, how fast, and that no process of the run is left."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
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


def _wait_for_workers(process: subprocess.Popen, count: int = 2, timeout: float = 60.0) -> set[int]:
    """The command's worker processes, once they are running (and a few seconds into their runs)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        workers = _children(process.pid)
        if len(workers) >= count:
            time.sleep(4)  # into the runs
            return _children(process.pid)
        time.sleep(0.2)
    raise AssertionError("the command started no workers")


@pytest.mark.parametrize("how,code", [("SIGTERM", 143), ("SIGINT", 130), ("SIGHUP", 129), ("group SIGINT", 130)])
def test_a_signal_stops_the_runs_writes_the_finished_part_and_leaves_no_process(tmp_path, how, code):
    """To the command alone (what SLURM, systemd, docker stop, timeout, kill -INT and a notebook do) or, for a
    terminal's Ctrl-C, to its whole group: the runs stop at the tick they are in, the finished part is written
    marked interrupted, within 3 s, with the signal's exit code, and no worker is left."""
    process = _track(tmp_path)
    workers = _wait_for_workers(process)
    start = time.monotonic()
    if how == "group SIGINT":
        os.killpg(process.pid, signal.SIGINT)
    else:
        os.kill(process.pid, getattr(signal, how))
    _, err = process.communicate(timeout=60)
    elapsed = time.monotonic() - start
    assert process.returncode == code, err
    assert "interrupted (" in err and "Traceback" not in err, err
    assert elapsed < 3.0 + 2.0, elapsed  # 3 s asked; the margin is the interpreter's exit on a loaded machine
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["interrupted"] is True and sorted(metrics["interrupted_runs"]) == ["ctc_tosm", "proposed_tosm"]
    assert all(metrics["tracking"][label]["rms"] for label in ("ctc_tosm", "proposed_tosm"))
    series = np.load(tmp_path / "ctc_tosm.npz")
    assert 0 < series["time"][-1] < 59 and np.all(np.isfinite(series["position"]))
    assert (tmp_path / "tracking_error.png").stat().st_size > 0
    time.sleep(0.5)
    assert not _alive(workers), _alive(workers)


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


def test_a_stopped_study_keeps_its_rows_and_says_how_to_resume(tmp_path):
    out = tmp_path / "sweep"
    process = subprocess.Popen([sys.executable, "-m", "framework", "sweep", "--robot", "ur5", "--n", "40",
                                "--duration", "0.5", "--out", str(out)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    end = time.monotonic() + 120
    while time.monotonic() < end:  # until the first task's rows are in
        if (out / "sweep.csv").is_file() and len((out / "sweep.csv").read_text().splitlines()) > 1:
            break
        time.sleep(0.2)
    os.kill(process.pid, signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert f"finish with python -m framework sweep --resume {out}" in err and "Traceback" not in err
    assert len((out / "sweep.csv").read_text().splitlines()) > 1
    assert json.loads((out / "sweep.json").read_text())["complete"] is False
