"""Scalar summaries of a run, one value per joint."""

from __future__ import annotations

import numpy as np

from .log import SimulationLog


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


def tracking_metrics(log: SimulationLog, start: float) -> dict[str, list[float]]:
    """RMS and max of |q_d ⊖ q| per joint [rad] over t ≥ ``start`` [s]."""
    error = log.tracking_error[_after(log, start)]
    return {"rms": rms(error).tolist(), "max": np.max(np.abs(error), axis=0).tolist()}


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
