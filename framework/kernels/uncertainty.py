"""The plant's unmodelled forces d(t, q, q̇), one line per term (framework/uncertainty.py states them)."""

from __future__ import annotations

import math

import numpy as np

from ..layout import KF, PF, SF
from .jit import kernel

#: The uncertainty terms' coefficients and flags (framework/layout.py).
FLOAT_FIELDS = (("parameter", "QUADRATIC SINE_AMPLITUDE SINE_FREQUENCY VISCOUS COULOMB LOAD_AMPLITUDE LOAD_PHASE DRY "
                              "SMOOTHING LOAD_FREQUENCY STICTION_BAND"),)
INTEGER_FIELDS = (("parameter", "HAS_QUADRATIC HAS_SINE HAS_FRICTION HAS_LOAD HAS_DRY"),)


@kernel
def disturbance(S, G, P, K, n, t):
    """S[TE] ← τ − d(t, q_s, q̇_s) for scenario n at the RK4 stage's state, the terms summed in this order."""
    quadratic, sine, friction, load = (K[KF.HAS_QUADRATIC, n, 0] != 0, K[KF.HAS_SINE, n, 0] != 0,
                                       K[KF.HAS_FRICTION, n, 0] != 0, K[KF.HAS_LOAD, n, 0] != 0)
    dry, band = K[KF.HAS_DRY, n, 0] != 0, P[PF.STICTION_BAND, n, 0]
    for j in range(G.shape[2]):
        v = S[SF.VS, n, j]
        total = 0.0
        if quadratic:  # on vector-space joints (the scenario refuses it elsewhere): q's column IQ is the angle
            q = S[SF.QS, n, K[KF.IQ, n, j]]
            total = total + P[PF.QUADRATIC, n, j] * q * q
        if sine:
            total = total + P[PF.SINE_AMPLITUDE, n, j] * np.sin(P[PF.SINE_FREQUENCY, n, j] * v)
        if friction:
            total = total + (P[PF.VISCOUS, n, j] * v
                             + P[PF.COULOMB, n, j] * math.tanh(v / P[PF.SMOOTHING, n, 0]))
        if load:
            total = total + P[PF.LOAD_AMPLITUDE, n, j] * np.sin(P[PF.LOAD_FREQUENCY, n, 0] * t + P[PF.LOAD_PHASE, n, j])
        if dry:  # Karnopp: F sign(q̇) when sliding; in the stick band, as much as the joint's net torque, up to F
            limit = P[PF.DRY, n, j]
            if abs(v) > band:
                total = total + (limit if v > 0.0 else -limit)
            else:
                pushing = S[SF.TAU, n, j] - total
                total = total + min(max(pushing, -limit), limit)
        S[SF.TE, n, j] = S[SF.TAU, n, j] - total


@kernel
def disturbance_rows(S, G, P, K, times):
    """d at each row n's stage state and time times[n] (S[TE] with τ = 0 negated): the terms along a
    sampled motion, one row per sample."""
    for n in range(S.shape[1]):
        for j in range(G.shape[2]):
            S[SF.TAU, n, j] = 0.0
        disturbance(S, G, P, K, n, times[n])
        for j in range(G.shape[2]):
            S[SF.TE, n, j] = -S[SF.TE, n, j]


@kernel
def dissipation_slope(S, G, P, K, n, j):
    """∂d_j/∂q̇_j at the stage state, the velocity-dependent terms only, at least 0 [N·m·s/rad]: the viscous b,
    the smoothed Coulomb F_c / (ε cosh²(q̇/ε)) and the velocity sine's A ω cos(ω q̇) where positive (the dry
    friction's stick band is a constraint, not a slope: none)."""
    v = S[SF.VS, n, j]
    slope = 0.0
    if K[KF.HAS_SINE, n, 0] != 0:
        slope = P[PF.SINE_AMPLITUDE, n, j] * P[PF.SINE_FREQUENCY, n, j] * np.cos(P[PF.SINE_FREQUENCY, n, j] * v)
    if K[KF.HAS_FRICTION, n, 0] != 0:
        smoothing = P[PF.SMOOTHING, n, 0]
        slope = slope + P[PF.VISCOUS, n, j]
        x = abs(v) / smoothing
        if x < 40.0:  # beyond, cosh² overflows and the slope is below 10⁻³⁴ F_c / ε
            c = math.cosh(x)
            slope = slope + P[PF.COULOMB, n, j] / (smoothing * c * c)
    return max(slope, 0.0)
