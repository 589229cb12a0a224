"""The controller side of a tick, for any plant: observer + controller + saturation, at the control rate.

``ControlLoop`` is what a simulator, a hardware driver or a user's own loop
calls once per control period with the measured joint positions; it returns
the torque to apply until the next call::

    from framework import ControlLoop

    loop = ControlLoop.from_config("robots/panda.toml", controller="proposed", observer="tosm")
    loop.reset(q0)                       # measured configuration at t = 0 (optional velocity guess)
    while running:
        tau = loop.step(q_measured)      # the reference at k · control_period from the config
        ...                              # apply tau until the next call, one control period later
    loop.estimate                        # the observer's (position, velocity, uncertainty)

It keeps the order of framework/simulation.py's tick and runs the same
kernels: at call k ≥ 1 the observer steps from the previous sample and the
torque held since (one ABA per internal step on the controller's model,
none for the model-free observers), takes the new sample, and the
controller forms its torque (one RNEA), saturated at the torque limits. The
framework's own plant driven by a ControlLoop gives the simulator's numbers
bit for bit (tests/test_control_loop.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .config import Config, load_config
from .controllers import Controller, ReferencePoint
from .dynamics import Dynamics
from .engine import network_arrays, uses_kernel, write_joints
from .exceptions import InputError
from .kernels import controllers as controller_kernels
from .kernels import observers as observer_kernels
from .kernels import tick as tick_kernels
from .kernels.jit import entry_point
from .layout import GF, LEVANT, SF, TOSM, State
from .model import RobotModel
from .observers import Estimate, Observer, TrueVelocity
from .trajectories import Trajectory

FLOAT = np.dtype(float)

#: The reference is sampled this many control periods at a time.
REFERENCE_BLOCK = 4096


class ControlLoop:
    """Observer, controller and torque saturation of one robot, stepped once per control period.

    Args:
        model: The controller's model (the observer's, for the model-based observers).
        observer: A built-in observer (not the true-velocity one: a real plant has no such output).
        controller: A built-in controller.
        control_period: The period of the calls to :meth:`step` [s].
        trajectory: The reference motion, sampled at t = k · control_period (None: every call gives one).
        torque_limit: Per-joint actuator limit [N·m or N]; None for none.
    """

    def __init__(self, model: RobotModel, observer: Observer, controller: Controller, *, control_period: float,
                 trajectory: Trajectory | None = None, torque_limit: np.ndarray | None = None):
        if isinstance(observer, TrueVelocity):
            raise InputError("the true-velocity observer reads a simulated plant's state: a ControlLoop takes "
                             "positions only (use tosm, sosm, levant or fd)")
        if not (uses_kernel(observer) and uses_kernel(controller)):
            raise InputError("a ControlLoop runs the built-in observers and controllers; a block written in "
                             "Python runs in framework.simulation.simulate")
        if not control_period > 0:
            raise InputError(f"the control period must be > 0 s, got {control_period}")
        self.model, self.observer, self.controller = model, observer, controller
        self.control_period = float(control_period)
        self.trajectory = trajectory
        self.joint_names: tuple[str, ...] = model.dof_names
        self._limit = np.inf if torque_limit is None else np.asarray(torque_limit, dtype=float)
        self.state = state = State(1, model.nq, model.nv)
        self._write_blocks()
        weights, psi, table, indices = network_arrays([controller], model.nv)
        self._network = (indices, table, psi, weights)  # in the kernels' order
        S, G = state.arrays
        dynamics = Dynamics([model])
        self._sliding_mode = TOSM <= state.I[GF.OBSERVER, 0] <= LEVANT
        zero = np.zeros(model.nv)
        self._observer_aba = (dynamics.forward(state.C[SF.Y], state.T[SF.X2], state.T[SF.TAU_NET])
                              if self._sliding_mode and getattr(observer, "uses_model", False) else lambda: zero)
        self._rnea = dynamics.inverse(state.C[SF.Y], state.T[SF.X2], state.T[SF.ACMD])
        self._row = np.zeros((1, 3, model.nq))
        self._observe = entry_point(observer_kernels.sliding_mode_step, S, G, zero)
        self._front = entry_point(controller_kernels.front, S, G, self._row, 0, *self._network)
        self._torque = entry_point(controller_kernels.torque, S, G, zero)
        self._early_observer_steps = range(observer.substeps - 1 if self._sliding_mode else 0)
        # The fast path's bindings (step), its measurement checked to be a contiguous float array first: a
        # compiled entry point checks no type.
        take = entry_point(tick_kernels.take_sample, S, G, zero, zero, np.zeros((1, 3, model.nq)), 0, *self._network)
        self._fast = (S, G, self._observer_aba, take, self._rnea, self._torque, state.T[SF.TAU, 0], self._network)
        self._q_shape = (model.nq,)
        self._ticks = -1  # reset() has not been called

    @classmethod
    def from_config(cls, config: str | Path | Config, controller: str = "proposed",
                    observer: str = "tosm") -> ControlLoop:
        """The controller side a robot config describes, on the URDF as given.

        The controller's model is the config's robot as its URDF states it (no
        synthetic mass mismatch or payload: those describe a simulated plant);
        the gains, the network, the torque limits and the reference are the
        config's, the observer's gains derived as for a simulation where the
        config leaves them out.
        """
        from .scenario import Scenario, load_robot

        if observer == "true":
            raise InputError("the true-velocity observer reads a simulated plant's state: a ControlLoop takes "
                             "positions only (use tosm, sosm, levant or fd)")
        if not isinstance(config, Config):
            config = load_config(config)
        model = load_robot(config)
        scenario = Scenario(config, model, model)
        sim = config.simulation
        return cls(model, scenario.observer(observer, None), scenario.controller(controller),  # type: ignore[arg-type]
                   control_period=sim.control_period, trajectory=scenario.trajectory,
                   torque_limit=scenario.torque_limit())

    @property
    def estimate(self) -> Estimate:
        """The observer's current estimate: configuration, velocity [rad/s or m/s], uncertainty ẑ [rad/s²]."""
        C, T = self.state.C, self.state.T
        return Estimate(C[SF.X1, 0].copy(), T[SF.X2, 0].copy(), T[SF.Z, 0].copy())

    @property
    def torque(self) -> np.ndarray:
        """The last torque :meth:`step` returned [N·m or N]."""
        return self.state.T[SF.TAU, 0].copy()

    @property
    def saturated_ticks(self) -> np.ndarray:
        """Per joint, how many calls since :meth:`reset` saturated the torque."""
        return self.state.J[GF.SATURATED, 0].copy()

    def reset(self, position: Sequence[float] | np.ndarray, velocity: Sequence[float] | np.ndarray | None = None
              ) -> None:
        """Start from the measured configuration at t = 0 and a velocity guess (zero if None)."""
        q = self._checked(position, self.model.nq, "position")
        v = np.zeros(self.model.nv) if velocity is None else self._checked(velocity, self.model.nv, "velocity")
        state = self.state
        self.controller.reset()
        self._write_blocks()
        network = getattr(self.controller, "network", None)
        if network is not None:
            self._network[3][0] = network.weights  # zeros after the controller's reset
        state.C[SF.Y, 0] = state.C[SF.X1, 0] = state.C[SF.SAMPLE, 0] = q
        state.T[SF.X2, 0] = v
        self._ticks = 0
        self._block_start = -REFERENCE_BLOCK

    def _write_blocks(self) -> None:
        """A zero state with the joint layout, the blocks' parameters and the torque limit written."""
        state = self.state
        state.S[:], state.G[:] = 0.0, 0
        state.I[GF.ALIVE] = 1
        write_joints(state, 0, self.model)
        state.P[SF.CONTROL_PERIOD, 0] = self.control_period
        self.observer.write(state, 0, self.control_period)
        self.controller.write(state, 0, self.control_period)
        state.T[SF.LIMIT, 0] = self._limit

    def step(self, position: Sequence[float] | np.ndarray, t: float | None = None, *,
             reference: ReferencePoint | None = None) -> np.ndarray:
        """The torque for the measured configuration ``position`` (nq) [N·m or N], to apply until the next call.

        Args:
            position: The measured configuration, one control period after the last call (the first call
                after :meth:`reset` takes the configuration given there again, at t = 0).
            t: Time since reset [s] at which to sample the config's reference (default: k · control_period
                at the k-th call).
            reference: An explicit reference point (q_d, q̇_d, q̈_d) instead of the config's.
        """
        k = self._ticks
        block = self._block_start
        if (t is None and reference is None and k > 0 and block <= k < block + REFERENCE_BLOCK
                and type(position) is np.ndarray and position.shape == self._q_shape
                and position.dtype is FLOAT and position.flags.c_contiguous):
            # The usual call: the config's reference at k · control_period, an array measurement.
            S, G, aba, take, rnea, torque, tau, network = self._fast
            for _ in self._early_observer_steps:
                self._observe(S, G, aba())
            bad = take(S, G, aba(), position, self._block, k - block, *network)
            if bad < 0:
                torque(S, G, rnea())
                self._ticks = k + 1
                return tau.copy()
        return self._step_checked(position, t, reference)

    def _step_checked(self, position: Sequence[float] | np.ndarray, t: float | None,
                      reference: ReferencePoint | None) -> np.ndarray:
        """:meth:`step` with every input checked (a first call, an explicit time or reference, a list)."""
        if self._ticks < 0:
            raise InputError("call reset(q0) before the first step")
        S, G = self.state.arrays
        q = self._checked(position, self.model.nq, "position")
        R, k = self._reference(t, reference)
        if self._ticks == 0:  # the sample at t = 0: the observer starts on it
            bad = self._take_first(q, R, k)
        else:
            for _ in self._early_observer_steps:
                self._observe(S, G, self._observer_aba())
            bad = tick_kernels.take_sample(S, G, self._observer_aba(), q, R, k, *self._network)
        if bad >= 0:
            names = self.model.configuration_names
            raise InputError(f"measured position of joint '{names[bad]}' is {q[bad]}: expected a finite number")
        self._torque(S, G, self._rnea())
        self._ticks += 1
        return S[SF.TAU, 0, :self.model.nv].copy()

    def _take_first(self, q: np.ndarray, R: np.ndarray, k: int) -> int:
        bad = np.nonzero(~np.isfinite(q))[0]
        if len(bad):
            return int(bad[0])
        C = self.state.C
        C[SF.Y, 0] = C[SF.X1, 0] = C[SF.SAMPLE, 0] = q
        self._front(*self.state.arrays, R, k, *self._network)
        return -1

    def _reference(self, t: float | None, reference: ReferencePoint | None) -> tuple[np.ndarray, int]:
        """The reference rows and the row to read, for this call."""
        nv = self.model.nv
        if reference is not None:
            row = self._row
            row[0, 0] = self._checked(reference.position, self.model.nq, "reference position")
            row[0, 1, :nv] = self._checked(reference.velocity, nv, "reference velocity")
            row[0, 2, :nv] = self._checked(reference.acceleration, nv, "reference acceleration")
            return row, 0
        if self.trajectory is None:
            raise InputError("this ControlLoop has no trajectory: pass reference=ReferencePoint(...)")
        k = self._ticks
        if t is not None and abs(t - k * self.control_period) > 1e-9 * max(1.0, abs(t)):
            sample = self.trajectory.sample(np.array([float(t)]))
            row = self._row
            row[0, 0] = self.model.configuration(sample.position[0])
            row[0, 1, :nv], row[0, 2, :nv] = sample.velocity[0], sample.acceleration[0]
            return row, 0
        if not self._block_start <= k < self._block_start + REFERENCE_BLOCK:
            self._block_start = k
            times = (k + np.arange(REFERENCE_BLOCK)) * self.control_period
            sample = self.trajectory.sample(times)
            self._block = np.zeros((REFERENCE_BLOCK, 3, self.model.nq))
            self._block[:, 0] = self.model.configurations(sample.position)
            self._block[:, 1, :nv], self._block[:, 2, :nv] = sample.velocity, sample.acceleration
        return self._block, k - self._block_start

    def _checked(self, values: Sequence[float] | np.ndarray, size: int, what: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (size,):
            raise InputError(f"{what}: expected {size} values ({', '.join(self._names(size))}), got shape "
                             f"{array.shape}")
        bad = np.nonzero(~np.isfinite(array))[0]
        if len(bad):
            raise InputError(f"{what} of joint '{self._names(size)[bad[0]]}' is {array[bad[0]]}: expected a "
                             f"finite number")
        return array

    def _names(self, size: int) -> tuple[str, ...]:
        return self.model.configuration_names if size == self.model.nq else self.model.dof_names

