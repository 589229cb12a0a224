"""The command line's number types: each option's value checked where argparse reads it.

A bad value ends the command before anything runs, as argparse ends it for
an unknown option: exit 2, ``error: argument --duration: must be a finite
number > 0 [s], got 'inf'``. The ranges here are what the option can mean;
what a value costs (a run's length against memory) is checked where the
run is built (framework/resources.py).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable


def number(low: float | None = None, *, strict: bool = False, high: float | None = None, unit: str = ""
           ) -> Callable[[str], float]:
    """A finite float ≥ ``low`` (> with ``strict``) and ≤ ``high``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or not _within(value, low, strict, high):
            raise argparse.ArgumentTypeError(f"must be a finite number {_range(low, strict, high)}{unit}, "
                                             f"got {text!r}")
        return value

    return parse


def whole(low: int = 0, high: int | None = None) -> Callable[[str], int]:
    """A whole number in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number {_range(low, False, high)}, got {text!r}"
                                             ) from None
        if not _within(value, low, False, high):
            raise argparse.ArgumentTypeError(f"must be a whole number {_range(low, False, high)}, got {text!r}")
        return value

    return parse


def numbers(low: float = 0.0, *, strict: bool = True, high: float | None = None, unit: str = ""
            ) -> Callable[[str], list[float]]:
    """A comma-separated list of at least one finite number > ``low`` (≥ without ``strict``), ≤ ``high``."""
    one = number(low, strict=strict, high=high, unit=unit)

    def parse(text: str) -> list[float]:
        items = [item.strip() for item in text.split(",")]
        if not text.strip() or not all(items):
            raise argparse.ArgumentTypeError(f"must be comma-separated numbers {_range(low, strict, high)}{unit}, "
                                             f"got {text!r}")
        return [one(item) for item in items]

    return parse


def names(text: str) -> list[str]:
    """A comma-separated list of at least one name, none of them empty, none twice."""
    items = [item.strip() for item in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"must be comma-separated names, none of them empty, got {text!r}")
    if len(set(items)) != len(items):
        raise argparse.ArgumentTypeError(f"names a value twice: {text!r}")
    return items


def _within(value: float, low: float | None, strict: bool, high: float | None) -> bool:
    if low is not None and (value <= low if strict else value < low):
        return False
    return high is None or value <= high


def _range(low: float | None, strict: bool, high: float | None) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if strict else '≥'} {low:g}")
    if high is not None:
        parts.append(f"≤ {high:g}")
    return " and ".join(parts)


#: A local cluster's workers, at most, per core of this machine: each is a process with a single-threaded
#: simulation, so more than a few per core only adds start-up time and memory.
WORKERS_PER_CORE = 4


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def scheduler(text: str) -> str:
    """``local:N`` (1 ≤ N ≤ WORKERS_PER_CORE × the cores) or ``tcp://HOST:PORT`` (a port in 1–65535)."""
    if text.startswith("local:"):
        most = WORKERS_PER_CORE * cores()
        count = text.split(":", 1)[1]
        if not count.isdecimal() or not 1 <= int(count) <= most:
            raise argparse.ArgumentTypeError(
                f"local:N needs a whole number of worker processes N from 1 to {most} ({WORKERS_PER_CORE} per core "
                f"of this machine's {cores()}), got {text!r}")
        return f"local:{int(count)}"
    if text.startswith("tcp://"):
        host, _, port = text[len("tcp://"):].rpartition(":")
        if not host or not port.isdecimal() or not 1 <= int(port) <= 65535:
            raise argparse.ArgumentTypeError(f"tcp://HOST:PORT needs a host and a port from 1 to 65535, got {text!r}")
        return text
    raise argparse.ArgumentTypeError(f"must be local:N or tcp://HOST:PORT, got {text!r}")
