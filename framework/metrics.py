"""Scalar summaries of a run, one value per joint."""

from __future__ import annotations

import numpy as np

from .log import SimulationLog
from .model import RobotModel


def window_start(start: float, length: float) -> float:
    """Where the metrics window of a run of ``length`` [s] begins: ``start`` [s] (the config's
    ``simulation.metrics_start``, which leaves the start-up transient out), or the run's second half if the
    run is shorter than twice that (a quick check then still gets a window, not a sample or the transient)."""
    return start if length >= 2.0 * start else 0.5 * length


def _after(log: SimulationLog, start: float) -> np.ndarray:
    """The rows of the metrics window (:func:`window_start`)."""
    length = float(log.time[-1]) if len(log.time) else 0.0
    return log.time >= window_start(start, length) - 1e-12


def rms(x: np.ndarray) -> np.ndarray:
    """Root mean square over time (axis 0)."""
    return np.sqrt(np.mean(np.square(x), axis=0))


def tracking_metrics(log: SimulationLog, start: float) -> dict[str, list]:
    """Over t ≥ ``start`` [s], per joint: RMS and max of |q_d ⊖ q| [rad or m]; ``reference_rms``, the
    reference's own RMS motion about its mean there (:func:`reference_motion`); and ``follows``, whether the
    tracking RMS is below it (a joint whose error is as large as its motion does not follow the reference)."""
    window = _after(log, start)
    error = log.tracking_error[window]
    tracking = rms(error)
    motion = reference_motion(log, start)
    return {"rms": tracking.tolist(), "max": np.max(np.abs(error), axis=0).tolist(),
            "reference_rms": motion.tolist(), "follows": [bool(e < m) for e, m in zip(tracking, motion)]}


def reference_motion(log: SimulationLog, start: float) -> np.ndarray:
    """The reference's RMS motion about its mean over t ≥ ``start`` [s], per joint [rad or m]: the RMS of
    θ_d − mean θ_d, θ_d the integral of q̇_d (trapezoidal over the log's ticks; continuous joints included)."""
    window = _after(log, start)
    velocity = log.reference_velocity[window]
    if len(velocity) < 2:
        return np.zeros(velocity.shape[1])
    dt = np.diff(log.time[window])[:, None]
    theta = np.concatenate([np.zeros((1, velocity.shape[1])), np.cumsum(0.5 * (velocity[1:] + velocity[:-1]) * dt,
                                                                         axis=0)])
    return rms(theta - np.mean(theta, axis=0))


def chattering(error: np.ndarray) -> np.ndarray:
    """RMS of the second difference e_{k+1} − 2 e_k + e_{k−1}, per joint (same unit as e)."""
    if len(error) < 3:
        return np.zeros(error.shape[1])
    return rms(error[2:] - 2.0 * error[1:-1] + error[:-2])


def velocity_metrics(log: SimulationLog, start: float) -> dict[str, list[float]]:
    """RMS, max and chattering of the velocity-estimation error q̇ − q̇̂ [rad/s] over t ≥ ``start``."""
    error = log.velocity_error[_after(log, start)]
    return {
        "rms": rms(error).tolist(),
        "max": np.max(np.abs(error), axis=0).tolist(),
        "chattering": chattering(error).tolist(),
    }


def finite_difference_velocity(log: SimulationLog, model: RobotModel, cutoff_frequency: float) -> np.ndarray:
    """What the finite-difference observer (framework/observers/finite_difference.py) would have estimated from
    this run's own samples: the backward difference of the measured configurations over the sample period,
    low-passed at ``cutoff_frequency`` [Hz], from a zero estimate (T, nv) [rad/s or m/s]. The same readings the
    run's observer had, so its velocity error against this one's compares the observers, not the runs."""
    from .joints import joint_layout
    from .kernels.observers import finite_difference_series

    y = log.measured_position
    raw = np.zeros((len(y), model.nv))
    if len(y) > 1:
        dt = float(log.time[1] - log.time[0])
        for idx_q, idx_v, continuous in joint_layout(model):
            if continuous:  # (cos θ, sin θ): the angle moved, wrapped into (−π, π]
                step = np.diff(np.arctan2(y[:, idx_q + 1], y[:, idx_q]))
                step = (step + np.pi) % (2 * np.pi) - np.pi
            else:
                step = np.diff(y[:, idx_q])
            raw[1:, idx_v] = step / dt
        time_constant = 0.0 if np.isinf(cutoff_frequency) else 1.0 / (2.0 * np.pi * cutoff_frequency)
        alpha = dt / (time_constant + dt)
    else:
        alpha = 1.0
    estimate = np.zeros_like(raw)
    finite_difference_series(raw, alpha, estimate)
    return estimate


def finite_difference_metrics(log: SimulationLog, model: RobotModel, cutoff_frequency: float,
                              start: float) -> dict[str, list[float]]:
    """:func:`velocity_metrics` of the finite-difference estimate of the run's own samples."""
    error = (log.velocity - finite_difference_velocity(log, model, cutoff_frequency))[_after(log, start)]
    return {"rms": rms(error).tolist(), "max": np.max(np.abs(error), axis=0).tolist()}
