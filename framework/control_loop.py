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

A ControlLoop is N wide: framework/simulation.py runs a batch of scenarios
as one ControlLoop (``of_blocks``), each step taking one row of measurements
per scenario; a single run and a user's own loop are N = 1. At call k ≥ 1 the
observer steps from the previous sample and the torque held since (one ABA
per internal step on the controller's model, none for the model-free
observers), takes the new sample, and the controller forms its torque (one
RNEA), saturated at the torque limits. An observer or a controller written in
Python (N = 1) takes its slot in the same order.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .blocks import Blocks
from .config import Config, load_config
from .controllers import Controller, ReferencePoint
from .dynamics import Dynamics
from .exceptions import InputError
from .joints import write_joints
from .kernels import controllers as controller_kernels
from .kernels import tick as tick_kernels
from .kernels.jit import entry_point
from .layout import GF, PF, SF, State
from .model import RobotModel
from .observers import Estimate, Observer
from .packing import check_batch, controller_model, network_arrays, uses_kernel
from .trajectories import Trajectory

FLOAT = np.dtype(float)

#: The reference is sampled this many control periods at a time.
REFERENCE_BLOCK = 4096


class ControlLoop:
    """Observer, controller and torque saturation of one robot, stepped once per control period.

    Args:
        model: The controller's model (the observer's, for the model-based observers).
        observer: A built-in observer, or one written in Python (not the true-velocity one: a real plant has
            no such output).
        controller: A built-in controller, or one written in Python.
        control_period: The period of the calls to :meth:`step` [s].
        trajectory: The reference motion, sampled at t = k · control_period (None: every call gives one).
        torque_limit: Per-joint actuator limit [N·m or N]; None for none.
    """

    def __init__(self, model: RobotModel, observer: Observer, controller: Controller, *, control_period: float,
                 trajectory: Trajectory | None = None, torque_limit: np.ndarray | None = None):
        if observer.reads_true_state:
            raise InputError("the true-velocity observer reads a simulated plant's state: a ControlLoop takes "
                             "positions only (use tosm, sosm, levant or fd)")
        self._setup([model], [observer], [controller], [torque_limit], control_period, trajectory, None, 1, None)

    @classmethod
    def of_blocks(cls, blocks: Sequence[Blocks], *, control_period: float, reference: np.ndarray,
                  threads: int = 1, state: State | None = None) -> ControlLoop:
        """The controller side of N scenarios' blocks (framework/blocks.py), in lockstep on one reference
        table ``reference`` (ticks, 3, nq: q_d, and q̇_d, q̈_d in the first nv columns, row k at tick k).
        ``state``: a packed state to share with the plant (framework/simulation.py), or None."""
        check_batch(blocks)
        loop = cls.__new__(cls)
        loop._setup([b.plant_model for b in blocks], [b.observer for b in blocks], [b.controller for b in blocks],
                    [b.torque_limit for b in blocks], control_period, None, reference, threads, state)
        return loop

    def _setup(self, models: Sequence[RobotModel], observers: Sequence[Observer], controllers: Sequence[Controller],
               limits: Sequence[np.ndarray | None], control_period: float, trajectory: Trajectory | None,
               reference: np.ndarray | None, threads: int, state: State | None) -> None:
        if not control_period > 0:
            raise InputError(f"the control period must be > 0 s, got {control_period}")
        model, observer, controller = models[0], observers[0], controllers[0]
        self.model, self.observer, self.controller = controller_model(controller) or model, observer, controller
        self.observers, self.controllers = list(observers), list(controllers)
        self.size = len(observers)
        self.control_period = float(control_period)
        self.trajectory = trajectory
        self.joint_names: tuple[str, ...] = model.dof_names
        self.python_observer, self.python_controller = not uses_kernel(observer), not uses_kernel(controller)
        self.reads_true_state = observer.reads_true_state
        self.shared = state is not None
        self.state = state = state if state is not None else State(self.size, model.nq, model.nv)
        # The blocks' parameters, written once: a reset zeroes the state and leaves them be.
        params = state.params
        for n in range(self.size):
            write_joints(params, n, model)  # the joint layout and the period: the closed loop's own parameters
            params.P[PF.CONTROL_PERIOD, n] = control_period
            if not self.python_observer:
                observers[n].write(params, n, control_period)
            if not self.python_controller:
                controllers[n].write(params, n, control_period)
            limit = limits[n]
            params.T[PF.LIMIT, n] = np.inf if limit is None else np.asarray(limit, dtype=float)
        weights, psi, table, indices = network_arrays(controllers, model.nv)
        self.network = (indices, table, psi, weights)  # in the kernels' order
        S, G, P, K = state.arrays
        C, T = state.C, state.T
        self.internal_steps = 0 if self.python_observer else observer.internal_steps
        zero = np.zeros(self.size * model.nv)
        if self.internal_steps and observer.uses_model:
            self.observer_aba = Dynamics([o.model for o in observers], threads).forward(  # type: ignore[attr-defined]
                C[SF.Y], T[SF.X2], T[SF.TAU_NET])
        else:
            def no_model() -> np.ndarray:
                return zero
            self.observer_aba = no_model
        # The controller's one RNEA call: at the sample y, at the velocity it names (the estimate x̂2, or REST:
        # zero), and its front's reference acceleration.
        velocity = T[getattr(SF, controller.rnea_velocity)]
        self.rnea = (None if self.python_controller else Dynamics(
            [controller_model(c) for c in controllers], threads).inverse(C[SF.Y], velocity, T[SF.ACMD]))
        self._table = reference  # the whole run's reference rows, or None: sampled in blocks from the trajectory
        self._row = np.zeros((1, 3, model.nq))
        # The kernels' entry points: the observer's internal step, the controller's front (errors, network).
        # The ones a tick calls take the state's packed buffers (kernels/tick.py).
        F, I = state.packed
        self.observe = entry_point(tick_kernels.observe, F, I, zero)
        self.front = entry_point(controller_kernels.front, S, G, P, K, self._row, 0, *self.network)
        self._torque = entry_point(tick_kernels.saturated_torque, F, I, zero)
        self._early_steps = range(max(self.internal_steps - 1, 0))
        # The fast path's bindings (step), its measurement checked to be a contiguous float array first: a
        # compiled entry point checks no type.
        self._q_shape = (model.nq,) if self.size == 1 else (self.size, model.nq)
        self._q_strides = np.zeros(self._q_shape).strides  # a C-contiguous measurement's
        self._take = entry_point(tick_kernels.take_sample, F, I, zero, np.zeros(self._q_shape), self._row, 0,
                                 *self.network)
        self._bind_tick()
        self._ticks = -1  # reset() has not been called
        self._block_start = 0
        self._block = reference if reference is not None else self._row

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
        return cls(model, scenario.observer(observer), scenario.controller(controller),
                   control_period=config.simulation.control_period, trajectory=scenario.trajectory,
                   torque_limit=scenario.torque_limit())

    # -- what it exposes ------------------------------------------------------------------

    @property
    def estimate(self) -> Estimate:
        """The observer's current estimate: configuration, velocity [rad/s or m/s], uncertainty ẑ [rad/s²]
        (one scenario's vectors where N = 1, else one row per scenario)."""
        C, T = self.state.C, self.state.T
        if self.size == 1:
            return Estimate(C[SF.X1, 0].copy(), T[SF.X2, 0].copy(), T[SF.Z, 0].copy())
        return Estimate(C[SF.X1].copy(), T[SF.X2].copy(), T[SF.Z].copy())

    @property
    def torque(self) -> np.ndarray:
        """The last torque :meth:`step` returned [N·m or N]."""
        T = self.state.T
        return T[SF.TAU, 0].copy() if self.size == 1 else T[SF.TAU].copy()

    @property
    def saturated_ticks(self) -> np.ndarray:
        """Per joint, how many calls since :meth:`reset` saturated the torque (a row per scenario if N > 1)."""
        J = self.state.J
        return J[GF.SATURATED, 0].copy() if self.size == 1 else J[GF.SATURATED].copy()

    @property
    def weights(self) -> np.ndarray:
        """The networks' weights W now, one block per scenario (zero for a controller without a network)."""
        return self.network[3].copy()

    # -- running --------------------------------------------------------------------------

    def reset(self, position: Sequence[float] | np.ndarray, velocity: Sequence[float] | np.ndarray | None = None
              ) -> None:
        """Start from the measured configuration at t = 0 and a velocity guess (zero if None): the observer's
        and the controller's state zeroed, the network's weights too, the blocks' parameters as written."""
        q = self._checked(position, self.model.nq, "position")
        v = np.zeros(q.shape[:-1] + (self.model.nv,)) if velocity is None else self._checked(
            velocity, self.model.nv, "velocity")
        state = self.state
        state.clear("tick", "observers", "controllers")
        self.network[3][:] = 0.0
        for controller in self.controllers:
            controller.reset()
        state.C[SF.Y] = state.C[SF.X1] = state.C[SF.SAMPLE] = q
        state.T[SF.X2] = v
        self._ticks = 0
        if self._table is None and not (self._block_start == 0 and self._block is not self._row):
            self._block_start = -REFERENCE_BLOCK  # sampled at the first step (a block from t = 0 is kept)

    def stop(self, n: int) -> None:
        """Leave scenario n alone from now on (its plant diverged)."""
        self.state.I[GF.STOPPED, n] = 1

    def set_true_velocity(self, velocities: np.ndarray) -> None:
        """The plant's velocities (N, nv), for the true-velocity observer of a reference run (simulation.py)."""
        self.state.T[SF.V] = velocities

    def step(self, position: Sequence[float] | np.ndarray, t: float | None = None, *,
             reference: ReferencePoint | None = None) -> np.ndarray:
        """The torque for the measured configuration ``position`` [N·m or N], to apply until the next call.

        Args:
            position: The measured configuration (nq; N × nq for N scenarios), one control period after the
                last call (the first call after :meth:`reset` takes the configuration given there again, at
                t = 0).
            t: Time since reset [s] at which to sample the config's reference (default: k · control_period
                at the k-th call).
            reference: An explicit reference point (q_d, q̇_d, q̈_d) instead of the config's.

        Returns:
            τ (nv; N × nv for N scenarios), a view valid until the next call where N > 1.
        """
        k = self._ticks
        row = k - self._block_start
        block = self._block
        if (k > 0 and 0 <= row < len(block) and t is None and reference is None and type(position) is np.ndarray
                and position.shape == self._q_shape and position.dtype is FLOAT
                and position.strides == self._q_strides):  # C-contiguous (a cheaper test than its flag)
            # The usual call: the config's reference at k · control_period, an array measurement.
            return self._tick(position, block, row)
        if k < 0:
            raise InputError("call reset(q0) before the first step")
        q = np.ascontiguousarray(self._checked(position, self.model.nq, "position"))
        return self._tick(q, *self._reference(t, reference))

    def _bind_tick(self) -> None:
        """``_tick(q, R, row)``: the controller side of one tick, in its order: the observer's internal steps from
        the last sample and the torque held since (one ABA each on the model), the sample q taken in (the sampled
        observers, y ← q, the controller's front for row ``row`` of the reference rows R), the controller's
        torque (one RNEA), saturated. Returns τ. A closure bound once to the state's arrays and the compiled
        entry points: a call makes few attribute lookups."""
        S, G, P, K = self.state.arrays
        F, I = self.state.packed
        C, T = self.state.C, self.state.T
        indices, table, psi, W = self.network
        aba, rnea, observe, front, torque = self.observer_aba, self.rnea, self.observe, self.front, self._torque
        take, early_steps, nq = self._take, self._early_steps, self.model.nq
        python_observer, python_controller = self.python_observer, self.python_controller
        tau, taus, single = T[SF.TAU, 0], T[SF.TAU], self.size == 1

        def tick(q: np.ndarray, R: np.ndarray, row: int) -> np.ndarray:
            if python_observer:
                self._python_observe(q, R, row)
            elif self._ticks == 0:  # the sample at t = 0: the observer starts on it
                C[SF.Y] = C[SF.X1] = C[SF.SAMPLE] = q
                front(S, G, P, K, R, row, indices, table, psi, W)
            else:
                for _ in early_steps:
                    observe(F, I, aba())
                if take(F, I, aba(), q, R, row, indices, table, psi, W) >= 0:
                    self._checked(q, nq, "position")  # names the joint whose reading is not finite
            if python_controller:
                torque(F, I, self._python_torque(R, row))
            else:
                torque(F, I, rnea())  # type: ignore[misc]  # (None only for a controller in Python)
            self._ticks += 1
            return tau.copy() if single else taus

        self._tick = tick

    def _python_observe(self, q: np.ndarray, R: np.ndarray, row: int) -> None:
        """The slot of an observer written in Python (N = 1): reset on the first sample, then updated with each
        new sample and the torque held over the last period; its estimate written into the state."""
        C, T = self.state.C, self.state.T
        C[SF.Y, 0] = C[SF.SAMPLE, 0] = q.reshape(-1)
        if self._ticks == 0:
            estimate = self.observer.reset(C[SF.Y, 0].copy(), T[SF.X2, 0].copy())
        else:
            estimate = self.observer.update(C[SF.Y, 0].copy(), T[SF.TAU, 0].copy(), self.control_period)
        C[SF.X1, 0], T[SF.X2, 0], T[SF.Z, 0] = estimate.position, estimate.velocity, estimate.uncertainty
        self.front(*self.state.arrays, R, row, *self.network)

    def _python_torque(self, R: np.ndarray, row: int) -> np.ndarray:
        """The slot of a controller written in Python (N = 1): its torque for the sample and the estimate (the
        torque kernel then saturates it)."""
        C, T, nv = self.state.C, self.state.T, self.model.nv
        estimate = Estimate(C[SF.X1, 0].copy(), T[SF.X2, 0].copy(), T[SF.Z, 0].copy())
        point = ReferencePoint(R[row, 0].copy(), R[row, 1, :nv].copy(), R[row, 2, :nv].copy())
        return np.asarray(self.controller.step(C[SF.Y, 0].copy(), estimate, point, self.control_period), dtype=float)

    def _reference(self, t: float | None, reference: ReferencePoint | None) -> tuple[np.ndarray, int]:
        """The reference rows and the row to read, for this call."""
        nv, k = self.model.nv, self._ticks
        if reference is not None:
            row = self._row
            row[0, 0] = self._checked(reference.position, self.model.nq, "reference position")
            row[0, 1, :nv] = self._checked(reference.velocity, nv, "reference velocity")
            row[0, 2, :nv] = self._checked(reference.acceleration, nv, "reference acceleration")
            return row, 0
        if self._table is not None:
            return self._table, k
        if self.trajectory is None:
            raise InputError("this ControlLoop has no trajectory: pass reference=ReferencePoint(...)")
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
        expected = (size,) if self.size == 1 else (self.size, size)
        if array.shape != expected and not (self.size == 1 and array.shape == (1, size)):
            raise InputError(f"{what}: expected {size} values ({', '.join(self._names(size))})"
                             + (f" for each of {self.size} scenarios" if self.size > 1 else "")
                             + f", got shape {array.shape}")
        bad = np.argwhere(~np.isfinite(array.reshape(-1, size)))
        if len(bad):
            n, i = bad[0]
            where = f" of scenario {n}" if self.size > 1 else ""
            raise InputError(f"{what}{where} of joint '{self._names(size)[i]}' is {array.reshape(-1, size)[n, i]}: "
                             "expected a finite number")
        return array.reshape(expected)

    def _names(self, size: int) -> tuple[str, ...]:
        return self.model.configuration_names if size == self.model.nq else self.model.dof_names
