"""The blocks of one scenario's closed loop, and its initial state: what ``Scenario.build`` returns.

A closed loop is a plant (the true model and the forces only it feels), a
position sensor, an observer and a controller. framework/simulation.py runs
N of them in lockstep: the controller side (observer + controller) as one
:class:`~framework.control_loop.ControlLoop`, the plant as one backend
(framework/plants/), the sensor between them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .controllers import Controller
from .model import RobotModel
from .observers import Observer
from .sensor import PositionSensor
from .uncertainty import Uncertainty


@dataclass(frozen=True)
class Blocks:
    """One scenario's closed loop: its blocks and initial state. Read-only: a run keeps what evolves in its
    own state (framework/layout.py), so one Blocks serves every run of its scenario.

    Attributes:
        plant_model: The true model the plant integrates (what the controller knows may differ).
        uncertainty: Forces the plant feels and the controller's model does not know.
        observer: Velocity observer.
        controller: Tracking controller.
        sensor: Position sensor.
        initial_position: Plant configuration at t = 0 (nq).
        initial_velocity: Plant velocity at t = 0 [rad/s or m/s] (nv).
        observer_velocity: The observer's initial velocity estimate (nv); x̂1(0) is the first sample.
        torque_limit: Per-joint actuator limit [N·m or N], or None for none.
    """

    plant_model: RobotModel
    uncertainty: Uncertainty
    observer: Observer
    controller: Controller
    sensor: PositionSensor
    initial_position: np.ndarray
    initial_velocity: np.ndarray
    observer_velocity: np.ndarray
    torque_limit: np.ndarray | None = None
