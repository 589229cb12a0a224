"""The paper's proposed controller: CTC plus an on-line ONN, eq. (15).

    τ = CTC(q, q̇̂) + f_ONN,   f_ONN = Wᵀ Ψ(X),   W_j' = η s_j Ψ,   s = ė + Γ e

The network input X interleaves each joint's error and error rate,
[e_1, ė_1, e_2, ė_2, …] (eq. 16). Its output is a torque [N·m] added to
CTC's, as in the paper (``output="torque"``), or an acceleration [rad/s²]
added to CTC's reference acceleration, τ = RNEA(q, q̇̂, a_ref + f_ONN)
(``output="acceleration"``), which makes the same η and Γ mean the same
thing on a 1 kg arm and on a 30 kg one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..exceptions import ConfigError
from ..onn import OrthogonalNeuralNetwork, PerJointNetworks
from .computed_torque import ComputedTorqueController
from .controller import Controller

OUTPUTS = ("torque", "acceleration")


class OnnCompensatedController(Controller):
    """Computed torque control with an on-line ONN compensation term.

    Args:
        computed_torque: The CTC part (nominal model and gains).
        network: The ONN, with 2·nv inputs and nv outputs.
        sliding_gain: Γ in s = ė + Γ e, per joint [1/s].
        output: ``torque`` (eq. 15) or ``acceleration``.
        reference_velocity_input: Also feed each joint's desired velocity q̇_d
            to the network (an extension; the paper feeds errors only).
    """

    def __init__(
        self,
        computed_torque: ComputedTorqueController,
        network: OrthogonalNeuralNetwork | PerJointNetworks,
        sliding_gain: float | Sequence[float],
        output: str = "torque",
        reference_velocity_input: bool = False,
    ):
        if output not in OUTPUTS:
            raise ConfigError(f'ONN output "{output}" is not one of {list(OUTPUTS)}')
        self.output = output
        self.computed_torque = computed_torque
        self.network = network
        nv = computed_torque.model.nv
        self.sliding_gain = np.broadcast_to(np.asarray(sliding_gain, dtype=float), (nv,)).copy()
        # Inputs per joint: (e, ė) as in eq. (16), or (e, ė, q̇_d) so the network can
        # represent forces that depend on the joint's speed (friction) and not only on errors.
        self.inputs_per_joint = 3 if reference_velocity_input else 2
        self._network_input = np.empty(self.inputs_per_joint * nv)
        self.compensation = np.zeros(nv)  # last f_ONN [N·m or rad/s²]

    def reset(self) -> None:
        self.network.reset()
        self.compensation = np.zeros_like(self.compensation)

    def step(self, measured_position, estimate, reference, dt):
        ctc = self.computed_torque
        error, error_rate = ctc.errors(measured_position, estimate, reference)
        a_ref = ctc.reference_acceleration(error, error_rate, reference)
        x, m = self._network_input, self.inputs_per_joint
        x[0::m] = error
        x[1::m] = error_rate
        if m == 3:
            x[2::m] = reference.velocity
        sliding = error_rate + self.sliding_gain * error
        self.compensation = self.network.step(x, sliding, dt)
        if self.output == "acceleration":
            return ctc.model.inverse_dynamics(measured_position, estimate.velocity, a_ref + self.compensation)
        return ctc.model.inverse_dynamics(measured_position, estimate.velocity, a_ref) + self.compensation
