"""Blocks → packed state: what a run's blocks write into the kernels' arrays, for N ≥ 1 scenarios.

:func:`pack` takes one :class:`Run` (plant, observer, controller, sensor and
initial state) per scenario, has each block write its parameters into its
scenario's row of a :class:`~framework.layout.State` (every block class has
a ``write`` method next to its equations), and allocates what the kernels
need besides: the network's weights and work arrays, the sensor's delay ring
and noise draws. framework/simulation.py runs the tick loop on the result.

Scenarios of one batch share the joint layout, the observer's kind and
substeps, and the network's structure (kind, basis, order, inputs); gains,
limits, uncertainty terms, sensor settings, seeds, initial states and even
the models (a payload or mass mismatch per scenario) may differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .controllers import Controller, OnnCompensatedController
from .exceptions import InputError
from .layout import GF, SF, State
from .model import RobotModel
from .observers import Observer, TrueVelocity
from .onn import PerJointNetworks
from .plant import Plant
from .sensor import PositionSensor

#: Sensor noise is drawn this many samples at a time (long runs need not hold all of it).
NOISE_BLOCK = 4096

#: Joints the kernels integrate: vector spaces (⊕ is +) and continuous joints (SO(2)).
VECTOR_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                 "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
CONTINUOUS_JOINTS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")


class BatchError(InputError):
    """Scenarios that cannot run in one batch (they differ in structure), or a block with no kernel."""


@dataclass
class Run:
    """One scenario: its blocks and initial state.

    Attributes:
        plant: The simulated robot.
        observer: Velocity observer.
        controller: Tracking controller.
        sensor: Position sensor.
        initial_position: Plant configuration at t = 0 (nq).
        initial_velocity: Plant velocity at t = 0 [rad/s or m/s] (nv).
        observer_velocity: The observer's initial velocity estimate (nv); x̂1(0) is the first sample.
        torque_limit: Per-joint actuator limit [N·m or N], or None for none.
    """

    plant: Plant
    observer: Observer
    controller: Controller
    sensor: PositionSensor
    initial_position: np.ndarray
    initial_velocity: np.ndarray
    observer_velocity: np.ndarray
    torque_limit: np.ndarray | None = None


def joint_layout(model: RobotModel) -> list[tuple[int, int, bool]]:
    """(idx_q, idx_v, continuous) per joint; a BatchError naming the joints the kernels cannot integrate."""
    pin_model = model.model
    joints = [pin_model.joints[j] for j in range(1, pin_model.njoints)]
    other = [f"{pin_model.names[j + 1]} ({joint.shortname()})" for j, joint in enumerate(joints)
             if joint.shortname() not in VECTOR_JOINTS + CONTINUOUS_JOINTS]
    if other:
        raise BatchError(f"joints {other} cannot be simulated (revolute, prismatic and continuous joints can)")
    return [(joint.idx_q, joint.idx_v, joint.shortname() in CONTINUOUS_JOINTS) for joint in joints]


def write_joints(state: State, n: int, model: RobotModel) -> None:
    """The joint layout (each degree of freedom's configuration column, continuous or not) and the neutral
    configuration of ``model`` into scenario row n."""
    for idx_q, idx_v, continuous in joint_layout(model):
        state.J[GF.IQ, n, idx_v], state.J[GF.CIRCLE, n, idx_v] = idx_q, continuous
    state.C[SF.NEUTRAL, n] = pin.neutral(model.model)


def uses_kernel(block: Observer | Controller) -> bool:
    """Whether a built-in block runs on its kernel (a user's subclass that writes ``update`` or ``step``
    in Python runs in Python, on the loop's generic slot)."""
    if isinstance(block, Observer):
        return type(block).update is Observer.update
    return type(block).step is Controller.step


@dataclass
class Packed:
    """What the tick loop runs on: the state and the arrays beside it."""

    state: State
    weights: np.ndarray  # (N, a, b): the networks' W (framework/kernels/onn.py)
    psi: np.ndarray  # (N, groups, nodes)
    table: np.ndarray  # (N, orders, groups, inputs)
    indices: np.ndarray  # (nodes, inputs) int64, shared
    readings: np.ndarray  # (N, ring, nq): the sensors' delay lines
    noise: np.ndarray  # (N, block, nv): the current block of noise draws
    noise_block: int
    ideal_sensors: bool  # every scenario's sample is its q
    python_observer: bool
    python_controller: bool


def pack(runs: Sequence[Run], *, control_period: float, plant_step: float, ticks: int) -> Packed:
    """Write every scenario's blocks into one packed state (module docstring)."""
    first = runs[0]
    model = first.plant.model
    nq, nv, size = model.nq, model.nv, len(runs)
    layout = joint_layout(model)
    python_observer, python_controller = not uses_kernel(first.observer), not uses_kernel(first.controller)
    if size > 1 and (python_observer or python_controller):
        raise BatchError("blocks written in Python run one scenario at a time, not in a batch")
    _check_shared_structure(runs, layout)
    state = State(size, nq, nv)
    C, T, P, I = state.C, state.T, state.P, state.I
    for n, run in enumerate(runs):
        write_joints(state, n, model)
        P[SF.PLANT_STEP, n], P[SF.CONTROL_PERIOD, n] = plant_step, control_period
        run.plant.write(state, n)
        run.sensor.write(state, n)
        T[SF.LIMIT, n] = np.inf if run.torque_limit is None else run.torque_limit
        C[SF.Q, n], T[SF.V, n] = run.initial_position, run.initial_velocity
        if python_observer:
            I[GF.OBSERVER, n] = -1  # no kernel touches it
        else:
            run.observer.write(state, n, control_period)
        if not python_controller:
            run.controller.write(state, n, control_period)
        T[SF.X2, n] = run.initial_velocity if isinstance(run.observer, TrueVelocity) else run.observer_velocity

    weights, psi, table, indices = (network_arrays([run.controller for run in runs], nv) if not python_controller
                                    else _no_network(size))
    delay = max(run.sensor.delay for run in runs)
    ideal = all(run.sensor.is_ideal for run in runs)
    block = min(NOISE_BLOCK, ticks + 1)
    noisy = any(run.sensor.has_noise for run in runs)
    noise = np.zeros((size, block if noisy else 1, nv))
    return Packed(state, weights, psi, table, indices, np.zeros((size, delay + 1, nq)), noise, block, ideal,
                  python_observer, python_controller)


def draw_noise(runs: Sequence[Run], packed: Packed) -> None:
    """The next block of each noisy sensor's standard-normal draws (each sensor's own seeded stream)."""
    for n, run in enumerate(runs):
        if run.sensor.has_noise:
            packed.noise[n] = run.sensor.noise_draws(packed.noise_block)


def _check_shared_structure(runs: Sequence[Run], layout: list) -> None:
    first = runs[0]
    for i, run in enumerate(runs):
        models: list[tuple[str, Any]] = [("plant", run.plant.model), ("sensor", run.sensor.model),
                                         ("controller", controller_model(run.controller))]
        if not isinstance(run.observer, TrueVelocity) and hasattr(run.observer, "model"):
            models.append(("observer", run.observer.model))
        for what, m in models:
            if m is not None and joint_layout(m) != layout:
                raise BatchError(f"scenario {i}: the {what} model lays its joints out differently from scenario "
                                 f"0's plant model")
        if type(run.observer) is not type(first.observer) or getattr(run.observer, "substeps", 1) != getattr(
                first.observer, "substeps", 1):
            raise BatchError(f"scenario {i}: its observer ({type(run.observer).__name__}) differs in kind or "
                             f"substeps from scenario 0's; a batch runs one observer kind")
        if network_structure(run.controller) != network_structure(first.controller):
            raise BatchError(f"scenario {i}: its network differs in structure (kind, basis, order or inputs) "
                             f"from scenario 0's")
        if isinstance(run.observer, TrueVelocity) and run.observer.plant is not run.plant:
            raise BatchError(f"scenario {i}: the true-velocity observer reads another plant")


def controller_model(controller: Controller) -> Any:
    """The nominal model a controller computes with (None for a user's controller that has none)."""
    inner = getattr(controller, "computed_torque", controller)
    return getattr(inner, "model", None)


def network_structure(controller: Controller) -> tuple:
    """What scenarios of one batch must share of their networks."""
    if not isinstance(controller, OnnCompensatedController):
        return ()
    network = controller.network
    return (type(network).__name__, network.basis.name, network.basis.order, controller.inputs_per_joint,
            network.weights.shape)


def _no_network(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((size, 1, 1)), np.zeros((size, 1, 1)), np.zeros((size, 1, 1, 1)), np.zeros((1, 1), np.int64)


def network_arrays(controllers: Sequence[Controller], nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                         np.ndarray]:
    """The networks' weights (each controller's current W) and work arrays, one row per controller."""
    controller = controllers[0]
    if not isinstance(controller, OnnCompensatedController):
        return _no_network(len(controllers))
    network = controller.network
    single = not isinstance(network, PerJointNetworks)
    m = controller.inputs_per_joint
    groups, inputs = (1, m * nv) if single else (nv, m)
    weights = np.stack([c.network.weights for c in controllers])  # type: ignore[attr-defined]
    psi = np.zeros((len(controllers), groups, network.basis.size))
    table = np.zeros((len(controllers), network.basis.order + 1, groups, inputs))
    indices = np.ascontiguousarray(network.basis.indices, dtype=np.int64)
    return weights, psi, table, indices
