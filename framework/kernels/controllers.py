"""The controllers' arithmetic around their one RNEA call (framework/controllers/ states the laws).

Before RNEA (``front``): e = q_d ⊖ y, ė = q̇_d − x̂2, a_ref = q̈_d + K_v ė + K_e e
(− ẑ for CTC + ẑ; PD + gravity: a_ref = 0, its torque K_P e + K_D ė in OUT), s = ė + Γ e,
the network's inputs (e, ė[, q̇_d]) per joint scaled by (2x − (a + b)) / (b − a) and clipped to [−1, 1], its output and
learning, and a_ref + f_ONN for the acceleration output; where the model
states joint damping b and friction F, their compensation at the reference
velocity q̇_r = θ q̇_d + λ e, c = b q̇_r + F tanh(q̇_r / ε) (framework/
controllers/dissipation.py says why), plus its joint springs at the measured
position, k (y − q_s); where the proposed controller adapts the payload and
the drives (framework/kernels/adaptation.py), their torque Y Δθ̂ at a_ref.
After RNEA (``torque``): τ = RNEA(y, x̂2, a_ref) + c (+ f_ONN for the torque
output) (+ Y Δθ̂), then saturated to ±limit, the saturated ticks counted per
joint; and τ − c, the torque the observer's ABA sees; then, on a tick not
saturated, the adaptation's update.
"""

from __future__ import annotations

import math

from ..layout import GF, KF, PF, SF
from .adaptation import adapt, adapted_torque
from .jit import kernel
from .lie import difference
from .onn import NO_NETWORK, nodes, output_and_learning

#: The controllers' fields (framework/layout.py). State: τ, held over the period. Scratch: a_ref (+ f),
#: f_ONN, s = ė + Γ e, τ minus the compensation c, c itself, the network's inputs scaled onto [-1, 1], and REST,
#: never written (zero), the velocity of a controller whose RNEA is taken at rest.
#: Parameters: the inputs' ranges (a + b, b - a), the gains, the torque limit, the model's joint damping b and
#: friction F, the compensation's λ, ε and θ per joint, dt η and dt σ, the model's joint springs' stiffness k and
#: rest position q_s. Integers: the network's kind, inputs per joint and flags (JOINT_FRICTION: the model states
#: joint torques RNEA leaves out), and PD: the gains are torques, PD + gravity (RNEA at rest, a_ref = 0, their
#: torque in OUT); the saturated ticks per joint.
FLOAT_FIELDS = (("state", "TAU"),
                ("scratch", "ACMD OUT SLIDE TAU_NET DISSIPATION UNIT0 UNIT1 UNIT2 REST"),
                ("parameter", "SUM0 SUM1 SUM2 SPAN0 SPAN1 SPAN2 KP KD GAMMA LIMIT DAMPING FRICTION DISSIPATION_GAIN "
                              "FRICTION_SMOOTHING DISSIPATION_SHARE LEARNING LEAK STIFFNESS REST_POSITION"))
INTEGER_FIELDS = (("parameter", "NETWORK INPUTS ACCELERATION_OUTPUT SUBTRACT_Z TENSOR JOINT_FRICTION PD"),
                  ("state", "SATURATED"))


@kernel
def front(S, G, P, K, R, k, indices, table, psi, W):
    """Every live scenario's controller up to its RNEA call, for tick k of the reference R (k, 3, nq):
    q_d, and q̇_d, q̈_d in the first nv columns."""
    nv = G.shape[2]
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        m, network = K[KF.INPUTS, n, 0], K[KF.NETWORK, n, 0]
        subtract_z = K[KF.SUBTRACT_Z, n, 0] != 0
        known = K[KF.JOINT_FRICTION, n, 0] != 0
        pd = K[KF.PD, n, 0] != 0
        adaptive = K[KF.ADAPT_PAYLOAD, n, 0] != 0 or K[KF.ADAPT_DRIVES, n, 0] != 0
        for j in range(nv):
            e = difference(K, n, j, S[SF.Y, n], R[k, 0])
            if adaptive or known:  # the reference velocity the compensation and the adapted drive terms take
                reference = P[PF.DISSIPATION_SHARE, n, j] * R[k, 1, j] + P[PF.DISSIPATION_GAIN, n, j] * e
                S[SF.REFERENCE_VELOCITY, n, j] = reference
            if known:  # the model's own joint torques: dissipation, and springs (on vector-space joints)
                spring = P[PF.STIFFNESS, n, j] * (S[SF.Y, n, K[KF.IQ, n, j]] - P[PF.REST_POSITION, n, j])
                S[SF.DISSIPATION, n, j] = joint_friction(P, n, j, reference) + spring
            ed = R[k, 1, j] - S[SF.X2, n, j]
            if pd:  # τ = K_P e + K_D ė + g(y) + c: the PD torque in OUT, RNEA at rest with no acceleration
                S[SF.OUT, n, j] = P[PF.KP, n, j] * e + P[PF.KD, n, j] * ed
                S[SF.ACMD, n, j] = 0.0
                continue
            a = R[k, 2, j] + P[PF.KD, n, j] * ed + P[PF.KP, n, j] * e
            if subtract_z:
                a = a - S[SF.Z, n, j]
            S[SF.ACMD, n, j] = a
            S[SF.SLIDE, n, j] = ed + P[PF.GAMMA, n, j] * e
            for c in range(m):
                x = e if c == 0 else (ed if c == 1 else R[k, 1, j])
                u = (2.0 * x - P[PF.SUM0 + c, n, j]) / P[PF.SPAN0 + c, n, j]
                if u < -1.0:
                    u = -1.0
                if u > 1.0:
                    u = 1.0
                S[SF.UNIT0 + c, n, j] = u
        if network != NO_NETWORK:
            nodes(S, K, n, indices, table, psi)
            output_and_learning(S, P, K, n, psi, W)
            if K[KF.ACCELERATION_OUTPUT, n, 0] != 0:
                for j in range(nv):
                    S[SF.ACMD, n, j] = S[SF.ACMD, n, j] + S[SF.OUT, n, j]
        if adaptive:
            adapted_torque(S, P, K, n, S[SF.ACMD, n])


@kernel
def joint_friction(P, n, j, v):
    """The model's own joint damping and friction of joint j at the velocity v: b v + F tanh(v / ε)."""
    return P[PF.DAMPING, n, j] * v + P[PF.FRICTION, n, j] * math.tanh(v / P[PF.FRICTION_SMOOTHING, n, j])


@kernel
def torque(S, G, P, K, rnea):
    """τ from the RNEA result (flat, n nv + j), plus the compensation of the model's joint damping, friction and
    springs (``front``'s), plus f_ONN for the torque output, saturated and counted; and τ − the compensation, the torque
    the observer's ABA sees (TAU_NET)."""
    nv = G.shape[2]
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        add_output = (K[KF.NETWORK, n, 0] != NO_NETWORK and K[KF.ACCELERATION_OUTPUT, n, 0] == 0) or \
            K[KF.PD, n, 0] != 0
        known = K[KF.JOINT_FRICTION, n, 0] != 0
        adaptive = K[KF.ADAPT_PAYLOAD, n, 0] != 0 or K[KF.ADAPT_DRIVES, n, 0] != 0
        saturated = False
        for j in range(nv):
            friction = S[SF.DISSIPATION, n, j] if known else 0.0
            tau = rnea[n * nv + j] + friction
            if add_output:
                tau = tau + S[SF.OUT, n, j]
            if adaptive:
                tau = tau + S[SF.ADAPTED, n, j]
            bound = P[PF.LIMIT, n, j]
            if abs(tau) > bound:
                G[GF.SATURATED, n, j] += 1
                tau = bound if tau > bound else -bound
                saturated = True
            S[SF.TAU, n, j] = tau
            S[SF.TAU_NET, n, j] = tau - friction
        if adaptive and not saturated:  # a saturated tick says nothing of the parameters: the estimate is held
            adapt(S, P, K, n, S[SF.ACMD, n])
