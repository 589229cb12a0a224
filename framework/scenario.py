"""A scenario: one robot config, its models and its reference, and the blocks of a run built from them.

``Scenario.from_config(config)`` loads the robot and builds the plant's true
model and the controller's nominal model; ``scenario.build("proposed",
"tosm")`` asks each block's class to build itself from the config
(``from_config``: the registries ``OBSERVERS`` and ``CONTROLLERS``, and
``PositionSensor``, ``Uncertainty``) and returns the :class:`Blocks` of one
closed loop; ``framework.simulation.run_scenario(scenario, ...)`` runs them on
the plant the config names. The plant gets the true model and the uncertainty;
the observer and controller get only the nominal model.

The numbers the blocks derive from the robot where the config leaves them
out (the torque scale, the observer's bounds, the reference's peak velocity)
follow the rules of framework/defaults.py and are computed once per scenario.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import defaults
from .blocks import Blocks
from .config import Config, PerturbationSection, PlantSection, check_for_robot, per_joint, plant_of
from .controllers import CONTROLLERS, Controller
from .controllers.dissipation import DissipationCompensation, JointEnvelope, compensation
from .descriptions import described
from .exceptions import ConfigError
from .model import RobotModel
from .observers import OBSERVERS, Observer
from .perturbation import Perturbation, perturb
from .sensor import PositionSensor
from .trajectories import QuinticViaPoints, Sinusoid, Trajectory, read_csv_trajectory
from .uncertainty import Uncertainty


def load_robot(config: Config) -> RobotModel:
    """The robot a config names (its one description, framework/descriptions.py), a file taken relative to the
    config file."""
    kind, value = described(config)
    return kind.load(value, config)


def check_names(names: Any, valid: Any, what: str) -> None:
    """A ConfigError naming the first of ``names`` that is not one of ``valid``, and the valid ones."""
    for name in names:
        if name not in valid:
            raise ConfigError(f'unknown {what} "{name}"; valid {what}s are {list(valid)}')


@dataclass
class Scenario:
    """One robot config, its models and its reference.

    Attributes:
        config: The checked config.
        true_model: What the plant integrates.
        nominal_model: What the observer and the controller know.
        perturbation: What ``[perturbation]`` drew for the plant (framework/perturbation.py), or None.
    """

    config: Config
    true_model: RobotModel
    nominal_model: RobotModel
    perturbation: Perturbation | None = None
    payload: float = 0.0  # [kg] at the last link, in the plant only
    mass_mismatch: float = 0.0  # δ: the controller's masses and inertias × U(1 − δ, 1 + δ)
    _built: dict[tuple[str, str], Blocks] = dataclasses.field(default_factory=dict, init=False, repr=False,
                                                             compare=False)  # build()'s, by (controller, observer)

    @classmethod
    def from_config(cls, config: Config) -> Scenario:
        """Load the robot and build the true (plant) and nominal (controller) models.

        The plant's model is the URDF's plus the payload and the armature of
        ``[uncertainty]``; the controller's is the URDF's with every body's
        mass and inertia scaled by a factor drawn uniformly in [1 − δ, 1 + δ]
        with the config's seed.
        """
        model = load_robot(config)
        check_for_robot(config, model.nv)
        section = config.uncertainty
        own_plant = plant_of(config).model is not None
        if own_plant:
            # A plant model of its own: the synthetic uncertainty describes the framework's plant, so only
            # what the config states explicitly is kept (its None defaults become zero).
            zeros: dict[str, Any] = {f.name: 0.0 for f in dataclasses.fields(section)
                                     if getattr(section, f.name) is None and f.name != "payload_offset"}
            section = dataclasses.replace(section, **zeros)
            config = dataclasses.replace(config, uncertainty=section)
        payload = section.payload_mass
        if payload is None:
            # "The last link" of a branched tree (a humanoid torso with two hands) is one finger
            # among many: the default payload applies to serial chains only.
            payload = defaults.PAYLOAD_FRACTION * model.total_mass if model.is_serial_chain else 0.0
        offset = model.last_body_com if section.payload_offset is None else np.array(section.payload_offset)
        true_model = model.with_payload(payload, offset) if payload > 0 else model.copy()
        perturbation = None
        if config.perturbation != PerturbationSection():
            if own_plant:
                raise ConfigError("perturbs the robot's own model; a plant model of its own ([plant] model, or "
                                  "MuJoCo on an MJCF robot's file) is used as it is (--plant pinocchio runs the "
                                  "framework's plant)", file=config.path, key="perturbation")
            seed = config.simulation.seed if config.perturbation.seed is None else config.perturbation.seed
            described = Scenario(config, model, model)  # the description's torques and speeds, before the draw
            true_model, perturbation = perturb(true_model, config.perturbation, seed, described.torque_scale,
                                               described.peak_velocity, tool=model.is_serial_chain)
        delta = defaults.MASS_MISMATCH if section.mass_mismatch is None else section.mass_mismatch
        rng = np.random.default_rng(config.simulation.seed)
        factors = rng.uniform(1 - delta, 1 + delta, model.model.njoints - 1)
        nominal = model.with_scaled_inertias(factors) if delta > 0 else model.copy()
        if config.robot.overlay is not None:  # what identification found, in the controller's model only
            from .identification.overlay import apply_overlay, read_overlay

            base = config.path.parent if config.path else Path.cwd()
            nominal = apply_overlay(nominal, read_overlay(base / config.robot.overlay))
        armature = np.array(per_joint(section.armature, model.nv, "uncertainty.armature", config.path))
        true_model.model.armature[:] = true_model.model.armature + armature  # the plant's rotors, not the model's
        return cls(config, true_model, nominal, perturbation, float(payload), float(delta))

    def per_joint(self, value: Any, key: str) -> np.ndarray:
        """A scalar or per-joint config value (or a derived array) as an array of nv entries."""
        if isinstance(value, np.ndarray):
            return np.broadcast_to(value, (self.true_model.nv,)).astype(float)
        return np.array(per_joint(value, self.true_model.nv, key, self.config.path))

    # -- the reference ----------------------------------------------------------------------
    @cached_property
    def trajectory(self) -> Trajectory:
        """The reference motion, checked against the URDF's position limits."""
        trajectory = self._build_trajectory()
        self._check_within_limits(trajectory)
        return trajectory

    def _check_within_limits(self, trajectory: Trajectory) -> None:
        model, sim = self.true_model, self.config.simulation
        times = np.linspace(0.0, sim.duration, max(2, min(20001, int(sim.duration / sim.control_period) + 1)))
        theta = trajectory.sample(times).position
        lower, upper = model.position_limits
        q = model.configurations(theta)
        # A URDF joint without limits reads as lower = upper (0, 0): nothing to check there.
        limited = lower < upper
        outside = limited & ((q < lower - 1e-9) | (q > upper + 1e-9))
        if outside.any():
            k, i = np.argwhere(outside)[0]
            raise ConfigError(
                f"the reference leaves the limits of joint '{model.configuration_names[i]}' at t = {times[k]:.4g} s "
                f"(q = {q[k, i]:.6g}, limits [{lower[i]:.6g}, {upper[i]:.6g}])",
                file=self.config.path, key="trajectory")

    def _build_trajectory(self) -> Trajectory:
        section, path = self.config.trajectory, self.config.path
        if section.kind == "auto":
            return defaults.reference_motion(self.true_model)
        if section.kind == "csv":
            if section.file is None:
                raise ConfigError('missing (needed by kind = "csv")', file=path, key="trajectory.file")
            base = path.parent if path else Path.cwd()
            return read_csv_trajectory(base / section.file, self.true_model.dof_names)
        if section.kind == "sinusoid":
            values: dict[str, Any] = {}
            for name in ("amplitude", "angular_frequency", "phase", "offset"):
                value = getattr(section, name)
                if value is None:
                    raise ConfigError("missing (needed by kind = \"sinusoid\")", file=path, key=f"trajectory.{name}")
                values[name] = self.per_joint(value, f"trajectory.{name}")
            return Sinusoid(**values, ramp_time=section.ramp_time)
        if section.via_points is None:  # quintic (config.py checks the kind)
            raise ConfigError("missing (needed by kind = \"quintic\")", file=path, key="trajectory.via_points")
        points = [self.per_joint(tuple(p), f"trajectory.via_points[{i}]") for i, p in enumerate(section.via_points)]
        return QuinticViaPoints(np.array(points), section.segment_time)

    # -- what the blocks derive from the robot (framework/defaults.py) -------------------------
    @cached_property
    def torque_scale(self) -> np.ndarray:
        """Each joint's largest inverse-dynamics torque along the reference [N·m or N] (defaults.torque_scale)."""
        return defaults.torque_scale(self.nominal_model, self.trajectory, self.config.simulation.duration)

    @cached_property
    def peak_velocity(self) -> np.ndarray:
        """max_t |q̇_d| per joint along the reference, at least 0.05 [rad/s or m/s]."""
        return defaults.peak_velocity(self.trajectory, self.config.simulation.duration)

    @cached_property
    def envelope(self) -> JointEnvelope:
        """What bounds each joint's compensation of the described dissipation (controllers/dissipation.py): the
        controller's model's least effective inertia along the reference, the reference's peak velocity and
        acceleration, its room to the position limits, the velocity limits."""
        return defaults.joint_envelope(self.nominal_model, self.trajectory, self.config.simulation.duration)

    @cached_property
    def uncertainty(self) -> Uncertainty:
        """The forces only the plant knows (Uncertainty.from_config)."""
        return Uncertainty.from_config(self)

    @cached_property
    def uncertainty_bound(self) -> np.ndarray:
        """L per joint [rad/s³]: the config's ``observers.uncertainty_bound``, or derived along the reference."""
        bound = self.config.observers.uncertainty_bound
        if bound is not None:
            return np.full(self.nominal_model.nv, bound)
        return defaults.uncertainty_bound(self.true_model, self.nominal_model, self.uncertainty,
                                          self.trajectory, self.config.simulation.duration,
                                          compensation=self.compensation)

    @cached_property
    def compensation(self) -> DissipationCompensation:
        """The controllers' compensation of the described damping and friction (controllers/dissipation.py)."""
        section = self.config.controller
        model = self.nominal_model.model
        return compensation(model.damping, model.friction, self.per_joint(section.kp, "controller.kp"),
                            self.per_joint(section.kd, "controller.kd"), self.envelope, section.dissipation_gain,
                            self.config.simulation.control_period)

    @cached_property
    def motion_bound(self) -> np.ndarray:
        """Levant's L, a bound on |q⃛| per joint [rad/s³ or m/s³] (defaults.motion_bound)."""
        init, section = self.config.initial_state, self.config.controller
        return defaults.motion_bound(
            self.trajectory, self.config.simulation.duration, self.per_joint(section.kp, "controller.kp"),
            self.per_joint(section.kd, "controller.kd"),
            self.per_joint(init.position_error, "initial_state.position_error"),
            self.per_joint(init.velocity, "initial_state.velocity"), self.uncertainty_bound)

    # -- the blocks -------------------------------------------------------------------------
    def observer(self, name: str) -> Observer:
        """The observer called ``name`` (one of OBSERVERS), built from the config."""
        check_names([name], OBSERVERS, "observer")
        return OBSERVERS[name].from_config(self)

    def controller(self, name: str) -> Controller:
        """The controller called ``name`` (one of CONTROLLERS), built from the config."""
        check_names([name], CONTROLLERS, "controller")
        return CONTROLLERS[name].from_config(self)

    def sensor(self) -> PositionSensor:
        """The position sensor of ``[sensor]``."""
        return PositionSensor.from_config(self)

    def torque_limit(self) -> np.ndarray | None:
        """The description's effort limits (joints without one: none) if the torque is saturated at them:
        where ``controller.torque_limits`` says so, or, unset, where the limits carry the reference (its largest
        torque on every joint within them), as a real drive saturates. A description whose limits are below
        what its own reference needs (an underwater arm's, say) is run unsaturated then, and says so
        (:meth:`notes`)."""
        setting = self.config.controller.torque_limits
        limits = self.true_model.effort_limits
        stated = (limits > 0) & np.isfinite(limits)
        if setting is False or (setting is None and not self.limits_carry_reference):
            return None
        return np.where(stated, limits, np.inf)

    @cached_property
    def limits_carry_reference(self) -> bool:
        """Whether every stated effort limit is above the largest torque its joint needs along the reference."""
        limits = self.true_model.effort_limits
        stated = (limits > 0) & np.isfinite(limits)
        return bool(np.all(self.torque_scale[stated] <= limits[stated]))

    def uncertainty_summary(self) -> str:
        """What the plant has that the controller's model does not, in a line (a run's header)."""
        parts = []
        if self.payload > 0:
            parts.append(f"a payload of {self.payload:.3g} kg at the last link")
        parts += self.uncertainty.labels
        armature = np.asarray(self.true_model.model.armature) - np.asarray(self.nominal_model.model.armature)
        if np.any(np.abs(armature) > 0):
            parts.append(f"rotor inertia up to {np.max(armature):.3g} kg·m²")
        if self.mass_mismatch > 0:
            parts.append(f"masses and inertias that the controller's model has off by up to ±{self.mass_mismatch:.0%}")
        if self.perturbation is not None:
            parts.append("link inertias, a tool and drive terms drawn around the description ([perturbation])")
        model = self.nominal_model.model
        stated = np.any(np.asarray(model.damping) != 0) or np.any(np.asarray(model.friction) != 0)
        share = self.per_joint(self.config.uncertainty.described_dissipation, "uncertainty.described_dissipation")
        if stated and self.plant.model is None and np.any(share != 1.0):
            parts.append(f"the description's damping and friction × {', '.join(f'{x:g}' for x in np.unique(share))}")
        if not parts:
            return "the plant is the description as it is"
        return "the plant has " + ", ".join(parts) + " (--as-described: none)"

    def notes(self) -> list[str]:
        """What a user of this scenario should know that no error says."""
        notes = list(self.nominal_model.source.notes)
        if self.config.robot.overlay is not None:
            notes.append(f"{self.config.name}: the controller's model takes the bodies and drive terms of the model "
                         f"overlay {self.config.robot.overlay}")
        if self.config.controller.torque_limits is None and not self.limits_carry_reference:
            limits = self.true_model.effort_limits
            j = int(np.argmax(np.where((limits > 0) & np.isfinite(limits), self.torque_scale / limits, 0.0)))
            notes.append(f"{self.config.name}: the effort limit of joint '{self.true_model.dof_names[j]}' "
                         f"({limits[j]:.4g}) is below the {self.torque_scale[j]:.4g} its reference needs: the torque "
                         "is not saturated (controller.torque_limits = true saturates it anyway)")
        return notes

    @property
    def plant(self) -> PlantSection:
        """``[plant]``, its model file (if any) made absolute: relative paths in a config are the config's."""
        section = plant_of(self.config)
        if section.model is None:
            return section
        base = self.config.path.parent if self.config.path else Path.cwd()
        return dataclasses.replace(section, model=str((base / section.model).resolve()))

    def build(self, controller: str, observer: str) -> Blocks:
        """The named controller and observer (CONTROLLERS, OBSERVERS) with this scenario's plant, sensor and
        initial state: one closed loop for framework/simulation.py, built at the first call and the same
        (read-only) object at every later one."""
        if (controller, observer) not in self._built:
            self._built[controller, observer] = self._build(controller, observer)
        return self._built[controller, observer]

    def _build(self, controller: str, observer: str) -> Blocks:
        init = self.config.initial_state
        start = self.trajectory.sample(np.array([0.0])).position[0]
        start = start + self.per_joint(init.position_error, "initial_state.position_error")
        return Blocks(self.true_model, self.uncertainty, self.observer(observer), self.controller(controller),
                      self.sensor(), self.true_model.configuration(start),
                      self.per_joint(init.velocity, "initial_state.velocity"),
                      self.per_joint(init.observer_velocity, "initial_state.observer_velocity"), self.torque_limit())
