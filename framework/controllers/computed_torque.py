"""Computed torque control (CTC), eq. (4) of the paper with NOTES item 1.

    τ = M(q) [q̈_d + K_v (q̇_d − q̇̂) + K_e (q_d ⊖ q)] + H(q, q̇̂)

which is one inverse-dynamics call: τ = RNEA(q, q̇̂, a_ref) with the
reference acceleration a_ref in brackets. q is the measured position and
q̇̂ the observer's velocity estimate.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model import RobotModel
from ..observers.observer import Estimate
from .controller import Controller, ReferencePoint


class ComputedTorqueController(Controller):
    """Computed torque control on the controller's (nominal) model.

    Args:
        model: Nominal robot model.
        kp: Position gain K_e per joint [1/s²].
        kd: Velocity gain K_v per joint [1/s].
    """

    def __init__(self, model: RobotModel, kp: float | Sequence[float], kd: float | Sequence[float]):
        self.model = model
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (model.nv,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (model.nv,)).copy()

    def errors(
        self, measured_position: np.ndarray, estimate: Estimate, reference: ReferencePoint
    ) -> tuple[np.ndarray, np.ndarray]:
        """Tracking error e = q_d ⊖ q [rad] and its rate ė = q̇_d − q̇̂ [rad/s]."""
        error = self.model.difference(measured_position, reference.position)
        return error, reference.velocity - estimate.velocity

    def reference_acceleration(self, error: np.ndarray, error_rate: np.ndarray, reference: ReferencePoint) -> np.ndarray:
        """a_ref = q̈_d + K_v ė + K_e e [rad/s²]."""
        return reference.acceleration + self.kd * error_rate + self.kp * error

    def step(self, measured_position, estimate, reference, dt):
        error, error_rate = self.errors(measured_position, estimate, reference)
        a_ref = self.reference_acceleration(error, error_rate, reference)
        return self.model.inverse_dynamics(measured_position, estimate.velocity, a_ref)
