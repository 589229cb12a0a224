"""Defaults derived from the robot, for robots nobody has tuned for.

Every function here takes the robot (and the reference motion) and returns
numbers with a stated rule, so that a new URDF runs without tuning:

* ``reference_motion``: a ramped sinusoid per joint inside the URDF's
  position and velocity limits, different frequencies so the joints interact;
* ``torque_scale``: the largest inverse-dynamics torque of each joint along
  that motion, the unit in which the default uncertainty is expressed;
* ``uncertainty_bound``: L, a bound on the rate of the lumped uncertainty
  φ̇ [rad/s³] along the reference, from which the observer gains follow;
* ``motion_bound``: Levant's L, a bound on |q⃛| along the reference and its
  start-up transient;
* ``peak_velocity``: each joint's peak reference velocity (the network's
  third input is scaled by it, the default viscous friction set at it).

and the fractions the default uncertainty is expressed in.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .controllers.dissipation import JointEnvelope
from .model import RobotModel
from .trajectories import Sinusoid, Trajectory

#: Fallback half-range of a joint with no (or huge) position limits [rad or m].
FALLBACK_HALF_RANGE = {"revolute": 1.0, "prismatic": 0.1}
#: Fallback velocity limit where the URDF gives none (0 or inf) [rad/s or m/s].
FALLBACK_VELOCITY = {"revolute": 2.0, "prismatic": 0.5}
#: Fraction of the half-range and of the velocity limit the default motion uses.
RANGE_FRACTION = 0.3
VELOCITY_FRACTION = 0.4
#: Start-up ramp of the default motion [s].
RAMP_TIME = 1.0

#: The default uncertainty, as fractions of each joint's torque scale (``torque_scale``).
FRICTION_FRACTION = 0.05  # Coulomb F_c, and viscous b at the peak reference velocity
LOAD_FRACTION = 0.05  # load disturbance amplitude
PAYLOAD_FRACTION = 0.05  # payload mass / robot mass
MASS_MISMATCH = 0.1  # δ: the controller's masses and inertias × U(1 − δ, 1 + δ)
#: Levant's bound L = LEVANT_SAFETY × (max |q⃛_d| + |e⃛(0)|) + the bound on |φ̇| (``motion_bound``).
LEVANT_SAFETY = 3.0


def joint_ranges(model: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, usable half-range and velocity limit of each joint coordinate, with fallbacks."""
    pm = model.model
    kinds = model.dof_kinds
    lower, upper = model.position_limits
    velocity_limit = model.velocity_limits
    centre, half, speed = np.zeros(model.nv), np.zeros(model.nv), np.zeros(model.nv)
    for j in range(1, pm.njoints):
        joint = pm.joints[j]
        if joint.nv == 0:
            continue
        iv, iq = joint.idx_v, joint.idx_q
        kind = kinds[iv]
        lo, hi = lower[iq], upper[iq]
        bounded = joint.nq == joint.nv and np.isfinite(lo) and np.isfinite(hi) and 0 < hi - lo < 1e3
        if bounded:
            centre[iv], half[iv] = 0.5 * (lo + hi), min(0.5 * (hi - lo), np.pi)
        else:
            centre[iv], half[iv] = 0.0, FALLBACK_HALF_RANGE[kind]
        vmax = velocity_limit[iv]
        speed[iv] = vmax if np.isfinite(vmax) and vmax > 0 else FALLBACK_VELOCITY[kind]
    return centre, half, speed


def reference_motion(model: RobotModel) -> Sinusoid:
    """Default reference: θ_j = c_j + r(t) A_j sin(ω_j t), starting at rest at the centre.

    A_j is 30 % of the joint's half-range; ω_j goes from 0.6 to 1.4 rad/s
    across the joints (a different period for each) and is lowered where
    needed so the peak velocity A_j (ω_j + 1.875 / T_ramp) stays within 40 %
    of the velocity limit.
    """
    centre, half, speed = joint_ranges(model)
    amplitude = RANGE_FRACTION * half
    omega = np.linspace(0.6, 1.4, model.nv) if model.nv > 1 else np.array([1.0])
    ramp_rate = 1.875 / RAMP_TIME  # max of the smoothstep's derivative, per unit amplitude
    peak = amplitude * (omega + ramp_rate)
    allowed = VELOCITY_FRACTION * speed
    scale = np.minimum(1.0, allowed / np.maximum(peak, 1e-12))
    return Sinusoid(amplitude * scale, omega, np.zeros(model.nv), centre, ramp_time=RAMP_TIME)


def sample_reference(model: RobotModel, trajectory: Trajectory, duration: float,
                     samples: int = 2000) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times, configurations, velocities and accelerations along a reference."""
    t = np.linspace(0.0, duration, samples)
    ref = trajectory.sample(t)
    q = model.configurations(ref.position)
    return t, q, ref.velocity, ref.acceleration


def torque_scale(model: RobotModel, trajectory: Trajectory, duration: float) -> np.ndarray:
    """max_t |RNEA(q_d, q̇_d, q̈_d)| per joint [N·m or N], at least 1e-3."""
    _, q, v, a = sample_reference(model, trajectory, duration, 1000)
    return np.maximum(np.max(np.abs(model.inverse_dynamics_rows(q, v, a)), axis=0), 1e-3)


def uncertainty_bound(true_model: RobotModel, nominal_model: RobotModel, uncertainty: Any,
                      trajectory: Trajectory, duration: float, safety: float = 3.0, floor: float = 1.0,
                      compensation: Any = None) -> np.ndarray:
    """L per joint: ``safety`` × max |φ̇| along the reference, tracked perfectly [rad/s³].

    ``uncertainty``: the plant's terms (framework/uncertainty.py: its ``torque`` along a motion);
    ``compensation``: the controller's compensation of the described dissipation
    (framework/controllers/dissipation.py), or None. With q = q_d and q̇ = q̇_d, the controller's torque is
    τ = RNEA_nominal(q_d, q̇_d, q̈_d) + c(q̇_d), of which the observer's model expects RNEA's part to
    accelerate the arm (it takes c to be dissipated), so φ = ABA_true(q_d, q̇_d, τ − d) − q̈_d; φ̇ by finite
    differences.
    """
    t, q, v, a = sample_reference(true_model, trajectory, duration, 4000)
    d = uncertainty.torque(t, q, v)
    if compensation is not None:
        d = d - compensation.at(v)
    tau = nominal_model.inverse_dynamics_rows(q, v, a)
    phi = true_model.forward_dynamics_rows(q, v, tau - d) - a
    rate = np.abs(np.diff(phi, axis=0)) / np.diff(t)[:, None]
    return np.maximum(safety * np.max(rate, axis=0), floor)


def peak_velocity(trajectory: Trajectory, duration: float) -> np.ndarray:
    """max_t |q̇_d| per joint along the reference, at least 0.05 [rad/s or m/s]."""
    times = np.linspace(0, duration, 500)
    return np.maximum(np.max(np.abs(trajectory.sample(times).velocity), axis=0), 0.05)


def motion_bound(trajectory: Trajectory, duration: float, kp: np.ndarray, kd: np.ndarray,
                 position_error: np.ndarray, velocity: np.ndarray, uncertainty_rate: np.ndarray) -> np.ndarray:
    """L per joint for Levant's differentiator, a bound on |q⃛| [rad/s³ or m/s³].

    q = q_d − e, so |q⃛| ≤ |q⃛_d| + |e⃛|. Along the reference, max |q⃛_d| comes from finite differences of
    q̈_d. The error's third derivative is largest at the start, where the initial errors e(0), ė(0)
    meet the controller's gains: with ë = −K_v ė − K_e e, e⃛(0) = (K_v² − K_e) ė(0) + K_v K_e e(0). Once
    the error has settled, the uncertainty's rate φ̇ is what is left (``uncertainty_rate``, the bound L of
    ``uncertainty_bound``). So L = ``LEVANT_SAFETY`` (max |q⃛_d| + |e⃛(0)|) + the bound on |φ̇|, and the
    largest over the joints for every joint: the arm's inertial coupling carries one joint's transient into
    the others' q⃛ as soon as the velocity estimates are off.

    Args:
        trajectory: The reference.
        duration: The run's length [s].
        kp, kd: CTC's gains per joint.
        position_error: q(0) ⊖ q_d(0) per joint [rad or m].
        velocity: q̇(0) per joint.
        uncertainty_rate: The bound on |φ̇| per joint [rad/s³].
    """
    times = np.linspace(0.0, duration, 4001)
    reference = trajectory.sample(times)
    jerk = np.max(np.abs(np.diff(reference.acceleration, axis=0) / np.diff(times)[:, None]), axis=0)
    error = -position_error
    error_rate = reference.velocity[0] - velocity
    transient = np.abs((kd * kd - kp) * error_rate + kd * kp * error)
    bound = LEVANT_SAFETY * (jerk + transient) + uncertainty_rate
    return np.full_like(bound, np.max(bound))



def joint_envelope(model: RobotModel, trajectory: Trajectory, duration: float, samples: int = 1000) -> JointEnvelope:
    """What bounds each joint's compensation of its described dissipation (framework/controllers/dissipation.py):
    min_t 1 / (M(q_d)⁻¹)_jj over 50 points of the reference (under computed torque a torque error Δτ_j
    accelerates joint j by (M⁻¹)_jj Δτ_j), the reference's peak |q̇_d| and |q̈_d|, how far it stays from the
    position limits (the fallback half-range where a joint has none) and the velocity limits (fallbacks where
    none is stated)."""
    _, q, v, a = sample_reference(model, trajectory, duration, samples)
    stride = max(1, samples // 50)
    largest = np.max(np.array([np.diag(model.mass_matrix_inverse(x)) for x in q[::stride]]), axis=0)
    _, _, speed = joint_ranges(model)
    lower, upper = model.position_limits
    room = np.empty(model.nv)
    pm = model.model
    for j in range(1, pm.njoints):
        joint = pm.joints[j]
        if joint.nv == 0:
            continue
        iq, iv = joint.idx_q, joint.idx_v
        lo, hi = lower[iq], upper[iq]
        if joint.nq == joint.nv and np.isfinite(lo) and np.isfinite(hi) and lo < hi:
            room[iv] = max(min(np.min(q[:, iq] - lo), np.min(hi - q[:, iq])), 0.0)
        else:
            room[iv] = FALLBACK_HALF_RANGE[model.dof_kinds[iv]]
    return JointEnvelope(1.0 / largest, np.max(np.abs(v), axis=0), np.max(np.abs(a), axis=0), room, speed)
