"""The plant's classical RK4 step on the configuration manifold, split at its four ABA calls.

With τ held over a step of length h (framework/plants/rigid_body.py states the method):

    a_1 = f(t, q, v),               v_2 = v + h/2 a_1,  q_2 = q ⊕ h/2 v
    a_2 = f(t + h/2, q_2, v_2),     v_3 = v + h/2 a_2,  q_3 = q ⊕ h/2 v_2
    a_3 = f(t + h/2, q_3, v_3),     v_4 = v + h a_3,    q_4 = q ⊕ h v_3
    a_4 = f(t + h, q_4, v_4)
    q ← q ⊕ h/6 (v + 2 (v_2 + v_3) + v_4),   v ← v + h/6 (a_1 + 2 (a_2 + a_3) + a_4)

with f = ABA(q, v, τ − d(t, q, v)). Each kernel works on every live scenario
row; ``a`` is the ABA result, scenario n's acceleration at a[n nv : (n+1) nv].

Where the joints' dissipation is stiff for the step (framework/plants/rigid_body.py
decides), the plant takes semi-implicit Euler steps instead, the dissipation
linearised implicitly, as MuJoCo's implicit integrators take joint damping:

    (M(q) + h D) a = τ − d(t, q, v) − H(q, v),   v ← v + h a,   q ← q ⊕ h v

D = diag(∂d_j/∂q̇_j) ≥ 0 at the step's start (``implicit_begin`` writes h D, which
the plant adds to the model's armature for that step's ABA); ``implicit_end``
takes a.
"""

from __future__ import annotations

from ..exceptions import DIVERGENCE_BOUND
from ..layout import GF, PF, SF
from .jit import kernel
from .lie import integrate
from .uncertainty import dissipation_slope, disturbance

#: The plant's fields (framework/layout.py): q and q̇; the RK4 stage's q, q̇ and τ − d, the stage accelerations
#: and velocities; the step.
#: (Implicit steps: h D, the dissipation's slope times the step, added to the armature.)
FLOAT_FIELDS = (("state", "Q V"), ("scratch", "QS VS TE A1 A2 A3 V2 V3 V4 STIFF_ARMATURE"),
                ("parameter", "PLANT_STEP"))

BOUND = DIVERGENCE_BOUND


@kernel
def rk4_begin(S, G, P, K, t):
    """Stage 1 at time t: the stage state is the state itself, and its τ − d."""
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        for i in range(S.shape[2]):
            S[SF.QS, n, i] = S[SF.Q, n, i]
        for j in range(G.shape[2]):
            S[SF.VS, n, j] = S[SF.V, n, j]
        disturbance(S, G, P, K, n, t)


@kernel
def rk4_stage(S, G, P, K, a, stage, t):
    """Take stage ``stage``'s (0, 1, 2) acceleration a and form the next stage's state, at time t."""
    nv = G.shape[2]
    acceleration, velocity = SF.A1 + stage, SF.V2 + stage
    previous = SF.V if stage == 0 else SF.V2 + stage - 1
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        dt = P[PF.PLANT_STEP, n, 0]
        h = dt if stage == 2 else 0.5 * dt
        for j in range(nv):
            S[acceleration, n, j] = a[n * nv + j]
            S[velocity, n, j] = S[SF.V, n, j] + h * a[n * nv + j]
            integrate(K, n, j, S[SF.Q, n], h * S[previous, n, j], S[SF.QS, n])
            S[SF.VS, n, j] = S[velocity, n, j]
        disturbance(S, G, P, K, n, t)


@kernel
def rk4_combine(S, G, P, K, a):
    """The fourth stage's acceleration a and the new state. Returns the number of live scenarios whose
    state left |x| < BOUND (or is NaN); they are the caller's to report (their STOPPED is left clear)."""
    nv = G.shape[2]
    unbounded = 0
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        sixth = P[PF.PLANT_STEP, n, 0] / 6.0
        bounded = True
        for j in range(nv):
            step = sixth * (S[SF.V, n, j] + 2.0 * (S[SF.V2, n, j] + S[SF.V3, n, j]) + S[SF.V4, n, j])
            integrate(K, n, j, S[SF.Q, n], step, S[SF.Q, n])
            v = S[SF.V, n, j] + sixth * (S[SF.A1, n, j] + 2.0 * (S[SF.A2, n, j] + S[SF.A3, n, j]) + a[n * nv + j])
            S[SF.V, n, j] = v
            if not -BOUND < v < BOUND:
                bounded = False
        for i in range(S.shape[2]):
            if not -BOUND < S[SF.Q, n, i] < BOUND:
                bounded = False
        if not bounded:
            unbounded += 1
    return unbounded


@kernel
def rk4_last_stage(S, G, P, K, a, t):
    """The fourth stage of a step that another step follows in the same tick: combine, then begin at t."""
    unbounded = rk4_combine(S, G, P, K, a)
    rk4_begin(S, G, P, K, t)
    return unbounded


@kernel
def implicit_begin(S, G, P, K, t, h):
    """A semi-implicit step of length h at time t: the stage state is the state, its τ − d, and h D (module
    docstring) in STIFF_ARMATURE."""
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        for i in range(S.shape[2]):
            S[SF.QS, n, i] = S[SF.Q, n, i]
        for j in range(G.shape[2]):
            S[SF.VS, n, j] = S[SF.V, n, j]
        disturbance(S, G, P, K, n, t)
        for j in range(G.shape[2]):
            S[SF.STIFF_ARMATURE, n, j] = h * dissipation_slope(S, G, P, K, n, j)


@kernel
def implicit_end(S, G, P, K, a, h):
    """The step's acceleration a (from ABA with the armature plus h D): v ← v + h a, q ← q ⊕ h v. Returns the
    number of live scenarios whose state left |x| < BOUND (or is NaN), as ``rk4_combine``."""
    nv = G.shape[2]
    unbounded = 0
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        bounded = True
        for j in range(nv):
            v = S[SF.V, n, j] + h * a[n * nv + j]
            S[SF.V, n, j] = v
            integrate(K, n, j, S[SF.Q, n], h * v, S[SF.Q, n])
            if not -BOUND < v < BOUND:
                bounded = False
        for i in range(S.shape[2]):
            if not -BOUND < S[SF.Q, n, i] < BOUND:
                bounded = False
        if not bounded:
            unbounded += 1
    return unbounded
