"""Forces the simulated robot feels and the controller's model does not know.

Each term maps (t, q, v) to a generalised force [N·m or N] that acts
*against* the actuators, as F_f and τ_c in eq. (1) of the paper:
M(q) q̈ + H(q, q̇) + F_f + τ_c = τ. Only the plant adds them; controllers
and observers never see them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from . import libm


class UncertaintyTerm(ABC):
    """One generalised force unknown to the controller."""

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Generalised force opposing the actuators at time t [s], state (q, v)."""


class PositionQuadraticFriction(UncertaintyTerm):
    """The paper's friction F_f = c ⊙ q² (section VI: c = [1.2, 3.2]).

    Args:
        coefficients: c per joint [N·m/rad²].
        position_indices: index in q of each joint's angle (1-DoF joints whose
            configuration is the angle itself: revolute or prismatic).
    """

    def __init__(self, coefficients: Sequence[float], position_indices: Sequence[int]):
        self.coefficients = np.asarray(coefficients, dtype=float)
        self.position_indices = np.asarray(position_indices, dtype=int)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        angle = q[self.position_indices]
        return self.coefficients * angle * angle


class VelocitySineDisturbance(UncertaintyTerm):
    """The paper's load disturbance τ_c = A ⊙ sin(ω ⊙ q̇) (A = [0.25, 3], ω = 2 s/rad).

    Args:
        amplitude: A per joint [N·m].
        frequency: ω per joint [s/rad]: the sine's argument is ω q̇.
    """

    def __init__(self, amplitude: Sequence[float], frequency: Sequence[float]):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.frequency = np.asarray(frequency, dtype=float)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.amplitude * np.sin(self.frequency * v)


class Uncertainty:
    """The sum of the terms the plant adds; empty means the exact model.

    Args:
        terms: The terms to add.
        nv: Number of degrees of freedom.
    """

    def __init__(self, terms: Sequence[UncertaintyTerm], nv: int):
        self.terms = tuple(terms)
        self.nv = nv

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Total generalised force opposing the actuators [N·m or N]."""
        total = np.zeros(self.nv)
        for term in self.terms:
            total += term.torque(t, q, v)
        return total


class ViscousCoulombFriction(UncertaintyTerm):
    """Joint friction b ⊙ q̇ + F_c ⊙ tanh(q̇ / ε).

    The Coulomb part is smoothed over ε so that the plant's ODE stays
    Lipschitz and RK4 keeps its order; ε ≪ the reference velocities. Its
    tanh is the C library's (libm.py), as the compiled loop's.

    Args:
        viscous: b per joint [N·m·s/rad].
        coulomb: F_c per joint [N·m].
        smoothing: ε [rad/s].
    """

    def __init__(self, viscous: Sequence[float], coulomb: Sequence[float], smoothing: float):
        self.viscous = np.asarray(viscous, dtype=float)
        self.coulomb = np.asarray(coulomb, dtype=float)
        self.smoothing = float(smoothing)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.viscous * v + self.coulomb * libm.tanh(v / self.smoothing)


class LoadDisturbance(UncertaintyTerm):
    """A load torque varying in time, A ⊙ sin(ω t + φ), per joint.

    Args:
        amplitude: A per joint [N·m].
        angular_frequency: ω [rad/s].
        phase: φ per joint [rad].
    """

    def __init__(self, amplitude: Sequence[float], angular_frequency: float, phase: Sequence[float]):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.angular_frequency = float(angular_frequency)
        self.phase = np.asarray(phase, dtype=float)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.amplitude * np.sin(self.angular_frequency * t + self.phase)
