"""How a command ends: the signals that stop a run where it is, and worker processes that die with their parent.

A run ends early in the ways runs really end: SIGINT (a terminal's Ctrl-C
to the whole foreground group, or ``kill -INT`` to the command alone, a
notebook's interrupt), SIGTERM (what SLURM, systemd, ``docker stop``,
Kubernetes and ``timeout`` send) and SIGHUP (a terminal closed under it).
Each ends the run at the tick it is in; the finished part is written, marked
interrupted; the command exits 128 + the signal's number (130, 143, 129).
Once stopping, further signals are ignored until the command has written
what it has.

Where a signal acts is chosen, not left to chance. In a *raising* section
(the default, and :func:`raising`: a run's ticks, a scenario being built)
the handler raises :class:`Stopped`, a ``KeyboardInterrupt``, which the
simulation loop turns into a log of the finished ticks. In a *deferred*
section (:func:`deferred`: waiting on worker processes, writing results) a
signal is only recorded: an exception there could leave a lock of a queue
or of a future held, or a result half written, so the section polls
:func:`stop_requested` and ends itself in order.

A worker process (framework/studies/runner.py) records the same signals,
whether they reach it with its parent's group or are forwarded by the parent
that alone received them; inside a run (:func:`interruptible_run`) they end
the run and the finished part goes back. A worker that was between runs
starts no other. It never outlives the command: the kernel kills it when its
parent dies (Linux's parent-death signal), and a watchdog thread exits it
where that is not available.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType

#: The signals that end a run early, and keep what it finished.
STOPPING = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """A signal asked the command to stop (``signum``: which)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: The first stopping signal this process received (None: none yet), and when [s, time.monotonic()].
received: int | None = None
received_at = 0.0
#: A signalled command has ended within this much of the signal [s] (docs/errors.md, tests/test_endings.py).
ENDING_BUDGET = 3.0
#: Whether a stopping signal raises :class:`Stopped` where the main thread is (else it is only recorded).
_raising = True


def _stop(signum: int, frame: FrameType | None) -> None:
    global received, received_at
    if received is not None:
        return  # already stopping: let the command write what it has
    received, received_at = signum, time.monotonic()
    if _raising:
        raise Stopped(signum)


def _install(raising: bool) -> None:
    global received, _raising
    received, _raising = None, raising
    for s in STOPPING:
        signal.signal(s, _stop)


@contextlib.contextmanager
def stopping_on_signals() -> Iterator[None]:
    """While inside, SIGINT, SIGTERM and SIGHUP raise :class:`Stopped` (once) in the main thread, except in
    :func:`deferred` sections."""
    global received, _raising
    received = None
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in STOPPING}
    _install(raising=True)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _raising = True


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A section that a signal must not cut at an arbitrary point (waiting on other processes through locks and
    pipes, writing results): inside, a stopping signal is recorded in :data:`received`, not raised; the section
    polls :func:`stop_requested` and ends itself. A :func:`raising` section inside it is cut as usual."""
    global _raising
    before, _raising = _raising, False
    try:
        yield
    finally:
        _raising = before


@contextlib.contextmanager
def raising() -> Iterator[None]:
    """A section of pure computation (a run's ticks) that a stopping signal ends where it is: :class:`Stopped`
    is raised at once, also for a signal recorded before the section began."""
    global _raising
    before, _raising = _raising, True
    try:
        check()
        yield
    finally:
        _raising = before


def hold() -> None:
    """From here to the command's end, outside :func:`raising` sections, a signal is recorded, not raised: what
    follows writes results, and a signal waits for them to be written whole (the command then exits with its
    code)."""
    global _raising
    _raising = False


def time_left() -> float:
    """What is left of the ending's budget since the signal [s] (all of it before any signal)."""
    return ENDING_BUDGET if received is None else ENDING_BUDGET - (time.monotonic() - received_at)


def stop_requested() -> bool:
    """Whether a stopping signal has been received."""
    return received is not None


def check() -> None:
    """Raise :class:`Stopped` if a stopping signal has been received."""
    if received is not None:
        raise Stopped(received)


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
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def worker_signals() -> None:
    """A worker process records the stopping signals between runs (its parent handles the command's ending);
    :func:`interruptible_run` makes them end the run it is in. A signal delivered twice (the group's and the
    parent's forwarded one) counts once."""
    _install(raising=False)


@contextlib.contextmanager
def interruptible_run() -> Iterator[None]:
    """A worker's run: a stopping signal ends it where it is (:class:`Stopped`), also one received before the
    run began (a worker that was between runs when its parent stopped starts no other)."""
    with raising():
        yield
