"""Reference motions in joint coordinates.

A trajectory gives, for an array of times, the desired joint coordinates
θ_d (angles [rad] or displacements [m], one per degree of freedom) and their
first two derivatives. :meth:`RobotModel.configuration` turns θ_d into a
configuration q_d, so continuous joints need nothing special here.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np


class Reference(NamedTuple):
    """Desired motion at a set of times; each array is (len(t), nv)."""

    position: np.ndarray  # θ_d [rad or m]
    velocity: np.ndarray  # θ̇_d [rad/s or m/s]
    acceleration: np.ndarray  # θ̈_d [rad/s² or m/s²]


class Trajectory(ABC):
    """A smooth reference motion."""

    @abstractmethod
    def sample(self, t: np.ndarray) -> Reference:
        """Desired position, velocity and acceleration at times ``t`` [s]."""


class Sinusoid(Trajectory):
    """θ_d,j(t) = offset_j + amplitude_j sin(ω_j t + phase_j), per joint.

    The paper's reference is q1 = sin(2t/π) − 1, q2 = sin(t/π + π/2):
    amplitude [1, 1], ω = [2/π, 1/π], phase [0, π/2], offset [−1, 0].

    Args:
        amplitude: Per joint [rad or m].
        angular_frequency: ω per joint [rad/s].
        phase: Per joint [rad].
        offset: Per joint [rad or m].
    """

    def __init__(
        self,
        amplitude: Sequence[float],
        angular_frequency: Sequence[float],
        phase: Sequence[float],
        offset: Sequence[float],
    ):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.angular_frequency = np.asarray(angular_frequency, dtype=float)
        self.phase = np.asarray(phase, dtype=float)
        self.offset = np.asarray(offset, dtype=float)

    def sample(self, t: np.ndarray) -> Reference:
        t = np.asarray(t, dtype=float)[:, None]
        arg = self.angular_frequency * t + self.phase
        a, w = self.amplitude, self.angular_frequency
        return Reference(
            self.offset + a * np.sin(arg),
            a * w * np.cos(arg),
            -a * w * w * np.sin(arg),
        )
