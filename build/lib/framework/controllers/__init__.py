"""Tracking controllers: computed torque, and computed torque plus the ONN."""

from .computed_torque import ComputedTorqueController
from .controller import Controller, ReferencePoint
from .observer_compensated import ObserverCompensatedController
from .onn_compensated import OnnCompensatedController

__all__ = [
    "ComputedTorqueController",
    "Controller",
    "ObserverCompensatedController",
    "OnnCompensatedController",
    "ReferencePoint",
]
