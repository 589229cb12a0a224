"""Batched closed loop: N scenarios of one robot in lockstep, one Pinocchio call per batch.

Each block of the single-scenario tick (framework/simulation.py) has a twin
here that holds one row per scenario, and every rigid-body call goes through
a ``pin.ModelPool`` with ``pin.abaInParallel`` / ``pin.rneaInParallel`` (one
column per scenario). The twins do the single blocks' floating-point
operations in the same order, and every per-scenario slice of a batched
array has the single block's memory layout, so that numpy's reductions
(``prod``, the ONN's ``cumsum``) run the same inner loop on it. A
scenario in a batch therefore gives bit for bit the numbers
``Scenario.run`` gives. (``abaInParallel`` computes ABA in Pinocchio's WORLD
convention; ``RobotModel.forward_dynamics`` uses the same one for that reason.
RNEA has no convention: ``rneaInParallel`` equals ``pin.rnea`` bit for bit.)

What a batch shares, because a ModelPool holds one model: the true (plant)
model and the nominal (controller) model, so the payload and the mass
mismatch are the batch's, not each scenario's; the reference trajectory;
the time steps and run length. What may differ per scenario: the
uncertainty terms' coefficients (friction, load disturbance), the gains
(CTC, observer, ONN learning rate, Γ, input ranges), the initial state and
the seeds. Supported blocks: the RK4 plant, the TOSM observer (``taylor``
and ``euler``, any number of substeps), CTC, CTC + ẑ and the ONN controller
(single and per-joint networks, torque and acceleration outputs), the ideal
sensor, and models whose every joint is a vector space (nq == nv: revolute,
prismatic, ... — not continuous or free joints). Anything else is a
:class:`BatchError` that names it.

Memory: only the series named in ``record`` are kept (T × N × nv each);
per-scenario metrics are accumulated on line, so a long sweep keeps none.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from . import libm
from .controllers import ComputedTorqueController, ObserverCompensatedController, OnnCompensatedController
from .exceptions import InputError, SimulationDiverged
from .model import RobotModel
from .observers import TosmObserver
from .onn import OrthogonalNeuralNetwork, PerJointNetworks, chebyshev_table, node_order_sum, scale_to_unit
from .plant import Plant
from .scenario import Scenario
from .simulation import DIVERGENCE_BOUND, SimulationLog, check_finite, substeps_per_tick
from .uncertainty import (
    LoadDisturbance,
    PositionQuadraticFriction,
    Uncertainty,
    VelocitySineDisturbance,
    ViscousCoulombFriction,
)

#: Series a batch can record, as in SimulationLog (``time`` is always kept).
SERIES = tuple(name for name in SimulationLog.array_names() if name != "time")

#: The simulation keys all scenarios of a batch must share (the seed may differ).
SHARED_SIMULATION_KEYS = ("duration", "plant_step", "control_period", "metrics_start")


class BatchError(InputError):
    """Scenarios that cannot run in one batch, or a block the batch engine does not support."""


# -- rigid-body dynamics over a batch ------------------------------------------

class BatchDynamics:
    """ABA and RNEA for a batch of states (rows), on one model.

    Args:
        model: The model every scenario uses.
        threads: OpenMP threads of the parallel calls.
    """

    def __init__(self, model: RobotModel, threads: int):
        self.model = model
        self.threads = threads
        self.pool = pin.ModelPool(model.model, threads)

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations (N, nv) [rad/s²] for rows of q, v, τ."""
        out = np.empty(v.shape)
        # (N, n) C-order arrays are (n, N) Fortran-order matrices: Pinocchio's column per scenario.
        pin.abaInParallel(self.threads, self.pool, q.T, v.T, tau.T, out.T)
        return out

    def inverse(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Torques (N, nv) [N·m] for rows of q, v, a (RNEA)."""
        out = np.empty(v.shape)
        pin.rneaInParallel(self.threads, self.pool, q.T, v.T, a.T, out.T)
        return out


def check_vector_space(model: RobotModel, what: str) -> None:
    """Refuse a model whose configurations are not plain vectors (batched ⊕ and ⊖ are + and −)."""
    joints = [model.model.names[j] for j in range(1, model.model.njoints)
              if model.model.joints[j].nq != model.model.joints[j].nv]
    if joints:
        raise BatchError(f"batched runs need nq == nv for every joint; the {what} model's joint(s) "
                         f"{joints} have nq != nv (continuous, spherical or free joints)")
    rng = np.random.default_rng(0)
    for _ in range(8):
        q, v = rng.uniform(-3, 3, (2, model.nq))
        if not (np.array_equal(model.integrate(q, v), q + v) and np.array_equal(model.difference(q, v), v - q)):
            raise BatchError(f"the {what} model's integrate/difference are not plain + and − "
                             f"(a joint that is not a vector space); batched runs need them to be")


# -- uncertainty and plant -------------------------------------------------------

#: The order in which Scenario adds uncertainty terms; a batch sums them in this order.
TERM_ORDER = (PositionQuadraticFriction, VelocitySineDisturbance, ViscousCoulombFriction, LoadDisturbance)


class BatchUncertainty:
    """The scenarios' uncertainty terms with stacked coefficients (zeros where a scenario lacks a term).

    Adding an all-zero term leaves a sum unchanged bit for bit, so a
    scenario without a term gets the single run's torque.
    """

    def __init__(self, uncertainties: Sequence[Uncertainty], nv: int):
        n = len(uncertainties)
        by_type: list[dict[type, object]] = []
        for i, uncertainty in enumerate(uncertainties):
            kinds = [type(term) for term in uncertainty.terms]
            unknown = [k.__name__ for k in kinds if k not in TERM_ORDER]
            if unknown:
                raise BatchError(f"scenario {i}: uncertainty term(s) {unknown} are not supported in a batch")
            if kinds != sorted(set(kinds), key=TERM_ORDER.index):
                raise BatchError(f"scenario {i}: uncertainty terms must be at most one of each, in the order "
                                 f"{[k.__name__ for k in TERM_ORDER]}; got {[k.__name__ for k in kinds]}")
            by_type.append({type(term): term for term in uncertainty.terms})
        self.kinds = [k for k in TERM_ORDER if any(k in terms for terms in by_type)]

        def stack(kind, attribute, width=nv, default=0.0):
            rows = np.full((n, width), default, dtype=float)
            for i, terms in enumerate(by_type):
                if kind in terms:
                    rows[i] = getattr(terms[kind], attribute)
            return rows

        if PositionQuadraticFriction in self.kinds:
            indices = {tuple(t[PositionQuadraticFriction].position_indices) for t in by_type
                       if PositionQuadraticFriction in t}
            if len(indices) > 1:
                raise BatchError("scenarios use different position indices for the position friction")
            self.friction_indices = np.array(indices.pop(), dtype=int)
            self.friction_coefficients = stack(PositionQuadraticFriction, "coefficients")
        if VelocitySineDisturbance in self.kinds:
            self.sine_amplitude = stack(VelocitySineDisturbance, "amplitude")
            self.sine_frequency = stack(VelocitySineDisturbance, "frequency")
        if ViscousCoulombFriction in self.kinds:
            self.viscous = stack(ViscousCoulombFriction, "viscous")
            self.coulomb = stack(ViscousCoulombFriction, "coulomb")
            self.smoothing = stack(ViscousCoulombFriction, "smoothing", 1, 1.0)  # [rad/s]; any value if absent
        if LoadDisturbance in self.kinds:
            self.load_amplitude = stack(LoadDisturbance, "amplitude")
            self.load_frequency = stack(LoadDisturbance, "angular_frequency", 1)
            self.load_phase = stack(LoadDisturbance, "phase")
        self.shape = (n, nv)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Total generalised force opposing the actuators, (N, nv) [N·m]; see uncertainty.py."""
        total = np.zeros(self.shape)
        for kind in self.kinds:
            if kind is PositionQuadraticFriction:
                angle = q[:, self.friction_indices]
                total += self.friction_coefficients * angle * angle
            elif kind is VelocitySineDisturbance:
                total += self.sine_amplitude * np.sin(self.sine_frequency * v)
            elif kind is ViscousCoulombFriction:
                total += self.viscous * v + self.coulomb * libm.tanh(v / self.smoothing)
            else:
                total += self.load_amplitude * np.sin(self.load_frequency * t + self.load_phase)
        return total


class BatchPlant:
    """N copies of :class:`framework.plant.Plant` (RK4, torque held), one row each."""

    def __init__(self, dynamics: BatchDynamics, uncertainty: BatchUncertainty):
        self.dynamics = dynamics
        self.uncertainty = uncertainty
        self.time = 0.0  # [s], accumulated step by step as Plant does

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """Set every scenario's (q, q̇) at t = 0."""
        self.position = np.array(position, dtype=float)
        self.velocity = np.array(velocity, dtype=float)
        self.time = 0.0

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True accelerations [rad/s²] under torques ``tau``."""
        return self.dynamics.forward(q, v, tau - self.uncertainty.torque(t, q, v))

    def step(self, tau: np.ndarray, dt: float) -> None:
        """One RK4 step of ``dt`` [s], Plant.step's operations with ⊕ = + (vector-space joints)."""
        t, q, v = self.time, self.position, self.velocity
        half = 0.5 * dt
        a1 = self.acceleration(t, q, v, tau)
        v2 = v + half * a1
        q2 = q + half * v
        a2 = self.acceleration(t + half, q2, v2, tau)
        v3 = v + half * a2
        q3 = q + half * v2
        a3 = self.acceleration(t + half, q3, v3, tau)
        v4 = v + dt * a3
        q4 = q + dt * v3
        a4 = self.acceleration(t + dt, q4, v4, tau)
        sixth = dt / 6.0
        self.position = q + sixth * (v + 2.0 * (v2 + v3) + v4)
        self.velocity = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        self.time = t + dt


# -- observer ----------------------------------------------------------------------

class BatchTosm:
    """N TOSM observers (observers/tosm.py and the step of observers/sliding_mode.py)."""

    def __init__(self, observers: Sequence[TosmObserver], dynamics: BatchDynamics):
        for i, observer in enumerate(observers):
            if type(observer) is not TosmObserver:
                raise BatchError(f"scenario {i}: observer {type(observer).__name__} is not supported in a batch "
                                 f"(only the TOSM observer)")
        schemes = {(o.discretisation, getattr(o, "substeps", 1)) for o in observers}
        if len(schemes) > 1:
            raise BatchError(f"the scenarios' TOSM discretisations and substeps differ: {sorted(schemes)}")
        self.discretisation, self.substeps = schemes.pop()
        if self.discretisation not in ("taylor", "euler"):
            raise BatchError(f'TOSM discretisation "{self.discretisation}" is not supported in a batch '
                             f'(taylor or euler)')
        self.dynamics = dynamics
        self.k1, self.k2, self.k3 = (np.array([getattr(o, k) for o in observers]) for k in ("k1", "k2", "k3"))

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """Start at (x̂1, x̂2, ẑ) = (position, velocity, 0) with ``position`` as the held sample."""
        self.position = np.array(position, dtype=float)  # x̂1
        self.velocity = np.array(velocity, dtype=float)  # x̂2 [rad/s]
        self.uncertainty = np.zeros(self.velocity.shape)  # ẑ [rad/s²]
        self.last_measurement = self.position.copy()

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> None:
        """Advance by ``dt`` [s] with the held sample and torque, then hold the new sample."""
        h = dt / self.substeps
        for _ in range(self.substeps):
            self._step(self.last_measurement, torque, h)
        self.last_measurement = np.array(measured_position, dtype=float)

    def _step(self, y: np.ndarray, torque: np.ndarray, h: float) -> None:
        e1 = y - self.position
        nominal = self.dynamics.forward(y, self.velocity, torque) + self.uncertainty
        sign = np.sign(e1)
        cube_root = libm.cbrt(np.abs(e1))
        u1, u2, u3 = self.k1 * cube_root * cube_root * sign, self.k2 * cube_root * sign, self.k3 * sign
        position_rate = self.velocity + u1
        velocity_rate = nominal + u2
        if self.discretisation == "taylor":
            position_step = h * position_rate + (0.5 * h * h) * velocity_rate
            velocity_step = h * velocity_rate + (0.5 * h * h) * u3
        else:
            position_step = h * position_rate
            velocity_step = h * velocity_rate
        self.position = self.position + position_step
        self.velocity = self.velocity + velocity_step
        self.uncertainty = self.uncertainty + h * u3


# -- ONN ---------------------------------------------------------------------------

def _same_basis(networks, structure: str):
    first = networks[0]
    for i, network in enumerate(networks):
        if type(network) is not type(first):
            raise BatchError(f"scenario {i}: ONN structure differs from scenario 0's ({structure})")
        if (network.basis.name, network.basis.order, network.basis.indices.shape, network.n_outputs) != (
                first.basis.name, first.basis.order, first.basis.indices.shape, first.n_outputs):
            raise BatchError(f"scenario {i}: ONN basis {network.basis.name} of order {network.basis.order} over "
                             f"{network.basis.indices.shape[1]} inputs differs from scenario 0's "
                             f"{first.basis.name} of order {first.basis.order} over {first.basis.indices.shape[1]}")
    return first.basis


def _table(unit: np.ndarray, order: int) -> np.ndarray:
    """chebyshev_table of each scenario's inputs, the order axis second: (N, order+1, ...)."""
    return np.moveaxis(chebyshev_table(unit, order), 0, 1)


class BatchSingleNetwork:
    """N copies of :class:`framework.onn.OrthogonalNeuralNetwork`; weights (N, nodes, outputs)."""

    def __init__(self, networks: Sequence[OrthogonalNeuralNetwork]):
        basis = _same_basis(networks, "single")
        self.identity_gather = basis.name == "diagonal"  # node i is row i of the table, as in ChebyshevBasis
        self.indices = basis.indices
        self.columns = np.arange(basis.indices.shape[1])
        self.order = basis.order
        self.lower = np.array([n.input_lower for n in networks])
        self.upper = np.array([n.input_upper for n in networks])
        self.rate = np.array([n.learning_rate for n in networks])[:, None, None]  # η
        self.weights = np.zeros((len(networks), basis.size, networks[0].n_outputs))

    def step(self, x: np.ndarray, learning_error: np.ndarray, dt: float) -> np.ndarray:
        """Outputs Wᵀ Ψ(x) per scenario, then W += dt η Ψ sᵀ (OrthogonalNeuralNetwork.step)."""
        table = _table(scale_to_unit(x, self.lower, self.upper), self.order)  # (N, order+1, inputs)
        # Advanced indexing may put the batch axis innermost; the copy gives each scenario the layout it
        # has alone, so that prod reduces in the same order.
        gathered = table if self.identity_gather else table[:, self.indices, self.columns]
        psi = np.ascontiguousarray(gathered).prod(axis=2)  # (N, nodes)
        output = node_order_sum(psi[:, :, None] * self.weights, axis=1)  # as each scenario alone
        self.weights += (dt * self.rate) * (psi[:, :, None] * learning_error[:, None, :])
        return output


class BatchPerJointNetworks:
    """N copies of :class:`framework.onn.PerJointNetworks`; weights (N, joints, nodes)."""

    def __init__(self, networks: Sequence[PerJointNetworks]):
        basis = _same_basis(networks, "per-joint")
        self.joints = networks[0].n_outputs
        self.indices = basis.indices  # (nodes, inputs per joint)
        inputs, orders = basis.indices.shape[1], basis.order + 1
        grid = np.array(list(itertools.product(range(orders), repeat=inputs))).reshape(-1, inputs)
        self.tensor = np.array_equal(basis.indices, grid)  # every product, the last input's order fastest
        self.order = basis.order
        self.lower = np.array([n.input_lower for n in networks])  # (N, joints, inputs)
        self.upper = np.array([n.input_upper for n in networks])
        self.rate = np.array([n.learning_rate for n in networks])[:, None, None]
        self.weights = np.zeros((len(networks), self.joints, basis.size))

    def step(self, x: np.ndarray, learning_error: np.ndarray, dt: float) -> np.ndarray:
        """Outputs per scenario and joint, then W_j += dt η s_j Ψ_j (PerJointNetworks.step)."""
        unit = scale_to_unit(x.reshape(self.lower.shape), self.lower, self.upper)
        table = _table(unit, self.order)  # (N, order+1, joints, inputs)
        psi = self._hidden(table)  # (N, nodes, joints), each scenario laid out as alone
        output = node_order_sum(self.weights * psi.transpose(0, 2, 1), axis=2)  # as each scenario alone
        self.weights += (dt * self.rate) * (learning_error[:, :, None] * psi.transpose(0, 2, 1))
        return output

    def _hidden(self, table: np.ndarray) -> np.ndarray:
        """Ψ per scenario and joint: Π_k T_{α_k}(x_k), multiplied in PerJointNetworks' order (k = 0, 1, …)."""
        n = len(table)
        if self.tensor:  # the products of a full grid are outer products: no gathers
            psi = table[..., 0]
            for k in range(1, self.indices.shape[1]):
                psi = (psi[:, :, None, :] * table[:, None, :, :, k]).reshape(n, -1, self.joints)
            return np.ascontiguousarray(psi)
        psi = table[..., 0][:, self.indices[:, 0]]
        for k in range(1, self.indices.shape[1]):
            psi = psi * table[..., k][:, self.indices[:, k]]
        return np.ascontiguousarray(psi)


# -- controllers ---------------------------------------------------------------------

class BatchController:
    """N controllers of one kind: CTC, CTC + ẑ, or CTC + ONN (controllers/*.py).

    Args:
        controllers: One per scenario, all of the same class.
        dynamics: The nominal model's batch dynamics.
    """

    def __init__(self, controllers: Sequence, dynamics: BatchDynamics):
        kinds = {type(c) for c in controllers}
        if len(kinds) > 1:
            raise BatchError(f"the scenarios' controllers differ: {sorted(k.__name__ for k in kinds)}")
        kind = kinds.pop()
        if kind not in (ComputedTorqueController, ObserverCompensatedController, OnnCompensatedController):
            raise BatchError(f"controller {kind.__name__} is not supported in a batch")
        self.kind = kind
        self.dynamics = dynamics
        ctcs = [c if kind is ComputedTorqueController else c.computed_torque for c in controllers]
        self.kp = np.array([c.kp for c in ctcs])  # K_e [1/s²]
        self.kd = np.array([c.kd for c in ctcs])  # K_v [1/s]
        if kind is OnnCompensatedController:
            outputs = {c.output for c in controllers}
            if len(outputs) > 1:
                raise BatchError(f"the scenarios' ONN outputs differ: {sorted(outputs)}")
            self.output = outputs.pop()
            self.sliding_gain = np.array([c.sliding_gain for c in controllers])  # Γ [1/s]
            self._networks = [c.network for c in controllers]
            # Network inputs per joint, as OnnCompensatedController interleaves them: (e, ė) or (e, ė, q̇_d).
            self.inputs_per_joint = controllers[0].inputs_per_joint
            self.reset()

    def reset(self) -> None:
        """Zero the networks' weights."""
        if self.kind is OnnCompensatedController:
            single = type(self._networks[0]) is OrthogonalNeuralNetwork
            self.network = BatchSingleNetwork(self._networks) if single else BatchPerJointNetworks(self._networks)

    def step(self, measured: np.ndarray, velocity: np.ndarray, uncertainty: np.ndarray,
             reference: tuple[np.ndarray, np.ndarray, np.ndarray], dt: float) -> np.ndarray:
        """Torques (N, nv) [N·m] from the samples, the observer's x̂2 and ẑ, and the reference."""
        ref_q, ref_v, ref_a = reference
        error = ref_q - measured  # q_d ⊖ q
        error_rate = ref_v - velocity
        a_ref = ref_a + self.kd * error_rate + self.kp * error
        if self.kind is ComputedTorqueController:
            return self.dynamics.inverse(measured, velocity, a_ref)
        if self.kind is ObserverCompensatedController:
            return self.dynamics.inverse(measured, velocity, a_ref - uncertainty)
        m = self.inputs_per_joint
        x = np.empty((len(error), m * error.shape[1]))
        x[:, 0::m] = error
        x[:, 1::m] = error_rate
        if m == 3:
            x[:, 2::m] = ref_v
        sliding = error_rate + self.sliding_gain * error
        compensation = self.network.step(x, sliding, dt)
        if self.output == "acceleration":
            return self.dynamics.inverse(measured, velocity, a_ref + compensation)
        return self.dynamics.inverse(measured, velocity, a_ref) + compensation


# -- metrics on line -----------------------------------------------------------------

class RunningMetrics:
    """framework.metrics' tracking and velocity metrics, accumulated tick by tick over the window.

    The window is t ≥ ``metrics_start`` (the whole run if it is shorter), as
    in metrics.py. Sums run in time order, as numpy's mean over axis 0 does.
    """

    def __init__(self, times: np.ndarray, start: float, shape: tuple[int, int]):
        selected = np.nonzero(times >= start)[0]
        self.first = int(selected[0]) if len(selected) else 0
        self.count = 0
        self.tracking_squares, self.velocity_squares, self.chatter_squares = (np.zeros(shape) for _ in range(3))
        self.tracking_max, self.velocity_max = np.zeros(shape), np.zeros(shape)
        self.previous: list[np.ndarray] = []  # the last two velocity errors

    def add(self, k: int, tracking_error: np.ndarray, velocity_error: np.ndarray) -> None:
        """Include tick ``k`` if it is in the window."""
        if k < self.first:
            return
        self.count += 1
        self.tracking_squares += np.square(tracking_error)
        self.tracking_max = np.maximum(self.tracking_max, np.abs(tracking_error))
        self.velocity_squares += np.square(velocity_error)
        self.velocity_max = np.maximum(self.velocity_max, np.abs(velocity_error))
        if len(self.previous) == 2:
            second_difference = velocity_error - 2.0 * self.previous[1] + self.previous[0]
            self.chatter_squares += np.square(second_difference)
            self.previous.pop(0)
        self.previous.append(velocity_error)

    def snapshot(self, i: int) -> dict:
        """Scenario i's metrics so far, in metrics.py's format (NaN before the window starts)."""
        n = self.count
        if n == 0:
            nan = [math.nan] * self.tracking_squares.shape[1]
            return {"tracking": {"rms": nan, "max": nan}, "velocity": {"rms": nan, "max": nan, "chattering": nan}}
        chatter = np.sqrt(self.chatter_squares[i] / (n - 2)) if n >= 3 else np.zeros_like(self.chatter_squares[i])
        return {
            "tracking": {"rms": np.sqrt(self.tracking_squares[i] / n).tolist(),
                         "max": self.tracking_max[i].tolist()},
            "velocity": {"rms": np.sqrt(self.velocity_squares[i] / n).tolist(),
                         "max": self.velocity_max[i].tolist(), "chattering": chatter.tolist()},
        }


# -- the batch -----------------------------------------------------------------------

@dataclass
class BatchRun:
    """What a batched run returns.

    Attributes:
        time: Tick times [s] (T,).
        series: Recorded series, name → (T, N, width), NaN after a scenario diverged.
        reference: ``reference_position`` and ``reference_velocity`` (T, width), shared.
        metrics: Per scenario, ``{"tracking": …, "velocity": …}`` as metrics.py gives them,
            over the window up to the scenario's last tick.
        diverged: Per scenario, the divergence (as the single run reports it) or None.
        last_tick: Per scenario, the index of its last logged tick.
        saturated_ticks: (N, nv) ticks with the torque saturated, or None without limits.
        joint_names: One per degree of freedom.
    """

    time: np.ndarray
    series: dict[str, np.ndarray]
    reference: dict[str, np.ndarray]
    metrics: list[dict]
    diverged: list[SimulationDiverged | None]
    last_tick: np.ndarray
    saturated_ticks: np.ndarray | None
    joint_names: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)

    def log(self, i: int) -> SimulationLog:
        """Scenario i as a SimulationLog (needs every series recorded), truncated as a single run's."""
        missing = [name for name in SERIES if name not in self.series and name not in self.reference]
        if missing:
            raise BatchError(f"log() needs every series recorded; missing {missing} (pass record=SERIES)")
        rows = int(self.last_tick[i]) + 1
        arrays = {name: (self.reference[name] if name in self.reference else self.series[name][:, i])[:rows].copy()
                  for name in SERIES}
        log = SimulationLog(self.time[:rows].copy(), joint_names=self.joint_names, diverged=self.diverged[i],
                            **arrays)
        if self.saturated_ticks is not None:
            log.meta["saturated_ticks"] = self.saturated_ticks[i].tolist()
        return log


def non_default_keys(section) -> list[str]:
    """Keys of a config section away from their defaults (0 and (0, …, 0) count as equal)."""
    default = type(section)()
    keys = []
    for f in dataclasses.fields(section):
        value, base = getattr(section, f.name), getattr(default, f.name)
        if value == base:
            continue
        if value is None or base is None or isinstance(value, str) or not np.all(np.asarray(value) == base):
            keys.append(f.name)
    return keys


class Batch:
    """N scenarios of one robot, built once and run in lockstep.

    Args:
        scenarios: The scenarios; they must share the models, reference and
            time steps (module docstring).
        controller: A name of framework.scenario.CONTROLLERS.
        observer: ``tosm`` (the only observer supported).
        threads: OpenMP threads of the Pinocchio calls (default 1: more
            threads pay only on otherwise idle cores; on a shared 2-vCPU
            machine two were several times slower, see benchmarks/run.py).
    """

    def __init__(self, scenarios: Sequence[Scenario], controller: str, observer: str = "tosm", *,
                 threads: int | None = None):
        if not scenarios:
            raise BatchError("a batch needs at least one scenario")
        if observer != "tosm":
            raise BatchError(f'observer "{observer}" is not supported in a batch (only "tosm")')
        first = scenarios[0]
        self.scenarios = list(scenarios)
        self.controller_name, self.observer_name = controller, observer
        self.model, self.nominal = first.true_model, first.nominal_model
        check_vector_space(self.model, "true")
        check_vector_space(self.nominal, "nominal")
        self._check_shared()
        self.threads = threads or 1
        true_dynamics = BatchDynamics(self.model, self.threads)
        nominal_dynamics = BatchDynamics(self.nominal, self.threads)
        plants = [Plant(self.model, s.uncertainty) for s in scenarios]
        self.plant = BatchPlant(true_dynamics, BatchUncertainty([p.uncertainty for p in plants], self.model.nv))
        self.observer = BatchTosm([s.observer(observer, p) for s, p in zip(scenarios, plants)], nominal_dynamics)
        self.controller = BatchController([s.controller(controller) for s in scenarios], nominal_dynamics)
        limits = [s.torque_limit() for s in scenarios]
        self.torque_limit = None if all(x is None for x in limits) else np.array(
            [np.full(self.model.nv, np.inf) if x is None else x for x in limits])
        self._initial_state()

    def _check_shared(self) -> None:
        first = self.scenarios[0]
        for i, s in enumerate(self.scenarios):
            for what, mine, theirs in (("true", s.true_model, self.model), ("nominal", s.nominal_model, self.nominal)):
                if mine is not theirs and mine.model != theirs.model:
                    raise BatchError(f"scenario {i}: its {what} model differs from scenario 0's; a batch shares "
                                     f"one true and one nominal model (payload and mass mismatch included)")
            for key in SHARED_SIMULATION_KEYS:
                if getattr(s.config.simulation, key) != getattr(first.config.simulation, key):
                    raise BatchError(f"scenario {i}: simulation.{key} = {getattr(s.config.simulation, key)} differs "
                                     f"from scenario 0's {getattr(first.config.simulation, key)}")
            if s.config.trajectory != first.config.trajectory or s.config.robot != first.config.robot:
                raise BatchError(f"scenario {i}: its robot or trajectory section differs from scenario 0's; "
                                 f"a batch shares one reference")
            sensor_keys = non_default_keys(s.config.sensor)
            if sensor_keys:
                raise BatchError(f"scenario {i}: batched runs support only the ideal sensor; its [sensor] "
                                 f"section sets {sensor_keys}")

    def _initial_state(self) -> None:
        """Scenario.run's initial state, for every scenario (the reference is scenario 0's, shared)."""
        start = self.scenarios[0].trajectory.sample(np.array([0.0])).position[0]
        q0, v0, w0 = [], [], []
        for s in self.scenarios:
            init = s.config.initial_state
            q0.append(self.model.configuration(start + s.per_joint(init.position_error, "initial_state.position_error")))
            v0.append(s.per_joint(init.velocity, "initial_state.velocity"))
            w0.append(s.per_joint(init.observer_velocity, "initial_state.observer_velocity"))
        self.initial_position, self.initial_velocity, self.observer_velocity = np.array(q0), np.array(v0), np.array(w0)

    @property
    def size(self) -> int:
        """Number of scenarios N."""
        return len(self.scenarios)

    @np.errstate(over="ignore", invalid="ignore")
    def run(self, record: Sequence[str] = (), progress: Callable[[int], None] | None = None) -> BatchRun:
        """Run every scenario to the end, as framework.simulation.simulate runs one.

        Args:
            record: Series to keep (names of :data:`SERIES`); per-scenario
                metrics are always computed.
            progress: Called with the number of ticks done since the last call.

        A scenario that diverges stops counting (its series are NaN and its
        metrics frozen from the next tick on) while the others go on.
        """
        unknown = sorted(set(record) - set(SERIES))
        if unknown:
            raise BatchError(f"unknown series {unknown}; valid series are {list(SERIES)}")
        sim = self.scenarios[0].config.simulation
        dt = sim.control_period
        substeps = substeps_per_tick(dt, sim.plant_step)
        ticks = int(math.floor(sim.duration / dt + 1e-9)) + 1
        model, n, nv = self.model, self.size, self.model.nv
        times = np.arange(ticks) * dt
        reference = self.scenarios[0].trajectory.sample(times)
        reference_q = model.configurations(reference.position)
        shared = {"reference_position": reference_q, "reference_velocity": reference.velocity}
        series = {name: np.full((ticks, n, nv), np.nan) for name in record if name not in shared}
        metrics = RunningMetrics(times, sim.metrics_start, (n, nv))
        frozen: dict[int, dict] = {}
        diverged: list[SimulationDiverged | None] = [None] * n
        last_tick = np.full(n, ticks - 1)
        alive = np.ones(n, dtype=bool)
        saturated = np.zeros((n, nv), dtype=int)

        plant, observer, controller = self.plant, self.observer, self.controller
        plant.reset(self.initial_position, self.initial_velocity)
        controller.reset()
        measured = plant.position.copy()  # the ideal sensor
        observer.reset(measured, self.observer_velocity)
        report_every = max(1, ticks // 200)
        for k in range(ticks):
            ref = (reference_q[k], reference.velocity[k], reference.acceleration[k])
            tau = controller.step(measured, observer.velocity, observer.uncertainty, ref, dt)
            if self.torque_limit is not None:
                saturated += np.abs(tau) > self.torque_limit
                tau = np.clip(tau, -self.torque_limit, self.torque_limit)
            tracking_error = ref[0] - plant.position
            metrics.add(k, tracking_error, plant.velocity - observer.velocity)
            for name, values in (("position", plant.position), ("velocity", plant.velocity),
                                 ("measured_position", measured), ("velocity_estimate", observer.velocity),
                                 ("uncertainty_estimate", observer.uncertainty), ("torque", tau),
                                 ("tracking_error", tracking_error)):
                if name in series:
                    series[name][k] = values
            for _ in range(substeps):
                plant.step(tau, sim.plant_step)
            finite = ((np.abs(plant.velocity) < DIVERGENCE_BOUND).all(axis=1)
                      & (np.abs(plant.position) < DIVERGENCE_BOUND).all(axis=1))
            for i in np.nonzero(alive & ~finite)[0]:
                diverged[i] = self._divergence(plant.time, plant.position[i], plant.velocity[i])
                alive[i], last_tick[i] = False, k
                frozen[i] = metrics.snapshot(i)
            measured = plant.position.copy()
            observer.update(measured, tau, dt)
            if progress is not None and (k + 1) % report_every == 0:
                progress(report_every)
        for i in np.nonzero(~alive)[0]:
            for values in series.values():
                values[last_tick[i] + 1:, i] = np.nan
        return BatchRun(
            time=times, series=series, reference=shared,
            metrics=[frozen[i] if i in frozen else metrics.snapshot(i) for i in range(n)],
            diverged=diverged, last_tick=last_tick,
            saturated_ticks=saturated if self.torque_limit is not None else None,
            joint_names=model.joint_names,
            meta={"controller": self.controller_name, "observer": self.observer_name, "threads": self.threads},
        )

    def _divergence(self, time: float, position: np.ndarray, velocity: np.ndarray) -> SimulationDiverged:
        """The error a single run raises for this state (its joint and quantity named)."""
        try:
            check_finite(time, position, velocity, self.model.dof_names, self.model.configuration_names)
        except SimulationDiverged as err:
            return err
        raise AssertionError("a state flagged as diverged passed the single run's check")


def simulate_batch(scenarios: Sequence[Scenario], controller: str, observer: str = "tosm", *,
                   record: Sequence[str] = (), threads: int | None = None,
                   progress: Callable[[int], None] | None = None) -> BatchRun:
    """Build a :class:`Batch` and run it (see there and the module docstring)."""
    return Batch(scenarios, controller, observer, threads=threads).run(record, progress)
