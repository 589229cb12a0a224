"""The closed loop of ``simulation.py`` with the arithmetic between Pinocchio calls compiled.

A tick makes the rigid-body calls the plain loop makes, in the same order
and on the same numbers: one RNEA for the controller, four ABA per plant
RK4 step and one ABA per observer step (the plain loop's ``integrate`` and
``difference`` are + and − on the joints covered here, which the kernels
do). What the plain blocks do between
those calls (about 150 NumPy calls on vectors of n entries, each costing
more than the arithmetic it does) is done here by a few numba kernels
working in place on one state array, so that the Pinocchio calls are most
of a tick's cost.

The same numbers, bit for bit. Each kernel does the floating-point
operations of the plain block it replaces in the same order (numba
without fast-math does not fuse multiply-adds), and what a kernel cannot
reproduce exactly is left to the NumPy call the plain block makes:

* the functions NumPy computes with its own SIMD code, which can differ
  from the C library's in the last bit: ``arccos`` (the ONN's Chebyshev
  nodes), ``cbrt`` (the TOSM injections), ``tanh`` (Coulomb friction);
* the single network's output Wᵀ Ψ, a BLAS product (``np.dot`` into a
  preallocated row, the very call ``psi @ W`` makes).

The kernels' ``sin``, ``cos`` and ``sqrt`` are the C library's, and the
per-joint networks' output is summed in node order, which is what
``np.einsum("jn,nj->j")`` does on those layouts, and a node's product is
taken in input order, as NumPy's ``prod`` does; at first use
:func:`unsupported_reason` checks on a probe sample that all five equal
NumPy's on this machine, and refuses the compiled loop otherwise. Because
the closed loop is sensitive to its last bits (the observer's sign(e1)),
"the same numbers" means exactly the same: tests/test_compiled_loop.py
compares every logged series of whole runs with ``np.array_equal``. So a
change to a block's arithmetic must be made in its kernel here too; those
tests fail until it is (or until :func:`unsupported_reason` sends the
changed block to the plain loop).

What it covers: the RK4 plant with any mix of the four uncertainty terms
(at most one viscous/Coulomb term) and any number of substeps; the TOSM
and SOSM observers with the ``taylor`` or ``euler`` discretisation and any
number of substeps, the finite-difference observer and the true velocity;
the ``ctc``, ``ctc-z`` and ``proposed`` controllers (single or per-joint
networks, every basis, torque or acceleration output, with or without the
q̇_d input); the sensor with quantisation, seeded noise (drawn up front:
NumPy's generator gives the same stream in one call as in many), delay,
stuck and spike faults; a torque limit; and models whose joints are all
vector spaces (nq == nv, ⊕ and ⊖ are + and −). Anything else (continuous
or free joints, the ``semi-implicit`` discretisation, subclassed blocks)
runs on the plain loop: :func:`unsupported_reason` says why.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from .controllers import ComputedTorqueController, ObserverCompensatedController, OnnCompensatedController
from .controllers.controller import Controller
from .exceptions import DIVERGENCE_BOUND, SimulationDiverged
from .observers import FiniteDifferenceObserver, SosmObserver, TosmObserver, TrueVelocity
from .observers.observer import Observer
from .onn import ChebyshevBasis, OrthogonalNeuralNetwork, PerJointNetworks
from .plant import Plant
from .sensor import PositionSensor
from .uncertainty import (
    LoadDisturbance,
    PositionQuadraticFriction,
    Uncertainty,
    VelocitySineDisturbance,
    ViscousCoulombFriction,
)

try:
    from numba import njit
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a dependency; this keeps the plain loop usable without it
    HAVE_NUMBA = False


def kernel(function):
    """Compile ``function`` with numba, cached on disk (where no cache directory is writable, compiled in
    each process instead). No fast-math: IEEE operations in source order. NumPy's error model: x / 0 is
    ±inf or NaN, as in the plain blocks, not a ZeroDivisionError."""
    if not HAVE_NUMBA:  # pragma: no cover
        return function
    try:
        return njit(cache=True, error_model="numpy")(function)
    except RuntimeError:  # numba found no writable place for its cache
        return njit(error_model="numpy")(function)


# The array S: one column per joint. State rows first, then the settings the kernels read, as rows
# (a scalar setting fills its row), so that a kernel takes S and little else.
(Y, X1, X2, Z, Q, V, TAU, SLIDE, ACMD, OUT, TRACKING, QS, VS, TE, A1, A2, A3, V2, V3, V4, ARG, TH, E1, ABS_E1,
 SATURATED, SAMPLE, FROZEN,  # the state: y, x̂1, x̂2, ẑ, q, q̇, τ, s, a_cmd, f_ONN, q_d − q, RK4 stages, e1,
 #                             saturated ticks, the new sample y_k+1, the stuck sensor's reading
 KP, KD, GAMMA, K1, K2, K3, LIMIT, RESOLUTION, NOISE, SPIKE,  # per joint: gains, limits, sensor
 LEARNING, PLANT_STEP, OBSERVER_STEP, SMOOTHING, CONTROL_PERIOD, FD_ALPHA,  # scalars: dt η, steps, ε, α
 STUCK_START, STUCK_END, SPIKE_TIME, DELAY,  # scalars: the sensor's faults and delay [s, s, s, samples]
 INPUTS, NETWORK, ACCELERATION_OUTPUT, SUBTRACT_Z, COULOMB, OBSERVER_KIND, THIRD_ORDER, TAYLOR, TERMS,  # flags
 HAS_STUCK, HAS_SPIKE, HAS_NOISE, SHAPES_READING, FROZEN_VALID, SPIKE_DONE, FAULTY,  # sensor flags and state
 UNCERTAINTY) = range(64)  # then 4 rows per uncertainty term: its kind and 3 parameters
SLIDING_MODE, FINITE_DIFFERENCE, TRUE_VELOCITY = range(3)  # OBSERVER_KIND
NO_NETWORK, SINGLE, PER_JOINT = range(3)
QUADRATIC, VELOCITY_SINE, VISCOUS_COULOMB, LOAD = range(4)

# Rows of the log block L (ticks × joints each), in SimulationLog's order.
LOG_Q, LOG_V, LOG_Y, LOG_X2, LOG_Z, LOG_TAU, LOG_E = range(7)

#: Sensor noise is drawn this many samples at a time (long runs need not hold all of it).
NOISE_BLOCK = 4096

#: The divergence bound, a compile-time constant of the kernels.
BOUND = DIVERGENCE_BOUND


# -- the kernels (compiled at first call, then loaded from numba's on-disk cache) --

@kernel
def control_errors(S, R, k, NET, unit):
    """Controller, first part: e = q_d − y, ė = q̇_d − x̂2, a_ref = q̈_d + K_v ė + K_e e (− ẑ for ctc-z),
    s = ė + Γ e, and the ONN input (e, ė[, q̇_d] per joint) scaled onto [−1, 1] and clipped.
    Also the logged tracking error q_d ⊖ q and the observer's output error e1 = y − x̂1 for its first step."""
    m, subtract_z = int(S[INPUTS, 0]), S[SUBTRACT_Z, 0] != 0.0
    for j in range(S.shape[1]):
        e = R[k, 0, j] - S[Y, j]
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
        S[TRACKING, j] = R[k, 0, j] - S[Q, j]
        e1 = S[Y, j] - S[X1, j]
        S[E1, j] = e1
        S[ABS_E1, j] = abs(e1)


@kernel
def chebyshev_nodes(theta, indices, table, psi):
    """Ψ[i, g] = Π_c T_{α_ic}(x_gc) for each group g of inputs (the one network, or joint g's),
    T_o(x) = cos(o θ) with θ = arccos x, multiplied in input order as NumPy's prod does."""
    groups, inputs = table.shape[1], table.shape[2]
    for o in range(table.shape[0]):
        for g in range(groups):
            for c in range(inputs):
                table[o, g, c] = np.cos(float(o) * theta[g * inputs + c])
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
    n, lr = S.shape[1], S[LEARNING, 0]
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
def per_joint_network(S, theta, indices, table, psi, W):
    """Per-joint networks in one kernel: nodes, the output f_j = Σ_i W[j, i] Ψ[i, j] summed in node
    order (what np.einsum("jn,nj->j") does on these layouts; checked by the probe), then learning."""
    chebyshev_nodes(theta, indices, table, psi)
    for j in range(S.shape[1]):
        total = 0.0
        for i in range(W.shape[1]):
            total = total + W[j, i] * psi[i, j]
        S[OUT, j] = total
    learn(S, W, psi)


@kernel
def disturbance(S, t):
    """TE = τ − d(t, q_s, v_s): the uncertainty terms summed in the plant's order (row TH: tanh(v_s / ε))."""
    for j in range(S.shape[1]):
        total = 0.0
        for term in range(int(S[TERMS, 0])):
            r = UNCERTAINTY + 4 * term
            kind = S[r, 0]
            if kind == QUADRATIC:
                value = S[r + 1, j] * S[QS, j] * S[QS, j]
            elif kind == VELOCITY_SINE:
                value = S[r + 1, j] * np.sin(S[r + 2, j] * S[VS, j])
            elif kind == VISCOUS_COULOMB:
                value = S[r + 1, j] * S[VS, j] + S[r + 2, j] * S[TH, j]
            else:
                value = S[r + 1, j] * np.sin(S[r + 2, j] * t + S[r + 3, j])
            total = total + value
        S[TE, j] = S[TAU, j] - total


@kernel
def stage_torque(S, t):
    """The stage's TE, or with Coulomb friction its tanh argument v_s / ε (row ARG; TE once NumPy's tanh is known)."""
    if S[COULOMB, 0] != 0.0:
        for j in range(S.shape[1]):
            S[ARG, j] = S[VS, j] / S[SMOOTHING, j]
    else:
        disturbance(S, t)


@kernel
def rk4_begin(S, t):
    """Stage 1 of a plant step at time t: the state itself."""
    for j in range(S.shape[1]):
        S[QS, j] = S[Q, j]
        S[VS, j] = S[V, j]
    stage_torque(S, t)


@kernel
def apply_torque(S, rnea_tau, L, k, t, W, psi):
    """τ = RNEA (+ f_ONN for the torque output) saturated to ±limit (counted), the tick's log row,
    and the first stage of the plant step at time t. A single network with the torque output learns
    here (its update does not feed the RNEA call, and one kernel call fewer is 2 % of a tick)."""
    add_output = S[NETWORK, 0] != NO_NETWORK and S[ACCELERATION_OUTPUT, 0] == 0.0
    if add_output and S[NETWORK, 0] == SINGLE:
        learn(S, W, psi)
    for j in range(S.shape[1]):
        tau = rnea_tau[j] + S[OUT, j] if add_output else rnea_tau[j]
        bound = S[LIMIT, j]
        if abs(tau) > bound:
            S[SATURATED, j] += 1.0
        if tau > bound:
            tau = bound
        elif tau < -bound:
            tau = -bound
        S[TAU, j] = tau
        L[LOG_Q, k, j] = S[Q, j]
        L[LOG_V, k, j] = S[V, j]
        L[LOG_Y, k, j] = S[Y, j]
        L[LOG_X2, k, j] = S[X2, j]
        L[LOG_Z, k, j] = S[Z, j]
        L[LOG_TAU, k, j] = tau
        L[LOG_E, k, j] = S[TRACKING, j]
    rk4_begin(S, t)


@kernel
def rk4_stage(S, a, stage, t):
    """Take stage ``stage``'s acceleration a; form the next stage (at time t) or, after the fourth, the new
    state and then the first stage of the next plant step (at time t). Returns whether every |q|, |q̇|
    < BOUND (False for NaN)."""
    n, dt = S.shape[1], S[PLANT_STEP, 0]
    half = 0.5 * dt
    if stage < 3:  # a_s; v_{s+1} = v + h a_s and q_{s+1} = q + h v_s, h = dt/2, dt/2, dt (plant.py)
        h = dt if stage == 2 else half
        acceleration, velocity, previous = A1 + stage, V2 + stage, V if stage == 0 else V2 + stage - 1
        for j in range(n):
            S[acceleration, j] = a[j]
            S[velocity, j] = S[V, j] + h * a[j]
            S[QS, j] = S[Q, j] + h * S[previous, j]
            S[VS, j] = S[velocity, j]
    else:  # the RK4 combination
        sixth = dt / 6.0
        bounded = True
        for j in range(n):
            q = S[Q, j] + sixth * (S[V, j] + 2.0 * (S[V2, j] + S[V3, j]) + S[V4, j])
            v = S[V, j] + sixth * (S[A1, j] + 2.0 * (S[A2, j] + S[A3, j]) + a[j])
            S[Q, j] = q
            S[V, j] = v
            S[SAMPLE, j] = q  # the ideal sensor's reading; sample_sensor overwrites it for any other
            if not (-BOUND < q < BOUND and -BOUND < v < BOUND):
                bounded = False
        rk4_begin(S, t)
        return bounded
    stage_torque(S, t)
    return True


@kernel
def observer_step(S, nominal_acceleration, root, last):
    """One internal observer step (sliding_mode.py) from e1 (row E1), f(y, x̂2, τ) and, for the TOSM,
    root = |e1|^(1/3). Then e1 for the next step, or after the last step y ← the new sample."""
    h = S[OBSERVER_STEP, 0]
    hh = 0.5 * h * h
    third_order, taylor = S[THIRD_ORDER, 0] != 0.0, S[TAYLOR, 0] != 0.0
    for j in range(S.shape[1]):
        nominal = nominal_acceleration[j] + S[Z, j]
        sign = np.sign(S[E1, j])
        if third_order:
            u1 = S[K1, j] * root[j] * root[j] * sign
            u2 = S[K2, j] * root[j] * sign
            u3 = S[K3, j] * sign
        else:  # SOSM
            u1 = S[K1, j] * np.sqrt(S[ABS_E1, j]) * sign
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
        S[X1, j] = S[X1, j] + position_step
        S[X2, j] = S[X2, j] + velocity_step
        if third_order:
            S[Z, j] = S[Z, j] + h * u3
        if last:
            S[Y, j] = S[SAMPLE, j]
        else:
            e1 = S[Y, j] - S[X1, j]
            S[E1, j] = e1
            S[ABS_E1, j] = abs(e1)


@kernel
def direct_observer_step(S):
    """The finite-difference observer (v̂ += α ((y_k+1 − y_k) / dt − v̂), x̂1 ← y_k+1) or the true
    velocity (reference runs); then y ← the new sample."""
    finite_difference, dt, alpha = S[OBSERVER_KIND, 0] == FINITE_DIFFERENCE, S[CONTROL_PERIOD, 0], S[FD_ALPHA, 0]
    for j in range(S.shape[1]):
        if finite_difference:
            raw = (S[SAMPLE, j] - S[X1, j]) / dt
            S[X2, j] = S[X2, j] + alpha * (raw - S[X2, j])
        else:
            S[X2, j] = S[V, j]
        S[X1, j] = S[SAMPLE, j]
        S[Y, j] = S[SAMPLE, j]


@kernel
def sample_sensor(S, readings, noise, i, row):
    """Sample i (at t = i · control period) of the true q into row SAMPLE, as sensor.py forms it:
    quantised, plus noise (the pre-drawn ``noise[row]``), delayed through the ring ``readings``, then
    stuck or spiked."""
    n, delay = S.shape[1], int(S[DELAY, 0])
    t = i * S[CONTROL_PERIOD, 0]
    slot = i % (delay + 1)
    for j in range(n):
        theta = S[Q, j]
        if S[SHAPES_READING, 0] != 0.0:
            step = S[RESOLUTION, j]
            if step > 0:
                theta = np.round(theta / step) * step
            if S[HAS_NOISE, 0] != 0.0:
                theta = theta + S[NOISE, j] * noise[row, j]
        readings[slot, j] = theta
    oldest = max(0, i - delay) % (delay + 1)  # the first sample until the delay line fills
    if S[HAS_STUCK, 0] != 0.0 and S[STUCK_START, 0] <= t < S[STUCK_END, 0]:
        if S[FROZEN_VALID, 0] == 0.0:
            for j in range(n):
                S[FROZEN, j] = readings[oldest, j]
            S[FROZEN_VALID] = 1.0
        S[FAULTY] += 1.0
        for j in range(n):
            S[SAMPLE, j] = S[FROZEN, j]
        return
    S[FROZEN_VALID] = 0.0
    spike = S[HAS_SPIKE, 0] != 0.0 and S[SPIKE_DONE, 0] == 0.0 and t >= S[SPIKE_TIME, 0]
    if spike:
        S[SPIKE_DONE] = 1.0
        S[FAULTY] += 1.0
    for j in range(n):
        S[SAMPLE, j] = readings[oldest, j] + S[SPIKE, j] if spike else readings[oldest, j]


@kernel
def probe(x, W, psi):
    """The kernels' sin, cos, sqrt, node-order sum and input-order product, for the check against NumPy's."""
    out = np.empty((3, x.shape[0]))
    for i in range(x.shape[0]):
        out[0, i] = np.sin(x[i])
        out[1, i] = np.cos(x[i])
        out[2, i] = np.sqrt(abs(x[i]))
    sums = np.empty(W.shape[0])
    for j in range(W.shape[0]):
        total = 0.0
        for i in range(W.shape[1]):
            total = total + W[j, i] * psi[i, j]
        sums[j] = total
    products = np.empty(W.shape[1])
    for i in range(W.shape[1]):
        p = psi[i, 0]
        for c in range(1, psi.shape[1]):
            p = p * psi[i, c]
        products[i] = p
    return out, sums, products


_PROBE_RESULT: str | None = None


def _kernels_match_numpy() -> str | None:
    """None if the kernels' sin, cos, sqrt, per-joint output sum and node product equal NumPy's on a
    probe sample, else what differs (then the compiled loop is not used)."""
    global _PROBE_RESULT
    if _PROBE_RESULT is None:
        rng = np.random.default_rng(0)
        x = np.concatenate([rng.uniform(-4.0, 4.0, 4000), rng.uniform(-40.0, 40.0, 4000),
                            rng.uniform(-1e4, 1e4, 4000)])  # Chebyshev o θ up to order · π, load ω t + φ
        W, psi = rng.standard_normal((7, 300)), rng.standard_normal((300, 7))
        values, sums, products = probe(x, W, psi)
        checks = list(zip(("sin", "cos", "sqrt"), values, (np.sin(x), np.cos(x), np.sqrt(np.abs(x)))))
        checks.append(("einsum", sums, np.einsum("jn,nj->j", W, psi)))
        checks.append(("prod", products, psi.prod(axis=1)))
        bad = [name for name, ours, numpy_s in checks if not np.array_equal(ours, numpy_s)]
        _PROBE_RESULT = f"the kernels' {', '.join(bad)} differ from NumPy's on this machine" if bad else ""
    return _PROBE_RESULT or None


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
    for what, model in (("plant", plant.model), ("controller", controller_model(controller)),
                        ("observer", observer_model_of(observer, plant)), ("sensor", sensor.model)):
        pin_model = model.model
        if model.nq != model.nv or any(pin_model.joints[j].nq != pin_model.joints[j].nv
                                       for j in range(1, pin_model.njoints)):
            return f"the {what} model has joints whose configuration is not a vector (nq != nv)"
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
    return _kernels_match_numpy()


def observer_model_of(observer: Observer, plant: Plant):
    """The model an observer computes with (the true-velocity observer reads the plant's)."""
    return plant.model if isinstance(observer, TrueVelocity) else observer.model


def controller_model(controller: Controller):
    """The nominal model a controller computes with."""
    return controller.model if isinstance(controller, ComputedTorqueController) else controller.computed_torque.model


def _settings(S: np.ndarray, plant: Plant, observer, controller, sensor: PositionSensor, *, plant_step: float,
              control_period: float, torque_limit: np.ndarray | None) -> None:
    """Write the blocks' gains, limits, steps, flags, sensor and uncertainty terms into the settings rows of S."""
    ctc = controller if isinstance(controller, ComputedTorqueController) else controller.computed_torque
    S[KP], S[KD] = ctc.kp, ctc.kd
    S[SUBTRACT_Z] = isinstance(controller, ObserverCompensatedController)
    if isinstance(controller, OnnCompensatedController):
        network = controller.network
        S[GAMMA] = controller.sliding_gain
        S[INPUTS] = controller._per_joint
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
            S[COULOMB], S[SMOOTHING] = 1.0, term.smoothing
        else:
            kind[:], rows[0][:], rows[1][:], rows[2][:] = LOAD, term.amplitude, term.angular_frequency, term.phase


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
    """The tick loop of ``simulate`` on the compiled kernels; fills ``log_block`` (7, ticks, nv).

    ``plant`` is already reset to the initial state and the controller
    reset; the sensor is reset here and takes every sample from t = 0 on.
    ``check_state(t, q, q̇)`` raises SimulationDiverged when the bound check
    fails. Returns (ticks run, None), or (ticks logged, the error) after a
    divergence. A run that ends leaves the blocks in the state the plain
    loop leaves them in (plant state, observer estimates, network weights,
    the sensor's count of faulty samples); ``saturated`` gets the per-joint
    counts of saturated ticks.
    """
    aba, rnea, world = pin.aba, pin.rnea, pin.Convention.WORLD
    arccos, cbrt, tanh, dot = np.arccos, np.cbrt, np.tanh, np.dot
    true_model, control_model = plant.model.model, controller_model(controller).model
    observer_model = observer_model_of(observer, plant).model
    true_data, control_data, observer_data = (m.createData() for m in (true_model, control_model, observer_model))
    nv = plant.model.nv

    S = np.zeros((UNCERTAINTY + 4 * len(plant.uncertainty.terms), nv))
    _settings(S, plant, observer, controller, sensor, plant_step=plant_step, control_period=control_period,
              torque_limit=torque_limit)
    S[Q], S[V] = plant.position, plant.velocity
    sensor.reset()  # the samples are the kernels' from t = 0 on: the noise draws restart with them
    shaped, noisy = not sensor.is_ideal, bool(S[HAS_NOISE, 0])
    block = min(NOISE_BLOCK, ticks + 1)  # noise drawn a block of samples at a time: the same stream
    noise = sensor.noise_draws(block) if noisy else np.zeros((1, 1))
    readings = np.zeros((sensor.delay + 1, nv))  # the delay line, a ring
    if shaped:
        sample_sensor(S, readings, noise, 0, 0)
    else:
        S[SAMPLE] = S[Q]
    S[Y] = S[X1] = S[SAMPLE]  # the first sample, the observer's initial x̂1
    S[X2] = plant.velocity if isinstance(observer, TrueVelocity) else observer_velocity
    R = np.ascontiguousarray(np.stack([reference_q, reference_velocity, reference_acceleration], axis=1))

    network = controller.network if isinstance(controller, OnnCompensatedController) else None
    NET, unit, W, psi = np.ones((2, 1)), np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1))
    if network is not None:
        per_joint = isinstance(network, PerJointNetworks)
        m = controller._per_joint
        lower, upper = network.input_lower.ravel(), network.input_upper.ravel()
        NET, unit = np.stack([lower + upper, upper - lower]), np.zeros(m * nv)  # as scale_to_unit forms them
        groups, inputs = (nv, m) if per_joint else (1, m * nv)
        table = np.empty((network.basis.order + 1, groups, inputs))
        psi = np.empty((network.basis.size, groups))
        psi_single, out, theta = psi[:, 0], S[OUT], np.empty(m * nv)
        indices = np.ascontiguousarray(network.basis.indices, dtype=np.int64)
        W = network.weights
        acceleration_output = controller.output == "acceleration"
    # Rows the Pinocchio and NumPy calls read or write (views: the kernels update them in place).
    y, x2, tau, a_cmd, q, v, qs, vs, te = S[Y], S[X2], S[TAU], S[ACMD], S[Q], S[V], S[QS], S[VS], S[TE]
    arg, th, abs_e1, root = S[ARG], S[TH], S[ABS_E1], np.empty(nv)
    coulomb, third_order = bool(S[COULOMB, 0]), bool(S[THIRD_ORDER, 0])
    sliding_mode = S[OBSERVER_KIND, 0] == SLIDING_MODE
    observer_substeps = observer.substeps if sliding_mode else 1
    last_substep = observer_substeps - 1
    report_every = max(1, ticks // 200)
    half = 0.5 * plant_step
    t_plant = 0.0
    k = 0
    try:
        for k in range(ticks):
            # controller: τ_k from y_k, x̂2 (and ẑ), the reference at t_k
            control_errors(S, R, k, NET, unit)
            if network is not None:
                if per_joint:
                    per_joint_network(S, arccos(unit, out=theta), indices, table, psi, W)
                else:
                    chebyshev_nodes(arccos(unit, out=theta), indices, table, psi)
                    dot(psi_single, W, out=out)  # the BLAS product of psi @ W
                    if acceleration_output:  # a_cmd += f_ONN before the RNEA call (else apply_torque learns)
                        learn(S, W, psi)
            apply_torque(S, rnea(control_model, control_data, y, x2, a_cmd), log_block, k, t_plant, W, psi)
            if monitor is not None:
                monitor(times[k], q.copy(), reference_q[k])

            # plant: RK4 steps with τ_k held, stages at t, t + dt/2, t + dt/2, t + dt
            for _ in range(substeps):
                t = t_plant
                t_half, t_plant = t + half, t + plant_step
                if coulomb:  # each stage's tanh(v_s / ε) by NumPy, then its torque
                    tanh(arg, out=th)
                    disturbance(S, t)
                    rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 0, t_half)
                    tanh(arg, out=th)
                    disturbance(S, t_half)
                    rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 1, t_half)
                    tanh(arg, out=th)
                    disturbance(S, t_half)
                    rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 2, t_plant)
                    tanh(arg, out=th)
                    disturbance(S, t_plant)
                    bounded = rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 3, t_plant)
                else:
                    rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 0, t_half)
                    rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 1, t_half)
                    rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 2, t_plant)
                    bounded = rk4_stage(S, aba(true_model, true_data, qs, vs, te, world), 3, t_plant)
            if not bounded:
                check_state(t_plant, q.copy(), v.copy())

            # sensor: y_k+1; observer: from x̂(t_k) to x̂(t_k+1) (a sliding mode one with y_k and τ_k held)
            if shaped:
                row = (k + 1) % block
                if noisy and row == 0:
                    noise = sensor.noise_draws(block)
                sample_sensor(S, readings, noise, k + 1, row)
            if sliding_mode:
                for sub in range(observer_substeps):
                    observer_step(S, aba(observer_model, observer_data, y, x2, tau, world),
                                  cbrt(abs_e1, out=root) if third_order else abs_e1, sub == last_substep)
            else:
                direct_observer_step(S)
            if progress is not None and (k + 1) % report_every == 0:
                progress(report_every)
    except SimulationDiverged as err:
        return k + 1, err
    finally:
        saturated += S[SATURATED].astype(saturated.dtype)
        sensor.faulty_samples = int(S[FAULTY, 0])
    _write_back(plant, observer, controller, S, t_plant)
    return ticks, None


def _write_back(plant, observer, controller, S, t_plant) -> None:
    """Leave the blocks in the state the plain loop leaves them in."""
    plant.reset(S[Q].copy(), S[V].copy(), t_plant)
    if not isinstance(observer, TrueVelocity):
        observer.position, observer.velocity = S[X1].copy(), S[X2].copy()
    if isinstance(observer, TosmObserver):
        observer.uncertainty = S[Z].copy()
    if isinstance(observer, (TosmObserver, SosmObserver)):
        observer.last_measurement = S[Y].copy()
    if isinstance(controller, OnnCompensatedController):
        controller.compensation = S[OUT].copy()


