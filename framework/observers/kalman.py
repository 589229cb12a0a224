"""A Kalman filter on each joint's encoder position: the estimator drives run, and the sliding modes' baseline.

Per joint, the constant-acceleration model of the measured coordinate θ,
driven by a white jerk, sampled at the control period T:

    x = (θ, θ̇, θ̈),  x_k+1 = F x_k + w_k,  y_k = θ_k + v_k,
    F = [[1, T, T²/2], [0, 1, T], [0, 0, 1]],
    Q = S [[T⁵/20, T⁴/8, T³/6], [T⁴/8, T³/3, T²/2], [T³/6, T²/2, T]],  R = σ²

with the jerk's spectral density S = J² T, J a bound on the joint's |q⃛| (by
default the motion's bound that Levant's differentiator is given,
``scenario.motion_bound``: the reference's jerk and the start's transient), and
the reading's variance R = Δ²/12 + σ_n² (the encoder's count Δ as a uniform
quantisation error, its noise σ_n; at least (10⁻⁹ rad)² for an ideal sensor).
The filter runs with its steady-state gain, the limit of the Riccati
recursion (an α-β-γ filter): the prediction x̂1 ⊕ (T x̂2 + T²/2 x̂3), x̂2 +
T x̂3, x̂3, corrected by the gain times the innovation y ⊖ x̂1 predicted. It
needs no model of the arm. Kernel: ``kalman_step`` in framework/kernels/observers.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..config import PerJoint, positive
from ..exceptions import ConfigError
from ..kernels.observers import KALMAN
from ..layout import KF, PF, Rows
from ..model import RobotModel
from ..registry import OBSERVERS
from .observer import Observer

#: The least standard deviation of a reading [rad or m]: an ideal sensor still leaves the filter a finite gain.
NOISE_FLOOR = 1e-9


@dataclass(frozen=True)
class KalmanSection:
    """The Kalman filter's noise model; unset: from the reference's motion and the sensor."""

    jerk: PerJoint | None = field(default=None, metadata=positive())  # J of S = J² T [rad/s³]; unset: |q⃛| bound
    noise: PerJoint | None = field(default=None, metadata=positive())  # reading's σ [rad]; unset: √(Δ²/12 + σ_n²)


@OBSERVERS.register("kalman", "a steady-state Kalman filter on each joint's constant-acceleration model",
                    section=KalmanSection)
class KalmanObserver(Observer):
    """Velocity (and acceleration) from each joint's encoder position by a steady-state Kalman filter.

    Args:
        model: The robot model, for ⊕ and ⊖ on the configuration manifold only.
        jerk: J per joint, the bound on |q⃛| that sets the process noise S = J² T [rad/s³ or m/s³].
        noise: The reading's standard deviation per joint [rad or m] (at least ``NOISE_FLOOR``).
    """

    def __init__(self, model: RobotModel, jerk: ArrayLike, noise: ArrayLike):
        self.model = model
        self.jerk = np.broadcast_to(np.asarray(jerk, dtype=float), (model.nv,)).copy()
        self.noise = np.maximum(np.broadcast_to(np.asarray(noise, dtype=float), (model.nv,)), NOISE_FLOOR)
        if not (np.all(np.isfinite(self.jerk) & (self.jerk > 0)) and np.all(np.isfinite(self.noise))):
            raise ConfigError(f"the Kalman filter's jerk bound must be finite and > 0 and its noise finite, got "
                              f"{self.jerk.tolist()} and {self.noise.tolist()}")

    @classmethod
    def from_config(cls, scenario: Any) -> KalmanObserver:
        """The filter of ``[observers.kalman]``: its jerk bound and noise as stated, else the motion's bound on
        |q⃛| and the sensor's quantisation and noise."""
        section, sensor = scenario.config.observers.kalman, scenario.sensor()
        jerk = scenario.motion_bound if section.jerk is None else scenario.per_joint(section.jerk,
                                                                                     "observers.kalman.jerk")
        noise = (np.sqrt(sensor.resolution ** 2 / 12.0 + sensor.noise ** 2) if section.noise is None
                 else scenario.per_joint(section.noise, "observers.kalman.noise"))
        return cls(scenario.nominal_model, jerk, noise)

    def gains(self, period: float) -> np.ndarray:
        """The steady-state gains (3, nv) at the sample period ``period`` [s] (module docstring)."""
        return np.array([steady_state_gain(period, j * j * period, r * r)
                         for j, r in zip(self.jerk, self.noise)]).T

    def write(self, params: Rows, n: int, control_period: float) -> None:
        params.I[KF.OBSERVER, n] = KALMAN
        T = params.T
        T[PF.KALMAN_GAIN0, n], T[PF.KALMAN_GAIN1, n], T[PF.KALMAN_GAIN2, n] = self.gains(control_period)


def steady_state_gain(period: float, density: float, variance: float, tolerance: float = 1e-14,
                      steps: int = 200) -> np.ndarray:
    """The Kalman gain (3,) of the constant-acceleration model (module docstring) at the limit of the Riccati
    recursion, from the jerk's spectral density ``density`` and the reading's ``variance``: the a-priori
    covariance X of the filter's algebraic Riccati equation by the structure-preserving doubling algorithm
    (quadratic convergence: tens of steps where the recursion itself takes 10⁵), then K = X Hᵀ / (H X Hᵀ + R)."""
    T = period
    F = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    A = F.T.copy()  # the filter's equation is the control one's dual: A = Fᵀ, B = Hᵀ
    G = np.zeros((3, 3))
    G[0, 0] = 1.0 / variance
    X = density * np.array([[T ** 5 / 20, T ** 4 / 8, T ** 3 / 6], [T ** 4 / 8, T ** 3 / 3, T ** 2 / 2],
                            [T ** 3 / 6, T ** 2 / 2, T]])
    identity = np.eye(3)
    for _ in range(steps):
        W = np.linalg.inv(identity + G @ X)
        A, G, X_next = A @ W @ A, G + A @ W @ G @ A.T, X + A.T @ X @ W @ A
        if np.all(np.abs(X_next - X) <= tolerance * np.abs(X_next)):
            X = X_next
            break
        X = X_next
    return X[:, 0] / (X[0, 0] + variance)
