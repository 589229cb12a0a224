"""The closed loop: a plant backend × a ControlLoop × a sensor, one tick at a time, for N ≥ 1 scenarios.

One tick k, at time t_k = k · control_period, for every scenario, is written
once, in :meth:`Simulation.run`:

1. ``tau = loop.step(y)``: the controller side (framework/control_loop.py):
   the observer's step from y_{k−1} and τ_{k−1} (one ABA per internal step,
   none for the model-free observers), the sample y_k taken in, the
   controller's torque τ_k (one RNEA), saturated;
2. the tick is logged (``kernels.tick.record``);
3. ``plant.step(tau)``: the plant side (framework/plants/), τ_k held for one
   control period: the framework's RK4 on Pinocchio or MuJoCo, as the
   config's ``[plant] engine`` says (``plants.plant_for``: the one place the
   plant is chosen);
4. ``y = sampler.read(...)``: the sensor's sample y_{k+1} (framework/sensor.py).

Where the plant is the framework's own, the three share one packed state
(framework/layout.py) and the tick runs fused: the same kernels in the same
order, with the calls between the Pinocchio calls merged (kernels/tick.py),
which is a third of a tick's cost on a small arm (docs/performance.md).
tests/test_engine.py checks that the fused tick gives the unfused loop's
numbers bit for bit. A single run is a batch of one, so a scenario gives the
same numbers alone or in a batch.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .blocks import Blocks
from .config import PlantSection
from .control_loop import ControlLoop
from .exceptions import DIVERGENCE_BOUND, BatchError, ConfigError, SimulationDiverged
from .kernels import tick as tick_kernels
from .kernels.jit import entry_point
from .layout import GF, SF, State
from .limits import limit_report
from .log import SimulationLog, check_finite
from .memory import check_fits, run_bytes
from .packing import check_batch, uses_kernel
from .plants import RigidBodyPlant, plant_for
from .plants.backend import PlantBackend
from .plants.rigid_body import substeps_per_tick
from .sensor import NOISE_BLOCK, Sampler
from .trajectories import Trajectory

__all__ = ["BatchError", "Blocks", "Simulation", "SimulationLog", "check_run", "preflight", "run_scenario", "simulate",
           "simulate_scenarios", "substeps_per_tick", "tick_count"]

#: Called with the number of ticks done since the last call.
Progress = Callable[[int], None]
#: Called every tick with (t [s], true q, desired q_d) of the first scenario: the hook of live viewers.
Monitor = Callable[[float, np.ndarray, np.ndarray], None]


def tick_count(duration: float, control_period: float) -> int:
    """Ticks of a run of ``duration`` [s], t = 0 included."""
    return int(math.floor(duration / control_period + 1e-9)) + 1


def check_run(blocks: Sequence[Blocks], trajectory: Trajectory, *, duration: float, control_period: float,
              plant_step: float, reference: bool = True) -> int:
    """What a run checks before it allocates anything: the plant steps per period, the ticks against memory,
    the sensor's delay against the ticks, and (``reference``) the reference on every tick, in pieces. Returns
    the tick count; a ConfigError names the key at fault."""
    substeps_per_tick(control_period, plant_step)
    model = blocks[0].plant_model
    ticks = _checked_ticks(duration, control_period, len(blocks), model.nq)
    for block in blocks:
        if block.sensor.delay >= ticks:
            raise ConfigError(f"a delay of {block.sensor.delay} samples is not shorter than the run ({ticks} ticks)",
                              key="sensor.delay")
    if reference:
        for start in range(0, ticks, REFERENCE_PIECE):
            times = np.arange(start, min(ticks, start + REFERENCE_PIECE)) * control_period
            with np.errstate(all="ignore"):  # what overflows is named below, by joint and time
                sampled = trajectory.sample(times)
            _check_reference(sampled, times, model.dof_names)
    return ticks


def preflight(scenario: Any, runs: Sequence[tuple[str, str]]) -> None:
    """Everything the runs of ``scenario`` with these (controller, observer) pairs check before their first
    tick, here, before any of them starts (in this process, not minutes later in a worker): each pair's
    blocks, the run's length, the reference and the plant (a MuJoCo model loaded and its joints matched)."""
    config = scenario.config
    sim = config.simulation
    try:
        for i, (controller, observer) in enumerate(runs):
            blocks = [scenario.build(controller, observer)]
            check_batch(blocks)
            check_run(blocks, scenario.trajectory, duration=sim.duration, control_period=sim.control_period,
                      plant_step=sim.plant_step, reference=i == 0)
            if i == 0:
                plant_for(scenario.plant, blocks, control_period=sim.control_period, plant_step=sim.plant_step).close()
    except ConfigError as error:
        raise error.in_file(config.path) from None


#: The reference is checked this many ticks at a time (a long run's reference is not held twice).
REFERENCE_PIECE = 100_000


def _checked_ticks(duration: float, control_period: float, scenarios: int, coordinates: int) -> int:
    """The run's tick count, once it is known to be at least one period long and to fit in memory."""
    ratio = duration / control_period
    if not ratio >= 1.0 - 1e-9:
        raise ConfigError(f"a run of {duration:g} s is shorter than one control period ({control_period:g} s)",
                          key="simulation.duration")
    check_fits(run_bytes(ratio + 1, scenarios, coordinates),
               f"a run of {duration:g} s at {1 / control_period:g} Hz ({ratio + 1:.4g} ticks, {scenarios} "
               f"scenario{'s' if scenarios > 1 else ''} of {coordinates} coordinates)",
               "shorten simulation.duration (--duration), lower the rate, or run fewer scenarios at once")
    return tick_count(duration, control_period)


def _check_reference(reference: Any, times: np.ndarray, joints: tuple[str, ...]) -> None:
    """A ConfigError naming the joint and the time where the reference is not finite or beyond any robot's
    motion (|q_d|, |q̇_d|, |q̈_d| < the divergence bound): a trajectory key is at fault, not the controller."""
    for name, values in (("position", reference.position), ("velocity", reference.velocity),
                         ("acceleration", reference.acceleration)):
        bad = ~(np.abs(values) < DIVERGENCE_BOUND)
        if bad.any():
            k, j = np.argwhere(bad)[0]
            raise ConfigError(f"the reference's {name} is {values[k, j]:.4g} on joint '{joints[j]}' at "
                              f"t = {times[k]:.6g} s (not finite, or beyond {DIVERGENCE_BOUND:g}): check the "
                              "[trajectory] keys (its frequency, amplitude, ramp_time, segment_time or file)",
                              key="trajectory")


class Simulation:
    """N scenarios' closed loops in lockstep on one reference: one ControlLoop, one plant backend, one sampler.

    Args:
        blocks: Each scenario's blocks and initial state (``Scenario.build``); they share the joint layout,
            the observer's kind and the network's structure (framework/packing.py).
        trajectory: The reference all of them track.
        duration: Length of the run [s].
        control_period: Sampling and control period [s].
        plant_step: The framework's RK4 step [s] (MuJoCo: its step unless ``plant`` sets one); must divide
            ``control_period``.
        plant: The ``[plant]`` section naming the backend (default: the framework's own).
        threads: OpenMP threads of the parallel Pinocchio calls (N > 1).
    """

    def __init__(self, blocks: Sequence[Blocks], trajectory: Trajectory, *, duration: float, control_period: float,
                 plant_step: float, plant: PlantSection | None = None, threads: int = 1):
        check_batch(blocks)
        section = plant or PlantSection()
        self.blocks, self.size = list(blocks), len(blocks)
        first = blocks[0]
        model = self.model = first.plant_model
        self.control_period = float(control_period)
        self.ticks = check_run(blocks, trajectory, duration=duration, control_period=control_period,
                               plant_step=plant_step, reference=False)
        self.times = np.arange(self.ticks) * control_period
        with np.errstate(all="ignore"):  # what overflows is named below, by joint and time
            reference = trajectory.sample(self.times)
        _check_reference(reference, self.times, model.dof_names)
        self.reference_q = model.configurations(reference.position)
        self.reference_velocity = reference.velocity
        R = self.R = np.zeros((self.ticks, 3, model.nq))  # q_d, and q̇_d, q̈_d in the first nv columns
        R[:, 0], R[:, 1, :model.nv], R[:, 2, :model.nv] = self.reference_q, reference.velocity, reference.acceleration
        # The framework's own plant shares the closed loop's packed state (one struct for the whole tick, as
        # MuJoCo's mjData); another backend keeps its own, and the loop and the sensor theirs.
        shared = State(self.size, model.nq, model.nv) if section.engine == RigidBodyPlant.name else None
        self.loop = ControlLoop.of_blocks(blocks, control_period=control_period, reference=R, threads=threads,
                                          state=shared)
        self.plant: PlantBackend = plant_for(section, blocks, control_period=control_period, plant_step=plant_step,
                                             threads=threads, state=shared)
        self.sampler = Sampler([b.sensor for b in blocks], model, control_period, state=shared)
        self.shared = shared is not None
        self.python = [type(block).__name__ for block, python in ((first.observer, not uses_kernel(first.observer)),
                                                                 (first.controller, not uses_kernel(first.controller)))
                       if python]

    @property
    def fusable(self) -> bool:
        """Whether the tick can run fused: the framework's plant on the loop's state, every block on its kernel."""
        return (self.shared and isinstance(self.plant, RigidBodyPlant) and not self.plant.implicit
                and not self.python)

    # Overflow and NaN are caught as a divergence that names the joint; numpy's warnings would only add noise.
    @np.errstate(over="ignore", invalid="ignore")
    def run(self, progress: Progress | None = None, monitor: Monitor | None = None, interruptible: bool = False,
            fused: bool = True) -> list[SimulationLog]:
        """Run every tick and return one log per scenario.

        A scenario whose state leaves |x| < 10⁶ (or turns NaN) is reported by joint and time and stops (its
        log ends at its last finite tick, ``log.diverged`` holds the error); the others go on.

        Args:
            progress: Called with the number of ticks done since the last call.
            monitor: Called every tick with (t [s], true q, desired q_d) of the first scenario, after logging.
            interruptible: A Ctrl-C (KeyboardInterrupt) ends the run at the tick it is in, and the logs of the
                finished ticks come back with ``meta["interrupted"]`` set (otherwise it propagates).
            fused: Run the fused tick where the plant allows it (``fusable``); False: the loop as written in
                the module docstring, the reference the fused tick equals bit for bit.
        """
        blocks, loop, plant, sampler = self.blocks, self.loop, self.plant, self.sampler
        model = self.model
        plant.reset(np.array([b.initial_position for b in blocks]), np.array([b.initial_velocity for b in blocks]))
        sampler.reset()
        first = sampler.read(None if self.shared else plant.positions())
        estimate = [b.initial_velocity if loop.reads_true_state else b.observer_velocity for b in blocks]
        loop.reset(first if self.size > 1 else first[0], np.array(estimate) if self.size > 1 else estimate[0])
        # framework/layout.py's LOG_* rows; every row a scenario logs is written before it is read (_logs keeps a
        # scenario's rows up to its last tick)
        self.L = np.empty((7, self.ticks, self.size, model.nq))
        self.diverged: list[SimulationDiverged | None] = [None] * self.size
        self.last_tick = np.full(self.size, self.ticks - 1)
        interrupted = False
        try:
            if fused and self.fusable:
                self._fused_ticks(progress, monitor)
            else:
                self._ticks(progress, monitor)
        except _Interrupted as stop:
            if not interruptible:
                raise KeyboardInterrupt from None
            interrupted = True
            np.minimum(self.last_tick, stop.tick - 1, out=self.last_tick)  # tick k may be half done
        return self._logs(interrupted)

    def _ticks(self, progress: Progress | None, monitor: Monitor | None) -> None:
        """The tick as the module docstring writes it, for any plant backend."""
        loop, plant, sampler, R, L = self.loop, self.plant, self.sampler, self.R, self.L
        S, G, P, K = loop.state.arrays
        samples = sampler.state.S[SF.SAMPLE]
        y = samples if self.size > 1 else samples[0]  # the reading's rows, in place: the loop's fast path
        report_every = max(1, self.ticks // 200)
        k = 0
        try:
            for k in range(self.ticks):
                if loop.reads_true_state and not self.shared:
                    loop.set_true_velocity(plant.velocities())
                tau = loop.step(y)
                tick_kernels.record(S, G, P, K, L, k, R, plant.positions(), plant.velocities())
                if monitor is not None:
                    monitor(self.times[k], plant.positions()[0].copy(), self.reference_q[k])
                unbounded = plant.step(tau if self.size > 1 else tau.reshape(1, -1))
                if unbounded and not self._report_divergence(k):
                    break
                sampler.read(None if self.shared else plant.positions())
                if progress is not None and (k + 1) % report_every == 0:
                    progress(report_every)
        except KeyboardInterrupt:
            raise _Interrupted(k) from None

    def _fused_ticks(self, progress: Progress | None, monitor: Monitor | None) -> None:
        """:meth:`_ticks` on the framework's plant, the calls between the Pinocchio calls fused
        (kernels/tick.py): τ_k, the log row and the plant's first stage in one call; the observer's last step
        with the first stage of the plant's last step; the plant's last combination with the sample, the
        sampled observers and the controller's front for tick k+1. Bit for bit :meth:`_ticks`'s numbers."""
        loop, plant, sampler, R, L = self.loop, self.plant, self.sampler, self.R, self.L
        assert isinstance(plant, RigidBodyPlant)
        S, G, P, K = loop.state.arrays
        indices, table, psi, weights = network = loop.network
        readings, noise, ideal = sampler.readings, sampler.noise, sampler.ideal
        rnea, observer_aba, observe = loop.rnea, loop.observer_aba, loop.observe
        plant_aba, stage = plant.aba, plant.stage
        assert rnea is not None
        a = plant_aba()
        apply_torque = entry_point(tick_kernels.apply_torque, S, G, P, K, a, L, 0, R, 0.0)
        observe_and_stage = entry_point(tick_kernels.observe_and_stage, S, G, P, K, a, a, 0.0)
        finish_tick = entry_point(tick_kernels.finish_tick, S, G, P, K, readings, noise, 0, 0, R, 0, *network)
        if ideal:
            end_tick = entry_point(tick_kernels.end_tick_ideal, S, G, P, K, a, R, 0, *network)
        else:
            end_sampled = entry_point(tick_kernels.end_tick, S, G, P, K, a, readings, noise, 0, 0, R, 0, *network)
        # Tick 0's sample is in (run); the controller's front for it, as loop.step's first call forms it.
        loop.front(S, G, P, K, R, 0, *network)
        report_every = max(1, self.ticks // 200)
        sliding_mode = loop.internal_steps > 0
        early_observer_steps = range(max(loop.internal_steps - 1, 0))
        early_plant_steps = plant.early_steps if plant.substeps > 1 else None
        h = plant.plant_step
        half = 0.5 * h
        noisy = sampler.noisy
        q_first = S[SF.Q, 0]
        t = plant.time  # the plant's clock, kept here and handed back to it (set_time) where anyone reads it
        k = 0
        try:
            for k in range(self.ticks):
                apply_torque(S, G, P, K, rnea(), L, k, R, t)
                if monitor is not None:
                    monitor(self.times[k], q_first.copy(), self.reference_q[k])
                if early_plant_steps is not None:
                    t = early_plant_steps(t)
                t_half = t + half
                t = t + h
                if sliding_mode:  # the observer reads y_k, x̂ and τ_k only: it steps before the plant's last step
                    for _ in early_observer_steps:
                        observe(S, G, P, K, observer_aba())
                    observe_and_stage(S, G, P, K, observer_aba(), plant_aba(), t_half)
                else:
                    stage(S, G, P, K, plant_aba(), 0, t_half)
                stage(S, G, P, K, plant_aba(), 1, t_half)
                stage(S, G, P, K, plant_aba(), 2, t)
                i = k + 1  # the sample of tick k + 1 (the first, tick 0's, was taken in run)
                if ideal:
                    unbounded = end_tick(S, G, P, K, plant_aba(), R, i, indices, table, psi, weights)
                else:
                    row = i % NOISE_BLOCK
                    if row == 0 and noisy:
                        sampler.draw_noise()
                    unbounded = end_sampled(S, G, P, K, plant_aba(), readings, noise, i, row, R, i, indices, table, psi,
                                            weights)
                if unbounded:
                    plant.set_time(t)
                    if not self._report_divergence(k):
                        break
                    sample, row = (-1, 0) if ideal else (i, i % NOISE_BLOCK)
                    finish_tick(S, G, P, K, readings, noise, sample, row, R, i, indices, table, psi, weights)
                if progress is not None and (k + 1) % report_every == 0:
                    progress(report_every)
        except KeyboardInterrupt:
            raise _Interrupted(k) from None
        finally:
            plant.set_time(t)
            sampler.samples = k + 2

    def _report_divergence(self, k: int) -> bool:
        """Stop each live scenario whose plant failed at tick k (its state left the bound, or the backend says
        why), naming its joint; whether any scenario lives on."""
        model, plant, stopped = self.model, self.plant, self.loop.state.I[GF.STOPPED]
        positions, velocities = plant.positions(), plant.velocities()
        for n in range(self.size):
            if stopped[n]:
                continue
            q, v = positions[n], velocities[n]
            failure = plant.failure(n)
            if failure is not None:
                self.diverged[n] = failure
            elif np.all(np.abs(q) < DIVERGENCE_BOUND) and np.all(np.abs(v) < DIVERGENCE_BOUND):
                continue
            else:
                try:
                    check_finite(plant.time, q, v, model.dof_names, model.configuration_names)
                except SimulationDiverged as error:
                    self.diverged[n] = error
            self.loop.stop(n)
            plant.stop(n)
            self.sampler.stop(n)
            self.last_tick[n] = k
        return bool(np.any(stopped == 0))

    def _logs(self, interrupted: bool) -> list[SimulationLog]:
        model, L, nv = self.model, self.L, self.model.nv
        blocks = "kernels" + (f", with {' and '.join(self.python)} in Python" if self.python else "")
        faulty = self.sampler.faulty_samples
        saturated = self.loop.state.J[GF.SATURATED]
        logs = []
        for n, block in enumerate(self.blocks):
            rows = int(self.last_tick[n]) + 1
            series = [np.ascontiguousarray(L[i, :rows, n, :(model.nq if i in (0, 2) else nv)]) for i in range(7)]
            position, velocity, measured, estimate, uncertainty, torque, error = series
            log = SimulationLog(self.times[:rows].copy(), position, velocity, self.reference_q[:rows].copy(),
                                self.reference_velocity[:rows].copy(), measured, estimate, uncertainty, torque, error,
                                model.joint_names, self.diverged[n])
            log.meta.update(blocks=blocks, plant=getattr(self.plant, "name", type(self.plant).__name__),
                            faulty_samples=int(faulty[n]),
                            limits=limit_report(model, log.time, position, velocity, torque,
                                                block.torque_limit is not None))
            if block.torque_limit is not None:
                log.meta["saturated_ticks"] = saturated[n].tolist()
            if self.plant.notes:
                log.meta["notes"] = list(self.plant.notes)
            if interrupted:
                log.meta["interrupted"] = True
            logs.append(log)
        return logs


class _Interrupted(Exception):
    """A Ctrl-C at tick ``tick``."""

    def __init__(self, tick: int):
        super().__init__(tick)
        self.tick = tick


def simulate(blocks: Sequence[Blocks], trajectory: Trajectory, *, duration: float, control_period: float,
             plant_step: float, plant: PlantSection | None = None, threads: int = 1,
             progress: Progress | None = None, monitor: Monitor | None = None,
             interruptible: bool = False) -> list[SimulationLog]:
    """Run N scenarios' blocks in lockstep (a :class:`Simulation`) and return one log per scenario."""
    return Simulation(blocks, trajectory, duration=duration, control_period=control_period, plant_step=plant_step,
                      plant=plant, threads=threads).run(progress, monitor, interruptible)


def run_scenario(scenario: Any, controller: str, observer: str, *, progress: Progress | None = None,
                 monitor: Monitor | None = None, interruptible: bool = False) -> SimulationLog:
    """Simulate one scenario (framework/scenario.py) with the named controller fed by the named observer, on
    the plant its config names (``[plant] engine``), and return its log."""
    return simulate_scenarios([scenario], controller, observer, progress=progress, monitor=monitor,
                              interruptible=interruptible)[0]


def simulate_scenarios(scenarios: Sequence[Any], controller: str, observer: str, *, threads: int = 1,
                       progress: Progress | None = None, monitor: Monitor | None = None,
                       interruptible: bool = False) -> list[SimulationLog]:
    """Each scenario (framework/scenario.py) with the named controller and observer, on the plant its config
    names: in one batch where they share the reference, the time grid and the plant, else one by one."""
    first = scenarios[0]
    sim, plant = first.config.simulation, first.plant
    together = all(s.config.simulation == sim and s.config.trajectory == first.config.trajectory
                   and s.config.robot == first.config.robot and s.plant == plant for s in scenarios)
    groups = [list(scenarios)] if together else [[s] for s in scenarios]
    logs = []
    for group in groups:
        config = group[0].config
        try:
            logs += simulate([s.build(controller, observer) for s in group], group[0].trajectory,
                             duration=config.simulation.duration, control_period=config.simulation.control_period,
                             plant_step=config.simulation.plant_step, plant=group[0].plant, threads=threads,
                             progress=progress, monitor=monitor, interruptible=interruptible)
        except ConfigError as error:
            raise error.in_file(config.path) from None
    for log, scenario in zip(logs, scenarios, strict=True):
        log.meta.update(controller=controller, observer=observer, robot=scenario.config.name)
        notes = scenario.notes()
        if notes:
            log.meta["notes"] = log.meta.get("notes", []) + notes
    return logs

