"""The velocity observers' steps (framework/observers/ states each observer's equations).

Sliding-mode observers (TOSM, SOSM, Levant), per joint, with e1 = y ⊖ x̂1
and one internal step of length h with the sample y_k and the torque τ_k
held; ``f`` is the nominal forward dynamics ABA(y, x̂2, τ) (zero for the
model-free Levant differentiator, whose third state x̂3 takes ẑ's place), fed
with τ − b x̂2 − F tanh(x̂2 / ε) where the model states joint damping b and
friction F:

    u1 = k1 |e1|^α sign e1,  u2 = k2 |e1|^β sign e1,  u3 = k3 sign e1
    (TOSM and Levant: α = 2/3, β = 1/3; SOSM: α = 1/2, β = 0, no u3)

    euler:  x̂1 ← x̂1 ⊕ h (x̂2 + u1),  x̂2 ← x̂2 + h (f + ẑ + u2)
    taylor: x̂1 ← x̂1 ⊕ (h (x̂2 + u1) + h²/2 (f + ẑ + u2)),  x̂2 ← x̂2 + h (f + ẑ + u2) + h²/2 u3
    semi-implicit: e⁺ solves e⁺ + h k1 |e⁺|^α sign e⁺ = e1 − h x̂2 − h²/2 (f + ẑ); u2, u3 from e⁺;
            x̂1 ← x̂1 ⊕ (e1 − e⁺),  x̂2 ← x̂2 + h (f + ẑ + u2) + h²/2 u3
    ẑ ← ẑ + h u3
"""

from __future__ import annotations

import numpy as np

from ..layout import EULER, GF, LEVANT, SEMI_IMPLICIT, SF, SOSM, TAYLOR, TOSM, TRUE_VELOCITY
from .controllers import joint_friction
from .jit import kernel
from .lie import difference, integrate, sign_of


@kernel
def implicit_error(predicted, c, square_root):
    """The e solving e + c |e|^α sign(e) = predicted (α = 1/2 if ``square_root``, else 2/3), c ≥ 0."""
    target = abs(predicted)
    sign = sign_of(predicted)
    if square_root:  # e = z², z² + c z = |r|
        z = 0.5 * (np.sqrt(c * c + 4.0 * target) - c)
        return sign * z * z
    # α = 2/3: e = z³, z³ + c z² = |r|; convex in z ≥ 0, so Newton from above converges monotonically.
    z = np.cbrt(target)
    for _ in range(60):
        g = z * z * (z + c) - target
        slope = z * (3.0 * z + 2.0 * c)
        if slope <= 1e-300:
            break
        step = g / slope
        z = max(z - step, 0.0)
        if abs(step) <= 1e-15 * z:
            break
    return sign * z * z * z


@kernel
def sliding_mode_step(S, G, f):
    """One internal step of every live sliding-mode scenario (module docstring); f flat, n nv + j."""
    nv = G.shape[2]
    for n in range(S.shape[1]):
        kind = G[GF.OBSERVER, n, 0]
        if G[GF.ALIVE, n, 0] == 0 or kind < TOSM or kind > LEVANT:  # < TOSM: an observer in Python
            continue
        h = S[SF.OBSERVER_STEP, n, 0]
        hh = 0.5 * h * h
        scheme = G[GF.DISCRETISATION, n, 0]
        second_order = kind == SOSM
        third = SF.X3 if kind == LEVANT else SF.Z
        known = G[GF.JOINT_FRICTION, n, 0] != 0
        for j in range(nv):
            e1 = difference(G, n, j, S[SF.X1, n], S[SF.Y, n])
            nominal = f[n * nv + j] + (0.0 if second_order else S[third, n, j])
            if scheme == SEMI_IMPLICIT:
                error = implicit_error(e1 - h * S[SF.X2, n, j] - hh * nominal, h * S[SF.K1, n, j], second_order)
            else:
                error = e1
            sign = sign_of(error)
            if second_order:
                u1 = S[SF.K1, n, j] * np.sqrt(abs(error)) * sign
                u2 = S[SF.K2, n, j] * sign
                u3 = 0.0
            else:
                root = np.cbrt(abs(error))
                u1 = S[SF.K1, n, j] * root * root * sign
                u2 = S[SF.K2, n, j] * root * sign
                u3 = S[SF.K3, n, j] * sign
            velocity_rate = nominal + u2
            if scheme == EULER:
                position_step = h * (S[SF.X2, n, j] + u1)
                velocity_step = h * velocity_rate
            elif scheme == TAYLOR:
                position_step = h * (S[SF.X2, n, j] + u1) + hh * velocity_rate
                velocity_step = h * velocity_rate + hh * u3
            else:
                position_step = e1 - error
                velocity_step = h * velocity_rate + hh * u3
            integrate(G, n, j, S[SF.X1, n], position_step, S[SF.X1, n])
            S[SF.X2, n, j] = S[SF.X2, n, j] + velocity_step
            if not second_order:
                S[third, n, j] = S[third, n, j] + h * u3
            if known:  # the next internal step's ABA sees τ minus the joint friction at the new x̂2
                S[SF.TAU_NET, n, j] = S[SF.TAU, n, j] - joint_friction(S, n, j)


@kernel
def sampled_step(S, G):
    """After the sample y_k+1 (S[SAMPLE]): the finite-difference observer, v_raw = (y_k+1 ⊖ x̂1) / dt and
    x̂2 ← x̂2 + α (v_raw − x̂2), x̂1 ← y_k+1; or the true velocity, x̂2 ← q̇. Sliding modes are left alone."""
    for n in range(S.shape[1]):
        kind = G[GF.OBSERVER, n, 0]
        if G[GF.ALIVE, n, 0] == 0 or kind <= LEVANT:
            continue
        dt, alpha = S[SF.CONTROL_PERIOD, n, 0], S[SF.FD_ALPHA, n, 0]
        for j in range(G.shape[2]):
            if kind == TRUE_VELOCITY:
                S[SF.X2, n, j] = S[SF.V, n, j]
            else:
                raw = difference(G, n, j, S[SF.X1, n], S[SF.SAMPLE, n]) / dt
                S[SF.X2, n, j] = S[SF.X2, n, j] + alpha * (raw - S[SF.X2, n, j])
        for i in range(S.shape[2]):
            S[SF.X1, n, i] = S[SF.SAMPLE, n, i]

