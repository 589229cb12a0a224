"""How the project compiles its kernels: one decorator, one set of flags."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit, typeof


def kernel(function: Callable[..., Any]) -> Any:
    """Compile ``function`` with numba, cached on disk (where no cache directory is writable, compiled in
    each process instead). No fast-math: IEEE operations in source order, so that a scenario's numbers do
    not depend on the batch it runs in. NumPy's error model: x / 0 is ±inf or NaN, not a ZeroDivisionError
    (a diverging run is caught by the bound check and reported by joint)."""
    try:
        return njit(cache=True, error_model="numpy")(function)
    except RuntimeError:  # pragma: no cover - numba found no writable place for its cache
        return njit(error_model="numpy")(function)


def entry_point(dispatcher: Any, *example: Any) -> Any:
    """The kernel's compiled function for the types of ``example``: a call to it skips numba's per-call type
    dispatch (about 0.15 µs of a 0.3 µs call). It must then only be given arguments of those types."""
    return dispatcher.compile(tuple(typeof(x) for x in example))
