"""Compensation of the joint damping and friction a description states, safe for a plant with less or more.

(A description's joint springs, k (q − q_s), are the other joint torque RNEA
leaves out: a term of the measured position, which the controllers add exactly,
k (y − q_s), in the same place, framework/kernels/controllers.py.)

A URDF's ``<dynamics damping friction>`` (an MJCF's ``damping`` and
``frictionloss``) is what the description says the joint dissipates,
b q̇ + F sign(q̇). RNEA leaves it out, so the controllers add it to their
torque. How they add it decides what a plant with other dissipation does:

* at the velocity estimate, b q̂̇, it is negative damping wherever the plant
  dissipates less than stated; on a light joint (b / M ≫ K_v) the run
  leaves its limits, and sampled at T it is unstable even where exact once
  b T / M ≳ 1;
* here it is taken at the reference velocity corrected by the measured
  position error, never at the estimate:

      c = b q̇_r + F tanh(q̇_r / ε),   q̇_r = θ q̇_d + λ (q_d ⊖ q)

  It depends on positions only, so whatever the plant dissipates acts on the
  error as damping. With the plant as described and θ = 1 the error obeys
  ë + (K_v + b/M) ė + (K_e + λ b/M) e = 0 (no forcing: the plant's damping
  works with the controller); with none of it or twice it, the error settles
  within θ |q̇_d| / λ on a joint the damping dominates (λ b ≫ M K_e), within
  b |q̇_d| / (M K_e) elsewhere.

Where the plant lacks the dissipation, c acts on the joint as a spring of
stiffness k = λ (b + F/ε) pulling it towards the reference. Held over a
control period T, a spring adds a negative damping of about k T / 2, which
the controller's own M K_v must outweigh; so, per joint, k ≤
``STIFFNESS_FRACTION`` M K_v / T (M: the joint's least effective inertia along
the reference): damping takes at most half of that budget (λ lowered from
``controller.dissipation_gain`` if need be), friction the rest (ε widened
from ``FRICTION_SMOOTHING`` if need be). Where even then the spring could not
hold the joint should the plant lack the dissipation, θ < 1 feeds forward
only the share of the reference velocity it holds: the joint's position
error at most ``HOLD_ROOM`` of its room to its limits, and the error's rate
at most ``VELOCITY_ROOM`` of its velocity limit. Such a joint cannot follow
a plant with its described dissipation closely at this rate (a run says so:
"does not follow"); it cannot leave its limits on a plant without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..model import RobotModel

#: ε of the compensation's F tanh(q̇_r / ε), at least [rad/s].
FRICTION_SMOOTHING = 0.01
#: The compensation's stiffness λ (b + F/ε) is at most this fraction of M K_v / T.
STIFFNESS_FRACTION = 0.5
#: Should the plant lack the dissipation, the compensation pushes a joint by at most this share of its room to its
#: position limits, and its error's rate stays within this share of its velocity limit.
HOLD_ROOM = 0.5
VELOCITY_ROOM = 0.5


@dataclass(frozen=True)
class JointEnvelope:
    """What bounds a joint's compensation: its inertia and what the reference asks of it, per joint.

    Attributes:
        inertia: The least effective inertia along the reference, min 1 / (M⁻¹)_jj [kg·m² or kg].
        peak_velocity: max |q̇_d| [rad/s or m/s].
        peak_acceleration: max |q̈_d| [rad/s² or m/s²].
        room: How far the reference stays from the position limits [rad or m].
        velocity_limit: The joint's velocity limit [rad/s or m/s].
    """

    inertia: np.ndarray
    peak_velocity: np.ndarray
    peak_acceleration: np.ndarray
    room: np.ndarray
    velocity_limit: np.ndarray

    @classmethod
    def at_rest(cls, model: RobotModel) -> JointEnvelope:
        """The envelope of a controller built without a reference: the inertia at the neutral configuration, no
        motion asked (θ = 1)."""
        zero = np.zeros(model.nv)
        inertia = 1.0 / np.diag(model.mass_matrix_inverse(model.neutral()))
        return cls(inertia, zero, zero, np.full(model.nv, np.inf), np.full(model.nv, np.inf))


@dataclass(frozen=True)
class DissipationCompensation:
    """The compensation c = b q̇_r + F tanh(q̇_r / ε), q̇_r = θ q̇_d + λ e, per joint (module docstring).

    Attributes:
        damping: b [N·m·s/rad or N·s/m].
        friction: F [N·m or N].
        gain: λ [1/s].
        smoothing: ε [rad/s or m/s].
        share: θ, the share of the reference velocity fed forward (1 unless the joint cannot be held).
    """

    damping: np.ndarray
    friction: np.ndarray
    gain: np.ndarray
    smoothing: np.ndarray
    share: np.ndarray

    def at(self, velocity: np.ndarray) -> np.ndarray:
        """c along a perfectly tracked reference, q̇_r = θ q̇_d, for rows of q̇_d (samples, nv) [N·m or N]."""
        reference = self.share * np.asarray(velocity, dtype=float)
        return self.damping * reference + self.friction * np.tanh(reference / self.smoothing)

    @property
    def active(self) -> bool:
        """Whether the description states any damping or friction."""
        return bool(np.any(self.damping != 0) or np.any(self.friction != 0))


def compensation(damping: ArrayLike, friction: ArrayLike, kp: ArrayLike, kd: ArrayLike, envelope: JointEnvelope,
                 gain: float, control_period: float) -> DissipationCompensation:
    """λ, ε and θ per joint for the described ``damping`` and ``friction``, CTC's gains ``kp``, ``kd``, the
    joints' ``envelope``, λ at most ``gain`` [1/s] and the control period [s] (module docstring)."""
    b, F = np.asarray(damping, dtype=float), np.asarray(friction, dtype=float)
    kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    M = envelope.inertia
    budget = STIFFNESS_FRACTION * M * kd / control_period
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.minimum(gain, np.where(b > 0, 0.5 * budget / b, np.inf))
        smoothing = np.maximum(FRICTION_SMOOTHING, np.where(F > 0, lam * F / (budget - lam * b), 0.0))
        holding = M * kp + lam * (b + F / smoothing)  # the stiffness that holds a joint lacking the dissipation
        pushed = b * envelope.peak_velocity + F  # the most the compensation feeds forward
        rate = (b + F / smoothing) * envelope.peak_acceleration  # how fast that can change
        share = np.minimum.reduce([np.ones_like(b),
                                   np.where(pushed > 0, holding * HOLD_ROOM * envelope.room / pushed, np.inf),
                                   np.where(rate > 0, holding * VELOCITY_ROOM * envelope.velocity_limit / rate,
                                            np.inf)])
    return DissipationCompensation(b, F, lam, smoothing, share)
