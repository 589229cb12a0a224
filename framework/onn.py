"""Chebyshev orthogonal neural network (ONN), section IV–V of the paper.

The network maps an input X ∈ R^m, scaled onto [−1, 1] (eq. 17 as
corrected: the printed offset is wrong; see docs/paper.md) and clipped, to outputs y = Wᵀ Ψ(X) (eq. 21).
Each hidden node is a product of one-dimensional Chebyshev polynomials of
the first kind, Ψ_i(X) = Π_k T_{α_ik}(x_k) (eq. 13), where the multi-index
α_i says which order each input takes. Three choices of the node set:

* ``diagonal``: α_i = (i, i, …, i) for i = 0..n — the paper's literal
  reading of eq. (13), n + 1 nodes;
* ``tensor``: every α with entries in 0..n — the full orthogonal product
  basis of Yang and Tseng (1996), (n + 1)^m nodes;
* ``total-degree``: every α with Σ α_k ≤ n — C(n + m, m) nodes.

Each output column j is trained on its own (eq. 22–23):
W_j' = η s_j Ψ − σ W_j with s = ė + Γ e, integrated with explicit Euler
over the control period, the output taken with the weights before the
update. σ ≥ 0 is the leakage of Ioannou's σ-modification, an n-DOF
extension (the paper has σ = 0): the weights forget with time constant
1/σ, which keeps the learning from winding up while dry friction holds a
joint still (docs/robots.md).
T_i comes from the recursion T_{i+1} = 2x T_i − T_{i−1} (eq. 19).
These classes hold the structure; the weights live in a run's state, the arithmetic is the
kernel's (framework/kernels/onn.py).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .config import BASES
from .config import per_joint as per_joint_values
from .exceptions import ConfigError

#: Refuse bases larger than this: the weight update is O(nodes · outputs) per tick.
MAX_NODES = 20000


def node_count(basis: str, n_inputs: int, order: int) -> int:
    """Number of hidden nodes a basis has, by its closed form."""
    if basis == "diagonal":
        return order + 1
    if basis == "tensor":
        return (order + 1) ** n_inputs
    if basis == "total-degree":
        return math.comb(order + n_inputs, n_inputs)
    raise ConfigError(f'basis "{basis}" is not one of {list(BASES)}')


def multi_indices(basis: str, n_inputs: int, order: int) -> np.ndarray:
    """The orders α_i (one row per node, one column per input) of a basis."""
    count = node_count(basis, n_inputs, order)
    if count > MAX_NODES:
        raise ConfigError(
            f'basis "{basis}" with {n_inputs} inputs and order {order} has {count} nodes '
            f"(more than {MAX_NODES}); use a lower order, the total-degree basis or per-joint networks"
        )
    if basis == "diagonal":
        return np.repeat(np.arange(order + 1)[:, None], n_inputs, axis=1)
    grid = itertools.product(range(order + 1), repeat=n_inputs)
    if basis == "tensor":
        return np.array(list(grid), dtype=int).reshape(-1, n_inputs)
    return np.array([a for a in grid if sum(a) <= order], dtype=int).reshape(-1, n_inputs)


class ChebyshevBasis:
    """Hidden layer: Ψ_i(X) = Π_k T_{α_ik}(x_k) on inputs already in [−1, 1].

    Args:
        basis: ``diagonal``, ``tensor`` or ``total-degree``.
        n_inputs: Input dimension m.
        order: Highest polynomial order n.
    """

    def __init__(self, basis: str, n_inputs: int, order: int):
        self.name = basis
        self.order = order
        self.indices = multi_indices(basis, n_inputs, order)

    @property
    def size(self) -> int:
        """Number of hidden nodes."""
        return self.indices.shape[0]


class OrthogonalNeuralNetwork:
    """Single-hidden-layer Chebyshev network with per-output gradient learning.

    Args:
        basis: Hidden layer.
        input_lower: a per input (the physical range [a, b] of each input).
        input_upper: b per input.
        n_outputs: Number of outputs (joints).
        learning_rate: η, one or per output [output units per (s · learning-error unit)].
        leakage: σ [1/s].
    """

    def __init__(
        self,
        basis: ChebyshevBasis,
        input_lower: ArrayLike,
        input_upper: ArrayLike,
        n_outputs: int,
        learning_rate: ArrayLike,
        leakage: float = 0.0,
    ):
        self.basis = basis
        self.input_lower = np.asarray(input_lower, dtype=float)
        self.input_upper = np.asarray(input_upper, dtype=float)
        self.n_outputs = n_outputs
        self.learning_rate = np.broadcast_to(np.asarray(learning_rate, dtype=float), (n_outputs,)).copy()
        self.leakage = float(leakage)

    @property
    def weight_shape(self) -> tuple[int, int]:
        """The shape of W: (nodes, outputs). The weights start at zero (the network knows nothing) and live
        in the run's state, not here (framework/packing.py: network_arrays)."""
        return self.basis.size, self.n_outputs


class PerJointNetworks:
    """One Chebyshev network per joint over that joint's own inputs (e_j, ė_j[, q̇_d,j]).

    Same interface as :class:`OrthogonalNeuralNetwork` (interleaved input
    [e_1, ė_1, …], one learning error and one output per joint), but output j
    depends only on joint j's inputs: n small networks instead of one over 2n
    inputs, so tensor and total-degree bases stay small on 7-DOF arms.

    Args:
        basis: Hidden layer over the m inputs of one joint, shared in shape by every joint.
        input_lower: a per input (m · n_joints entries, interleaved by joint).
        input_upper: b per input.
        n_joints: Number of joints (outputs).
        learning_rate: η, one or per output.
        leakage: σ [1/s].
    """

    def __init__(self, basis: ChebyshevBasis, input_lower: ArrayLike, input_upper: ArrayLike,
                 n_joints: int, learning_rate: ArrayLike, leakage: float = 0.0):
        self.basis = basis
        self.inputs_per_joint = basis.indices.shape[1]
        self.input_lower = np.asarray(input_lower, dtype=float).reshape(n_joints, self.inputs_per_joint)
        self.input_upper = np.asarray(input_upper, dtype=float).reshape(n_joints, self.inputs_per_joint)
        self.n_outputs = n_joints
        self.learning_rate = np.broadcast_to(np.asarray(learning_rate, dtype=float), (n_joints,)).copy()
        self.leakage = float(leakage)

    @property
    def weight_shape(self) -> tuple[int, int]:
        """The shape of W: (joints, nodes), row j joint j's network (starting at zero, in the run's state)."""
        return self.n_outputs, self.basis.size


def network_from_config(section: Any, nv: int, peak_velocity: np.ndarray) -> OrthogonalNeuralNetwork | PerJointNetworks:
    """The ONN an ``[onn]`` section describes for ``nv`` joints: one over all joints' (e, ė) (eq. 16) or one per
    joint over (e_j, ė_j), with each joint's q̇_d as a third input scaled by ``peak_velocity`` if asked."""
    columns = [np.full(nv, section.error_range), np.full(nv, section.error_rate_range)]
    if section.reference_velocity_input:
        columns.append(np.asarray(peak_velocity, dtype=float))
    per_joint = len(columns)
    rate = np.array(per_joint_values(section.learning_rate, nv, "onn.learning_rate"))
    half_ranges = np.column_stack(columns).ravel()  # interleaved by joint, as the controller builds x
    if section.structure == "single":
        basis = ChebyshevBasis(section.basis, per_joint * nv, section.order)
        return OrthogonalNeuralNetwork(basis, -half_ranges, half_ranges, nv, rate, section.leakage)
    return PerJointNetworks(ChebyshevBasis(section.basis, per_joint, section.order), -half_ranges, half_ranges,
                            nv, rate, section.leakage)
