"""The framework's own plant: the true model plus its uncertainty, RK4 on the kernels, and the sensor."""

from __future__ import annotations

import numpy as np

from ..dynamics import Dynamics
from ..engine import joint_layout, write_joints
from ..exceptions import DIVERGENCE_BOUND
from ..kernels import plant as plant_kernels
from ..kernels.jit import entry_point
from ..layout import GF, SF, State
from ..log import check_finite
from ..plant import Plant
from ..sensor import PositionSensor
from ..simulation import substeps_per_tick
from .plant import PlantBackend, Sampler


class PinocchioPlant(PlantBackend):
    """The simulated robot of framework/plant.py as a backend: ``substeps`` RK4 steps per control period.

    Args:
        plant: The true model and the uncertainty terms.
        control_period: The length of one :meth:`step` [s].
        plant_step: The RK4 step [s]; must divide ``control_period``.
        sensor: The position sensor (ideal if None).
    """

    def __init__(self, plant: Plant, *, control_period: float, plant_step: float,
                 sensor: PositionSensor | None = None):
        self.plant, self.model = plant, plant.model
        self.sensor = sensor or PositionSensor(plant.model)
        self.control_period, self.plant_step = float(control_period), float(plant_step)
        self.substeps = substeps_per_tick(control_period, plant_step)
        self.joint_names = plant.model.dof_names
        joint_layout(plant.model)  # refuses joints the kernels cannot integrate
        self.state = State(1, plant.model.nq, plant.model.nv)
        self.sampler = Sampler(self.sensor, plant.model)
        S, G = self.state.arrays
        self._aba = Dynamics([plant.model]).forward(self.state.C[SF.QS], self.state.T[SF.VS], self.state.T[SF.TE])
        a = self._aba()
        self._stage = entry_point(plant_kernels.rk4_stage, S, G, a, 0, 0.0)
        self._last = entry_point(plant_kernels.rk4_last_stage, S, G, a, 0.0)
        self._begin = entry_point(plant_kernels.rk4_begin, S, G, 0.0)

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> None:
        state = self.state
        state.S[:], state.G[:] = 0.0, 0
        state.I[GF.ALIVE] = 1
        write_joints(state, 0, self.model)
        self.plant.write(state, 0)
        self.sampler.reset()
        state.P[SF.PLANT_STEP, 0], state.P[SF.CONTROL_PERIOD, 0] = self.plant_step, self.control_period
        state.C[SF.Q, 0], state.T[SF.V, 0] = position, velocity
        self._time = 0.0

    def step(self, torque: np.ndarray) -> None:
        S, G = self.state.arrays
        self.state.T[SF.TAU, 0] = torque
        t, h = self._time, self.plant_step
        self._begin(S, G, t)
        for _ in range(self.substeps):
            self._stage(S, G, self._aba(), 0, t + 0.5 * h)
            self._stage(S, G, self._aba(), 1, t + 0.5 * h)
            self._stage(S, G, self._aba(), 2, t + h)
            t = t + h
            self._last(S, G, self._aba(), t)
        self._time = t
        q, v = self.state.C[SF.Q, 0], self.state.T[SF.V, 0]
        if not (np.all(np.abs(q) < DIVERGENCE_BOUND) and np.all(np.abs(v) < DIVERGENCE_BOUND)):
            check_finite(t, q, v, self.model.dof_names, self.model.configuration_names)

    def measure(self) -> np.ndarray:
        return self.sampler.sample(self.state.C[SF.Q, 0], self.control_period)

    @property
    def position(self) -> np.ndarray:
        return self.state.C[SF.Q, 0].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.state.T[SF.V, 0].copy()

    @property
    def time(self) -> float:
        return self._time

