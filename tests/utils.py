"""Shared test helpers: packed states for a model, and user-written (Python) blocks."""

from __future__ import annotations

import numpy as np

from framework.engine import write_joints
from framework.layout import State
from framework.model import RobotModel


def state_for(model: RobotModel, size: int = 1) -> State:
    """A zero state of ``size`` scenarios with ``model``'s joint layout and neutral configuration."""
    state = State(size, model.nq, model.nv)
    for n in range(size):
        write_joints(state, n, model)
    return state


def max_abs(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
