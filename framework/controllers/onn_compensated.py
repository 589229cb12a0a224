"""The paper's proposed controller: CTC plus an on-line ONN, eq. (15).

    τ = CTC(q, q̇̂) + f_ONN,   f_ONN = Wᵀ Ψ(X),   W_j' = η s_j Ψ,   s = ė + Γ e

The network input X interleaves each joint's error and error rate,
[e_1, ė_1, e_2, ė_2, …] (eq. 16), and its output is a torque [N·m].
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..onn import OrthogonalNeuralNetwork
from .computed_torque import ComputedTorqueController
from .controller import Controller


class OnnCompensatedController(Controller):
    """Computed torque control with an on-line ONN compensation term.

    Args:
        computed_torque: The CTC part (nominal model and gains).
        network: The ONN, with 2·nv inputs and nv outputs.
        sliding_gain: Γ in s = ė + Γ e, per joint [1/s].
    """

    def __init__(
        self,
        computed_torque: ComputedTorqueController,
        network: OrthogonalNeuralNetwork,
        sliding_gain: float | Sequence[float],
    ):
        self.computed_torque = computed_torque
        self.network = network
        nv = computed_torque.model.nv
        self.sliding_gain = np.broadcast_to(np.asarray(sliding_gain, dtype=float), (nv,)).copy()
        self._network_input = np.empty(2 * nv)
        self.compensation = np.zeros(nv)  # last f_ONN [N·m], for logs

    def reset(self) -> None:
        self.network.reset()
        self.compensation = np.zeros_like(self.compensation)

    def step(self, measured_position, estimate, reference, dt):
        ctc = self.computed_torque
        error, error_rate = ctc.errors(measured_position, estimate, reference)
        a_ref = ctc.reference_acceleration(error, error_rate, reference)
        x = self._network_input
        x[0::2] = error
        x[1::2] = error_rate
        sliding = error_rate + self.sliding_gain * error
        self.compensation = self.network.step(x, sliding, dt)
        return ctc.model.inverse_dynamics(measured_position, estimate.velocity, a_ref) + self.compensation
