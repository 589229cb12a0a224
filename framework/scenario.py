"""A scenario: one robot, one config, and the blocks of a run built from them.

``Scenario.from_config(config)`` loads the robot; ``scenario.run("proposed",
"tosm")`` builds the plant, observer and controller named and hands them to
:func:`framework.simulation.simulate`. The plant gets the true model and
the uncertainty; the observer and controller get only the nominal model.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import Config, per_joint
from .controllers import ComputedTorqueController, Controller, OnnCompensatedController
from .exceptions import ConfigError, ModelError
from .model import RobotModel
from .observers import FiniteDifferenceObserver, Observer, SosmObserver, TosmObserver, TrueVelocity
from .onn import BASES, ChebyshevBasis, OrthogonalNeuralNetwork
from .plant import Plant
from .simulation import SimulationLog, simulate
from .trajectories import Sinusoid, Trajectory
from .uncertainty import PositionQuadraticFriction, Uncertainty, VelocitySineDisturbance

CONTROLLERS = ("ctc", "proposed")
OBSERVERS = ("tosm", "sosm", "fd", "true")


def tosm_gains_from_bound(bound: float) -> tuple[float, float, float]:
    """Levant's balanced non-recursive gains for a bound L [rad/s³] (NOTES, last section)."""
    return 2.0 * bound ** (1 / 3), 2.12 * bound ** (2 / 3), 1.1 * bound


def sosm_gains_from_bound(bound: float) -> tuple[float, float]:
    """Davila-Fridman-Levant super-twisting gains k1 = 1.5 √L, k2 = 1.1 L (NOTES item 3)."""
    return 1.5 * math.sqrt(bound), 1.1 * bound


def load_robot(config: Config) -> RobotModel:
    """The robot a config names, its URDF path taken relative to the config file."""
    section = config.robot
    base = config.path.parent if config.path else Path.cwd()
    if (section.urdf is None) == (section.example_robot_data is None):
        raise ConfigError("give exactly one of 'urdf' and 'example_robot_data'", file=config.path, key="robot")
    if section.urdf is not None:
        dirs = tuple(base / d for d in section.package_dirs)
        return RobotModel.from_urdf(base / section.urdf, dirs)
    raise ModelError("example-robot-data models are not supported yet")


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
    def from_config(cls, config: Config) -> "Scenario":
        """Load the robot; the nominal model is an exact copy of the true one."""
        model = load_robot(config)
        return cls(config, model, model.copy())

    # -- per-joint values -----------------------------------------------------
    def per_joint(self, value, key: str) -> np.ndarray:
        """A scalar or per-joint config value as an array of nv entries."""
        return np.array(per_joint(value, self.true_model.nv, key, self.config.path))

    # -- blocks -------------------------------------------------------------
    def uncertainty(self) -> Uncertainty:
        """The forces only the plant knows."""
        section, model = self.config.uncertainty, self.true_model
        terms = []
        friction = self.per_joint(section.position_friction, "uncertainty.position_friction")
        if np.any(friction != 0):
            if model.nq != model.nv:
                raise ConfigError("position_friction needs every joint's configuration to be its angle "
                                  "(no continuous joints)", file=self.config.path, key="uncertainty.position_friction")
            terms.append(PositionQuadraticFriction(friction, np.arange(model.nv)))
        amplitude = self.per_joint(section.velocity_sine_amplitude, "uncertainty.velocity_sine_amplitude")
        if np.any(amplitude != 0):
            frequency = self.per_joint(section.velocity_sine_frequency, "uncertainty.velocity_sine_frequency")
            terms.append(VelocitySineDisturbance(amplitude, frequency))
        return Uncertainty(terms, model.nv)

    def trajectory(self) -> Trajectory:
        """The reference motion."""
        section = self.config.trajectory
        if section.kind != "sinusoid":
            raise ConfigError(f'unknown trajectory kind "{section.kind}"; valid kinds are ["sinusoid"]',
                              file=self.config.path, key="trajectory.kind")
        values = {}
        for name in ("amplitude", "angular_frequency", "phase", "offset"):
            value = getattr(section, name)
            if value is None:
                raise ConfigError("missing", file=self.config.path, key=f"trajectory.{name}")
            values[name] = self.per_joint(value, f"trajectory.{name}")
        return Sinusoid(**values)

    def observer(self, name: str, plant: Plant) -> Observer:
        """The observer called ``name`` (one of OBSERVERS), on the nominal model."""
        section, model = self.config.observers, self.nominal_model
        if name == "tosm":
            gains = (section.tosm.k1, section.tosm.k2, section.tosm.k3)
            derived = tosm_gains_from_bound(self._bound()) if None in gains else gains
            k = [self.per_joint(g if g is not None else d, f"observers.tosm.k{i + 1}")
                 for i, (g, d) in enumerate(zip(gains, derived))]
            return TosmObserver(model, *k, discretisation=section.tosm.discretisation)
        if name == "sosm":
            gains = (section.sosm.k1, section.sosm.k2)
            derived = sosm_gains_from_bound(self._bound()) if None in gains else gains
            k = [self.per_joint(g if g is not None else d, f"observers.sosm.k{i + 1}")
                 for i, (g, d) in enumerate(zip(gains, derived))]
            return SosmObserver(model, *k, discretisation=section.sosm.discretisation)
        if name == "fd":
            return FiniteDifferenceObserver(model, section.finite_difference.cutoff_frequency)
        if name == "true":
            return TrueVelocity(plant)
        raise ConfigError(f'unknown observer "{name}"; valid observers are {list(OBSERVERS)}')

    def _bound(self) -> float:
        bound = self.config.observers.uncertainty_bound
        if bound is None:
            raise ConfigError("observer gains not given and no uncertainty_bound to derive them from",
                              file=self.config.path, key="observers.uncertainty_bound")
        return bound

    def controller(self, name: str) -> Controller:
        """The controller called ``name`` (one of CONTROLLERS), on the nominal model."""
        section, model = self.config.controller, self.nominal_model
        ctc = ComputedTorqueController(model, self.per_joint(section.kp, "controller.kp"),
                                       self.per_joint(section.kd, "controller.kd"))
        if name == "ctc":
            return ctc
        if name == "proposed":
            return OnnCompensatedController(ctc, self.network(), self.per_joint(
                self.config.onn.sliding_gain, "onn.sliding_gain"))
        raise ConfigError(f'unknown controller "{name}"; valid controllers are {list(CONTROLLERS)}')

    def network(self) -> OrthogonalNeuralNetwork:
        """The ONN over all joints' (e, ė), inputs interleaved as in eq. (16)."""
        onn, nv = self.config.onn, self.nominal_model.nv
        if onn.basis not in BASES:
            raise ConfigError(f'basis "{onn.basis}" is not one of {list(BASES)}', file=self.config.path,
                              key="onn.basis")
        half_ranges = np.tile([onn.error_range, onn.error_rate_range], nv)
        basis = ChebyshevBasis(onn.basis, 2 * nv, onn.order)
        return OrthogonalNeuralNetwork(basis, -half_ranges, half_ranges, nv, onn.learning_rate)

    # -- running -----------------------------------------------------------
    def run(self, controller: str, observer: str, progress: Callable[[int], None] | None = None) -> SimulationLog:
        """Simulate the named controller fed by the named observer."""
        sim, init = self.config.simulation, self.config.initial_state
        model = self.true_model
        plant = Plant(model, self.uncertainty())
        trajectory = self.trajectory()
        start = trajectory.sample(np.array([0.0])).position[0]
        start = start + self.per_joint(init.position_error, "initial_state.position_error")
        log = simulate(
            plant,
            self.observer(observer, plant),
            self.controller(controller),
            trajectory,
            duration=sim.duration,
            control_period=sim.control_period,
            plant_step=sim.plant_step,
            initial_position=model.configuration(start),
            initial_velocity=self.per_joint(init.velocity, "initial_state.velocity"),
            observer_velocity=self.per_joint(init.observer_velocity, "initial_state.observer_velocity"),
            progress=progress,
        )
        log.meta.update(controller=controller, observer=observer, robot=self.config.name)
        return log
