"""Computed-torque control with a Chebyshev ONN and a TOSM observer, on any robot.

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

from .blocks import Blocks
from .config import Config, load_config
from .control_loop import ControlLoop
from .controllers import CONTROLLERS, ReferencePoint
from .exceptions import ConfigError, FrameworkError, InputError, ModelError, SimulationDiverged
from .model import RobotModel
from .observers import OBSERVERS
from .plants import PLANTS
from .scenario import Scenario
from .simulation import Simulation, SimulationLog, run_scenario, simulate, simulate_scenarios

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
    "run_scenario",
    "simulate",
    "simulate_scenarios",
]
__version__ = "0.1.0"
