"""What a run or a study will hold in memory, checked before anything is allocated.

A run keeps its time series (seven per-joint arrays per scenario, every
tick, and a copy as the logs are cut); a study keeps its draws and one row
per run. Asking for more than the machine has would be met by the kernel
killing the process minutes later, or by a swap storm; instead the command
stops at once with exit 2, saying what it would need, what is available,
and which key or option sets the size.
"""

from __future__ import annotations

import math
import os

from .exceptions import InputError

#: Of the memory available when a run is built, how much one run or study may plan to use.
SHARE = 0.8


def available_bytes() -> int:
    """Memory available to a new allocation now [bytes]: Linux's MemAvailable, else the physical memory."""
    try:
        with open("/proc/meminfo") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 1 << 34  # unknown: assume 16 GiB


def size_text(count: float) -> str:
    """A number of bytes as people read it (3.2 GiB)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if count < 1024 or unit == "PiB":
            return f"{count:.3g} {unit}"
        count /= 1024
    return f"{count:.3g} EiB"


def check_fits(needed: float, what: str, advice: str) -> None:
    """An InputError if ``needed`` bytes (for ``what``) exceed SHARE of the available memory; ``advice`` says
    which key or option makes it smaller."""
    available = available_bytes()
    if not math.isfinite(needed) or needed > SHARE * available:
        shown = size_text(needed) if math.isfinite(needed) else "more memory than exists"
        raise InputError(f"{what} needs {shown}; this machine has {size_text(available)} available: {advice}")


def run_bytes(ticks: float, scenarios: int, coordinates: int) -> float:
    """What a run of ``scenarios`` scenarios over ``ticks`` ticks holds [bytes]: the seven logged series per
    joint and their cut copies, the reference and the times (framework/simulation.py)."""
    return 8.0 * ticks * (2 * 7 * scenarios * coordinates + 3 * coordinates + 2)
