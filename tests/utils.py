"""Shared test helpers: packed states for a model, and user-written (Python) blocks."""

from __future__ import annotations

import numpy as np

from framework.joints import write_joints
from framework.layout import State
from framework.model import RobotModel


def state_for(model: RobotModel, size: int = 1) -> State:
    """A zero state of ``size`` scenarios with ``model``'s joint layout and neutral configuration."""
    state = State(size, model.nq, model.nv)
    for n in range(size):
        write_joints(state.params, n, model)
    return state


def max_abs(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


#: One link spinning about the vertical axis: no gravity torque; inertia about the axis 0.2 kg·m².
SPINNER = """<?xml version="1.0"?>
<robot name="spinner">
  <link name="base"/>
  <joint name="spin" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="10" velocity="100"/></joint>
  <link name="arm"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"/></inertial></link>
</robot>
"""


def run_one(model: RobotModel, observer, controller, trajectory, *, duration: float, control_period: float,
            plant_step: float, initial_position, initial_velocity, observer_velocity, uncertainty=None, sensor=None,
            torque_limit=None, plant=None):
    """One closed loop of the given blocks on ``model``'s plant (framework.simulation.simulate, N = 1)."""
    from framework.blocks import Blocks
    from framework.sensor import PositionSensor
    from framework.simulation import simulate
    from framework.uncertainty import Uncertainty

    blocks = Blocks(model, uncertainty or Uncertainty([], model.nv), observer, controller,
                    sensor or PositionSensor(model), np.asarray(initial_position, float),
                    np.asarray(initial_velocity, float), np.asarray(observer_velocity, float), torque_limit)
    return simulate([blocks], trajectory, duration=duration, control_period=control_period, plant_step=plant_step,
                    plant=plant)[0]


def with_drives(model: RobotModel, rng: np.random.Generator) -> RobotModel:
    """A copy with random armature, damping and friction."""
    pm = model.model.copy()
    pm.armature[:] = rng.uniform(0.0, 0.5, model.nv)
    pm.damping[:] = rng.uniform(0.0, 2.0, model.nv)
    pm.friction[:] = rng.uniform(0.0, 1.0, model.nv)
    return RobotModel(pm, model.source)
