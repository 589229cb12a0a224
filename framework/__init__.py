"""Computed-torque control with a Chebyshev ONN and a TOSM observer, on any robot.

The blocks, one per file, as parameter classes that state their equations:
:mod:`~framework.model` (Pinocchio behind one interface),
:mod:`~framework.plant`, :mod:`~framework.sensor`,
:mod:`~framework.observers`, :mod:`~framework.onn`,
:mod:`~framework.controllers`, :mod:`~framework.trajectories`; their
arithmetic, once, in :mod:`~framework.kernels`; and the loop that wires
them, for one scenario or a batch, :mod:`~framework.simulation`.
"""

from .config import Config, load_config
from .control_loop import ControlLoop
from .controllers import ReferencePoint
from .engine import Run
from .exceptions import ConfigError, FrameworkError, InputError, ModelError, SimulationDiverged
from .model import RobotModel
from .scenario import CONTROLLERS, OBSERVERS, Scenario
from .simulation import SimulationLog, simulate, simulate_batch

__all__ = [
    "CONTROLLERS",
    "OBSERVERS",
    "Config",
    "ControlLoop",
    "ConfigError",
    "FrameworkError",
    "InputError",
    "ModelError",
    "ReferencePoint",
    "RobotModel",
    "Run",
    "Scenario",
    "SimulationDiverged",
    "SimulationLog",
    "load_config",
    "simulate",
    "simulate_batch",
]
__version__ = "0.1.0"
