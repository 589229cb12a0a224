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

With adapted gains (framework/observers/adaptation.py) each step first
scales the gains by ρ and updates ρ (``adapted_gains``); with the model-free
twin, the TOSM observer and the twin each take that step on their own
states and the one chosen per joint is copied into x̂1, x̂2, ẑ (``twin_step``).
"""

from __future__ import annotations

import numpy as np

from ..layout import GF, KF, PF, SF
from .jit import kernel
from .lie import difference, integrate, sign_of

#: The observers' fields (framework/layout.py). State: x̂1, x̂2, ẑ (Levant, Kalman: x̂3, the q̈ estimate), and,
#: when the TOSM observer runs beside its model-free twin, each one's own; the gain scale ρ (L = ρ L₀) and ρ when
#: |e1| last rose past the accuracy, for the observer and for its twin. Parameters: the gains in a row (its own, the
#: twin's), ρ's bounds (min, max) and start, the observer's and the twin's, the sensor's accuracy, the internal
#: step, the finite difference's α, the adaptation's rates, the Kalman filter's gains. Integers: the kind, internal
#: steps per sample (0: it reads samples only), the discretisation, whether it feeds the model's ABA, adapts, runs
#: a twin; per joint whether the twin gives the estimate; whether its first step since the reset was taken.
FLOAT_FIELDS = (("state", "X1 XM1 XF1 X2 Z X3 XM2 ZM XF2 XF3 GAIN_SCALE SCALE_BASE GAIN_SCALE_F SCALE_BASE_F"),
                ("parameter", "K1 K2 K3 KF1 KF2 KF3 SCALE_MIN SCALE_MAX SCALE_START SCALE_MIN_F SCALE_MAX_F "
                              "SCALE_START_F ACCURACY OBSERVER_STEP FD_ALPHA ADAPT_UP ADAPT_DOWN ADAPT_EPISODE "
                              "KALMAN_GAIN0 KALMAN_GAIN1 KALMAN_GAIN2"))
INTEGER_FIELDS = (("parameter", "OBSERVER INTERNAL_STEPS DISCRETISATION USES_MODEL ADAPTIVE TWIN"),
                  ("state", "MODEL_FREE STARTED"))

#: The values of K[OBSERVER], the equations an observer's kernel steps (NO_OBSERVER: a block written in Python,
#: which no kernel touches), and of K[DISCRETISATION].
NO_OBSERVER, TOSM, SOSM, LEVANT, FINITE_DIFFERENCE, TRUE_VELOCITY, KALMAN = range(7)
EULER, TAYLOR, SEMI_IMPLICIT = range(3)
DISCRETISATION_NAMES = ("euler", "taylor", "semi-implicit")

#: The discrete sliding accuracy's constant c in |e1| ≤ c L h³ (TOSM, Levant) and c L h² (SOSM).
DISCRETE_ACCURACY = 10.0
#: The twin gives the estimate once its bound L is below this fraction of the other's.
TWIN_SWITCH = 0.5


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
def adapted_gains(S, P, n, j, e1, h, second_order, gains, scale, base, low, high):
    """The gains of parameter fields ``gains`` (K1, K2, K3 in a row) at the scale ρ = S[scale] (L = ρ L₀:
    k1 ρ^(1/3), k2 ρ^(2/3), k3 ρ; SOSM k1 ρ^(1/2), k2 ρ), then ρ's update: up at ADAPT_UP [1/s] while |e1|
    exceeds what sliding leaves (the sensor's ACCURACY plus the discrete accuracy c L h³, c L h² for the SOSM),
    up to ADAPT_EPISODE times the ρ at which it rose past that level (kept in S[base], 0 below it) or to 1 (L₀)
    if that is more, down at ADAPT_DOWN otherwise, within [P[low], P[high]]."""
    rho = S[scale, n, j]
    if second_order:
        root = np.sqrt(rho)
        k1, k2, k3 = P[gains, n, j] * root, P[gains + 1, n, j] * rho, 0.0
        discrete = DISCRETE_ACCURACY * k2 * h * h
    else:
        root = np.cbrt(rho)
        k1, k2, k3 = P[gains, n, j] * root, P[gains + 1, n, j] * root * root, P[gains + 2, n, j] * rho
        discrete = DISCRETE_ACCURACY * k3 * h * h * h
    if abs(e1) > P[PF.ACCURACY, n, j] + discrete:
        if S[base, n, j] == 0.0:  # the error has just risen past what sliding leaves
            S[base, n, j] = rho
        rho = min(rho * (1.0 + h * P[PF.ADAPT_UP, n, 0]), max(S[base, n, j] * P[PF.ADAPT_EPISODE, n, 0], 1.0))
    else:
        S[base, n, j] = 0.0
        rho = rho * (1.0 - h * P[PF.ADAPT_DOWN, n, 0])
    S[scale, n, j] = min(max(rho, P[low, n, j]), P[high, n, j])
    return k1, k2, k3


@kernel
def bank_step(S, G, P, K, n, j, x1, x2, x3, gains, scale, base, low, high, f, second_order, adaptive):
    """One internal step of one sliding-mode observer on joint j (module docstring): its states in fields
    x1 (configuration), x2, x3 (ẑ, or Levant's q̈ estimate), its gains from parameter field ``gains`` on, its
    adaptation's ρ in ``scale`` and ``base``, ρ's bounds in parameter fields ``low``, ``high``; f the model's
    prediction (0 for a model-free observer)."""
    h = P[PF.OBSERVER_STEP, n, 0]
    hh = 0.5 * h * h
    scheme = K[KF.DISCRETISATION, n, 0]
    e1 = difference(K, n, j, S[x1, n], S[SF.Y, n])
    nominal = f + (0.0 if second_order else S[x3, n, j])
    if adaptive:
        k1, k2, k3 = adapted_gains(S, P, n, j, e1, h, second_order, gains, scale, base, low, high)
    else:
        k1, k2, k3 = P[gains, n, j], P[gains + 1, n, j], P[gains + 2, n, j]
    if scheme == SEMI_IMPLICIT:
        error = implicit_error(e1 - h * S[x2, n, j] - hh * nominal, h * k1, second_order)
    else:
        error = e1
    sign = sign_of(error)
    if second_order:
        u1 = k1 * np.sqrt(abs(error)) * sign
        u2 = k2 * sign
        u3 = 0.0
    else:
        root = np.cbrt(abs(error))
        u1 = k1 * root * root * sign
        u2 = k2 * root * sign
        u3 = k3 * sign
    velocity_rate = nominal + u2
    if scheme == EULER:
        position_step = h * (S[x2, n, j] + u1)
        velocity_step = h * velocity_rate
    elif scheme == TAYLOR:
        position_step = h * (S[x2, n, j] + u1) + hh * velocity_rate
        velocity_step = h * velocity_rate + hh * u3
    else:
        position_step = e1 - error
        velocity_step = h * velocity_rate + hh * u3
    integrate(K, n, j, S[x1, n], position_step, S[x1, n])
    S[x2, n, j] = S[x2, n, j] + velocity_step
    if not second_order:
        S[x3, n, j] = S[x3, n, j] + h * u3


@kernel
def copy_joint(K, n, j, source, target):
    """target ← source on joint j's configuration columns."""
    i = K[KF.IQ, n, j]
    target[i] = source[i]
    if K[KF.CIRCLE, n, j] != 0:
        target[i + 1] = source[i + 1]


@kernel
def twin_step(S, G, P, K, n, j, f):
    """The TOSM observer and its model-free twin (Levant's differentiator) on joint j, each with its own
    adapted gains; the one whose bound L is the smaller gives the estimate (X1, X2 and ẑ, which for the
    twin is its q̈ estimate minus f), switching when the other's L is below half its own."""
    bank_step(S, G, P, K, n, j, SF.XM1, SF.XM2, SF.ZM, PF.K1, SF.GAIN_SCALE, SF.SCALE_BASE, PF.SCALE_MIN,
              PF.SCALE_MAX, f, False, True)
    bank_step(S, G, P, K, n, j, SF.XF1, SF.XF2, SF.XF3, PF.KF1, SF.GAIN_SCALE_F, SF.SCALE_BASE_F, PF.SCALE_MIN_F,
              PF.SCALE_MAX_F, 0.0, False, True)
    bound_model = P[PF.K3, n, j] * S[SF.GAIN_SCALE, n, j]
    bound_free = P[PF.KF3, n, j] * S[SF.GAIN_SCALE_F, n, j]
    if G[GF.MODEL_FREE, n, j] == 0 and bound_free < TWIN_SWITCH * bound_model:
        G[GF.MODEL_FREE, n, j] = 1
    elif G[GF.MODEL_FREE, n, j] != 0 and bound_model < TWIN_SWITCH * bound_free:
        G[GF.MODEL_FREE, n, j] = 0
    if G[GF.MODEL_FREE, n, j] != 0:
        copy_joint(K, n, j, S[SF.XF1, n], S[SF.X1, n])
        S[SF.X2, n, j], S[SF.Z, n, j] = S[SF.XF2, n, j], S[SF.XF3, n, j] - f
    else:
        copy_joint(K, n, j, S[SF.XM1, n], S[SF.X1, n])
        S[SF.X2, n, j], S[SF.Z, n, j] = S[SF.XM2, n, j], S[SF.ZM, n, j]


@kernel
def start(S, G, P, K, n):
    """An observer's own initial values, at its first step since a reset (which zeroed its state): ρ at its
    start (the observer's and its twin's), and the twin's states from the estimate as set."""
    nv = G.shape[2]
    for j in range(nv):
        S[SF.GAIN_SCALE, n, j] = P[PF.SCALE_START, n, j]
        S[SF.GAIN_SCALE_F, n, j] = P[PF.SCALE_START_F, n, j]
    if K[KF.TWIN, n, 0] != 0:
        for j in range(nv):
            copy_joint(K, n, j, S[SF.X1, n], S[SF.XM1, n])
            copy_joint(K, n, j, S[SF.X1, n], S[SF.XF1, n])
            S[SF.XM2, n, j] = S[SF.XF2, n, j] = S[SF.X2, n, j]
            S[SF.ZM, n, j] = S[SF.XF3, n, j] = S[SF.Z, n, j]
    G[GF.STARTED, n, 0] = 1


@kernel
def sliding_mode_step(S, G, P, K, f):
    """One internal step of every live scenario whose observer steps between samples (module docstring);
    f flat, n nv + j."""
    nv = G.shape[2]
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0 or K[KF.INTERNAL_STEPS, n, 0] == 0:  # or it reads samples only (or is Python)
            continue
        kind = K[KF.OBSERVER, n, 0]
        second_order = kind == SOSM
        third = SF.X3 if kind == LEVANT else SF.Z
        adaptive = K[KF.ADAPTIVE, n, 0] != 0
        # A controller that feeds ẑ back (CTC + ẑ) would close a loop through the twin's ẑ = q̈̂ − f, f being
        # the prediction for a torque formed from that ẑ: the twin is for observers whose ẑ is not fed back.
        twin = K[KF.TWIN, n, 0] != 0 and K[KF.SUBTRACT_Z, n, 0] == 0
        if G[GF.STARTED, n, 0] == 0:
            start(S, G, P, K, n)
        for j in range(nv):
            if twin:
                twin_step(S, G, P, K, n, j, f[n * nv + j])
            else:
                bank_step(S, G, P, K, n, j, SF.X1, SF.X2, third, PF.K1, SF.GAIN_SCALE, SF.SCALE_BASE, PF.SCALE_MIN,
                          PF.SCALE_MAX, f[n * nv + j], second_order, adaptive)


@kernel
def sampled_step(S, G, P, K):
    """After the sample y_k+1 (S[SAMPLE]): the finite-difference observer, v_raw = (y_k+1 ⊖ x̂1) / dt and
    x̂2 ← x̂2 + α (v_raw − x̂2), x̂1 ← y_k+1; the Kalman filter (``kalman_step``); or the true velocity,
    x̂2 ← q̇. Sliding modes are left alone."""
    for n in range(S.shape[1]):
        kind = K[KF.OBSERVER, n, 0]
        if G[GF.STOPPED, n, 0] != 0:
            continue
        if kind == KALMAN:
            kalman_step(S, P, K, n)
            continue
        if kind != FINITE_DIFFERENCE and kind != TRUE_VELOCITY:
            continue
        dt, alpha = P[PF.CONTROL_PERIOD, n, 0], P[PF.FD_ALPHA, n, 0]
        for j in range(G.shape[2]):
            if kind == TRUE_VELOCITY:
                S[SF.X2, n, j] = S[SF.V, n, j]
            else:
                raw = difference(K, n, j, S[SF.X1, n], S[SF.SAMPLE, n]) / dt
                S[SF.X2, n, j] = S[SF.X2, n, j] + alpha * (raw - S[SF.X2, n, j])
        for i in range(S.shape[2]):
            S[SF.X1, n, i] = S[SF.SAMPLE, n, i]


@kernel
def kalman_step(S, P, K, n):
    """The steady-state Kalman filter of scenario n on each joint's constant-acceleration model
    (framework/observers/kalman.py): the prediction over the sample period T, x̂1 ⊕ (T x̂2 + T²/2 x̂3),
    x̂2 + T x̂3, x̂3, corrected by the gains (KALMAN_GAIN0-2) times the innovation y_k+1 ⊖ the predicted x̂1."""
    dt = P[PF.CONTROL_PERIOD, n, 0]
    for j in range(K.shape[2]):
        acceleration = S[SF.X3, n, j]
        velocity = S[SF.X2, n, j] + dt * acceleration
        integrate(K, n, j, S[SF.X1, n], dt * S[SF.X2, n, j] + 0.5 * dt * dt * acceleration, S[SF.X1, n])
        innovation = difference(K, n, j, S[SF.X1, n], S[SF.SAMPLE, n])
        integrate(K, n, j, S[SF.X1, n], P[PF.KALMAN_GAIN0, n, j] * innovation, S[SF.X1, n])
        S[SF.X2, n, j] = velocity + P[PF.KALMAN_GAIN1, n, j] * innovation
        S[SF.X3, n, j] = acceleration + P[PF.KALMAN_GAIN2, n, j] * innovation


@kernel
def finite_difference_series(raw, alpha, out):
    """The finite-difference observer's low-pass over a record: from out[0] (given: the estimate's start),
    out[k] = out[k − 1] + α (raw[k] − out[k − 1]) per column (raw: (T, nv) backward differences over the sample
    period)."""
    for k in range(1, raw.shape[0]):
        for j in range(raw.shape[1]):
            out[k, j] = out[k - 1, j] + alpha * (raw[k, j] - out[k - 1, j])
