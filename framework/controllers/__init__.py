"""Tracking controllers: computed torque, and computed torque plus the ONN."""

from .computed_torque import ComputedTorqueController
from .controller import Controller, ReferencePoint
from .onn_compensated import OnnCompensatedController

__all__ = ["ComputedTorqueController", "Controller", "OnnCompensatedController", "ReferencePoint"]
