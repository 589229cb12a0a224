"""How the project compiles its kernels: one decorator, one set of flags, one cache per version of them.

numba caches each compiled kernel on disk, keyed on its own source file; a
kernel that calls a kernel of another file would keep its old machine code
when only that other file changes (and crash on a changed layout). So the
cache lives in a folder named after a hash of every kernel source and of the
layout: any change to them starts a new cache. The folder is under
``$NUMBA_CACHE_DIR`` if set, else under the user's cache directory.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numba import njit, typeof
from numba.core import config as _numba_config
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic

numba_config: Any = _numba_config  # its settings are set at run time: no types to check


def _cache_dir() -> str:
    package = Path(__file__).resolve().parents[1]
    sources = sorted(package.glob("kernels/*.py")) + [package / "layout.py", package / "exceptions.py"]
    digest = hashlib.sha256(b"".join(path.read_bytes() for path in sources)).hexdigest()[:16]
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "onn-tosm-framework")
    return os.path.join(base, f"kernels-{digest}")


#: Where this version of the kernels is cached (module docstring).
CACHE_DIR = _cache_dir()


def kernel(function: Callable[..., Any]) -> Any:
    """Compile ``function`` with numba, cached on disk in ``CACHE_DIR`` (where no cache directory is writable,
    compiled in each process instead). No fast-math: IEEE operations in source order, so that a scenario's numbers do
    not depend on the batch it runs in. NumPy's error model: x / 0 is ±inf or NaN, not a ZeroDivisionError
    (a diverging run is caught by the bound check and reported by joint)."""
    previous, numba_config.CACHE_DIR = numba_config.CACHE_DIR, CACHE_DIR  # for these kernels only
    try:
        return njit(cache=True, error_model="numpy")(function)
    except RuntimeError:  # pragma: no cover - numba found no writable place for its cache
        return njit(error_model="numpy")(function)
    finally:
        numba_config.CACHE_DIR = previous


def entry_point(dispatcher: Any, *example: Any) -> Any:
    """The kernel's compiled function for the types of ``example``: a call to it skips numba's per-call type
    dispatch (about 0.15 µs of a 0.3 µs call). It must then only be given arguments of those types."""
    return dispatcher.compile(tuple(typeof(x) for x in example))


@intrinsic
def read_only(typingctx: Any, array: Any) -> Any:
    """``array`` typed read-only: the same memory, through which numba refuses to compile a write (the
    parameters split off a packed buffer, framework/layout.py, typed as ``State.arrays`` gives them)."""
    result = array.copy(readonly=True)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return impl_ret_borrowed(context, builder, result, args[0])
    return result(array), codegen
