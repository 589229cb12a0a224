"""Blocks → packed state: the joint layout, the networks' arrays, and what the scenarios of one batch share.

Every block class writes its own parameters into its scenario's row of a
:class:`~framework.layout.State` (its ``write`` method, next to its
equations); this module holds what several of them need: the ONN's
weight and work arrays (``network_arrays``), and the check that a batch's
scenarios share their structure (``check_batch``).

Scenarios of one batch share the joint layout, the observer's kind and
internal steps, and the network's structure (kind, basis, order, inputs);
gains, limits, uncertainty terms, sensor settings, seeds, initial states and
even the models (a payload or mass mismatch per scenario) may differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .blocks import Blocks
from .controllers import Controller, OnnCompensatedController
from .exceptions import BatchError
from .joints import joint_layout
from .observers import Observer
from .onn import PerJointNetworks


def uses_kernel(block: Observer | Controller) -> bool:
    """Whether a built-in block runs on its kernel (a user's subclass that writes ``update`` or ``step``
    in Python runs in Python, on the loop's generic slot)."""
    if isinstance(block, Observer):
        return type(block).update is Observer.update
    return type(block).step is Controller.step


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
            network.weight_shape)


def network_arrays(controllers: Sequence[Controller], nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                         np.ndarray]:
    """The networks' weights (zero: a network starts knowing nothing) and work arrays, one row per controller,
    in the kernels' order reversed: (weights, psi, table, indices)."""
    size, controller = len(controllers), controllers[0]
    if not isinstance(controller, OnnCompensatedController):
        return np.zeros((size, 1, 1)), np.zeros((size, 1, 1)), np.zeros((size, 1, 1, 1)), np.zeros((1, 1), np.int64)
    network = controller.network
    single = not isinstance(network, PerJointNetworks)
    m = controller.inputs_per_joint
    groups, inputs = (1, m * nv) if single else (nv, m)
    weights = np.zeros((size, *network.weight_shape))
    psi = np.zeros((size, groups, network.basis.size))
    table = np.zeros((size, network.basis.order + 1, groups, inputs))
    indices = np.ascontiguousarray(network.basis.indices, dtype=np.int64)
    return weights, psi, table, indices


def check_batch(blocks: Sequence[Blocks]) -> None:
    """A BatchError naming the first scenario whose structure differs from scenario 0's (module docstring)."""
    if not blocks:
        raise BatchError("a batch needs at least one scenario")
    first = blocks[0]
    layout = joint_layout(first.plant_model)
    python = not (uses_kernel(first.observer) and uses_kernel(first.controller))
    if len(blocks) > 1 and python:
        raise BatchError("blocks written in Python run one scenario at a time, not in a batch")
    for i, run in enumerate(blocks):
        models: list[tuple[str, Any]] = [("sensor", run.sensor.model), ("controller", controller_model(run.controller)),
                                         ("observer", getattr(run.observer, "model", None))]
        for what, m in models:
            if m is not None and joint_layout(m) != layout:
                raise BatchError(f"scenario {i}: the {what} model lays its joints out differently from scenario "
                                 f"0's plant model")
        if type(run.observer) is not type(first.observer) or run.observer.internal_steps != \
                first.observer.internal_steps:
            raise BatchError(f"scenario {i}: its observer ({type(run.observer).__name__}) differs in kind or "
                             f"internal steps from scenario 0's; a batch runs one observer kind")
        if network_structure(run.controller) != network_structure(first.controller):
            raise BatchError(f"scenario {i}: its network differs in structure (kind, basis, order or inputs) "
                             f"from scenario 0's")
