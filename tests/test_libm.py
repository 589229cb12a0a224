"""libm.py: tanh and cbrt as the C library (CPython's math module) rounds them, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from framework import libm
from framework.uncertainty import ViscousCoulombFriction


def _sample() -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.concatenate([rng.normal(0.0, 1.0, 3000), rng.normal(0.0, 1e-4, 1000), rng.normal(0.0, 50.0, 1000),
                           [0.0, -0.0, 1e-310, -1e-310, 20.0, -20.0, 1e300]])


@pytest.mark.parametrize("name,reference", [("tanh", math.tanh), ("cbrt", math.cbrt)])
@pytest.mark.parametrize("compiled", [True, False])
def test_equals_the_math_module_bit_for_bit(monkeypatch, name, reference, compiled):
    """Both paths (the numba loop and the Python fallback) give math's numbers, signed zeros included."""
    monkeypatch.setattr(libm, "_use_compiled", lambda: compiled)
    x = _sample()
    ours = getattr(libm, name)(x)
    expected = np.array([reference(v) for v in x])
    assert ours.tobytes() == expected.tobytes()


def test_the_probe_accepts_the_numba_loop_on_this_machine():
    libm._use_compiled.cache_clear()
    assert libm._use_compiled() is True


@pytest.mark.parametrize("shape", [(), (5,), (3, 4), (2, 3, 2)])
def test_keeps_the_shape_and_does_not_touch_its_argument(shape):
    x = np.random.default_rng(1).normal(size=shape)
    before = x.copy()
    for function in (libm.tanh, libm.cbrt):
        assert function(x).shape == np.shape(x)
    assert np.array_equal(x, before)
    transposed = np.random.default_rng(2).normal(size=(4, 3)).T  # not C-contiguous
    assert np.array_equal(libm.tanh(transposed), np.vectorize(math.tanh)(transposed))


def test_coulomb_friction_uses_the_c_library_tanh():
    """The plant's friction b q̇ + F_c tanh(q̇ / ε), formed with math.tanh: the compiled kernels' numbers."""
    rng = np.random.default_rng(3)
    viscous, coulomb, v = rng.uniform(0, 1, 200), rng.uniform(0, 2, 200), rng.normal(0, 0.05, 200)
    term = ViscousCoulombFriction(viscous, coulomb, smoothing=0.01)
    expected = viscous * v + coulomb * np.array([math.tanh(x / 0.01) for x in v])
    assert term.torque(0.0, np.zeros(200), v).tobytes() == expected.tobytes()
