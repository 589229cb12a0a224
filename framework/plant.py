"""The simulated robot: the true model plus what the controller does not know.

The plant integrates M(q) q̈ + H(q, q̇) + d(t, q, q̇) = τ with classical
fourth-order Runge-Kutta on the configuration manifold (positions advanced
with ``integrate``, so continuous joints stay on their circle). The torque
is held constant over a step: it is the controller's zero-order hold.
"""

from __future__ import annotations

import numpy as np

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
        self.time = 0.0  # [s]
        self.position = model.neutral()  # configuration q (size nq)
        self.velocity = np.zeros(model.nv)  # [rad/s or m/s]

    def reset(self, position: np.ndarray, velocity: np.ndarray, time: float = 0.0) -> None:
        """Set the state (q, q̇) at ``time`` [s]."""
        self.position = np.array(position, dtype=float)
        self.velocity = np.array(velocity, dtype=float)
        self.time = float(time)

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True joint acceleration under torque ``tau`` [rad/s²]."""
        return self.model.forward_dynamics(q, v, tau - self.uncertainty.torque(t, q, v))

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Advance the state by one RK4 step of ``dt`` [s] with ``tau`` held."""
        model, t, q, v = self.model, self.time, self.position, self.velocity
        half = 0.5 * dt
        a1 = self.acceleration(t, q, v, tau)
        v2 = v + half * a1
        q2 = model.integrate(q, half * v)
        a2 = self.acceleration(t + half, q2, v2, tau)
        v3 = v + half * a2
        q3 = model.integrate(q, half * v2)
        a3 = self.acceleration(t + half, q3, v3, tau)
        v4 = v + dt * a3
        q4 = model.integrate(q, dt * v3)
        a4 = self.acceleration(t + dt, q4, v4, tau)
        sixth = dt / 6.0
        self.position = model.integrate(q, sixth * (v + 2.0 * (v2 + v3) + v4))
        self.velocity = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        self.time = t + dt
