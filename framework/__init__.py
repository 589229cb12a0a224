"""Computed-torque control with a Chebyshev ONN and a TOSM observer, on any robot.

The public API (:mod:`~framework.api`): ``robot_config`` (a config from a robot's name, a URDF or MJCF
path, or a config file), ``run`` (one closed loop) and ``tracking_metrics`` / ``velocity_metrics``; a
:class:`ControlLoop` puts the controller side on a plant of one's own, a :class:`Simulation` runs a batch.

The blocks, one per file, as parameter classes that state their equations:
:mod:`~framework.model` (Pinocchio behind one interface),
:mod:`~framework.sensor`, :mod:`~framework.uncertainty`,
:mod:`~framework.observers`, :mod:`~framework.onn`,
:mod:`~framework.controllers`, :mod:`~framework.trajectories`; their
arithmetic, once, in :mod:`~framework.kernels`; the controller side of a
tick, :mod:`~framework.control_loop`; the plant side,
:mod:`~framework.plants`; and the loop that wires them, for one scenario or
a batch, :mod:`~framework.simulation`.
"""

from .api import robot_config, run, tracking_metrics, velocity_metrics
from .blocks import Blocks
from .config import Config, load_config
from .control_loop import ControlLoop
from .controllers import CONTROLLERS, ReferencePoint
from .exceptions import ConfigError, FrameworkError, InputError, ModelError, SimulationDiverged
from .model import RobotModel
from .observers import OBSERVERS
from .plants import PLANTS
from .scenario import Scenario
from .simulation import Simulation, SimulationLog

__all__ = [
    "CONTROLLERS",
    "OBSERVERS",
    "PLANTS",
    "Blocks",
    "Config",
    "ConfigError",
    "ControlLoop",
    "FrameworkError",
    "InputError",
    "ModelError",
    "ReferencePoint",
    "RobotModel",
    "Scenario",
    "Simulation",
    "SimulationDiverged",
    "SimulationLog",
    "load_config",
    "robot_config",
    "run",
    "tracking_metrics",
    "velocity_metrics",
]
__version__ = "0.1.0"
