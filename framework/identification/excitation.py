"""The excitation: a finite Fourier series per joint, within the joint's limits, chosen for a well-conditioned
regressor.

Joint j moves as (Swevers et al., 1997)

    q̇_j(t) = Σ_l a_jl sin(l ω t) + b_jl cos(l ω t),   l = 1 … L,  ω = 2π / period
    q_j(t) = c_j + Σ_l (−a_jl cos(l ω t) + b_jl sin(l ω t)) / (l ω)

periodic, so a log of whole periods averages the noise, and starting at rest (Σ_l b_jl = 0: q̇(0) = 0;
Σ_l l a_jl = 0: q̈(0) = 0), so that a controller starts on it without a transient. Each candidate's
coefficients are drawn (seeded, harmonic l of size 1 / l), put on those two planes, and scaled per joint until
its motion fills ``POSITION_FRACTION`` of the joint's half-range about the range's centre c_j or its speed
reaches ``VELOCITY_FRACTION`` of the velocity limit (framework/defaults.py's fallbacks where the description
states none), then all together until the description's inverse dynamics stays within ``TORQUE_FRACTION`` of
every stated effort limit (the rest is room for what the description leaves out). Of ``candidates`` draws and
``refinements`` random steps from the best, the one whose regressor (framework/identification/regressor.py:
the payload's and the drives' columns, scaled to unit RMS, on the base) over one period has the smallest
condition number is kept. The series is written as the CSV reference the framework's trajectories run
(``[trajectory] kind = "csv"``; a real arm's controller can play the same file).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..defaults import joint_ranges
from ..exceptions import InputError
from ..model import RobotModel
from ..trajectories import Reference, Trajectory
from .regressor import Regressor

#: How much of each joint's room the excitation uses: position half-range, velocity limit, effort limit.
POSITION_FRACTION = 0.8
VELOCITY_FRACTION = 0.7
TORQUE_FRACTION = 0.8
#: Samples per period at which a candidate's limits and regressor are evaluated.
LIMIT_SAMPLES = 2000
REGRESSOR_SAMPLES = 120
#: Samples per second of the written CSV reference [Hz].
CSV_RATE = 200.0


class FourierExcitation(Trajectory):
    """The series of the module docstring.

    Args:
        period: The base period 2π / ω [s].
        sine: a (nv, L) [rad/s or m/s].
        cosine: b (nv, L) [rad/s or m/s].
        centre: c (nv) [rad or m].
    """

    def __init__(self, period: float, sine: np.ndarray, cosine: np.ndarray, centre: np.ndarray):
        self.period = float(period)
        self.sine = np.atleast_2d(np.asarray(sine, dtype=float))
        self.cosine = np.atleast_2d(np.asarray(cosine, dtype=float))
        self.centre = np.asarray(centre, dtype=float)

    @property
    def frequency(self) -> float:
        """ω [rad/s]."""
        return 2.0 * np.pi / self.period

    def sample(self, t: np.ndarray) -> Reference:
        t = np.asarray(t, dtype=float)
        harmonics = np.arange(1, self.sine.shape[1] + 1) * self.frequency  # l ω
        phase = t[:, None] * harmonics[None, :]  # (T, L)
        sin, cos = np.sin(phase), np.cos(phase)
        a, b = self.sine, self.cosine
        position = self.centre + (-cos @ (a / harmonics).T + sin @ (b / harmonics).T)
        velocity = sin @ a.T + cos @ b.T
        acceleration = cos @ (a * harmonics).T - sin @ (b * harmonics).T
        return Reference(position, velocity, acceleration)

    def scaled(self, factor: np.ndarray | float) -> FourierExcitation:
        """The series with each joint's coefficients × ``factor`` (about the same centre)."""
        f = np.broadcast_to(np.asarray(factor, dtype=float), self.centre.shape)[:, None]
        return FourierExcitation(self.period, self.sine * f, self.cosine * f, self.centre)


def at_rest(sine: np.ndarray, cosine: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The coefficients projected onto q̇(0) = 0 (Σ_l b_l = 0) and q̈(0) = 0 (Σ_l l a_l = 0), per joint."""
    L = sine.shape[1]
    ones, ls = np.ones(L) / np.sqrt(L), np.arange(1, L + 1) / np.linalg.norm(np.arange(1, L + 1))
    return sine - np.outer(sine @ ls, ls), cosine - np.outer(cosine @ ones, ones)


@dataclass(frozen=True)
class Design:
    """A designed excitation and what it was chosen by.

    Attributes:
        excitation: The series.
        condition_number: Of its scaled base regressor over one period.
        peak_position: Per joint, the largest |q − c| over the half-range used [fraction of the half-range].
        peak_velocity: Per joint, max |q̇| over the velocity limit.
        peak_torque: Per joint, max |τ| of the description over the effort limit (NaN where none is stated).
        evaluated: Candidates evaluated.
    """

    excitation: FourierExcitation
    condition_number: float
    peak_position: np.ndarray
    peak_velocity: np.ndarray
    peak_torque: np.ndarray
    evaluated: int


class _Limits:
    """A robot's room, and the fit of a candidate into it."""

    def __init__(self, model: RobotModel, period: float):
        self.model = model
        centre, half, speed = joint_ranges(model)
        self.centre, self.half, self.speed = centre, half, speed
        effort = model.effort_limits
        self.stated = np.isfinite(effort) & (effort > 0)
        self.effort = np.where(self.stated, effort, np.inf)
        self.times = np.linspace(0.0, period, LIMIT_SAMPLES, endpoint=False)
        self.torque_times = self.times[:: max(1, LIMIT_SAMPLES // 200)]
        gravity = np.abs(model.gravity(model.configuration(centre)))
        # A joint whose stated limit its own gravity torque at the centre already takes up: no motion there keeps
        # within it, so the excitation is bounded by positions and speeds only on that joint (a placeholder limit).
        self.held = self.stated & (gravity < TORQUE_FRACTION * self.effort)

    def kinematic(self, series: FourierExcitation) -> FourierExcitation:
        """Each joint scaled to fill its position or velocity room, centred on the range's centre."""
        ref = series.sample(self.times)
        low, high = ref.position.min(axis=0), ref.position.max(axis=0)
        moved = FourierExcitation(series.period, series.sine, series.cosine, series.centre - 0.5 * (low + high)
                                  + self.centre)
        swing = np.maximum(0.5 * (high - low), 1e-12)
        peak = np.maximum(np.max(np.abs(ref.velocity), axis=0), 1e-12)
        factor = np.minimum(POSITION_FRACTION * self.half / swing, VELOCITY_FRACTION * self.speed / peak)
        return _about_centre(moved, factor, self.centre)

    def torque_ratio(self, series: FourierExcitation) -> np.ndarray:
        """max |τ| / effort limit per joint along the series (the description's RNEA; NaN where none is stated)."""
        ref = series.sample(self.torque_times)
        tau = self.model.inverse_dynamics_rows(self.model.configurations(ref.position), ref.velocity,
                                               ref.acceleration)
        return np.where(self.stated, np.max(np.abs(tau), axis=0) / self.effort, np.nan)

    def fitted(self, series: FourierExcitation) -> FourierExcitation:
        """:meth:`kinematic`, then all joints scaled down together until the torque keeps within its limits."""
        series = self.kinematic(series)
        if not np.any(self.held) or np.all(self.torque_ratio(series)[self.held] <= TORQUE_FRACTION):
            return series
        low, high = 0.0, 1.0
        for _ in range(20):
            middle = 0.5 * (low + high)
            ratio = self.torque_ratio(_about_centre(series, middle, self.centre))[self.held]
            low, high = (middle, high) if np.all(ratio <= TORQUE_FRACTION) else (low, middle)
        return _about_centre(series, low, self.centre)


def _about_centre(series: FourierExcitation, factor: np.ndarray | float, centre: np.ndarray) -> FourierExcitation:
    """The series scaled by ``factor`` about the centre of its range (which stays at ``centre``)."""
    scaled = series.scaled(factor)
    offset = series.centre - centre
    f = np.broadcast_to(np.asarray(factor, dtype=float), centre.shape)
    return FourierExcitation(series.period, scaled.sine, scaled.cosine, centre + f * offset)


def condition_number(regressor: Regressor, series: FourierExcitation, basis: np.ndarray | None = None) -> float:
    """The condition number of the regressor's columns (scaled to unit RMS, on the structural base ``basis``) over
    one period of ``series``."""
    times = np.linspace(0.0, series.period, REGRESSOR_SAMPLES, endpoint=False)
    ref = series.sample(times)
    Y, _ = regressor.rows(regressor.robot.configurations(ref.position), ref.velocity, ref.acceleration)
    W = Y.reshape(-1, Y.shape[2])
    norms = np.sqrt(np.mean(W**2, axis=0))
    scale = np.where(norms > 0, norms, 1.0)
    if basis is None:
        from .least_squares import structural_basis

        basis = structural_basis(regressor, scale, np.random.default_rng(0))
    sigma = np.linalg.svd((W / scale) @ _rescaled(basis, scale), compute_uv=False)
    return float(sigma[0] / sigma[-1]) if sigma[-1] > 0 else float("inf")


def _rescaled(basis: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The base's orthonormal basis in the coordinates of ``scale`` (basis given in θ coordinates)."""
    q, _ = np.linalg.qr(basis / scale[:, None])
    return q


def design(model: RobotModel, period: float = 5.0, harmonics: int = 5, candidates: int = 24, refinements: int = 48,
           seed: int = 0, payload: bool | None = None, links: bool = False) -> Design:
    """The excitation of the module docstring for ``model`` (its description); ``links``: conditioned for every
    link's parameters too (regressor.py)."""
    if not (np.isfinite(period) and period > 0):
        raise InputError(f"the excitation's period must be positive [s], got {period}")
    if harmonics < 2:
        raise InputError(f"the excitation needs at least 2 harmonics (one is taken by starting at rest), got "
                         f"{harmonics}")
    limits = _Limits(model, period)
    regressor = Regressor(model, friction_smoothing=0.0, payload=payload, links=links)
    from .least_squares import structural_basis

    # The base in θ coordinates (scale 1): each candidate's own column scaling is applied to it.
    base = structural_basis(regressor, np.ones(regressor.layout.size), np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    decay = 1.0 / np.arange(1, harmonics + 1)
    best: tuple[float, FourierExcitation] | None = None
    evaluated = 0

    def evaluate(sine: np.ndarray, cosine: np.ndarray) -> tuple[float, FourierExcitation]:
        sine, cosine = at_rest(sine, cosine)
        series = limits.fitted(FourierExcitation(period, sine, cosine, limits.centre))
        return condition_number(regressor, series, base), series

    for _ in range(candidates):
        found = evaluate(rng.normal(size=(model.nv, harmonics)) * decay, rng.normal(size=(model.nv, harmonics)) * decay)
        evaluated += 1
        if best is None or found[0] < best[0]:
            best = found
    assert best is not None
    for _ in range(refinements):
        series = best[1]
        size = 0.3 * np.sqrt(np.mean(series.sine**2 + series.cosine**2, axis=1, keepdims=True))
        found = evaluate(series.sine + size * rng.normal(size=series.sine.shape) * decay,
                         series.cosine + size * rng.normal(size=series.cosine.shape) * decay)
        evaluated += 1
        if found[0] < best[0]:
            best = found
    condition, series = best
    ref = series.sample(limits.times)
    return Design(series, condition, np.max(np.abs(ref.position - limits.centre), axis=0) / limits.half,
                  np.max(np.abs(ref.velocity), axis=0) / limits.speed, limits.torque_ratio(series), evaluated)


def write_reference(path: str | Path, series: Trajectory, duration: float, joint_names: tuple[str, ...],
                    rate: float = CSV_RATE) -> None:
    """The series sampled at ``rate`` over ``duration`` as a CSV reference (``time,<joint names>``:
    framework/trajectories.py's ``read_csv_trajectory``)."""
    times = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    position = series.sample(times).position
    with Path(path).open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["time", *joint_names])
        writer.writerows([[repr(float(t)), *(repr(float(x)) for x in row)] for t, row in zip(times, position)])
