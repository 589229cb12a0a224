"""How the project compiles its numba kernels (compiled_loop.py, libm.py): one decorator, one set of flags."""

from __future__ import annotations

try:
    from numba import njit, typeof
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a dependency; this keeps the plain loop usable without it
    HAVE_NUMBA = False
    typeof = None


def kernel(function):
    """Compile ``function`` with numba, cached on disk (where no cache directory is writable, compiled in
    each process instead). No fast-math: IEEE operations in source order (numba's own np.cbrt sets it
    locally, and is lowered to the C library's cbrt; the probes check the result). NumPy's error model:
    x / 0 is ±inf or NaN, as in the plain blocks, not a ZeroDivisionError. Without numba, ``function``
    itself."""
    if not HAVE_NUMBA:  # pragma: no cover
        return function
    try:
        return njit(cache=True, error_model="numpy")(function)
    except RuntimeError:  # numba found no writable place for its cache
        return njit(error_model="numpy")(function)


def entry_point(dispatcher, *example):
    """The kernel's compiled function for the types of ``example`` (compiled, or loaded from numba's cache,
    now): a call to it skips the dispatcher's per-call type resolution. It must then only be given
    arguments of those types: an entry point checks none."""
    return dispatcher.compile(tuple(typeof(x) for x in example))
