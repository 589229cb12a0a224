"""Computed-torque control with a Chebyshev ONN and a TOSM observer, on any robot.

The blocks, one per file: :mod:`~framework.model` (Pinocchio behind one
interface), :mod:`~framework.plant`, :mod:`~framework.sensor`,
:mod:`~framework.observers`, :mod:`~framework.onn`,
:mod:`~framework.controllers`, :mod:`~framework.trajectories` and the loop
that wires them, :mod:`~framework.simulation`; the same loop with its
arithmetic compiled, bit for bit, :mod:`~framework.compiled_loop`.
"""

from .config import Config, load_config
from .exceptions import ConfigError, FrameworkError, InputError, ModelError, SimulationDiverged
from .model import RobotModel
from .scenario import CONTROLLERS, OBSERVERS, Scenario
from .simulation import ENGINES, SimulationLog, simulate

__all__ = [
    "CONTROLLERS",
    "Config",
    "ConfigError",
    "ENGINES",
    "FrameworkError",
    "InputError",
    "ModelError",
    "OBSERVERS",
    "RobotModel",
    "Scenario",
    "SimulationDiverged",
    "SimulationLog",
    "load_config",
    "simulate",
]
__version__ = "0.1.0"
