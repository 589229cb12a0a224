"""The closed loop of ``simulation.py`` with the arithmetic between Pinocchio calls compiled.

A tick makes the rigid-body calls the plain loop makes, on the same
numbers: one RNEA for the controller, four ABA per plant RK4 step and one
ABA per observer step (the plain loop's ``integrate`` and ``difference``
the kernels do themselves, below). What the plain blocks do between those
calls (about 150 NumPy calls on vectors of n entries, each costing more
than the arithmetic it does) is done here by five numba kernel calls per
tick (with the ideal sensor and one plant and one observer step per tick; a
shaped sensor adds two, each further plant step four, each further
observer step one), working in place on one state array, so that the
Pinocchio calls are most of a tick's cost:

* ``apply_torque``: τ_k from the RNEA result (+ f_ONN), saturated; the
  tick's log row; the plant step's first RK4 stage;
* ``observe_and_stage``: the observer's step (it reads y_k, x̂ and τ_k
  only, so it is taken before the plant step, its ABA call beside the
  plant's first one), and the plant's first stage acceleration;
* ``rk4_stage``, twice: the next two stages;
* ``last_stage``: the new state, the ideal sensor's y_k+1, and the
  controller's front for tick k+1 (errors, Chebyshev nodes, the network's
  output and learning), which the next RNEA call reads.

Each is called through its compiled entry point (:func:`entry_point`),
not numba's dispatcher; no NumPy call is left between the Pinocchio calls.

The same numbers, bit for bit. Each kernel does the floating-point
operations of the plain block it replaces in the same order (numba
without fast-math does not fuse multiply-adds). The plain blocks are
written so that a kernel can: the Chebyshev nodes come from the
recursion (plain arithmetic), ``tanh`` (Coulomb friction) and ``cbrt``
(TOSM) are the C library's (libm.py says why not NumPy's), and the single
networks sum their outputs in node order (``onn.node_order_sum``, not
BLAS's ``psi @ W`` or NumPy's pairwise sums).

The kernels' ``sin``, ``cos``, ``sqrt``, ``tanh`` and ``cbrt`` are the C
library's, the networks' outputs are summed in node order, as
``onn.node_order_sum`` does, and a node's product is taken in input order,
as NumPy's ``prod`` does; at first use
:func:`unsupported_reason` checks on a probe sample that all of them equal
the plain blocks' on this machine, and refuses the compiled loop
otherwise. Because the closed loop is sensitive to its last bits (the
observer's sign(e1)), "the same numbers" means exactly the same:
tests/test_compiled_loop.py compares every logged series of whole runs
with ``np.array_equal``. So a change to a block's arithmetic must be made
in its kernel here too; those tests fail until it is (or until
:func:`unsupported_reason` sends the changed block to the plain loop).

What it covers: the RK4 plant with any mix of the four uncertainty terms
(at most one viscous/Coulomb term) and any number of substeps; the TOSM
and SOSM observers with the ``taylor`` or ``euler`` discretisation and any
number of substeps, the finite-difference observer and the true velocity;
the ``ctc``, ``ctc-z`` and ``proposed`` controllers (single or per-joint
networks, every basis, torque or acceleration output, with or without the
q̇_d input); the sensor with quantisation, seeded noise (drawn up front:
NumPy's generator gives the same stream in one call as in many), delay,
stuck and spike faults; a torque limit; and revolute, prismatic and
continuous joints (⊕ and ⊖ are + and − on the first two; on a continuous
joint, whose configuration is (cos θ, sin θ), the kernels form Pinocchio's
SO(2) integrate and difference in its own operation order, which a probe
checks against Pinocchio at first use). Anything else (free, planar or
spherical joints, the ``semi-implicit`` discretisation, subclassed blocks)
runs on the plain loop: :func:`unsupported_reason` says why.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from . import libm
from .controllers import ComputedTorqueController, ObserverCompensatedController, OnnCompensatedController
from .controllers.controller import Controller
from .exceptions import DIVERGENCE_BOUND, SimulationDiverged
from .kernel import HAVE_NUMBA, entry_point, kernel
from .observers import FiniteDifferenceObserver, SosmObserver, TosmObserver, TrueVelocity
from .observers.observer import Observer
from .onn import ChebyshevBasis, OrthogonalNeuralNetwork, PerJointNetworks, node_order_sum
from .plant import Plant
from .sensor import PositionSensor
from .uncertainty import (
    LoadDisturbance,
    PositionQuadraticFriction,
    Uncertainty,
    VelocitySineDisturbance,
    ViscousCoulombFriction,
)

# The array S: one column per configuration coordinate (nq of them; a continuous joint has two, cos θ and
# sin θ). Configuration rows use all nq columns; tangent rows (velocities, torques, gains: one entry per
# degree of freedom) use the first nv. State rows first, then the settings the kernels read, as rows (a
# scalar setting fills its row), so that a kernel takes S and little else.
(Y, X1, Q, QS, SAMPLE, FROZEN, NEUTRAL,  # configurations: y, x̂1, q, the RK4 stage's q, y_k+1, the stuck reading
 X2, Z, V, TAU, SLIDE, ACMD, OUT, TRACKING, VS, TE, A1, A2, A3, V2, V3, V4, SATURATED,
 #   tangent state: x̂2, ẑ, q̇, τ, s, a_cmd, f_ONN, q_d ⊖ q, RK4 stages, saturated ticks
 IQ, CIRCLE,  # per degree of freedom: its first configuration column, whether it is a continuous joint
 KP, KD, GAMMA, K1, K2, K3, LIMIT, RESOLUTION, NOISE, SPIKE,  # per degree of freedom: gains, limits, sensor
 NV, LEARNING, PLANT_STEP, OBSERVER_STEP, SMOOTHING, CONTROL_PERIOD, FD_ALPHA,  # scalars: nv, dt η, steps, ε, α
 STUCK_START, STUCK_END, SPIKE_TIME, DELAY,  # scalars: the sensor's faults and delay [s, s, s, samples]
 INPUTS, NETWORK, ACCELERATION_OUTPUT, SUBTRACT_Z, OBSERVER_KIND, THIRD_ORDER, TAYLOR, TERMS,  # flags
 HAS_STUCK, HAS_SPIKE, HAS_NOISE, SHAPES_READING, FROZEN_VALID, SPIKE_DONE, FAULTY,  # sensor flags and state
 UNCERTAINTY) = range(63)  # then 4 rows per uncertainty term: its kind and 3 parameters
SLIDING_MODE, FINITE_DIFFERENCE, TRUE_VELOCITY = range(3)  # OBSERVER_KIND
NO_NETWORK, SINGLE, PER_JOINT = range(3)
QUADRATIC, VELOCITY_SINE, VISCOUS_COULOMB, LOAD = range(4)

# Rows of the log block L (ticks × nq each), in SimulationLog's order; tangent series use the first nv columns.
LOG_Q, LOG_V, LOG_Y, LOG_X2, LOG_Z, LOG_TAU, LOG_E = range(7)

#: Sensor noise is drawn this many samples at a time (long runs need not hold all of it).
NOISE_BLOCK = 4096

#: The divergence bound, a compile-time constant of the kernels.
BOUND = DIVERGENCE_BOUND

#: Joints the kernels integrate: vector spaces (⊕ is +) and continuous joints (SO(2), as Pinocchio does).
VECTOR_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                 "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
CONTINUOUS_JOINTS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")


# -- the kernels (compiled at first call, then loaded from numba's on-disk cache) --

@kernel
def so2_integrate(c, s, omega):
    """(cos, sin) of a continuous joint advanced by omega, as Pinocchio's SO(2) integrate forms it
    (rotation, then its first-order renormalisation)."""
    sin_omega, cos_omega = np.sin(omega), np.cos(omega)
    c1 = cos_omega * c - sin_omega * s
    s1 = sin_omega * c + cos_omega * s
    norm2 = c1 * c1 + s1 * s1
    factor = (3.0 - norm2) / 2.0
    return c1 * factor, s1 * factor


@kernel
def so2_difference(c0, s0, c1, s1):
    """The angle from (c0, s0) to (c1, s1), as Pinocchio's SO(2) difference and log form it."""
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
def sign_of(x):
    """np.sign of one float: ±1, 0.0 for ±0, the NaN itself for NaN (numba's np.sign costs 0.5 s to compile)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x


@kernel
def difference_dof(S, j, q0, q1):
    """(q1 ⊖ q0) of degree of freedom j."""
    i = int(S[IQ, j])
    if S[CIRCLE, j] != 0.0:
        return so2_difference(q0[i], q0[i + 1], q1[i], q1[i + 1])
    return q1[i] - q0[i]


@kernel
def integrate_dof(S, j, q, dv, out):
    """out ← q ⊕ dv on degree of freedom j (out may be q)."""
    i = int(S[IQ, j])
    if S[CIRCLE, j] != 0.0:
        c, s = so2_integrate(q[i], q[i + 1], dv)
        out[i] = c
        out[i + 1] = s
    else:
        out[i] = q[i] + dv


@kernel
def copy_configuration(S, source, target):
    for i in range(S.shape[1]):
        S[target, i] = S[source, i]


@kernel
def control_errors(S, R, k, NET, unit):
    """Controller, first part: e = q_d ⊖ y, ė = q̇_d − x̂2, a_ref = q̈_d + K_v ė + K_e e (− ẑ for ctc-z),
    s = ė + Γ e, and the ONN input (e, ė[, q̇_d] per joint) scaled onto [−1, 1] and clipped.
    Also the logged tracking error q_d ⊖ q."""
    m, subtract_z = int(S[INPUTS, 0]), S[SUBTRACT_Z, 0] != 0.0
    for j in range(int(S[NV, 0])):
        e = difference_dof(S, j, S[Y], R[k, 0])
        ed = R[k, 1, j] - S[X2, j]
        a = R[k, 2, j] + S[KD, j] * ed + S[KP, j] * e
        if subtract_z:
            a = a - S[Z, j]
        S[ACMD, j] = a
        S[SLIDE, j] = ed + S[GAMMA, j] * e
        for c in range(m):
            x = e if c == 0 else (ed if c == 1 else R[k, 1, j])
            i = j * m + c
            u = (2.0 * x - NET[0, i]) / NET[1, i]
            if u < -1.0:
                u = -1.0
            if u > 1.0:
                u = 1.0
            unit[i] = u
        S[TRACKING, j] = difference_dof(S, j, S[Q], R[k, 0])


@kernel
def chebyshev_nodes(unit, indices, table, psi):
    """Ψ[i, g] = Π_c T_{α_ic}(x_gc) for each group g of inputs (the one network, or joint g's),
    T_o(x) by the recursion T_{o+1} = 2x T_o − T_{o−1}, multiplied in input order as NumPy's prod does."""
    groups, inputs, orders = table.shape[1], table.shape[2], table.shape[0]
    for g in range(groups):
        for c in range(inputs):
            x = unit[g * inputs + c]
            table[0, g, c] = 1.0
            if orders > 1:
                table[1, g, c] = x
            for o in range(1, orders - 1):  # onn.chebyshev_table's recursion, in its operation order
                table[o + 1, g, c] = 2.0 * x * table[o, g, c] - table[o - 1, g, c]
    for i in range(indices.shape[0]):
        for g in range(groups):
            p = table[indices[i, 0], g, 0]
            for c in range(1, inputs):
                p = p * table[indices[i, c], g, c]
            psi[i, g] = p


@kernel
def learn(S, W, psi):
    """After the output f_ONN (row OUT) was taken: a_cmd += f_ONN for the acceleration output,
    then W += dt η Ψ sᵀ (eq. 22-23)."""
    n, lr = int(S[NV, 0]), S[LEARNING, 0]
    if S[ACCELERATION_OUTPUT, 0] != 0.0:
        for j in range(n):
            S[ACMD, j] = S[ACMD, j] + S[OUT, j]
    if S[NETWORK, 0] == PER_JOINT:
        for j in range(n):
            s = S[SLIDE, j]
            for i in range(W.shape[1]):
                W[j, i] = W[j, i] + lr * (s * psi[i, j])
    else:
        for i in range(W.shape[0]):
            p = psi[i, 0]
            for j in range(n):
                W[i, j] = W[i, j] + lr * (p * S[SLIDE, j])


@kernel
def single_network(S, unit, indices, table, psi, W):
    """The single network: nodes, the output f_j = Σ_i Ψ_i W[i, j] summed in node order (onn.node_order_sum;
    checked by the probe), then learning."""
    chebyshev_nodes(unit, indices, table, psi)
    for j in range(int(S[NV, 0])):
        total = psi[0, 0] * W[0, j]  # from the first term, not from 0.0 (-0.0 stays -0.0), as cumsum
        for i in range(1, W.shape[0]):
            total = total + psi[i, 0] * W[i, j]
        S[OUT, j] = total
    learn(S, W, psi)


@kernel
def per_joint_network(S, unit, indices, table, psi, W):
    """Per-joint networks in one kernel: nodes, the output f_j = Σ_i W[j, i] Ψ[i, j] summed in node
    order (onn.node_order_sum; checked by the probe), then learning."""
    chebyshev_nodes(unit, indices, table, psi)
    for j in range(int(S[NV, 0])):
        total = W[j, 0] * psi[0, j]  # from the first term, as cumsum
        for i in range(1, W.shape[1]):
            total = total + W[j, i] * psi[i, j]
        S[OUT, j] = total
    learn(S, W, psi)


@kernel
def disturbance(S, t):
    """TE = τ − d(t, q_s, v_s): the uncertainty terms summed in the plant's order."""
    for j in range(int(S[NV, 0])):
        total = 0.0
        for term in range(int(S[TERMS, 0])):
            r = UNCERTAINTY + 4 * term
            kind = S[r, 0]
            if kind == QUADRATIC:  # on vector-space joints only (unsupported_reason), where q has column j
                value = S[r + 1, j] * S[QS, j] * S[QS, j]
            elif kind == VELOCITY_SINE:
                value = S[r + 1, j] * np.sin(S[r + 2, j] * S[VS, j])
            elif kind == VISCOUS_COULOMB:
                value = S[r + 1, j] * S[VS, j] + S[r + 2, j] * math.tanh(S[VS, j] / S[SMOOTHING, j])
            else:
                value = S[r + 1, j] * np.sin(S[r + 2, j] * t + S[r + 3, j])
            total = total + value
        S[TE, j] = S[TAU, j] - total


@kernel
def rk4_begin(S, t):
    """Stage 1 of a plant step at time t: the state itself."""
    copy_configuration(S, Q, QS)
    for j in range(int(S[NV, 0])):
        S[VS, j] = S[V, j]
    disturbance(S, t)


@kernel
def apply_torque(S, rnea_tau, L, k, t):
    """τ = RNEA (+ f_ONN for the torque output) saturated to ±limit (counted), the tick's log row,
    and the first stage of the plant step at time t."""
    add_output = S[NETWORK, 0] != NO_NETWORK and S[ACCELERATION_OUTPUT, 0] == 0.0
    for j in range(int(S[NV, 0])):
        tau = rnea_tau[j] + S[OUT, j] if add_output else rnea_tau[j]
        bound = S[LIMIT, j]
        if abs(tau) > bound:
            S[SATURATED, j] += 1.0
        if tau > bound:
            tau = bound
        elif tau < -bound:
            tau = -bound
        S[TAU, j] = tau
        L[LOG_V, k, j] = S[V, j]
        L[LOG_X2, k, j] = S[X2, j]
        L[LOG_Z, k, j] = S[Z, j]
        L[LOG_TAU, k, j] = tau
        L[LOG_E, k, j] = S[TRACKING, j]
    for i in range(S.shape[1]):
        L[LOG_Q, k, i] = S[Q, i]
        L[LOG_Y, k, i] = S[Y, i]
    rk4_begin(S, t)


@kernel
def rk4_stage(S, a, stage, t):
    """Take stage ``stage``'s acceleration a and form the next stage (at time t); after the fourth, the new
    state (rk4_combine) and then the first stage of the tick's next plant step (at time t). Returns whether
    the state is bounded (True before the fourth stage)."""
    if stage == 3:
        bounded = rk4_combine(S, a)
        rk4_begin(S, t)
        return bounded
    n, dt = int(S[NV, 0]), S[PLANT_STEP, 0]
    h = dt if stage == 2 else 0.5 * dt  # a_s; v_{s+1} = v + h a_s and q_{s+1} = q ⊕ h v_s, h = dt/2, dt/2, dt
    acceleration, velocity, previous = A1 + stage, V2 + stage, V if stage == 0 else V2 + stage - 1
    for j in range(n):
        S[acceleration, j] = a[j]
        S[velocity, j] = S[V, j] + h * a[j]
        integrate_dof(S, j, S[Q], h * S[previous, j], S[QS])
        S[VS, j] = S[velocity, j]
    disturbance(S, t)
    return True


@kernel
def rk4_combine(S, a):
    """The fourth stage's acceleration a and the RK4 combination (plant.py): the new state, also the ideal
    sensor's reading (row SAMPLE; sample_sensor overwrites it for any other). Returns whether every |q|,
    |q̇| < BOUND (False for NaN). The tick's last plant step ends here: apply_torque begins the next."""
    n, dt = int(S[NV, 0]), S[PLANT_STEP, 0]
    sixth = dt / 6.0
    bounded = True
    for j in range(n):
        integrate_dof(S, j, S[Q], sixth * (S[V, j] + 2.0 * (S[V2, j] + S[V3, j]) + S[V4, j]), S[Q])
        v = S[V, j] + sixth * (S[A1, j] + 2.0 * (S[A2, j] + S[A3, j]) + a[j])
        S[V, j] = v
        if not -BOUND < v < BOUND:
            bounded = False
    for i in range(S.shape[1]):
        q = S[Q, i]
        S[SAMPLE, i] = q
        if not -BOUND < q < BOUND:
            bounded = False
    return bounded


@kernel
def observer_step(S, nominal_acceleration):
    """One internal observer step (sliding_mode.py) from e1 = y ⊖ x̂1 and f(y, x̂2, τ). It reads only y_k, x̂
    and τ_k, so the loop takes it before the plant step; y ← y_k+1 is end_tick's."""
    h = S[OBSERVER_STEP, 0]
    hh = 0.5 * h * h
    third_order, taylor = S[THIRD_ORDER, 0] != 0.0, S[TAYLOR, 0] != 0.0
    for j in range(int(S[NV, 0])):
        e1 = difference_dof(S, j, S[X1], S[Y])
        abs_e1 = abs(e1)
        nominal = nominal_acceleration[j] + S[Z, j]
        sign = sign_of(e1)
        if third_order:
            root = np.cbrt(abs_e1)  # lowered to the C library's cbrt here, as libm.cbrt (the probe checks)
            u1 = S[K1, j] * root * root * sign
            u2 = S[K2, j] * root * sign
            u3 = S[K3, j] * sign
        else:  # SOSM
            u1 = S[K1, j] * np.sqrt(abs_e1) * sign
            u2 = S[K2, j] * sign
            u3 = 0.0
        position_rate = S[X2, j] + u1
        velocity_rate = nominal + u2
        if taylor:
            position_step = h * position_rate + hh * velocity_rate
            velocity_step = h * velocity_rate + (hh * u3 if third_order else 0.0)
        else:
            position_step = h * position_rate
            velocity_step = h * velocity_rate
        integrate_dof(S, j, S[X1], position_step, S[X1])
        S[X2, j] = S[X2, j] + velocity_step
        if third_order:
            S[Z, j] = S[Z, j] + h * u3


@kernel
def observe_and_stage(S, nominal_acceleration, a, t):
    """The observer's last step, then the plant's first RK4 stage (the two share no rows)."""
    observer_step(S, nominal_acceleration)
    rk4_stage(S, a, 0, t)


@kernel
def controller_front(S, R, k, NET, unit, indices, table, psi, W):
    """The controller up to its RNEA call for tick k: the errors, then the network's nodes, output and
    learning (the output is taken before the update, as the plain networks take it)."""
    control_errors(S, R, k, NET, unit)
    if S[NETWORK, 0] == PER_JOINT:
        per_joint_network(S, unit, indices, table, psi, W)
    elif S[NETWORK, 0] == SINGLE:
        single_network(S, unit, indices, table, psi, W)


@kernel
def end_tick(S, R, k, NET, unit, indices, table, psi, W):
    """After the plant step and the sample y_k+1 (row SAMPLE): a finite-difference or true-velocity observer's
    step, y ← y_k+1, and the controller's front for tick k (none after the last tick)."""
    kind = S[OBSERVER_KIND, 0]
    if kind != SLIDING_MODE:
        finite_difference, dt, alpha = kind == FINITE_DIFFERENCE, S[CONTROL_PERIOD, 0], S[FD_ALPHA, 0]
        for j in range(int(S[NV, 0])):
            if finite_difference:
                raw = difference_dof(S, j, S[X1], S[SAMPLE]) / dt
                S[X2, j] = S[X2, j] + alpha * (raw - S[X2, j])
            else:
                S[X2, j] = S[V, j]
        copy_configuration(S, SAMPLE, X1)
    copy_configuration(S, SAMPLE, Y)
    if k < R.shape[0]:
        controller_front(S, R, k, NET, unit, indices, table, psi, W)


@kernel
def last_stage(S, a, R, k, NET, unit, indices, table, psi, W):
    """The tick's last RK4 combination and, with the ideal sensor's reading and the state bounded, end_tick.
    Returns whether the state is bounded (end_tick is then the loop's, after the divergence check)."""
    bounded = rk4_combine(S, a)
    if bounded:
        end_tick(S, R, k, NET, unit, indices, table, psi, W)
    return bounded


@kernel
def sample_sensor(S, readings, noise, i, row):
    """Sample i (at t = i · control period) of the true q into row SAMPLE, as sensor.py forms it: the joint
    coordinates q ⊖ neutral quantised, plus noise (the pre-drawn ``noise[row]``), back to a configuration
    (neutral ⊕ θ), delayed through the ring ``readings``, then stuck or spiked (⊕ spike)."""
    n, delay = int(S[NV, 0]), int(S[DELAY, 0])
    t = i * S[CONTROL_PERIOD, 0]
    slot = i % (delay + 1)
    shaped = S[SHAPES_READING, 0] != 0.0
    for j in range(n):
        if shaped:
            theta = difference_dof(S, j, S[NEUTRAL], S[Q])
            step = S[RESOLUTION, j]
            if step > 0:
                theta = np.rint(theta / step) * step  # np.round's own operation at 0 decimals, cheaper to compile
            if S[HAS_NOISE, 0] != 0.0:
                theta = theta + S[NOISE, j] * noise[row, j]
            integrate_dof(S, j, S[NEUTRAL], theta, readings[slot])
    if not shaped:
        for c in range(S.shape[1]):
            readings[slot, c] = S[Q, c]
    oldest = readings[max(0, i - delay) % (delay + 1)]  # the first sample until the delay line fills
    if S[HAS_STUCK, 0] != 0.0 and S[STUCK_START, 0] <= t < S[STUCK_END, 0]:
        if S[FROZEN_VALID, 0] == 0.0:
            for c in range(S.shape[1]):
                S[FROZEN, c] = oldest[c]
            S[FROZEN_VALID] = 1.0
        S[FAULTY] += 1.0
        copy_configuration(S, FROZEN, SAMPLE)
        return
    S[FROZEN_VALID] = 0.0
    if S[HAS_SPIKE, 0] != 0.0 and S[SPIKE_DONE, 0] == 0.0 and t >= S[SPIKE_TIME, 0]:
        S[SPIKE_DONE] = 1.0
        S[FAULTY] += 1.0
        for j in range(n):
            integrate_dof(S, j, oldest, S[SPIKE, j], S[SAMPLE])
        return
    for c in range(S.shape[1]):
        S[SAMPLE, c] = oldest[c]


@kernel
def probe_so2(starts, steps):
    """so2_integrate of each start by each step, and so2_difference back, for the check against Pinocchio."""
    out = np.empty((steps.shape[0], 3))
    for k in range(steps.shape[0]):
        c, s = so2_integrate(starts[k, 0], starts[k, 1], steps[k])
        out[k, 0], out[k, 1] = c, s
        out[k, 2] = so2_difference(starts[k, 0], starts[k, 1], c, s)
    return out


@kernel
def probe(x, W, psi):
    """The kernels' sin, cos, sqrt, tanh and cbrt, node-order sum and input-order product, for the check
    against the plain blocks' (NumPy's, and libm.py's)."""
    out = np.empty((5, x.shape[0]))
    for i in range(x.shape[0]):
        out[0, i] = np.sin(x[i])
        out[1, i] = np.cos(x[i])
        out[2, i] = np.sqrt(abs(x[i]))
        out[3, i] = math.tanh(x[i])
        out[4, i] = np.cbrt(abs(x[i]))
    sums = np.empty(W.shape[0])  # per-joint networks' outputs
    for j in range(W.shape[0]):
        total = W[j, 0] * psi[0, j]
        for i in range(1, W.shape[1]):
            total = total + W[j, i] * psi[i, j]
        sums[j] = total
    singles = np.empty(psi.shape[1])  # a single network's output: nodes W[0], weights psi
    for j in range(psi.shape[1]):
        total = W[0, 0] * psi[0, j]
        for i in range(1, psi.shape[0]):
            total = total + W[0, i] * psi[i, j]
        singles[j] = total
    products = np.empty(W.shape[1])
    for i in range(W.shape[1]):
        p = psi[i, 0]
        for c in range(1, psi.shape[1]):
            p = p * psi[i, c]
        products[i] = p
    return out, sums, singles, products


@functools.cache
def _kernels_match_reference() -> str | None:
    """None if the kernels' sin, cos, sqrt (against NumPy's), tanh, cbrt (against libm.py's), network
    output sums and node product (against NumPy's) equal the plain blocks' on a probe sample, else what
    differs (then the compiled loop is not used). Probed once per process."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-4.0, 4.0, 4000), rng.uniform(-40.0, 40.0, 4000),
                        rng.uniform(-1e4, 1e4, 4000)])  # friction and sine arguments; the load's ω t + φ
    W, psi = rng.standard_normal((7, 300)), rng.standard_normal((300, 7))
    values, _, _, products = probe(x, W, psi)
    references = (np.sin(x), np.cos(x), np.sqrt(np.abs(x)), libm.tanh(x), libm.cbrt(np.abs(x)))
    checks = list(zip(("sin", "cos", "sqrt", "tanh", "cbrt"), values, references))
    for outputs in (7, 1):  # one output: the layout on which NumPy's own reductions would sum pairwise
        w, p = np.ascontiguousarray(W[:outputs]), np.ascontiguousarray(psi[:, :outputs])
        _, sums, singles, _ = probe(x[:1], w, p)
        checks.append(("per-joint sum", sums, node_order_sum(w * p.T, axis=1)))
        checks.append(("single sum", singles, node_order_sum(w[0][:, None] * p, axis=0)))
    checks.append(("prod", products, psi.prod(axis=1)))
    bad = [name for name, ours, numpy_s in checks if not np.array_equal(ours, numpy_s)]
    return f"the kernels' {', '.join(bad)} differ from the plain blocks' on this machine" if bad else None


@functools.cache
def _so2_matches_pinocchio() -> str | None:
    """None if the kernels' SO(2) integrate and difference equal Pinocchio's on a continuous joint, on a
    probe sample (near and far angles), else what differs. Probed once per process."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "continuous")
    rng = np.random.default_rng(1)
    angles = np.concatenate([rng.uniform(-np.pi, np.pi, 3000), rng.uniform(-1e-3, 1e-3, 1000)])
    steps = np.concatenate([rng.uniform(-4.0, 4.0, 2000), rng.uniform(-1e-4, 1e-4, 1000),
                            np.pi + rng.uniform(-1e-6, 1e-6, 1000)])
    starts = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ours = probe_so2(starts, steps)
    for k in range(len(steps)):
        moved = pin.integrate(model, starts[k], steps[k:k + 1])
        for name, differs in (("integrate", not np.array_equal(ours[k, :2], moved)),
                              ("difference", ours[k, 2] != pin.difference(model, starts[k], moved)[0])):
            if differs:
                return f"the kernels' SO(2) {name} differs from Pinocchio's (continuous joints)"
    return None


def unsupported_reason(plant: Plant, observer: Observer, controller: Controller, sensor: PositionSensor) -> str | None:
    """Why these blocks cannot run on the compiled loop, or None if they can."""
    if not HAVE_NUMBA:
        return "numba is not installed"
    if type(plant) is not Plant or type(plant.uncertainty) is not Uncertainty:
        return f"plant {type(plant).__name__} with {type(plant.uncertainty).__name__} has no kernel"
    if type(controller) not in (ComputedTorqueController, ObserverCompensatedController, OnnCompensatedController):
        return f"controller {type(controller).__name__} has no kernel"
    if type(observer) not in (TosmObserver, SosmObserver, FiniteDifferenceObserver, TrueVelocity):
        return f"observer {type(observer).__name__} has no kernel"
    if isinstance(observer, TrueVelocity) and observer.plant is not plant:
        return "the true-velocity observer reads another plant"
    if type(sensor) is not PositionSensor:
        return f"sensor {type(sensor).__name__} has no kernel"
    layouts = {}
    for what, model in (("plant", plant.model), ("controller", controller_model(controller)),
                        ("observer", observer_model_of(observer, plant)), ("sensor", sensor.model)):
        pin_model = model.model
        other = [f"{pin_model.names[j]} ({pin_model.joints[j].shortname()})" for j in range(1, pin_model.njoints)
                 if pin_model.joints[j].shortname() not in VECTOR_JOINTS + CONTINUOUS_JOINTS]
        if other:
            return f"the {what} model's joints {other} have no kernel (revolute, prismatic and continuous do)"
        layouts[what] = (model.nq, model.nv, [(pin_model.joints[j].shortname() in CONTINUOUS_JOINTS,
                                                pin_model.joints[j].idx_q, pin_model.joints[j].idx_v)
                                               for j in range(1, pin_model.njoints)])
    if any(layout != layouts["plant"] for layout in layouts.values()):
        return "the plant's, controller's, observer's and sensor's models lay their joints out differently"
    if any(continuous for _, _, joints in layouts.values() for continuous, _, _ in joints):
        reason = _so2_matches_pinocchio()
        if reason:
            return reason
    kinds = [type(term) for term in plant.uncertainty.terms]
    unknown = [k.__name__ for k in kinds if k not in (PositionQuadraticFriction, VelocitySineDisturbance,
                                                      ViscousCoulombFriction, LoadDisturbance)]
    if unknown:
        return f"uncertainty terms {unknown} have no kernel"
    if kinds.count(ViscousCoulombFriction) > 1:
        return "more than one viscous/Coulomb friction term"
    for term in plant.uncertainty.terms:
        if isinstance(term, PositionQuadraticFriction) and not np.array_equal(
                term.position_indices, np.arange(plant.model.nv)):
            return "position friction on a subset of the configuration"
    if isinstance(observer, (TosmObserver, SosmObserver)) and observer.discretisation not in ("taylor", "euler"):
        return f'observer discretisation "{observer.discretisation}" has no kernel (taylor and euler do)'
    if isinstance(controller, OnnCompensatedController) and (
            type(controller.network) not in (OrthogonalNeuralNetwork, PerJointNetworks)
            or type(controller.network.basis) is not ChebyshevBasis):
        return f"network {type(controller.network).__name__} has no kernel"
    return _kernels_match_reference()


def observer_model_of(observer: Observer, plant: Plant):
    """The model an observer computes with (the true-velocity observer reads the plant's)."""
    return plant.model if isinstance(observer, TrueVelocity) else observer.model


def controller_model(controller: Controller):
    """The nominal model a controller computes with."""
    return controller.model if isinstance(controller, ComputedTorqueController) else controller.computed_torque.model


def _settings(S: np.ndarray, plant: Plant, observer, controller, sensor: PositionSensor, *, plant_step: float,
              control_period: float, torque_limit: np.ndarray | None) -> None:
    """Write the joint layout, the blocks' gains, limits, steps, flags, sensor and uncertainty terms into the
    settings rows of S (per-degree-of-freedom rows fill their first nv columns)."""
    model = plant.model.model
    S[NV] = model.nv
    S[NEUTRAL] = pin.neutral(model)
    S, full = S[:, :model.nv], S  # from here on, rows are written per degree of freedom
    for j in range(1, model.njoints):
        joint = model.joints[j]
        S[IQ, joint.idx_v] = joint.idx_q
        S[CIRCLE, joint.idx_v] = joint.shortname() in CONTINUOUS_JOINTS
    ctc = controller if isinstance(controller, ComputedTorqueController) else controller.computed_torque
    S[KP], S[KD] = ctc.kp, ctc.kd
    S[SUBTRACT_Z] = isinstance(controller, ObserverCompensatedController)
    if isinstance(controller, OnnCompensatedController):
        network = controller.network
        S[GAMMA] = controller.sliding_gain
        S[INPUTS] = controller.inputs_per_joint
        S[NETWORK] = PER_JOINT if isinstance(network, PerJointNetworks) else SINGLE
        S[ACCELERATION_OUTPUT] = controller.output == "acceleration"
        S[LEARNING] = control_period * network.learning_rate
    else:
        S[NETWORK] = NO_NETWORK
    S[LIMIT] = np.inf if torque_limit is None else torque_limit
    S[CONTROL_PERIOD], S[PLANT_STEP] = control_period, plant_step
    if isinstance(observer, (TosmObserver, SosmObserver)):
        S[OBSERVER_KIND] = SLIDING_MODE
        S[K1], S[K2] = observer.k1, observer.k2
        S[THIRD_ORDER] = isinstance(observer, TosmObserver)
        if isinstance(observer, TosmObserver):
            S[K3] = observer.k3
        S[TAYLOR] = observer.discretisation == "taylor"
        S[OBSERVER_STEP] = control_period / observer.substeps  # as SlidingModeObserver.update computes h
    elif isinstance(observer, FiniteDifferenceObserver):
        S[OBSERVER_KIND] = FINITE_DIFFERENCE
        S[FD_ALPHA] = control_period / (observer.time_constant + control_period)  # as its update computes α
    else:
        S[OBSERVER_KIND] = TRUE_VELOCITY
    S[RESOLUTION], S[NOISE], S[SPIKE] = sensor.resolution, sensor.noise, sensor.spike
    S[SHAPES_READING], S[HAS_NOISE], S[DELAY] = sensor.shapes_reading, bool(np.any(sensor.noise > 0)), sensor.delay
    if sensor.stuck_start is not None:
        S[HAS_STUCK], S[STUCK_START] = 1.0, sensor.stuck_start
        S[STUCK_END] = sensor.stuck_start + sensor.stuck_duration
    if sensor.spike_time is not None:
        S[HAS_SPIKE], S[SPIKE_TIME] = 1.0, sensor.spike_time
    terms = plant.uncertainty.terms
    S[TERMS] = len(terms)
    for i, term in enumerate(terms):
        kind, *rows = S[UNCERTAINTY + 4 * i:UNCERTAINTY + 4 * i + 4]
        if isinstance(term, PositionQuadraticFriction):
            kind[:], rows[0][:] = QUADRATIC, term.coefficients
        elif isinstance(term, VelocitySineDisturbance):
            kind[:], rows[0][:], rows[1][:] = VELOCITY_SINE, term.amplitude, term.frequency
        elif isinstance(term, ViscousCoulombFriction):
            kind[:], rows[0][:], rows[1][:] = VISCOUS_COULOMB, term.viscous, term.coulomb
            S[SMOOTHING] = term.smoothing
        else:
            kind[:], rows[0][:], rows[1][:], rows[2][:] = LOAD, term.amplitude, term.angular_frequency, term.phase
    scalar_rows = [LEARNING, PLANT_STEP, OBSERVER_STEP, SMOOTHING, CONTROL_PERIOD, FD_ALPHA, STUCK_START,
                   STUCK_END, SPIKE_TIME, DELAY, INPUTS, NETWORK, ACCELERATION_OUTPUT, SUBTRACT_Z,
                   OBSERVER_KIND, THIRD_ORDER, TAYLOR, TERMS, HAS_STUCK, HAS_SPIKE, HAS_NOISE, SHAPES_READING]
    scalar_rows += [UNCERTAINTY + 4 * i for i in range(len(terms))]  # the kinds
    full[scalar_rows] = full[scalar_rows, :1]  # a scalar fills its whole row


def run_compiled(
    plant: Plant,
    observer: Observer,
    controller: Controller,
    sensor: PositionSensor,
    *,
    ticks: int,
    times: np.ndarray,
    reference_q: np.ndarray,
    reference_velocity: np.ndarray,
    reference_acceleration: np.ndarray,
    substeps: int,
    control_period: float,
    plant_step: float,
    observer_velocity: np.ndarray,
    log_block: np.ndarray,
    saturated: np.ndarray,
    torque_limit: np.ndarray | None,
    progress: Callable[[int], None] | None,
    monitor: Callable[[float, np.ndarray, np.ndarray], None] | None,
    check_state: Callable[[float, np.ndarray, np.ndarray], None],
) -> tuple[int, SimulationDiverged | None]:
    """The tick loop of ``simulate`` on the compiled kernels; fills ``log_block`` (7, ticks, nq; the tangent
    series in the first nv columns).

    ``plant``, the controller and the sensor are already reset, and the
    sensor has taken no sample: the kernels take every sample from t = 0 on.
    ``check_state(t, q, q̇)`` raises SimulationDiverged when the bound check
    fails. Returns (ticks run, None), or (ticks logged, the error) after a
    divergence. A run that ends leaves the blocks in the state the plain
    loop leaves them in (plant state, observer estimates, network weights,
    the sensor's count of faulty samples); ``saturated`` gets the per-joint
    counts of saturated ticks.
    """
    aba, rnea, world = pin.aba, pin.rnea, pin.Convention.WORLD
    true_model, control_model = plant.model.model, controller_model(controller).model
    observer_model = observer_model_of(observer, plant).model
    true_data, control_data, observer_data = (m.createData() for m in (true_model, control_model, observer_model))
    nq, nv = plant.model.nq, plant.model.nv

    S = np.zeros((UNCERTAINTY + 4 * len(plant.uncertainty.terms), nq))
    _settings(S, plant, observer, controller, sensor, plant_step=plant_step, control_period=control_period,
              torque_limit=torque_limit)
    S[Q], S[V, :nv] = plant.position, plant.velocity
    shaped, noisy = not sensor.is_ideal, bool(S[HAS_NOISE, 0])
    block = min(NOISE_BLOCK, ticks + 1)  # noise drawn a block of samples at a time: the same stream
    noise = sensor.noise_draws(block) if noisy else np.zeros((1, 1))
    readings = np.zeros((sensor.delay + 1, nq))  # the delay line, a ring
    if shaped:
        sample_sensor(S, readings, noise, 0, 0)
    else:
        S[SAMPLE] = S[Q]
    S[Y] = S[X1] = S[SAMPLE]  # the first sample, the observer's initial x̂1
    S[X2, :nv] = plant.velocity if isinstance(observer, TrueVelocity) else observer_velocity
    R = np.zeros((ticks, 3, nq))  # q_d, and q̇_d, q̈_d in the first nv columns
    R[:, 0], R[:, 1, :nv], R[:, 2, :nv] = reference_q, reference_velocity, reference_acceleration

    network = controller.network if isinstance(controller, OnnCompensatedController) else None
    NET, unit, W, psi = np.ones((2, 1)), np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1))
    indices, table = np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1, 1))
    if network is not None:
        single = not isinstance(network, PerJointNetworks)
        m = controller.inputs_per_joint
        lower, upper = network.input_lower.ravel(), network.input_upper.ravel()
        NET, unit = np.stack([lower + upper, upper - lower]), np.zeros(m * nv)  # as scale_to_unit forms them
        groups, inputs = (1, m * nv) if single else (nv, m)
        table = np.empty((network.basis.order + 1, groups, inputs))
        psi = np.empty((network.basis.size, groups))
        indices = np.ascontiguousarray(network.basis.indices, dtype=np.int64)
        W = network.weights
    # Rows the Pinocchio and NumPy calls read (views: the kernels update them in place).
    y, q, qs = S[Y], S[Q], S[QS]
    x2, tau, a_cmd, v, vs, te = S[X2, :nv], S[TAU, :nv], S[ACMD, :nv], S[V, :nv], S[VS, :nv], S[TE, :nv]
    sliding_mode = S[OBSERVER_KIND, 0] == SLIDING_MODE
    early_observer_steps = observer.substeps - 1 if sliding_mode else 0  # the last is fused with RK4 stage 1
    early_plant_steps = substeps - 1
    report_every = max(1, ticks // 200)
    half = 0.5 * plant_step
    t_plant = 0.0
    k = 0
    # One tick: the controller's front (errors, network) was done by the previous tick's last kernel; then
    # RNEA and τ_k; the observer's steps (they read y_k, x̂ and τ_k only) with its last step fused into the
    # plant's first RK4 stage; the RK4 stages; the sample y_k+1, and end_tick (y ← y_k+1, the next front).
    # Each kernel's compiled entry point for this run's argument types: calling it skips numba's per-call
    # type dispatch, about 0.15 µs of a 0.3 µs call (measured), 0.75 µs of the paper arm's 8 µs tick. An
    # entry point checks no type, so the examples are the loop's own arguments (the result of a real ABA
    # call stands for every Pinocchio result). Only the kernels this run calls are compiled (the first time;
    # numba's cache after that).
    result = aba(true_model, true_data, pin.neutral(true_model), np.zeros(nv), np.zeros(nv), world)
    end_args = (R, 1, NET, unit, indices, table, psi, W)
    torque = entry_point(apply_torque, S, result, log_block, 0, 0.0)
    stage = entry_point(rk4_stage, S, result, 0, 0.0)
    observe = entry_point(observer_step, S, result) if early_observer_steps else None
    observe_then_stage = entry_point(observe_and_stage, S, result, result, 0.0) if sliding_mode else None
    end = entry_point(end_tick, S, *end_args) if shaped else None
    combine = entry_point(rk4_combine, S, result) if shaped else None
    last = None if shaped else entry_point(last_stage, S, result, *end_args)
    sample = entry_point(sample_sensor, S, readings, noise, 1, 1) if shaped else None
    controller_front(S, R, 0, NET, unit, indices, table, psi, W)
    try:
        for k in range(ticks):
            torque(S, rnea(control_model, control_data, y, x2, a_cmd), log_block, k, t_plant)
            if monitor is not None:
                monitor(times[k], q.copy(), reference_q[k])

            for _ in range(early_plant_steps):  # RK4 steps with τ_k held, stages at t, t + dt/2, t + dt/2, t + dt
                t = t_plant
                t_half, t_plant = t + half, t + plant_step
                stage(S, aba(true_model, true_data, qs, vs, te, world), 0, t_half)
                stage(S, aba(true_model, true_data, qs, vs, te, world), 1, t_half)
                stage(S, aba(true_model, true_data, qs, vs, te, world), 2, t_plant)
                stage(S, aba(true_model, true_data, qs, vs, te, world), 3, t_plant)  # checked after the last step
            t = t_plant
            t_half, t_plant = t + half, t + plant_step
            if sliding_mode:
                for _ in range(early_observer_steps):
                    observe(S, aba(observer_model, observer_data, y, x2, tau, world))
                observe_then_stage(S, aba(observer_model, observer_data, y, x2, tau, world),
                                   aba(true_model, true_data, qs, vs, te, world), t_half)
            else:
                stage(S, aba(true_model, true_data, qs, vs, te, world), 0, t_half)
            stage(S, aba(true_model, true_data, qs, vs, te, world), 1, t_half)
            stage(S, aba(true_model, true_data, qs, vs, te, world), 2, t_plant)
            if shaped:
                if not combine(S, aba(true_model, true_data, qs, vs, te, world)):
                    check_state(t_plant, q.copy(), v.copy())
                row = (k + 1) % block
                if noisy and row == 0:
                    noise = sensor.noise_draws(block)
                sample(S, readings, noise, k + 1, row)
                end(S, R, k + 1, NET, unit, indices, table, psi, W)
            elif not last(S, aba(true_model, true_data, qs, vs, te, world),
                          R, k + 1, NET, unit, indices, table, psi, W):
                check_state(t_plant, q.copy(), v.copy())
                end_tick(S, R, k + 1, NET, unit, indices, table, psi, W)  # not reached: check_state raises
            if progress is not None and (k + 1) % report_every == 0:
                progress(report_every)
    except SimulationDiverged as err:
        return k + 1, err
    finally:
        saturated += S[SATURATED, :nv].astype(saturated.dtype)
        sensor.faulty_samples = int(S[FAULTY, 0])
    _write_back(plant, observer, controller, S, t_plant)
    return ticks, None


def _write_back(plant, observer, controller, S, t_plant) -> None:
    """Leave the blocks in the state the plain loop leaves them in."""
    nv = plant.model.nv
    plant.reset(S[Q].copy(), S[V, :nv].copy(), t_plant)
    if not isinstance(observer, TrueVelocity):
        observer.position, observer.velocity = S[X1].copy(), S[X2, :nv].copy()
    if isinstance(observer, TosmObserver):
        observer.uncertainty = S[Z, :nv].copy()
    if isinstance(observer, (TosmObserver, SosmObserver)):
        observer.last_measurement = S[Y].copy()
    if isinstance(controller, OnnCompensatedController):
        controller.compensation = S[OUT, :nv].copy()


