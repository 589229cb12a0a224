"""The paper's proposed controller: CTC plus an on-line ONN, eq. (15).

    τ = CTC(q, q̇̂) + f_ONN,   f_ONN = Wᵀ Ψ(X),   W_j' = η s_j Ψ,   s = ė + Γ e

The network input X interleaves each joint's error and error rate,
[e_1, ė_1, e_2, ė_2, …] (eq. 16). Its output is a torque [N·m] added to
CTC's, as in the paper (``output="torque"``), or an acceleration [rad/s²]
added to CTC's reference acceleration, τ = RNEA(q, q̇̂, a_ref + f_ONN)
(``output="acceleration"``), which makes the same η and Γ mean the same
thing on a 1 kg arm and on a 30 kg one. Kernel: ``front`` and ``torque`` in
framework/kernels/controllers.py, and framework/kernels/onn.py.

Its n-DOF default also adapts what a description leaves out and has a structure, the payload's ten inertial
parameters and each joint's drive terms, on Pinocchio's regressor (framework/controllers/adaptation.py,
``[controller.proposed]``); the ONN learns what is left. The paper's config switches that off: the paper's law.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..config import OUTPUTS
from ..exceptions import ConfigError
from ..kernels.onn import PER_JOINT, SINGLE
from ..layout import KF, PF, Rows, State
from ..onn import OrthogonalNeuralNetwork, PerJointNetworks, network_from_config
from ..registry import CONTROLLERS
from .adaptation import AdaptationSection, StructuredAdaptation
from .computed_torque import ComputedTorqueController
from .controller import Controller, ParameterEstimates


@CONTROLLERS.register("proposed", "CTC + ONN, eq. (15): the paper's proposed controller", default=True,
                      section=AdaptationSection)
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
        sliding_gain: ArrayLike,
        output: str = "torque",
        reference_velocity_input: bool = False,
        adaptation: StructuredAdaptation | None = None,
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
        self.adaptation = adaptation

    @classmethod
    def from_config(cls, scenario: Any) -> OnnCompensatedController:
        """CTC of ``[controller]`` plus the network of ``[onn]`` on the scenario's nominal model; the desired
        velocity input is scaled by each joint's peak along the reference (``scenario.peak_velocity``)."""
        onn = scenario.config.onn
        network = network_from_config(onn, scenario.nominal_model.nv, scenario.peak_velocity)
        return cls(ComputedTorqueController.from_config(scenario), network,
                   scenario.per_joint(onn.sliding_gain, "onn.sliding_gain"), output=onn.output,
                   reference_velocity_input=onn.reference_velocity_input,
                   adaptation=StructuredAdaptation.from_config(scenario))

    def write(self, params: Rows, n: int, control_period: float) -> None:
        self.computed_torque.write(params, n, control_period)
        network, m, T = self.network, self.inputs_per_joint, params.T
        lower = np.asarray(network.input_lower, dtype=float).reshape(-1, m)  # (nv, m): interleaved by joint
        upper = np.asarray(network.input_upper, dtype=float).reshape(-1, m)
        for c in range(m):
            T[PF.SUM0 + c, n], T[PF.SPAN0 + c, n] = lower[:, c] + upper[:, c], upper[:, c] - lower[:, c]
        T[PF.GAMMA, n] = self.sliding_gain
        params.I[KF.NETWORK, n] = PER_JOINT if isinstance(network, PerJointNetworks) else SINGLE
        params.I[KF.INPUTS, n], params.I[KF.ACCELERATION_OUTPUT, n] = m, self.output == "acceleration"
        params.I[KF.TENSOR, n] = network.basis.name == "tensor"  # the kernel's gather-free path
        T[PF.LEARNING, n] = control_period * network.learning_rate  # dt η per joint
        params.P[PF.LEAK, n] = control_period * network.leakage
        if self.adaptation is not None:
            self.adaptation.write(params, n, control_period)

    def estimates(self, state: State | None = None, n: int = 0) -> ParameterEstimates | None:
        """The structured adaptation's estimate at the end of scenario n's run in ``state`` (None: no adaptation)."""
        if self.adaptation is None or state is None:
            return None
        return self.adaptation.estimates(state, n)
