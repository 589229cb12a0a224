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


def smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic 0 → 1 on x ∈ [0, 1] with zero first and second derivatives at both ends.

    Returns r, dr/dx, d²r/dx², with x clipped to [0, 1].
    """
    x = np.clip(x, 0.0, 1.0)
    return (x**3 * (10 - 15 * x + 6 * x**2), 30 * x**2 * (1 - x) ** 2, 60 * x * (1 - x) * (1 - 2 * x))


class Sinusoid(Trajectory):
    """θ_d,j(t) = offset_j + r(t) amplitude_j sin(ω_j t + phase_j), per joint.

    r(t) ramps from 0 to 1 over ``ramp_time`` with a quintic smoothstep, so a
    ramped motion starts at rest (zero velocity and acceleration) at the
    offset; ``ramp_time = 0`` gives the plain sinusoid. The paper's reference
    is q1 = sin(2t/π) − 1, q2 = sin(t/π + π/2): amplitude [1, 1],
    ω = [2/π, 1/π], phase [0, π/2], offset [−1, 0], no ramp.

    Args:
        amplitude: Per joint [rad or m].
        angular_frequency: ω per joint [rad/s].
        phase: Per joint [rad].
        offset: Per joint [rad or m].
        ramp_time: Length of the start-up ramp [s].
    """

    def __init__(
        self,
        amplitude: Sequence[float],
        angular_frequency: Sequence[float],
        phase: Sequence[float],
        offset: Sequence[float],
        ramp_time: float = 0.0,
    ):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.angular_frequency = np.asarray(angular_frequency, dtype=float)
        self.phase = np.asarray(phase, dtype=float)
        self.offset = np.asarray(offset, dtype=float)
        self.ramp_time = float(ramp_time)

    def sample(self, t: np.ndarray) -> Reference:
        t = np.asarray(t, dtype=float)[:, None]
        arg = self.angular_frequency * t + self.phase
        a, w = self.amplitude, self.angular_frequency
        sin, cos = np.sin(arg), np.cos(arg)
        if self.ramp_time > 0:
            r, dr, ddr = smoothstep(t / self.ramp_time)
            dr, ddr = dr / self.ramp_time, ddr / self.ramp_time**2
        else:
            r, dr, ddr = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
        return Reference(
            self.offset + a * r * sin,
            a * (dr * sin + r * w * cos),
            a * (ddr * sin + 2 * dr * w * cos - r * w * w * sin),
        )


class QuinticViaPoints(Trajectory):
    """Rest-to-rest quintic segments through via-points, then hold the last one.

    Args:
        points: (K, nv) joint coordinates [rad or m]; the motion starts at points[0].
        segment_time: Duration of each segment [s].
    """

    def __init__(self, points: np.ndarray, segment_time: float):
        self.points = np.asarray(points, dtype=float)
        self.segment_time = float(segment_time)

    def sample(self, t: np.ndarray) -> Reference:
        t = np.asarray(t, dtype=float)
        segments = len(self.points) - 1
        index = np.clip((t // self.segment_time).astype(int), 0, max(segments - 1, 0))
        if segments == 0:
            zero = np.zeros((len(t), self.points.shape[1]))
            return Reference(np.repeat(self.points[:1], len(t), axis=0), zero, zero.copy())
        x = (t - index * self.segment_time) / self.segment_time
        r, dr, ddr = (c[:, None] for c in smoothstep(x))
        start, step = self.points[index], self.points[index + 1] - self.points[index]
        return Reference(start + r * step, dr * step / self.segment_time,
                         ddr * step / self.segment_time**2)
