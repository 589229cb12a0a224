"""Reference motions in joint coordinates.

A trajectory gives, for an array of times, the desired joint coordinates
θ_d (angles [rad] or displacements [m], one per degree of freedom) and their
first two derivatives. :meth:`RobotModel.configuration` turns θ_d into a
configuration q_d, so continuous joints need nothing special here.
"""

from __future__ import annotations

import os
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
        amplitude: Sequence[float] | np.ndarray,
        angular_frequency: Sequence[float] | np.ndarray,
        phase: Sequence[float] | np.ndarray,
        offset: Sequence[float] | np.ndarray,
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
            with np.errstate(all="ignore"):  # a ramp too short to be sampled is refused by name in check_run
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


class SampledTrajectory(Trajectory):
    """A reference given as samples θ(t_i): a C² piecewise quintic through them.

    Velocities and accelerations at the samples come from second-order
    finite differences (``numpy.gradient``); each interval is the quintic
    matching position, velocity and acceleration at both ends, so θ, θ̇ and
    θ̈ are continuous. Before the first sample and after the last, the
    reference holds that sample at rest.

    Args:
        times: Strictly increasing sample times t_i [s], at least 3.
        positions: (len(times), nv) joint coordinates [rad or m].
    """

    def __init__(self, times: np.ndarray, positions: np.ndarray):
        self.times = np.asarray(times, dtype=float)
        self.positions = np.asarray(positions, dtype=float)
        self.velocities = np.gradient(self.positions, self.times, axis=0, edge_order=2)
        self.accelerations = np.gradient(self.velocities, self.times, axis=0, edge_order=2)

    def sample(self, t: np.ndarray) -> Reference:
        t = np.asarray(t, dtype=float)
        times = self.times
        index = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        h = (times[index + 1] - times[index])[:, None]
        s = np.clip((t[:, None] - times[index][:, None]) / h, 0.0, 1.0)
        p0, p1 = self.positions[index], self.positions[index + 1]
        v0, v1 = self.velocities[index], self.velocities[index + 1]
        a0, a1 = self.accelerations[index], self.accelerations[index + 1]
        big_p = p1 - p0 - v0 * h - 0.5 * a0 * h * h
        big_v = (v1 - v0 - a0 * h) * h
        big_a = (a1 - a0) * h * h
        c = [p0, v0 * h, 0.5 * a0 * h * h, 10 * big_p - 4 * big_v + 0.5 * big_a,
             -15 * big_p + 7 * big_v - big_a, 6 * big_p - 3 * big_v + 0.5 * big_a]
        position = np.asarray(sum(c[i] * s**i for i in range(6)))
        velocity = sum(i * c[i] * s ** (i - 1) for i in range(1, 6)) / h
        acceleration = sum(i * (i - 1) * c[i] * s ** (i - 2) for i in range(2, 6)) / (h * h)
        outside = ((t < times[0]) | (t > times[-1]))[:, None]
        return Reference(position, np.where(outside, 0.0, velocity), np.where(outside, 0.0, acceleration))


def read_csv_trajectory(path: str | os.PathLike[str], joint_names: Sequence[str]) -> SampledTrajectory:
    """Read a CSV reference: a header ``time,<joint>,…`` then one row per sample.

    The joint columns may come in any order but must name every joint once
    (positions in rad or m, time in s, strictly increasing).

    Raises:
        ConfigError naming the file, the line and what was expected.
    """
    import csv
    from pathlib import Path

    from .exceptions import ConfigError

    path = Path(path)
    if not path.is_file():
        raise ConfigError("reference CSV not found", file=path)
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            rows = [row for row in csv.reader(stream) if row and not row[0].startswith("#")]
    except UnicodeDecodeError:
        raise ConfigError("not UTF-8 text", file=path) from None
    except (OSError, csv.Error) as err:
        raise ConfigError(f"cannot be read ({err})", file=path) from None
    if not rows:
        raise ConfigError("empty reference CSV", file=path)
    header = [name.strip() for name in rows[0]]
    expected = ["time", *joint_names]
    if header[0] != "time" or sorted(header[1:]) != sorted(joint_names):
        raise ConfigError(f"line 1: expected the header {','.join(expected)} (joints in any order), got "
                          f"{','.join(header)}", file=path)
    data = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ConfigError(f"line {line}: expected {len(header)} values, got {len(row)}", file=path)
        try:
            data.append([float(x) for x in row])
        except ValueError:
            raise ConfigError(f"line {line}: not a number in {row}", file=path) from None
    table = np.array(data)
    if len(table) < 3:
        raise ConfigError(f"need at least 3 samples, got {len(table)}", file=path)
    if not np.all(np.isfinite(table)):
        raise ConfigError("non-finite value (nan or inf)", file=path)
    steps = np.diff(table[:, 0])
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 3
        raise ConfigError(f"line {bad}: time must increase strictly", file=path)
    order = [header.index(name) for name in joint_names]
    return SampledTrajectory(table[:, 0], table[:, order])
