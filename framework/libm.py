"""tanh and cbrt, elementwise, rounded as the C library rounds them.

NumPy computes these with its own SIMD code where the CPU has it (AVX-512
on this project's machines), and that code differs from the C library's in
the last bit on many arguments (of 200 000 samples: tanh 62 254, cbrt
106 002). One last bit matters here: the closed
loop is sensitive to it (the observer's sign(e1)), and the compiled loop
(compiled_loop.py), whose kernels call the C library, must give the plain
blocks' numbers bit for bit. So every block that needs one of these
functions calls it from here: the Coulomb friction's tanh, the TOSM
injections' cube root. (The Chebyshev nodes need no such function: they
come from the recursion, plain arithmetic.)

The reference is CPython's ``math`` module, which calls the C library. The
arrays are run through a small numba loop that calls the same C functions;
at first use a probe checks that loop against ``math`` on a sample, and if
it differs (or numba is missing), a Python loop over ``math`` is used
instead: slower, the same numbers.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .kernel import HAVE_NUMBA, kernel

TANH, CBRT = range(2)
_MATH = {TANH: math.tanh, CBRT: math.cbrt}


@kernel
def _loop(kind, x, out):
    for i in range(x.size):
        if kind == TANH:
            out[i] = math.tanh(x[i])
        else:
            out[i] = np.cbrt(x[i])  # lowered to the C library's cbrt (numba has no math.cbrt); probed below


@functools.cache
def _use_compiled() -> bool:
    """Whether the numba loop equals CPython's math module on a probe sample (checked once per process)."""
    if not HAVE_NUMBA:
        return False
    try:
        _loop(TANH, np.zeros(1), np.zeros(1))
    except Exception:  # pragma: no cover - numba present but unable to compile: the Python loop serves
        return False
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0.0, 1.0, 4000), rng.normal(0.0, 1e-3, 2000), rng.normal(0.0, 30.0, 2000),
                        [0.0, -0.0, 1.0, -1.0, 1e-300, 5e-324]])
    for kind in (TANH, CBRT):
        ours = np.empty_like(x)
        _loop(kind, x, ours)
        if not np.array_equal(ours, _python(kind, x)):
            return False
    return True


def _python(kind: int, x: np.ndarray) -> np.ndarray:
    function = _MATH[kind]
    return np.fromiter((function(v) for v in x.ravel()), dtype=float, count=x.size).reshape(x.shape)


def _apply(kind: int, x) -> np.ndarray:
    x = np.require(np.asarray(x, dtype=float), requirements="C")  # keeps a 0-d shape
    if not _use_compiled():
        return _python(kind, x)
    out = np.empty_like(x)
    _loop(kind, x.reshape(-1), out.reshape(-1))
    return out


def tanh(x) -> np.ndarray:
    """tanh of each entry, as the C library rounds it."""
    return _apply(TANH, x)


def cbrt(x) -> np.ndarray:
    """The real cube root of each entry, as the C library rounds it."""
    return _apply(CBRT, x)
