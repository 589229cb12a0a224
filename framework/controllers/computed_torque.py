"""Computed torque control (CTC), eq. (4) of the paper, its K_v term read as K_v (q̇_d − q̇̂).

    τ = M(q) [q̈_d + K_v (q̇_d − q̇̂) + K_e (q_d ⊖ q)] + H(q, q̇̂) + c

which is one inverse-dynamics call: τ = RNEA(q, q̇̂, a_ref) with the
reference acceleration a_ref in brackets, plus c, the compensation of the
joint damping and friction the description states, which RNEA leaves out
(framework/controllers/dissipation.py: taken at the reference velocity, so that
a plant with less or more dissipation than stated stays stable). q is the
measured position and q̇̂ the observer's velocity estimate (the paper prints
K_v (q̇_d − q), a typo).
Kernel: ``front`` and ``torque`` in framework/kernels/controllers.py.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ConfigError
from ..layout import KF, PF, Rows
from ..model import RobotModel
from ..registry import CONTROLLERS
from .controller import Controller
from .dissipation import JointEnvelope, compensation


@CONTROLLERS.register("ctc", "computed-torque control, eq. (4)", default=True)
class ComputedTorqueController(Controller):
    """Computed torque control on the controller's (nominal) model.

    Args:
        model: Nominal robot model.
        kp: Position gain K_e per joint [1/s²].
        kd: Velocity gain K_v per joint [1/s].
        dissipation_gain: λ of the compensation's q̇_r = θ q̇_d + λ e, at most [1/s] (dissipation.py).
        envelope: What bounds each joint's compensation (default: the model at rest, dissipation.py).
    """

    def __init__(self, model: RobotModel, kp: ArrayLike, kd: ArrayLike, dissipation_gain: float = 15.0,
                 envelope: JointEnvelope | None = None):
        if not (np.isfinite(dissipation_gain) and dissipation_gain > 0):
            raise ConfigError(f"the dissipation gain must be finite and > 0 [1/s], got {dissipation_gain}")
        self.model = model
        self.dissipation_gain = float(dissipation_gain)
        self.envelope = envelope if envelope is not None else JointEnvelope.at_rest(model)
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (model.nv,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (model.nv,)).copy()
        if not (np.all(np.isfinite(self.kp)) and np.all(np.isfinite(self.kd))):
            raise ConfigError(f"CTC gains must be finite, got kp = {self.kp.tolist()}, kd = {self.kd.tolist()}")

    @classmethod
    def from_config(cls, scenario: Any) -> ComputedTorqueController:
        """CTC with ``[controller]``'s gains on the scenario's nominal model."""
        section = scenario.config.controller
        return cls(scenario.nominal_model, scenario.per_joint(section.kp, "controller.kp"),
                   scenario.per_joint(section.kd, "controller.kd"), section.dissipation_gain, scenario.envelope)

    def write(self, params: Rows, n: int, control_period: float) -> None:
        T = params.T
        T[PF.KP, n], T[PF.KD, n] = self.kp, self.kd
        c = compensation(self.model.model.damping, self.model.model.friction, self.kp, self.kd, self.envelope,
                         self.dissipation_gain, control_period)
        T[PF.DAMPING, n], T[PF.FRICTION, n] = c.damping, c.friction
        T[PF.DISSIPATION_GAIN, n], T[PF.FRICTION_SMOOTHING, n], T[PF.DISSIPATION_SHARE, n] = (
            c.gain, c.smoothing, c.share)
        params.I[KF.JOINT_FRICTION, n] = c.active
