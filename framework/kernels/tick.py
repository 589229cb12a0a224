"""The kernels of a tick that cross from one block to the next: the log row, the new sample taken in, and the
fused entry points of the framework's own plant.

The controller side (framework/control_loop.py) takes a new sample in with ``take_sample`` (the
sliding-mode observer's last internal step, then the sample ``take_in``: the sampled observers, y ← the
sample, the controller's front) and forms τ with ``controllers.torque``; a tick's log row is ``record``.

Every entry point here that a tick calls takes the state's two packed buffers (F, I: ``State.packed``,
framework/layout.py) where the kernels it calls take (S, G, P, K), ``unpacked`` splitting them: two arrays to
unbox instead of four, at each of a tick's calls.

Where the plant is the framework's RK4 on the same packed state (framework/simulation.py), one tick k
calls the same arithmetic fused across the blocks, fewer calls between the Pinocchio calls:

1. ``apply_torque``: τ_k from the RNEA result, the tick's log row, the first RK4 stage's τ − d;
2. the plant's RK4 stages (``rk4.rk4_stage``; ``observe_and_stage`` fuses the sliding-mode observer's
   step, which reads only y_k, x̂ and τ_k, with the plant's first stage of the tick's last step);
3. ``end_tick`` (``end_tick_ideal`` when no scenario's sensor shapes its reading): the new state and its
   bound check, then ``finish_tick``: the sample y_k+1, taken in as ``take_sample`` takes it (``take_in``:
   the sampled observers, y ← y_k+1, the controller's front for tick k+1).
"""

from __future__ import annotations

from ..layout import GF, LOG_E, LOG_Q, LOG_TAU, LOG_V, LOG_X2, LOG_Y, LOG_Z, SF, STATE_FLOATS, STATE_INTEGERS
from .controllers import front, torque
from .jit import kernel, read_only
from .lie import difference
from .observers import sampled_step, sliding_mode_step
from .rk4 import rk4_begin, rk4_combine, rk4_last_stage, rk4_stage
from .sensor import sample

#: The closed loop's own fields (framework/layout.py): the sample y_k that the observer and the controller
#: read, the control period; whether a scenario stopped (it diverged: the kernels leave it alone).
FLOAT_FIELDS = (("state", "Y"), ("parameter", "CONTROL_PERIOD"))
INTEGER_FIELDS = (("state", "STOPPED"),)


@kernel
def unpacked(F, I):
    """(S, G, P, K) of the packed buffers F and I (``State.packed``), P and K read-only as ``State.arrays``
    gives them."""
    return F[:STATE_FLOATS], I[:STATE_INTEGERS], read_only(F[STATE_FLOATS:]), read_only(I[STATE_INTEGERS:])


@kernel
def record(S, G, P, K, L, k, R, q, v):
    """Log row k of every live scenario: the plant's q and q̇ (rows of q, v), the sample y_k, the estimate
    x̂2 and ẑ, τ_k, and the tracking error q_d ⊖ q (q_d: row k of the reference R)."""
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        for j in range(G.shape[2]):
            L[LOG_V, k, n, j] = v[n, j]
            L[LOG_X2, k, n, j] = S[SF.X2, n, j]
            L[LOG_Z, k, n, j] = S[SF.Z, n, j]
            L[LOG_TAU, k, n, j] = S[SF.TAU, n, j]
            L[LOG_E, k, n, j] = difference(K, n, j, q[n], R[k, 0])
        for i in range(S.shape[2]):
            L[LOG_Q, k, n, i] = q[n, i]
            L[LOG_Y, k, n, i] = S[SF.Y, n, i]


@kernel
def apply_torque(F, I, rnea, L, k, R, t):
    """τ_k (controllers.torque), log row k of every live scenario, and the first RK4 stage at time t."""
    S, G, P, K = unpacked(F, I)
    torque(S, G, P, K, rnea)
    record(S, G, P, K, L, k, R, S[SF.Q], S[SF.V])
    rk4_begin(S, G, P, K, t)


@kernel
def observe_and_stage(F, I, f, a, t):
    """The sliding-mode observer's last internal step, then the plant's first RK4 stage (disjoint fields)."""
    S, G, P, K = unpacked(F, I)
    sliding_mode_step(S, G, P, K, f)
    rk4_stage(S, G, P, K, a, 0, t)


@kernel
def observe(F, I, f):
    """The sliding-mode observer's internal step (observers.sliding_mode_step)."""
    S, G, P, K = unpacked(F, I)
    sliding_mode_step(S, G, P, K, f)


@kernel
def stage(F, I, a, index, t):
    """The plant's RK4 stage ``index`` (rk4.rk4_stage)."""
    S, G, P, K = unpacked(F, I)
    rk4_stage(S, G, P, K, a, index, t)


@kernel
def last_stage(F, I, a, t):
    """The fourth stage of a step another step follows (rk4.rk4_last_stage)."""
    S, G, P, K = unpacked(F, I)
    return rk4_last_stage(S, G, P, K, a, t)


@kernel
def saturated_torque(F, I, rnea):
    """τ from the RNEA result, saturated (controllers.torque)."""
    S, G, P, K = unpacked(F, I)
    torque(S, G, P, K, rnea)


@kernel
def take_in(S, G, P, K, R, k, indices, table, psi, W):
    """The new sample in S[SAMPLE] taken in: the sampled observers, y ← the sample, and the controller's front
    for row k of the reference R (none past its last row)."""
    sampled_step(S, G, P, K)
    for n in range(S.shape[1]):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        for c in range(S.shape[2]):
            S[SF.Y, n, c] = S[SF.SAMPLE, n, c]
    if k < R.shape[0]:
        front(S, G, P, K, R, k, indices, table, psi, W)


@kernel
def finish_tick(F, I, readings, noise, i, row, R, k, indices, table, psi, W):
    """Sample i (the new tick's; i < 0: every scenario's sensor is ideal, the sample is q itself) into
    S[SAMPLE], then taken in (``take_in``) with the front for tick k."""
    S, G, P, K = unpacked(F, I)
    sample_and_take_in(S, G, P, K, readings, noise, i, row, R, k, indices, table, psi, W)


@kernel
def sample_and_take_in(S, G, P, K, readings, noise, i, row, R, k, indices, table, psi, W):
    """``finish_tick`` on the unpacked arrays."""
    if i >= 0:
        sample(S, G, P, K, readings, noise, i, row)
    else:
        for n in range(S.shape[1]):
            for c in range(S.shape[2]):
                S[SF.SAMPLE, n, c] = S[SF.Q, n, c]
    take_in(S, G, P, K, R, k, indices, table, psi, W)


@kernel
def end_tick(F, I, a, readings, noise, i, row, R, k, indices, table, psi, W):
    """The tick's last RK4 combination; if every live scenario stayed bounded, finish_tick. Returns the
    number of scenarios that did not (then finish_tick is the caller's, once it has reported them)."""
    S, G, P, K = unpacked(F, I)
    unbounded = rk4_combine(S, G, P, K, a)
    if unbounded == 0:
        sample_and_take_in(S, G, P, K, readings, noise, i, row, R, k, indices, table, psi, W)
    return unbounded


@kernel
def end_tick_ideal(F, I, a, R, k, indices, table, psi, W):
    """end_tick where every scenario's sensor is ideal (fewer arguments: this call is on every tick)."""
    S, G, P, K = unpacked(F, I)
    unbounded = rk4_combine(S, G, P, K, a)
    if unbounded == 0:
        sample_and_take_in(S, G, P, K, W, W, -1, 0, R, k, indices, table, psi, W)
    return unbounded


@kernel
def take_sample(F, I, f, q, R, k, indices, table, psi, W):
    """The controller side's update for new measurements q (one row of nq per scenario, or one configuration
    where N = 1): the sliding-mode observer's last internal step (f: its ABA), then q as the sample, the sampled
    observers, y ← q, and the controller's front for row k of R. Returns n nq + i for the first entry i of a
    live scenario n's q that is not finite (nothing is changed then), or −1."""
    S, G, P, K = unpacked(F, I)
    size, width = S.shape[1], S.shape[2]
    rows = q.reshape((size, width))
    for n in range(size):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        for i in range(width):
            if not (rows[n, i] - rows[n, i] == 0.0):  # NaN and ±inf
                return n * width + i
    sliding_mode_step(S, G, P, K, f)
    for n in range(size):
        if G[GF.STOPPED, n, 0] != 0:
            continue
        for c in range(width):
            S[SF.SAMPLE, n, c] = rows[n, c]
    take_in(S, G, P, K, R, k, indices, table, psi, W)
    return -1
