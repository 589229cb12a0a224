"""Plants drawn around a robot's description: what a plant nobody tuned for brings, physically consistent.

A published model of the same arm has other link inertias, a tool more or
less at the flange, rotor inertia (armature), joint damping and dry friction
its URDF leaves out, each scaled to the joint: a wrist's rotor inertia can
dwarf its link's, a shoulder's friction is not a wrist's. ``[perturbation]``
(config.py) draws such a plant, per scenario, from
``numpy.random.default_rng(seed)``, in this order (every draw is taken,
whatever the ranges, so a change of one range changes only that key's
values):

* per moving body (Pinocchio's, the links rigidly attached to one joint):
  its mass × f_m, f_m ~ U(1 − r_mass, 1 + r_mass); its centre of mass
  moved by U(−1, 1) r_com ρ_g per axis (ρ_g = √(tr I_c / 2m), the body's
  radius of gyration); its mass distribution's second moments along its
  principal axes, σ_i = ½ (I_j + I_k − I_i), each × f_m U(1 − r_inertia,
  1 + r_inertia), its rotational inertia then I_i = σ_j + σ_k: positive
  second moments keep the triangle inequality and the pseudo-inertia
  positive definite by construction (a body whose description breaks them
  keeps its rotational inertia as described, scaled by f_m);
* a tool at the last body's centre of mass: U(−1, 1) r_tool × the robot's
  mass; a positive draw adds a point mass there, a negative one removes
  that much of the body (scales its mass and inertia, never below a tenth):
  the plant without the tool the model has;
* per joint: armature U(0, 1) r_armature D_j / (100 rad/s²), the rotor
  inertia the joint's drive accelerates at 100 rad/s² (rotor inertia goes
  with a drive's gearing and rating, not with its link: a light wrist's
  rotor can weigh a hundred times its link); D_j is the joint's effort
  limit, at most ``EFFORT_CAP`` × the largest torque any joint of the robot
  needs along the reference (a URDF's placeholder limit, such as 1000 N·m on
  a 0.3 kg finger, would otherwise give it a rotor of 10 kg·m²), and that
  cap where the description states no limit. Viscous damping U(0, 1)
  r_damping U_j / v_j and Coulomb friction with stiction (Karnopp) U(0, 1)
  r_friction U_j are scaled to the torque the joint uses, U_j: its gravity
  torque range over its limits, or its largest torque along the reference
  (defaults.torque_scale) where that is more, at most its effort limit; v_j
  is the joint's peak velocity along the reference. So a wrist's friction is
  a fraction of what moves the wrist, not of a shoulder's, and a draw tests
  the controllers rather than holding a joint still under either.

The inertial draws change the plant's true model (and so reach MuJoCo
through the plant model generated from it); damping and friction are plant
terms of ``Uncertainty`` (both plants apply them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .model import RobotModel

#: The least a removed tool leaves of the last body, as a fraction of its mass.
TOOL_REMOVAL_FLOOR = 0.1
#: A joint's drive torque τ_j (module docstring): its effort limit, at most EFFORT_CAP × the robot's largest torque
#: along the reference; without one, UNSTATED_DRIVE × its own.
EFFORT_CAP = 10.0
UNSTATED_DRIVE = 2.0
#: The acceleration a joint's effort gives its rotor inertia at the armature range's top [rad/s² or m/s²].
ROTOR_ACCELERATION = 100.0


@dataclass(frozen=True)
class Perturbation:
    """What one draw gave (per joint: nv entries).

    Attributes:
        mass_factors: Each moving body's mass factor f_m (njoints − 1).
        tool_mass: The tool added (> 0) or removed (< 0) at the last body [kg].
        armature: Rotor inertia added at each joint [kg·m² or kg].
        damping: Viscous damping added at each joint [N·m·s/rad or N·s/m].
        friction: Dry friction (Karnopp) added at each joint [N·m or N].
        dissipation: The factor on each joint's described damping and friction.
    """

    mass_factors: np.ndarray
    tool_mass: float
    armature: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    dissipation: np.ndarray


def drive_torque(model: RobotModel, reference_torque: np.ndarray) -> np.ndarray:
    """D_j per joint (module docstring): the effort limit, at most ``EFFORT_CAP`` × the largest of
    ``reference_torque`` (each joint's largest torque along the reference), and that where none is stated
    [N·m or N]."""
    effort = model.effort_limits
    cap = EFFORT_CAP * float(np.max(reference_torque))
    return np.where(np.isfinite(effort) & (effort > 0), np.minimum(effort, cap), cap)


def used_torque(model: RobotModel, reference_torque: np.ndarray, samples: int = 64) -> np.ndarray:
    """U_j per joint (module docstring): the gravity torque's range over ``samples`` configurations within the
    joint limits (seeded), or ``reference_torque`` where that is more, at most the effort limit [N·m or N]."""
    rng = np.random.default_rng(0)
    gravity = np.array([model.gravity(model.random_configuration(rng)) for _ in range(samples)])
    used = np.maximum(np.ptp(gravity, axis=0), np.asarray(reference_torque, dtype=float))
    effort = model.effort_limits
    return np.where(np.isfinite(effort) & (effort > 0), np.minimum(used, effort), used)


def perturb(model: RobotModel, section: Any, seed: int, reference_torque: np.ndarray, peak_velocity: np.ndarray, *,
            tool: bool = True) -> tuple[RobotModel, Perturbation]:
    """A copy of ``model`` drawn around it (module docstring), and what was drawn. ``section``: the config's
    ``[perturbation]``; ``reference_torque`` and ``peak_velocity``: each joint's largest torque [N·m or N] and
    velocity along the reference; ``tool``: whether a tool may be drawn (serial chains: a branched tree has no
    one last link)."""
    rng = np.random.default_rng(seed)
    pin_model = model.model.copy()
    bodies = pin_model.njoints - 1
    mass_factors = rng.uniform(1 - section.mass, 1 + section.mass, bodies)
    com_draws = rng.uniform(-1.0, 1.0, (bodies, 3))
    moment_draws = rng.uniform(1 - section.inertia, 1 + section.inertia, (bodies, 3))
    tool_draw = rng.uniform(-1.0, 1.0)
    armature_draws, damping_draws, friction_draws = rng.uniform(0.0, 1.0, (3, model.nv))
    dissipation = rng.uniform(1.0 - section.dissipation, 1.0 + section.dissipation, model.nv)
    for body in range(1, pin_model.njoints):
        inertia = pin_model.inertias[body]
        mass = inertia.mass
        if mass <= 0:
            continue
        factor = mass_factors[body - 1]
        rotational = np.asarray(inertia.inertia)
        moments, axes = np.linalg.eigh(0.5 * (rotational + rotational.T))
        gyration = np.sqrt(max(float(np.trace(rotational)), 0.0) / (2.0 * mass))
        lever = inertia.lever + section.com * gyration * com_draws[body - 1]
        spread = 0.5 * (np.sum(moments) - 2.0 * moments)  # σ_i = ½ (I_j + I_k − I_i)
        if np.all(spread >= 0):
            spread = factor * spread * moment_draws[body - 1]
            scaled = np.sum(spread) - spread  # I_i = σ_j + σ_k
        else:  # the description breaks the triangle inequality: no second moments to draw
            scaled = factor * moments
        pin_model.inertias[body] = pin.Inertia(mass * factor, lever, axes @ np.diag(scaled) @ axes.T)
    drawn = RobotModel(pin_model, model.source)
    tool_mass = float(tool_draw * section.tool_mass * model.total_mass) if tool else 0.0
    if tool_mass != 0.0:
        last = drawn._last_body
        inertia = pin_model.inertias[last]
        if tool_mass > 0:
            pin_model.inertias[last] = inertia + pin.Inertia(tool_mass, inertia.lever.copy(), np.zeros((3, 3)))
        else:
            keep = max(1.0 + tool_mass / inertia.mass, TOOL_REMOVAL_FLOOR) if inertia.mass > 0 else 1.0
            tool_mass = -(1.0 - keep) * inertia.mass
            pin_model.inertias[last] = pin.Inertia(inertia.mass * keep, inertia.lever.copy(), inertia.inertia * keep)
    armature = section.armature * armature_draws * drive_torque(model, reference_torque) / ROTOR_ACCELERATION
    used = used_torque(model, reference_torque)
    damping = section.damping * damping_draws * used / np.asarray(peak_velocity, dtype=float)
    pin_model.armature[:] = pin_model.armature + armature
    return drawn, Perturbation(mass_factors, tool_mass, armature, damping, section.friction * friction_draws * used,
                               dissipation)
