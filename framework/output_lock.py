"""One ``--out``, one run: the lock a command holds on its output directory while it writes there.

A command that writes into a directory first takes ``DIR/.framework.lock``: an exclusive ``flock`` on the
file, which names the process (its id, its command line, when it started, the host). A second command given
the same directory while the first lives is refused, naming the first. The kernel releases the lock when the
process that holds it ends, however it ends (its worker processes, which share it, included), so a lock file
left behind by a command killed with SIGKILL is free: the next command takes it over, with a note naming the
process that left it. On its way out the command removes the file, and the directory too where the command
created it and left nothing in it (a command refused after the lock was taken leaves no directory behind).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from .exceptions import InputError

#: The lock file's name inside the output directory.
LOCK_NAME = ".framework.lock"


def _holder(text: str) -> str:
    """Who a lock file names, as a phrase ("process 123 (framework track ...), since 12:00:01 on host")."""
    try:
        info = json.loads(text)
        return (f"process {int(info['pid'])} ({info['command']}), since {info['started']}"
                + (f" on {info['host']}" if info.get("host") != socket.gethostname() else ""))
    except (ValueError, KeyError, TypeError):
        return "a process that left no readable record"


@contextlib.contextmanager
def output_lock(directory: str | Path, command: str, option: str = "--out") -> Iterator[list[str]]:
    """Hold the lock of ``directory`` (created if missing) for ``command`` (its command line) while inside;
    yields the notes to print (a stale lock taken over). An InputError naming ``option`` and the live process if
    another command holds it."""
    directory = Path(directory)
    created = []
    missing = directory.absolute()
    while not missing.exists():
        created.append(missing)
        missing = missing.parent
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / LOCK_NAME
    notes: list[str] = []
    while True:
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(_read(descriptor))
            os.close(descriptor)
            raise InputError(f"{option} {directory}: another command is writing there: {holder}; wait for it to "
                             f"end, or give another {option}") from None
        with contextlib.suppress(FileNotFoundError):
            if os.fstat(descriptor).st_ino == os.stat(path).st_ino:
                break  # the file at the path is the one locked (not one its last holder removed meanwhile)
        os.close(descriptor)
    previous = _read(descriptor)
    if previous.strip():
        notes.append(f"{option} {directory}: took over the lock of {_holder(previous)}, which ended without "
                     "releasing it")
    record = {"pid": os.getpid(), "command": command,
              "started": time.strftime("%Y-%m-%d %H:%M:%S"), "host": socket.gethostname()}
    os.ftruncate(descriptor, 0)
    os.pwrite(descriptor, (json.dumps(record) + "\n").encode(), 0)
    try:
        yield notes
    finally:
        with contextlib.suppress(OSError):
            if os.fstat(descriptor).st_ino == os.stat(path).st_ino:
                path.unlink()
        os.close(descriptor)
        for folder in created:  # the deepest first
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty


def _read(descriptor: int) -> str:
    try:
        return os.pread(descriptor, 4096, 0).decode("utf-8", "replace")
    except OSError:
        return ""
