"""How a command ends: the signals that stop a run where it is, and worker processes that die with their parent.

A run ends early in the ways runs really end: SIGINT (a terminal's Ctrl-C
to the whole foreground group, or ``kill -INT`` to the command alone, a
notebook's interrupt), SIGTERM (what SLURM, systemd, ``docker stop``,
Kubernetes and ``timeout`` send) and SIGHUP (a terminal closed under it).
Each ends the run at the tick it is in: the command's handler raises
:class:`Stopped`, a ``KeyboardInterrupt``, which every interruptible path
catches; the finished part is written, marked interrupted; the command exits
128 + the signal's number (130, 143, 129). Once stopping, further signals are
ignored until the command has written what it has.

A worker process (framework/studies/runner.py) stops its run on the same
signals, whether they reach it with its parent's group or are forwarded by
the parent that alone received them, and returns the finished part. It never
outlives the command: the kernel kills it when its parent dies (Linux's
parent-death signal), and a watchdog thread exits it where that is not
available.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

#: The signals that end a run early, and keep what it finished.
STOPPING = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """A signal asked the command to stop (``signum``: which)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: The first stopping signal this process received (None: none yet).
received: int | None = None


def _stop(signum: int, frame: FrameType | None) -> None:
    global received
    if received is not None:
        return  # already stopping: let the command write what it has
    received = signum
    raise Stopped(signum)


@contextlib.contextmanager
def stopping_on_signals() -> Iterator[None]:
    """While inside, SIGINT, SIGTERM and SIGHUP raise :class:`Stopped` (once) in the main thread."""
    global received
    received = None
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in STOPPING}
    for s in STOPPING:
        signal.signal(s, _stop)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def exit_code() -> int:
    """128 + the signal that stopped the command (130 for a Ctrl-C, the default)."""
    return 128 + (received if received is not None else signal.SIGINT)


def signal_name() -> str:
    """The name of the signal that stopped the command (SIGINT by default)."""
    return signal.Signals(received if received is not None else signal.SIGINT).name


# -- worker processes ---------------------------------------------------------------------------

#: Linux's prctl option: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Make this (forked) process end when its parent does: the kernel's parent-death signal where there is
    one (Linux), and a watchdog thread that sees the parent change, in any case."""
    parent = os.getppid()
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the call took effect
        os._exit(1)

    def watch() -> None:
        import time

        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def ignore_stopping_signals() -> None:
    """Between runs, a worker has nothing to stop: it ignores the stopping signals (its parent handles them)."""
    for s in STOPPING:
        signal.signal(s, signal.SIG_IGN)


def _interrupt_once(signum: int, frame: FrameType | None) -> None:
    ignore_stopping_signals()  # a signal delivered twice (the group's and the parent's) stops the run once
    raise Stopped(signum)


@contextlib.contextmanager
def interruptible_run() -> Iterator[None]:
    """A worker's run: the first stopping signal ends it at the tick it is in (``Stopped``); after it, and on
    leaving, the signals are ignored again."""
    for s in STOPPING:
        signal.signal(s, _interrupt_once)
    try:
        yield
    finally:
        ignore_stopping_signals()
