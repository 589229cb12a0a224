"""A scenario: one robot, one config, and the blocks of a run built from them.

``Scenario.from_config(config)`` loads the robot; ``scenario.run("proposed",
"tosm")`` builds the plant, observer and controller named and hands them to
:func:`framework.simulation.simulate`. The plant gets the true model and
the uncertainty; the observer and controller get only the nominal model.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import defaults
from .config import Config, per_joint
from .controllers import (
    ComputedTorqueController,
    Controller,
    ObserverCompensatedController,
    OnnCompensatedController,
)
from .controllers.onn_compensated import OUTPUTS
from .engine import Run
from .exceptions import ConfigError
from .model import RobotModel
from .observers import (
    FiniteDifferenceObserver,
    LevantDifferentiator,
    Observer,
    SosmObserver,
    TosmObserver,
    TrueVelocity,
)
from .observers.adaptation import GainAdaptation, balanced_gains
from .observers.sliding_mode import SlidingModeObserver
from .onn import BASES, ChebyshevBasis, OrthogonalNeuralNetwork, PerJointNetworks
from .plant import Plant
from .plants.mujoco import MujocoPlant
from .robots import load_example_robot
from .sensor import PositionSensor
from .simulation import SimulationLog, simulate_batch
from .trajectories import QuinticViaPoints, Sinusoid, Trajectory, read_csv_trajectory
from .uncertainty import (
    DryFriction,
    LoadDisturbance,
    PositionQuadraticFriction,
    Uncertainty,
    UncertaintyTerm,
    VelocitySineDisturbance,
    ViscousCoulombFriction,
)

CONTROLLERS = ("ctc", "proposed", "ctc-z")
OBSERVERS = ("tosm", "sosm", "levant", "fd", "true")
STRUCTURES = ("single", "per-joint")
TRAJECTORY_KINDS = ("auto", "sinusoid", "quintic", "csv")
PLANT_ENGINES = ("pinocchio", "mujoco")

#: Levant's bound L = LEVANT_SAFETY × (max |q⃛_d| + |e⃛(0)|) + the bound on |φ̇| (Scenario.motion_bound).
LEVANT_SAFETY = 3.0


#: Levant's balanced non-recursive gains for a bound L [rad/s³] (docs/paper.md), for the TOSM observer.
tosm_gains_from_bound = balanced_gains


def sosm_gains_from_bound(bound: Any) -> tuple[Any, Any]:
    """Davila-Fridman-Levant super-twisting gains k1 = 1.5 √L, k2 = 1.1 L (docs/paper.md)."""
    return 1.5 * np.sqrt(bound), 1.1 * bound


def load_robot(config: Config) -> RobotModel:
    """The robot a config names, its URDF path taken relative to the config file."""
    section = config.robot
    base = config.path.parent if config.path else Path.cwd()
    if (section.urdf is None) == (section.example_robot_data is None):
        raise ConfigError("give exactly one of 'urdf' and 'example_robot_data'", file=config.path, key="robot")
    if section.urdf is not None:
        dirs = tuple(base / d for d in section.package_dirs)
        return RobotModel.from_urdf(base / section.urdf, dirs, section.locked_joints)
    assert section.example_robot_data is not None  # exactly one of the two, checked above
    return load_example_robot(section.example_robot_data, section.locked_joints)


#: Default uncertainty, as fractions of each joint's torque scale (defaults.torque_scale).
DEFAULT_FRICTION_FRACTION = 0.05  # Coulomb F_c, and viscous b at the peak reference velocity
DEFAULT_LOAD_FRACTION = 0.05  # load disturbance amplitude
DEFAULT_PAYLOAD_FRACTION = 0.05  # payload mass / robot mass
DEFAULT_MASS_MISMATCH = 0.1  # δ


@dataclass
class Scenario:
    """Everything one run needs.

    Attributes:
        config: The checked config.
        true_model: What the plant integrates.
        nominal_model: What the observer and the controller know.
    """

    config: Config
    true_model: RobotModel
    nominal_model: RobotModel

    @classmethod
    def from_config(cls, config: Config) -> Scenario:
        """Load the robot and build the true (plant) and nominal (controller) models.

        The plant's model is the URDF's plus the payload; the controller's is
        the URDF's with every body's mass and inertia scaled by a factor drawn
        uniformly in [1 − δ, 1 + δ] with the config's seed.
        """
        model = load_robot(config)
        section = config.uncertainty
        if config.plant.model is not None:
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
            payload = DEFAULT_PAYLOAD_FRACTION * model.total_mass if model.is_serial_chain else 0.0
        offset = model.last_body_com if section.payload_offset is None else np.array(section.payload_offset)
        true_model = model.with_payload(payload, offset) if payload > 0 else model.copy()
        delta = DEFAULT_MASS_MISMATCH if section.mass_mismatch is None else section.mass_mismatch
        if not 0 <= delta < 1:
            raise ConfigError(f"must be in [0, 1), got {delta}", file=config.path, key="uncertainty.mass_mismatch")
        rng = np.random.default_rng(config.simulation.seed)
        factors = rng.uniform(1 - delta, 1 + delta, model.model.njoints - 1)
        nominal = model.with_scaled_inertias(factors) if delta > 0 else model.copy()
        armature = np.array(per_joint(section.armature, model.nv, "uncertainty.armature", config.path))
        if np.any(armature < 0):
            raise ConfigError("must be ≥ 0", file=config.path, key="uncertainty.armature")
        true_model.model.armature[:] = true_model.model.armature + armature  # the plant's rotors, not the model's
        return cls(config, true_model, nominal)

    # -- per-joint values -----------------------------------------------------
    def per_joint(self, value: Any, key: str) -> np.ndarray:
        """A scalar or per-joint config value (or a derived array) as an array of nv entries."""
        if isinstance(value, np.ndarray):
            return np.broadcast_to(value, (self.true_model.nv,)).astype(float)
        return np.array(per_joint(value, self.true_model.nv, key, self.config.path))

    # -- blocks -------------------------------------------------------------
    @cached_property
    def uncertainty(self) -> Uncertainty:
        """The forces only the plant knows (terms left as None get the robot-scaled defaults)."""
        section, model = self.config.uncertainty, self.true_model
        terms: list[UncertaintyTerm] = []
        friction = self.per_joint(section.position_friction, "uncertainty.position_friction")
        if np.any(friction != 0):
            if model.nq != model.nv:
                raise ConfigError("position_friction needs every joint's configuration to be its angle "
                                  "(no continuous joints)", file=self.config.path, key="uncertainty.position_friction")
            terms.append(PositionQuadraticFriction(friction))
        amplitude = self.per_joint(section.velocity_sine_amplitude, "uncertainty.velocity_sine_amplitude")
        if np.any(amplitude != 0):
            frequency = self.per_joint(section.velocity_sine_frequency, "uncertainty.velocity_sine_frequency")
            terms.append(VelocitySineDisturbance(amplitude, frequency))
        viscous = self._given_or_default(section.viscous_friction, "uncertainty.viscous_friction",
                                         lambda: DEFAULT_FRICTION_FRACTION * self._torque_scale / self._peak_velocity)
        coulomb = self._given_or_default(section.coulomb_friction, "uncertainty.coulomb_friction",
                                         lambda: DEFAULT_FRICTION_FRACTION * self._torque_scale)
        # What the URDF's <dynamics damping friction> states acts in the plant (the controller knows it too:
        # ComputedTorqueController adds it to RNEA); the config's damping is what the URDF does not state.
        viscous = viscous + np.asarray(model.model.damping, dtype=float)
        viscous = viscous + self.per_joint(section.damping, "uncertainty.damping")
        coulomb = coulomb + np.asarray(model.model.friction, dtype=float)
        if np.any(viscous != 0) or np.any(coulomb != 0):
            terms.append(ViscousCoulombFriction(viscous, coulomb, section.coulomb_smoothing))
        load = self._given_or_default(section.load_disturbance, "uncertainty.load_disturbance",
                                      lambda: DEFAULT_LOAD_FRACTION * self._torque_scale)
        if np.any(load != 0):
            phase = np.linspace(0, np.pi, model.nv, endpoint=False)
            terms.append(LoadDisturbance(load, section.load_disturbance_frequency, phase))
        dry = self.per_joint(section.dry_friction, "uncertainty.dry_friction")
        if np.any(dry < 0) or np.any(viscous < 0):
            raise ConfigError("friction coefficients must be ≥ 0", file=self.config.path, key="uncertainty")
        if np.any(dry != 0):
            terms.append(DryFriction(dry, section.stiction_band))
        return Uncertainty(terms, model.nv)

    def _given_or_default(self, value: Any, key: str, default: Callable[[], np.ndarray]) -> np.ndarray:
        return self.per_joint(value, key) if value is not None else default()

    @cached_property
    def _torque_scale(self) -> np.ndarray:
        return defaults.torque_scale(self.nominal_model, self.trajectory, self.config.simulation.duration)

    @cached_property
    def _peak_velocity(self) -> np.ndarray:
        """max_t |q̇_d| per joint along the reference, at least 0.05 [rad/s or m/s]."""
        times = np.linspace(0, self.config.simulation.duration, 500)
        return np.maximum(np.max(np.abs(self.trajectory.sample(times).velocity), axis=0), 0.05)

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
        if section.kind == "quintic":
            if section.via_points is None:
                raise ConfigError("missing (needed by kind = \"quintic\")", file=path, key="trajectory.via_points")
            points = [self.per_joint(tuple(p), f"trajectory.via_points[{i}]") for i, p in enumerate(section.via_points)]
            return QuinticViaPoints(np.array(points), section.segment_time)
        raise ConfigError(f'unknown trajectory kind "{section.kind}"; valid kinds are {list(TRAJECTORY_KINDS)}',
                          file=path, key="trajectory.kind")

    def observer(self, name: str, plant: Plant) -> Observer:
        """The observer called ``name`` (one of OBSERVERS), on the nominal model."""
        section, model = self.config.observers, self.nominal_model
        observer: SlidingModeObserver
        if name == "tosm":
            given: tuple[Any, ...] = (section.tosm.k1, section.tosm.k2, section.tosm.k3)
            derived = None in given
            k = self._gains(given, tosm_gains_from_bound, "tosm")
            observer = TosmObserver(model, k[0], k[1], k[2], discretisation=section.tosm.discretisation,
                                    substeps=section.tosm.substeps)
        elif name == "sosm":
            given = (section.sosm.k1, section.sosm.k2)
            derived = None in given
            k = self._gains(given, sosm_gains_from_bound, "sosm")
            observer = SosmObserver(model, k[0], k[1], discretisation=section.sosm.discretisation,
                                    substeps=section.sosm.substeps)
        elif name == "levant":
            derived = True  # its gains always come from the motion bound
            k1, k2, k3 = tosm_gains_from_bound(self.motion_bound)
            observer = LevantDifferentiator(model, k1, k2, k3, discretisation=section.tosm.discretisation)
        elif name == "fd":
            return FiniteDifferenceObserver(model, section.finite_difference.cutoff_frequency)
        elif name == "true":
            return TrueVelocity(plant)
        else:
            raise ConfigError(f'unknown observer "{name}"; valid observers are {list(OBSERVERS)}')
        if section.adaptive_gains and derived and section.uncertainty_bound is None:
            bound = self.motion_bound if name == "levant" else self.uncertainty_bound
            twin = self.motion_bound if name == "tosm" and section.model_free_twin else None
            observer.adaptation = GainAdaptation(bound, self.sensor().accuracy, twin)
        return observer

    def _gains(self, given: tuple, rule: Callable[..., tuple], observer: str) -> list[np.ndarray]:
        """Each gain as given in the config, or from ``rule(L)`` where the config leaves it out."""
        derived = rule(self.uncertainty_bound) if None in given else given
        return [self.per_joint(g if g is not None else d, f"observers.{observer}.k{i + 1}")
                for i, (g, d) in enumerate(zip(given, derived))]

    @cached_property
    def motion_bound(self) -> np.ndarray:
        """L per joint for Levant's differentiator, a bound on |q⃛| [rad/s³ or m/s³].

        q = q_d − e, so |q⃛| ≤ |q⃛_d| + |e⃛|. Along the reference, max |q⃛_d| comes from finite differences of
        q̈_d. The error's third derivative is largest at the start, where the initial errors e(0), ė(0)
        meet the controller's gains: with ë = −K_v ė − K_e e, e⃛(0) = (K_v² − K_e) ė(0) + K_v K_e e(0). Once
        the error has settled, the uncertainty's rate φ̇ is what is left (:attr:`uncertainty_bound`). So
        L = ``LEVANT_SAFETY`` (max |q⃛_d| + |e⃛(0)|) + the bound on |φ̇|, and the largest over the joints for
        every joint: the arm's inertial coupling carries one joint's transient into the others' q⃛ as soon as
        the velocity estimates are off.
        """
        times = np.linspace(0.0, self.config.simulation.duration, 4001)
        reference = self.trajectory.sample(times)
        jerk = np.max(np.abs(np.diff(reference.acceleration, axis=0) / np.diff(times)[:, None]), axis=0)
        init, section = self.config.initial_state, self.config.controller
        kp, kd = self.per_joint(section.kp, "controller.kp"), self.per_joint(section.kd, "controller.kd")
        error = -self.per_joint(init.position_error, "initial_state.position_error")
        error_rate = reference.velocity[0] - self.per_joint(init.velocity, "initial_state.velocity")
        transient = np.abs((kd * kd - kp) * error_rate + kd * kp * error)
        bound = LEVANT_SAFETY * (jerk + transient) + self.uncertainty_bound
        return np.full_like(bound, np.max(bound))

    @cached_property
    def uncertainty_bound(self) -> np.ndarray:
        """L per joint [rad/s³]: the config's, or derived along the reference (defaults.py)."""
        bound = self.config.observers.uncertainty_bound
        if bound is not None:
            return np.full(self.nominal_model.nv, bound)
        return defaults.uncertainty_bound(self.true_model, self.nominal_model, self.uncertainty,
                                          self.trajectory, self.config.simulation.duration)

    def controller(self, name: str) -> Controller:
        """The controller called ``name`` (one of CONTROLLERS), on the nominal model."""
        section, model = self.config.controller, self.nominal_model
        ctc = ComputedTorqueController(model, self.per_joint(section.kp, "controller.kp"),
                                       self.per_joint(section.kd, "controller.kd"))
        if name == "ctc":
            return ctc
        if name == "ctc-z":
            return ObserverCompensatedController(ctc)
        if name == "proposed":
            if self.config.onn.output not in OUTPUTS:
                raise ConfigError(f'output "{self.config.onn.output}" is not one of {list(OUTPUTS)}',
                                  file=self.config.path, key="onn.output")
            return OnnCompensatedController(ctc, self.network(), self.per_joint(
                self.config.onn.sliding_gain, "onn.sliding_gain"), output=self.config.onn.output,
                reference_velocity_input=self.config.onn.reference_velocity_input)
        raise ConfigError(f'unknown controller "{name}"; valid controllers are {list(CONTROLLERS)}')

    def network(self) -> OrthogonalNeuralNetwork | PerJointNetworks:
        """The ONN: one over all joints' (e, ė) (eq. 16) or one per joint over (e_j, ė_j)."""
        onn, nv, path = self.config.onn, self.nominal_model.nv, self.config.path
        if onn.basis not in BASES:
            raise ConfigError(f'basis "{onn.basis}" is not one of {list(BASES)}', file=path, key="onn.basis")
        columns = [np.full(nv, onn.error_range), np.full(nv, onn.error_rate_range)]
        if onn.reference_velocity_input:
            columns.append(self._peak_velocity)
        per_joint = len(columns)
        half_ranges = np.column_stack(columns).ravel()  # interleaved by joint, as the controller builds x
        if onn.structure == "single":
            basis = ChebyshevBasis(onn.basis, per_joint * nv, onn.order)
            return OrthogonalNeuralNetwork(basis, -half_ranges, half_ranges, nv, onn.learning_rate, onn.leakage)
        if onn.structure == "per-joint":
            return PerJointNetworks(ChebyshevBasis(onn.basis, per_joint, onn.order), -half_ranges, half_ranges,
                                    nv, onn.learning_rate, onn.leakage)
        raise ConfigError(f'structure "{onn.structure}" is not one of {list(STRUCTURES)}', file=path,
                          key="onn.structure")

    def sensor(self) -> PositionSensor:
        """The position sensor: the config's resolution, noise, delay and faults."""
        section, model = self.config.sensor, self.true_model
        resolution = np.zeros(model.nv)
        prismatic = np.array([kind == "prismatic" for kind in model.dof_kinds])
        if section.counts_per_revolution is not None:
            resolution[~prismatic] = 2 * np.pi / section.counts_per_revolution
        if section.linear_resolution is not None:
            resolution[prismatic] = section.linear_resolution
        if section.delay < 0:
            raise ConfigError(f"must be a whole number of samples ≥ 0, got {section.delay}",
                              file=self.config.path, key="sensor.delay")
        noise = self.per_joint(section.noise, "sensor.noise")
        if np.any(noise < 0):
            raise ConfigError("must be ≥ 0", file=self.config.path, key="sensor.noise")
        return PositionSensor(model, section.stuck_start, section.stuck_duration, section.spike_time,
                              self.per_joint(section.spike, "sensor.spike"), resolution, noise,
                              section.delay, self.config.simulation.seed)

    def torque_limit(self) -> np.ndarray | None:
        """The URDF's effort limits if ``controller.torque_limits`` is on (joints without one: none)."""
        if not self.config.controller.torque_limits:
            return None
        limits = self.true_model.effort_limits
        return np.where((limits > 0) & np.isfinite(limits), limits, np.inf)

    def plant_engine(self) -> str:
        """``[plant] engine``, checked."""
        engine = self.config.plant.engine
        if engine not in PLANT_ENGINES:
            raise ConfigError(f'plant engine "{engine}" is not one of {list(PLANT_ENGINES)}', file=self.config.path,
                              key="plant.engine")
        return engine

    def mujoco_plant(self, sensor: PositionSensor | None = None) -> MujocoPlant:
        """The MuJoCo plant the config describes: its ``[plant] model``, or the robot's own URDF with the true
        model's inertias and the synthetic uncertainty (framework/plants/mujoco.py)."""
        from .plants.mujoco import MujocoPlant, parse_joint_map

        section, sim = self.config.plant, self.config.simulation
        joint_map = parse_joint_map(",".join(section.joint_map))
        options = dict(control_period=sim.control_period, joint_map=joint_map, sensor=sensor,
                       integrator=section.integrator)
        if section.model is not None:
            base = self.config.path.parent if self.config.path else Path.cwd()
            return MujocoPlant.from_file(base / section.model, self.nominal_model, timestep=section.timestep,
                                         uncertainty=self.uncertainty, **options)
        return MujocoPlant.from_robot(self.true_model, self.nominal_model, uncertainty=self.uncertainty,
                                      timestep=section.timestep or sim.plant_step, **options)

    def _run_on_mujoco(self, controller: str, observer: str, progress: Callable[[int], None] | None,
                       monitor: Callable[[float, np.ndarray, np.ndarray], None] | None,
                       interruptible: bool) -> SimulationLog:
        from .control_loop import ControlLoop
        from .simulation import simulate_on

        if observer == "true":
            raise ConfigError("the true-velocity observer reads the framework's own plant; on MuJoCo use tosm, "
                              "sosm, levant or fd", file=self.config.path, key="plant.engine")
        run = self.build(controller, observer)
        plant = self.mujoco_plant(run.sensor)
        loop = ControlLoop(self.nominal_model, run.observer, run.controller,
                           control_period=self.config.simulation.control_period, trajectory=self.trajectory,
                           torque_limit=run.torque_limit)
        log = simulate_on(plant, loop, duration=self.config.simulation.duration,
                          initial_position=run.initial_position, initial_velocity=run.initial_velocity,
                          observer_velocity=run.observer_velocity, progress=progress, monitor=monitor,
                          interruptible=interruptible)
        if plant.notes:
            log.meta["notes"] = plant.notes
        return log

    # -- running -----------------------------------------------------------
    def build(self, controller: str, observer: str) -> Run:
        """The named controller and observer (CONTROLLERS, OBSERVERS) with this scenario's plant, sensor and
        initial state, ready for :func:`framework.simulation.simulate_batch`."""
        init = self.config.initial_state
        model = self.true_model
        plant = Plant(model, self.uncertainty)
        start = self.trajectory.sample(np.array([0.0])).position[0]
        start = start + self.per_joint(init.position_error, "initial_state.position_error")
        return Run(plant, self.observer(observer, plant), self.controller(controller), self.sensor(),
                   model.configuration(start), self.per_joint(init.velocity, "initial_state.velocity"),
                   self.per_joint(init.observer_velocity, "initial_state.observer_velocity"), self.torque_limit())

    def run(self, controller: str, observer: str, progress: Callable[[int], None] | None = None,
            monitor: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
            interruptible: bool = False) -> SimulationLog:
        """Simulate the named controller fed by the named observer (``monitor``, ``interruptible``: see
        ``simulate_batch``), on the config's plant (``[plant] engine``)."""
        sim = self.config.simulation
        if self.plant_engine() == "mujoco":
            log = self._run_on_mujoco(controller, observer, progress, monitor, interruptible)
            log.meta.update(controller=controller, observer=observer, robot=self.config.name)
            return log
        log = simulate_batch([self.build(controller, observer)], self.trajectory, duration=sim.duration,
                             control_period=sim.control_period, plant_step=sim.plant_step, progress=progress,
                             monitor=monitor, interruptible=interruptible)[0]
        log.meta.update(controller=controller, observer=observer, robot=self.config.name)
        return log
