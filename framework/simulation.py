"""The closed loop: a plant backend × a ControlLoop × a sensor, one tick at a time, for N ≥ 1 scenarios.

One tick k, at time t_k = k · control_period, for every scenario, is written
once, in :meth:`Simulation._ticks`, as four phases:

1. ``control``: the controller side (framework/control_loop.py): the
   observer's internal steps from y_{k−1} and τ_{k−1} (one ABA each, none for
   the model-free observers), the sample y_k taken in, the controller's
   torque τ_k (one RNEA), saturated;
2. ``record``: log row k (``kernels.tick.record``);
3. ``advance``: the plant side (framework/plants/), τ_k held for one control
   period: the framework's RK4 on Pinocchio or MuJoCo, as the config's
   ``[plant] engine`` says (``plants.plant_for``: the one place the plant is
   chosen); a scenario that left the bound is reported and stops;
4. ``sense``: the sensor's sample y_{k+1} (framework/sensor.py).

Two classes run the phases. :class:`_LoopTick`, on any plant: the
ControlLoop's ``step``, the record kernel, the backend's ``step``, the
sampler's ``read``. :class:`_FusedTick`, where the plant is the framework's own
on the loop's packed state (framework/layout.py) and every block runs on its
kernel: the same kernels in the same order, the calls between the Pinocchio
calls merged (kernels/tick.py), which is a third of a tick's cost on a small
arm (docs/performance.md). tests/test_batches.py checks that the fused tick
gives the other's numbers bit for bit. A single run is a batch of one, so a
scenario gives the same numbers alone or in a batch.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .blocks import Blocks
from .config import PlantSection
from .control_loop import ControlLoop
from .controllers import CONTROLLERS, Controller
from .controllers.adaptation import ESTIMATED
from .exceptions import DIVERGENCE_BOUND, BatchError, ConfigError, SimulationDiverged
from .kernels import tick as tick_kernels
from .kernels.jit import entry_point
from .layout import GF, SF, State
from .limits import limit_report
from .log import SimulationLog, check_finite
from .memory import SHARE, available_bytes, check_fits, run_bytes
from .packing import check_batch, uses_kernel
from .plants import RigidBodyPlant, engine_of, plant_for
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
        shared = State(self.size, model.nq, model.nv) if engine_of(section) == RigidBodyPlant.name else None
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
        # a controller whose kernel adapts parameters: its state rows every few ticks (its estimates' series)
        adaptive = any(getattr(b.controller, "adaptation", None) is not None for b in blocks)
        self.estimate_rows: list[tuple[int, np.ndarray]] | None = [] if adaptive else None
        interrupted = False
        try:
            self._ticks(_FusedTick(self) if fused and self.fusable else _LoopTick(self), progress, monitor)
        except _Interrupted as stop:
            if not interruptible:
                raise KeyboardInterrupt from None
            interrupted = True
            np.minimum(self.last_tick, stop.tick - 1, out=self.last_tick)  # tick k may be half done
        return self._logs(interrupted)

    def _ticks(self, tick: _Tick, progress: Progress | None, monitor: Monitor | None) -> None:
        """Every tick k, in the order the module docstring writes it, whatever runs its phases (``tick``)."""
        report_every = max(1, self.ticks // 200)
        control, record, advance, sense = tick.control, tick.record, tick.advance, tick.sense
        estimates = self.estimate_rows
        S = self.loop.state.S
        k = 0
        try:
            for k in range(self.ticks):
                control(k)  # the observer's steps, the sample y_k taken in, τ_k = the controller's, saturated
                if estimates is not None and k % report_every == 0:  # (the last row: the state as the run left it)
                    estimates.append((k, S[ESTIMATED].copy()))  # the kernel's estimates after tick k's update
                record(k)  # log row k
                if monitor is not None:
                    monitor(self.times[k], tick.first_position(), self.reference_q[k])
                unbounded = advance(k)  # the plant holds τ_k for one control period
                if unbounded and not self._report_divergence(k):
                    break
                sense(k + 1, unbounded)  # the sensor's sample y_{k+1}
                if progress is not None and (k + 1) % report_every == 0:
                    progress(report_every)
        except KeyboardInterrupt:
            raise _Interrupted(k) from None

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
            estimates = block.controller.estimates(self.loop.state, n) if isinstance(block.controller, Controller) \
                else None
            adaptation = getattr(block.controller, "adaptation", None)
            if estimates is not None and adaptation is not None:
                # a kernel's: every few ticks, and its last tick's (the state as the run left it)
                kept = [(k, snapshot) for k, snapshot in (self.estimate_rows or []) if k < rows - 1]
                series = adaptation.series([snapshot for _, snapshot in kept], n)
                log.parameter_estimate = np.vstack([series, estimates.values])
                log.parameter_estimate_time = self.times[[k for k, _ in kept] + [rows - 1]].copy()
                if adaptation.note:  # why the payload is not adapted where it was asked for
                    log.meta["notes"] = log.meta.get("notes", []) + [adaptation.note]
                log.meta.update(parameter_names=list(estimates.names), estimates=estimates.summary)
            elif estimates is not None:  # a Python controller's, tick by tick
                log.parameter_estimate = estimates.values[:rows].copy()
                log.meta.update(parameter_names=list(estimates.names), estimates=estimates.summary)
            if self.plant.notes:
                log.meta["notes"] = list(self.plant.notes)
            if interrupted:
                log.meta["interrupted"] = True
            logs.append(log)
        return logs


class _Tick:
    """The phases of one tick k of a :class:`Simulation`, in its order (``Simulation._ticks`` calls them)."""

    def control(self, k: int) -> None:
        """The controller side: the observer's internal steps from y_{k−1} and τ_{k−1}, the sample y_k taken in,
        τ_k, saturated."""

    def record(self, k: int) -> None:
        """Log row k."""

    def advance(self, k: int) -> int:
        """The plant holds τ_k for one control period; the number of scenarios whose state left the bound."""
        raise NotImplementedError

    def sense(self, i: int, unbounded: int) -> None:
        """The sensor's sample i (y_{k+1}), after an ``advance`` that left ``unbounded`` scenarios (reported)."""

    def first_position(self) -> np.ndarray:
        """The first scenario's true configuration now (a copy), for a monitor."""
        raise NotImplementedError


class _LoopTick(_Tick):
    """The tick on any plant backend: the ControlLoop's step (framework/control_loop.py), the log row, the
    backend's step over one control period, the sampler's reading."""

    def __init__(self, sim: Simulation):
        self.loop, self.plant, self.sampler = sim.loop, sim.plant, sim.sampler
        self.R, self.L, self.size, self.shared = sim.R, sim.L, sim.size, sim.shared
        self.arrays = sim.loop.state.arrays
        samples = sim.sampler.state.S[SF.SAMPLE]
        self.y = samples if self.size > 1 else samples[0]  # the reading's rows, in place: the loop's fast path
        self.true_velocity = sim.loop.reads_true_state and not sim.shared
        self.tau = np.zeros(0)

    def control(self, k: int) -> None:
        if self.true_velocity:
            self.loop.set_true_velocity(self.plant.velocities())
        self.tau = self.loop.step(self.y)

    def record(self, k: int) -> None:
        tick_kernels.record(*self.arrays, self.L, k, self.R, self.plant.positions(), self.plant.velocities())

    def advance(self, k: int) -> int:
        return self.plant.step(self.tau if self.size > 1 else self.tau.reshape(1, -1))

    def sense(self, i: int, unbounded: int) -> None:
        self.sampler.read(None if self.shared else self.plant.positions())

    def first_position(self) -> np.ndarray:
        return self.plant.positions()[0].copy()


class _FusedTick(_Tick):
    """The tick on the framework's plant sharing the loop's state, every block on its kernel: the same kernels in
    the same order, the calls between the Pinocchio calls merged (kernels/tick.py). ``control``: τ_k from the
    RNEA result, log row k and the plant's first RK4 stage in one call (so ``record`` has nothing left to do);
    ``advance``: the plant's period (``RigidBodyPlant.period``) with the observer's internal steps beside the
    first stage of its last step, and its last combination with sample k+1, the sampled observers and the
    controller's front for tick k+1; ``sense``: that sample, where the combination left it to be taken after a
    divergence was reported. Bit for bit :class:`_LoopTick`'s numbers (tests/test_batches.py).

    The phases are closures bound once to the state's packed buffers and the compiled entry points: a tick looks
    up two attributes (the plant's time, the sampler's count) and builds no argument tuple."""

    def __init__(self, sim: Simulation):
        loop, plant, sampler = sim.loop, sim.plant, sim.sampler
        assert isinstance(plant, RigidBodyPlant) and loop.rnea is not None
        self.q_first = loop.state.S[SF.Q, 0]
        S, G, P, K = loop.state.arrays
        F, I = loop.state.packed
        R, L = sim.R, sim.L
        indices, table, psi, W = loop.network
        readings, noise, ideal, noisy = sampler.readings, sampler.noise, sampler.ideal, sampler.noisy
        rnea, observer_aba, observe, period = loop.rnea, loop.observer_aba, loop.observe, plant.period
        a = plant.aba()
        apply_torque = entry_point(tick_kernels.apply_torque, F, I, a, L, 0, R, 0.0)
        observe_and_stage = entry_point(tick_kernels.observe_and_stage, F, I, a, a, 0.0)
        finish = entry_point(tick_kernels.finish_tick, F, I, readings, noise, 0, 0, R, 0, indices, table, psi, W)
        end = (entry_point(tick_kernels.end_tick_ideal, F, I, a, R, 0, indices, table, psi, W) if ideal else
               entry_point(tick_kernels.end_tick, F, I, a, readings, noise, 0, 0, R, 0, indices, table, psi, W))
        early_observer_steps = range(max(loop.internal_steps - 1, 0))
        sample = 1  # the sample the period's last combination takes: k + 1

        def control(k: int) -> None:
            nonlocal sample
            sample = k + 1
            apply_torque(F, I, rnea(), L, k, R, plant.time)

        def observer_beside_stage(a: np.ndarray, t: float) -> None:
            """The observer reads y_k, x̂ and τ_k only: its internal steps run before the plant's last step."""
            for _ in early_observer_steps:
                observe(F, I, observer_aba())
            observe_and_stage(F, I, observer_aba(), a, t)

        def observer_step_beside_stage(a: np.ndarray, t: float) -> None:
            """``observer_beside_stage`` for an observer of one internal step."""
            observe_and_stage(F, I, observer_aba(), a, t)

        def combine_and_sample(a: np.ndarray) -> int:
            """The period's last combination and, if every scenario stayed bounded, sample k+1 and the next
            front."""
            i = sample
            sampler.samples = i + 1
            row = i % NOISE_BLOCK
            if row == 0 and noisy:
                sampler.draw_noise()
            return end(F, I, a, readings, noise, i, row, R, i, indices, table, psi, W)

        def combine_and_sample_ideal(a: np.ndarray) -> int:
            """``combine_and_sample`` where every sensor is ideal."""
            sampler.samples = sample + 1
            return end(F, I, a, R, sample, indices, table, psi, W)

        combine = combine_and_sample_ideal if ideal else combine_and_sample
        first_stage = (None if loop.internal_steps == 0 else
                       observer_step_beside_stage if loop.internal_steps == 1 else observer_beside_stage)

        def advance(k: int) -> int:
            return period(first_stage, combine)

        def sense(i: int, unbounded: int) -> None:
            if unbounded:  # the combination left the sample to be taken once the divergence was reported
                taken, row = (-1, 0) if ideal else (i, i % NOISE_BLOCK)
                finish(F, I, readings, noise, taken, row, R, i, indices, table, psi, W)

        self.control, self.advance, self.sense = control, advance, sense  # type: ignore[method-assign]
        # tick 0's sample is in (run): its front, as loop.step's first forms it
        loop.front(S, G, P, K, R, 0, indices, table, psi, W)

    def first_position(self) -> np.ndarray:
        return self.q_first.copy()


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


#: The share of the memory a run's check allows (framework/memory.py) that one batch may take: the other half is
#: for the other processes of a cluster on the same machine.
BATCH_SHARE = 0.5


def batch_that_fits(scenarios: Sequence[Any]) -> int:
    """How many of these scenarios (which share their time grid and robot) run in one batch: all of them, or as
    many as fit in ``BATCH_SHARE`` of what the run's memory check allows (a 101-joint robot's 20 draws of 5 s at
    10 kHz hold 12 GiB)."""
    sim = scenarios[0].config.simulation
    one = run_bytes(sim.duration / sim.control_period + 1, 1, scenarios[0].true_model.nq)
    return max(1, min(len(scenarios), int(BATCH_SHARE * SHARE * available_bytes() // one)))


def simulate_scenarios(scenarios: Sequence[Any], controller: str, observer: str, *, threads: int = 1,
                       progress: Progress | None = None, monitor: Monitor | None = None,
                       interruptible: bool = False) -> list[SimulationLog]:
    """Each scenario (framework/scenario.py) with the named controller and observer, on the plant its config
    names: in one batch where they share the reference, the time grid and the plant, else one by one; a batch
    that would not fit in memory runs a few scenarios at a time (:func:`batch_that_fits`: the same logs, a batch
    being bit for bit its single runs)."""
    first = scenarios[0]
    sim, plant = first.config.simulation, first.plant
    together = all(s.config.simulation == sim and s.config.trajectory == first.config.trajectory
                   and s.config.robot == first.config.robot and s.plant == plant for s in scenarios)
    python = CONTROLLERS[controller].step is not Controller.step  # a controller written in Python: one at a time
    size = batch_that_fits(scenarios) if together and not python else 1
    groups = [list(scenarios[i:i + size]) for i in range(0, len(scenarios), size)]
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
        log.meta.update(controller=controller, observer=observer, robot=scenario.config.name,
                        metrics_start=scenario.config.simulation.metrics_start)
        notes = scenario.notes()
        if notes:
            log.meta["notes"] = log.meta.get("notes", []) + notes
    return logs

