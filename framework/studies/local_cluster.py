"""A study's ``--scheduler local:N``: a Dask LocalCluster in a process of its own, owned by the command.

    python -m framework.studies.local_cluster N     (started by the command, not by hand)

The cluster runs in its own session, outside the command's process group, so that a terminal's Ctrl-C (sent
to the whole foreground group) reaches the command alone: the command stops streaming rows and ends, and no
Dask worker is interrupted mid-task to print its traceback. The process prints one JSON line (the scheduler's
address and dashboard), then waits on its standard input, a pipe from the command; when that closes (the
command ended, however it ended: SIGKILL included) or on SIGTERM, it closes the cluster in order, so its
workers end and the semaphores of their queues are released and unlinked, not left for the resource tracker
to report as leaked. It also asks the kernel for SIGTERM if the command dies first (Linux).
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import signal
import subprocess
import sys
import threading
import time
from types import FrameType
from typing import IO, Any

from ..exceptions import InputError

#: How long the command waits for the cluster's address [s] (its workers import the framework).
START_TIMEOUT = 120.0


class LocalClusterProcess:
    """The cluster's process, from the command's side: started by the constructor, ended by :meth:`close`."""

    def __init__(self, workers: int, is_stopping: Any = None):
        """Start the cluster of ``workers`` processes and wait for its address; ``is_stopping()`` (polled while
        waiting) ends the wait early, with KeyboardInterrupt."""
        self.process = subprocess.Popen([sys.executable, "-m", __name__, str(workers)], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True)
        assert self.process.stdout is not None
        try:
            line = _read_line(self.process.stdout, START_TIMEOUT, is_stopping)
        except BaseException:
            self.close()
            raise
        try:
            started = json.loads(line)
        except ValueError:
            started = {}
        if "address" not in started:
            self.close()
            raise InputError(f"--scheduler local:{workers}: the local Dask cluster did not start"
                             + (f" ({started['error']})" if "error" in started else ""))
        self.address: str = started["address"]
        self.dashboard: str | None = started.get("dashboard")

    def close(self, wait: float = 0.0) -> None:
        """Tell the cluster to close (its standard input ends) and wait up to ``wait`` [s] for it to be closed (a
        stopped command does not wait: the cluster closes in order on its own)."""
        with contextlib.suppress(OSError, ValueError):
            if self.process.stdin is not None:
                self.process.stdin.close()
        if wait > 0:
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=wait)


def _read_line(stream: IO[bytes], timeout: float, is_stopping: Any) -> str:
    """One line of ``stream`` within ``timeout`` [s], polling ``is_stopping`` (KeyboardInterrupt if it says so)."""
    import select

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if is_stopping is not None and is_stopping():
            raise KeyboardInterrupt
        ready, _, _ = select.select([stream], [], [], 0.1)
        if ready:
            return stream.readline().decode("utf-8", "replace")
    return ""


# -- the cluster's own process ----------------------------------------------------------------------

def _serve(workers: int) -> None:
    import dask
    from dask.distributed import LocalCluster

    # Dask's statistical profiler samples each worker's stack every 10 ms; on these tight numba loops it cost a
    # third of a worker's time (measured), so the workers run without it.
    dask.config.set({"distributed.worker.profile.enabled": False})
    closing = threading.Event()

    def end(signum: int, frame: FrameType | None) -> None:
        closing.set()

    signal.signal(signal.SIGTERM, end)
    for s in (signal.SIGINT, signal.SIGHUP):
        signal.signal(s, signal.SIG_IGN)  # ignored also by the workers it starts (an ignored signal is inherited)

    def watch_stdin() -> None:
        sys.stdin.buffer.read()  # returns when the command closes the pipe or dies
        closing.set()

    threading.Thread(target=watch_stdin, name="command-watch", daemon=True).start()
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=40)
    except Exception as err:  # told to the command, which names the option
        _say({"error": f"{type(err).__name__}: {err}"})
        return
    try:
        _say({"address": cluster.scheduler_address, "dashboard": cluster.dashboard_link})
        while not closing.wait(0.5):
            pass
    finally:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)


def _say(message: dict) -> None:
    with contextlib.suppress(OSError):
        sys.stdout.write(json.dumps(message) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    _serve(int(sys.argv[1]))
