"""Tracking controllers: computed torque, computed torque plus the ONN, and CTC minus the observer's ẑ.

Each controller registers itself (framework/registry.py) in its own module, and this package imports every
module it holds: ``CONTROLLERS`` (the registry) then names them all for configs, studies and the command line,
a new file included. Each class builds itself from a scenario (``from_config``).
"""

import importlib
import pkgutil

from ..registry import CONTROLLERS
from .computed_torque import ComputedTorqueController
from .controller import Controller, ParameterEstimates, ReferencePoint
from .observer_compensated import ObserverCompensatedController
from .onn_compensated import OnnCompensatedController

for _module in pkgutil.iter_modules(__path__):  # every controller's file, so that each registers itself
    importlib.import_module(f"{__name__}.{_module.name}")

__all__ = [
    "CONTROLLERS",
    "ComputedTorqueController",
    "Controller",
    "ObserverCompensatedController",
    "OnnCompensatedController",
    "ParameterEstimates",
    "ReferencePoint",
]
