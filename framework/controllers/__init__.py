"""Tracking controllers: computed torque, computed torque plus the ONN, and CTC minus the observer's ẑ.

``CONTROLLERS`` names them for configs, studies and the command line; each class builds itself from a
scenario (``from_config``).
"""

from .computed_torque import ComputedTorqueController
from .controller import Controller, ReferencePoint
from .observer_compensated import ObserverCompensatedController
from .onn_compensated import OnnCompensatedController

#: The controllers by the names the command line, configs and studies use.
CONTROLLERS: dict[str, type[Controller]] = {
    "ctc": ComputedTorqueController,
    "proposed": OnnCompensatedController,
    "ctc-z": ObserverCompensatedController,
}

__all__ = [
    "CONTROLLERS",
    "ComputedTorqueController",
    "Controller",
    "ObserverCompensatedController",
    "OnnCompensatedController",
    "ReferencePoint",
]
