"""⊕ and ⊖ per degree of freedom: vector-space joints (+, −) and continuous joints (SO(2), as Pinocchio).

A continuous joint's configuration is (cos θ, sin θ); its integrate and
difference are formed here in Pinocchio's own operation order (rotation,
then first-order renormalisation; the log of the relative rotation), and
tests/test_kernels.py checks them against ``pin.integrate`` and
``pin.difference``.
"""

from __future__ import annotations

import numpy as np

from ..layout import KF
from .jit import kernel

#: The fields of the joint layout (framework/layout.py concatenates every kernel module's): (role, names).
FLOAT_FIELDS = (("parameter", "NEUTRAL"),)  # the neutral configuration (nq)
INTEGER_FIELDS = (("parameter", "IQ CIRCLE"),)  # per degree of freedom: its first configuration column; continuous?


@kernel
def sign_of(x):
    """np.sign of one float (numba's own np.sign costs 0.5 s to compile)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x


@kernel
def so2_integrate(c, s, omega):
    """(cos, sin) of a continuous joint advanced by omega."""
    sin_omega, cos_omega = np.sin(omega), np.cos(omega)
    c1 = cos_omega * c - sin_omega * s
    s1 = sin_omega * c + cos_omega * s
    factor = (3.0 - (c1 * c1 + s1 * s1)) / 2.0
    return c1 * factor, s1 * factor


@kernel
def so2_difference(c0, s0, c1, s1):
    """The angle from (c0, s0) to (c1, s1)."""
    r00 = c0 * c1 + s0 * s1
    r10 = c0 * s1 - s0 * c1
    trace = r00 + r00
    if trace > 2.0:
        return 0.0
    if trace < -2.0:
        return np.pi if r10 >= 0.0 else -np.pi
    if trace > 2.0 - 1e-2:
        return np.arcsin((r10 - (-r10)) / 2.0)
    return np.arccos(trace / 2.0) if r10 >= 0.0 else -np.arccos(trace / 2.0)


@kernel
def difference(K, n, j, q0, q1):
    """(q1 ⊖ q0) on degree of freedom j of scenario n (q0, q1: configurations; K: the joint layout)."""
    i = K[KF.IQ, n, j]
    if K[KF.CIRCLE, n, j] != 0:
        return so2_difference(q0[i], q0[i + 1], q1[i], q1[i + 1])
    return q1[i] - q0[i]


@kernel
def integrate(K, n, j, q, dv, out):
    """out ← q ⊕ dv on degree of freedom j of scenario n (out may be q; K: the joint layout)."""
    i = K[KF.IQ, n, j]
    if K[KF.CIRCLE, n, j] != 0:
        c, s = so2_integrate(q[i], q[i + 1], dv)
        out[i] = c
        out[i + 1] = s
    else:
        out[i] = q[i] + dv
