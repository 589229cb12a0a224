"""The robot's limits, as its description states them, against what a run did.

Every run is checked, per joint, against the URDF's (or MJCF's) limits:

* peak |q̇| over the velocity limit;
* peak |τ| over the effort limit (the commanded torque: where the run
  saturates at the effort limits, at most 1);
* the time spent outside the position limits, and by how much.

A run *leaves its limits* when a joint's |q̇| exceeds ``VELOCITY_FACTOR`` ×
its limit, when it passes a position limit by more than ``POSITION_MARGIN``,
or when, without saturation, |τ| exceeds ``EFFORT_FACTOR`` × its effort
limit: a real arm would have stopped there (its drives' watchdogs trip), so
such a run is not a result. The thresholds leave room for what a
simulation's reference and a controller's transient may do to a limit that
a URDF states conservatively. A joint the description gives no limit (0, or
none) is not checked for it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .model import RobotModel

#: A run leaves its limits beyond these (module docstring).
VELOCITY_FACTOR = 1.5
EFFORT_FACTOR = 3.0
POSITION_MARGIN = {"revolute": 0.1, "prismatic": 0.01}  # [rad], [m]


def _stated(limits: np.ndarray) -> np.ndarray:
    """Which entries are a limit (positive and finite)."""
    return np.isfinite(limits) & (limits > 0)


def limit_report(model: RobotModel, time: np.ndarray, position: np.ndarray, velocity: np.ndarray,
                 torque: np.ndarray, saturated: bool) -> dict[str, Any]:
    """Per joint, what a run's series did against ``model``'s limits; ``left`` names each limit it left.

    Args:
        model: The robot whose limits apply (the controller's description; the plant's are the same joints).
        time: The run's times [s] (T,).
        position: True configurations (T, nq).
        velocity: True velocities (T, nv).
        torque: Commanded torques (T, nv).
        saturated: Whether the torque was saturated at the effort limits (then the effort check is moot).

    Returns:
        ``peak_velocity_ratio``, ``peak_torque_ratio`` (None where no limit is stated),
        ``time_outside_position_limits`` [s] and ``position_limit_excess`` [rad or m] per joint (0 where
        none), and ``left``: one message per limit left, naming the joint, the limit and when.
    """
    names, kinds = model.dof_names, model.dof_kinds
    dt = float(time[1] - time[0]) if len(time) > 1 else 0.0
    velocity_limit, effort_limit = model.velocity_limits, model.effort_limits
    left: list[str] = []
    report: dict[str, Any] = {"peak_velocity_ratio": [], "peak_torque_ratio": [],
                              "time_outside_position_limits": [], "position_limit_excess": [], "left": left}
    if not len(time):
        return report
    peak_velocity = np.max(np.abs(velocity), axis=0)
    peak_torque = np.max(np.abs(torque), axis=0)
    for j, (name, kind) in enumerate(zip(names, kinds, strict=True)):
        for quantity, peak, limits, factor, unit, series in (
                ("velocity", peak_velocity, velocity_limit, VELOCITY_FACTOR, "rad/s" if kind == "revolute" else "m/s",
                 velocity),
                ("effort", peak_torque, effort_limit, EFFORT_FACTOR, "N·m" if kind == "revolute" else "N", torque)):
            key = "peak_velocity_ratio" if quantity == "velocity" else "peak_torque_ratio"
            if not _stated(limits[j:j + 1])[0]:
                report[key].append(None)
                continue
            ratio = float(peak[j] / limits[j])
            report[key].append(ratio)
            if ratio > factor and not (quantity == "effort" and saturated):
                k = int(np.argmax(np.abs(series[:, j]) > factor * limits[j]))
                left.append(f"joint '{name}' passed {factor:g} × its {quantity} limit ({limits[j]:.4g} {unit}) at "
                            f"t = {time[k]:.4g} s, peak {peak[j]:.4g} {unit}")
    lower, upper = model.position_limits
    pin_model = model.model
    excess = np.zeros(model.nv)
    outside = np.zeros(model.nv)
    for joint_id in range(1, pin_model.njoints):
        joint = pin_model.joints[joint_id]
        if joint.nv != 1 or joint.nq != 1:  # continuous joints have no position limits
            continue
        iq, iv = joint.idx_q, joint.idx_v
        if not (np.isfinite(lower[iq]) and np.isfinite(upper[iq]) and lower[iq] < upper[iq]):
            continue
        q = position[:, iq]
        beyond = np.maximum(lower[iq] - q, q - upper[iq])
        outside[iv] = float(np.count_nonzero(beyond > 0) * dt)
        excess[iv] = float(max(np.max(beyond), 0.0))
        margin = POSITION_MARGIN[kinds[iv]]
        if excess[iv] > margin:
            k = int(np.argmax(beyond > margin))
            unit = "rad" if kinds[iv] == "revolute" else "m"
            left.append(f"joint '{names[iv]}' passed its position limits [{lower[iq]:.4g}, {upper[iq]:.4g}] {unit} "
                        f"by more than {margin:g} {unit} at t = {time[k]:.4g} s (by {excess[iv]:.4g} {unit})")
    report["time_outside_position_limits"] = outside.tolist()
    report["position_limit_excess"] = excess.tolist()
    return report
