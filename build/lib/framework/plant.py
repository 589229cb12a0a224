"""The simulated robot: the true model plus what the controller does not know.

The plant integrates M(q) q̈ + H(q, q̇) + d(t, q, q̇) = τ with classical
fourth-order Runge-Kutta on the configuration manifold (positions advanced
with ⊕, so continuous joints stay on their circle), τ held over each step
(the controller's zero-order hold). With step h and f(t, q, v) = ABA(q, v,
τ − d(t, q, v)) on the true model:

    a_1 = f(t, q, v),               v_2 = v + h/2 a_1,  q_2 = q ⊕ h/2 v
    a_2 = f(t + h/2, q_2, v_2),     v_3 = v + h/2 a_2,  q_3 = q ⊕ h/2 v_2
    a_3 = f(t + h/2, q_3, v_3),     v_4 = v + h a_3,    q_4 = q ⊕ h v_3
    a_4 = f(t + h, q_4, v_4)
    q ← q ⊕ h/6 (v + 2 (v_2 + v_3) + v_4),   v ← v + h/6 (a_1 + 2 (a_2 + a_3) + a_4)

Kernel: framework/kernels/plant.py (the stages between the ABA calls).
"""

from __future__ import annotations

import numpy as np

from .layout import State
from .model import RobotModel
from .uncertainty import Uncertainty


class Plant:
    """Rigid-body robot with unmodelled forces, integrated by RK4.

    Args:
        model: The true robot model (what the controller knows may differ).
        uncertainty: Forces unknown to the controller.
    """

    def __init__(self, model: RobotModel, uncertainty: Uncertainty):
        self.model = model
        self.uncertainty = uncertainty
        self.reset(model.neutral(), np.zeros(model.nv))

    def reset(self, position: np.ndarray, velocity: np.ndarray, time: float = 0.0) -> None:
        """Set the state (q, q̇) at ``time`` [s]; a run leaves its final state here."""
        self.position = np.array(position, dtype=float)  # configuration q (nq)
        self.velocity = np.array(velocity, dtype=float)  # [rad/s or m/s] (nv)
        self.time = float(time)  # [s]

    def write(self, state: State, n: int) -> None:
        """The plant's parameters into scenario row n: its uncertainty terms (the model is the dynamics')."""
        self.uncertainty.write(state, n)
