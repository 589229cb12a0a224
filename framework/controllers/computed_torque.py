"""Computed torque control (CTC), eq. (4) of the paper, its K_v term read as K_v (q̇_d − q̇̂).

    τ = M(q) [q̈_d + K_v (q̇_d − q̇̂) + K_e (q_d ⊖ q)] + H(q, q̇̂)

which is one inverse-dynamics call: τ = RNEA(q, q̇̂, a_ref) with the
reference acceleration a_ref in brackets. Where the URDF states joint
damping b and friction F (``<dynamics>``), which RNEA leaves out, the
controller adds them as the model states them: τ = RNEA + b q̇̂ + F tanh(q̇̂ / ε),
ε = JOINT_FRICTION_SMOOTHING. q is the measured position and
q̇̂ the observer's velocity estimate (the paper prints K_v (q̇_d − q), a typo).
Kernel: ``front`` and ``torque`` in framework/kernels/controllers.py.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ConfigError
from ..layout import GF, SF, State
from ..model import RobotModel
from .controller import Controller

#: ε of the model's joint friction F tanh(q̇ / ε) [rad/s] (the plant's default smoothing).
JOINT_FRICTION_SMOOTHING = 0.01


def write_joint_friction(state: State, n: int, model: RobotModel) -> None:
    """The joint damping and friction the model's URDF states (``<dynamics>``), which its RNEA and ABA leave
    out, into scenario row n: the controller adds them to its torque, the observers take them from theirs."""
    damping, friction = np.asarray(model.model.damping, float), np.asarray(model.model.friction, float)
    state.T[SF.DAMPING, n], state.T[SF.FRICTION, n] = damping, friction
    state.P[SF.MODEL_SMOOTHING, n] = JOINT_FRICTION_SMOOTHING
    state.I[GF.JOINT_FRICTION, n] = bool(np.any(damping != 0) or np.any(friction != 0))


class ComputedTorqueController(Controller):
    """Computed torque control on the controller's (nominal) model.

    Args:
        model: Nominal robot model.
        kp: Position gain K_e per joint [1/s²].
        kd: Velocity gain K_v per joint [1/s].
    """

    summary = "computed-torque control, eq. (4)"

    def __init__(self, model: RobotModel, kp: ArrayLike, kd: ArrayLike):
        self.model = model
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (model.nv,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (model.nv,)).copy()
        if not (np.all(np.isfinite(self.kp)) and np.all(np.isfinite(self.kd))):
            raise ConfigError(f"CTC gains must be finite, got kp = {self.kp.tolist()}, kd = {self.kd.tolist()}")

    @classmethod
    def from_config(cls, scenario: Any) -> ComputedTorqueController:
        """CTC with ``[controller]``'s gains on the scenario's nominal model."""
        section = scenario.config.controller
        return cls(scenario.nominal_model, scenario.per_joint(section.kp, "controller.kp"),
                   scenario.per_joint(section.kd, "controller.kd"))

    def write(self, state: State, n: int, control_period: float) -> None:
        state.T[SF.KP, n], state.T[SF.KD, n] = self.kp, self.kd
        write_joint_friction(state, n, self.model)
