"""The closed loop: plant → sensor → observer → controller, one tick at a time, for N ≥ 1 scenarios.

One control tick k, at time t_k = k · control_period, for every scenario:

1. the controller turns the sample y_k, the observer's estimate and the
   reference at t_k into a torque τ_k (one RNEA call), saturated;
2. the tick is logged;
3. the observer steps from (y_k, x̂, τ_k) (one ABA call per internal step,
   none for the model-free ones), and the plant integrates ``substeps`` RK4
   steps with τ_k held (four ABA calls each);
4. the sensor samples y_{k+1}; the finite-difference observer takes it in;
   the controller's front for tick k+1 (errors, network) is formed.

Between the Pinocchio calls (framework/dynamics.py) the arithmetic is the
kernels' (framework/kernels/), on the packed state of every scenario
(framework/layout.py, framework/engine.py): a single run is a batch of one,
so a scenario gives the same numbers alone or in a batch, bit for bit.

An observer or controller that a user writes in Python (a subclass with its
own ``update`` or ``step``) takes its slot in the same loop, one scenario at
a time; ``log.meta["engine"]`` says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .controllers.controller import Controller, ReferencePoint
from .dynamics import Dynamics
from .engine import BatchError, Run, controller_model, draw_noise, pack
from .exceptions import DIVERGENCE_BOUND, ConfigError, SimulationDiverged
from .kernels import controllers as controller_kernels
from .kernels import observers as observer_kernels
from .kernels import plant as plant_kernels
from .kernels import sensor as sensor_kernels
from .kernels import tick as tick_kernels
from .kernels.jit import entry_point
from .layout import GF, LEVANT, SF
from .log import SimulationLog, check_finite
from .observers.observer import Estimate, Observer
from .plant import Plant
from .sensor import PositionSensor
from .trajectories import Trajectory

__all__ = ["BatchError", "Run", "SimulationLog", "simulate", "simulate_batch", "substeps_per_tick"]

#: Called with the number of ticks done since the last call.
Progress = Callable[[int], None]
#: Called every tick with (t [s], true q, desired q_d) of the first scenario: the hook of live viewers.
Monitor = Callable[[float, np.ndarray, np.ndarray], None]


def substeps_per_tick(control_period: float, plant_step: float) -> int:
    """How many plant steps make one control period; an error unless a whole number."""
    if not (control_period > 0 and plant_step > 0):
        raise ConfigError(f"control_period ({control_period}) and plant_step ({plant_step}) must be positive",
                          key="simulation")
    ratio = control_period / plant_step
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        raise ConfigError(f"control_period = {control_period} s is not a whole multiple of "
                          f"plant_step = {plant_step} s (ratio {ratio:.9g})", key="simulation.control_period")
    return count


def tick_count(duration: float, control_period: float) -> int:
    """Ticks of a run of ``duration`` [s], t = 0 included."""
    return int(math.floor(duration / control_period + 1e-9)) + 1


def simulate(plant: Plant, observer: Observer, controller: Controller, trajectory: Trajectory, *,
             duration: float, control_period: float, plant_step: float, initial_position: np.ndarray,
             initial_velocity: np.ndarray, observer_velocity: np.ndarray, sensor: PositionSensor | None = None,
             progress: Progress | None = None, monitor: Monitor | None = None,
             torque_limit: np.ndarray | None = None) -> SimulationLog:
    """Run the closed loop of one scenario for ``duration`` [s] and return its log.

    Args:
        plant: The simulated robot.
        observer: Velocity observer fed with positions only.
        controller: Tracking controller.
        trajectory: Reference motion in joint coordinates.
        duration: Length of the run [s].
        control_period: Sampling and control period [s].
        plant_step: RK4 step of the plant [s]; must divide ``control_period``.
        initial_position: Plant configuration at t = 0.
        initial_velocity: Plant velocity at t = 0 [rad/s].
        observer_velocity: Observer's initial velocity estimate [rad/s]; its
            initial position estimate is the first sample.
        sensor: Position sensor (ideal if None).
        progress: Called with the number of ticks done since the last call.
        monitor: Called every tick with (t [s], true q, desired q_d), after logging.
        torque_limit: Per-joint actuator limit [N·m or N]; the commanded torque
            is saturated to ±limit and the saturated ticks are counted per
            joint in ``log.meta["saturated_ticks"]``. None: no saturation.

    Returns:
        The log. If the state diverged, the log stops at the last finite tick
        and ``log.diverged`` holds the error (it is not raised).
    """
    run = Run(plant, observer, controller, sensor or PositionSensor(plant.model), np.asarray(initial_position, float),
              np.asarray(initial_velocity, float), np.asarray(observer_velocity, float), torque_limit)
    return simulate_batch([run], trajectory, duration=duration, control_period=control_period,
                          plant_step=plant_step, progress=progress, monitor=monitor)[0]


# Overflow and NaN are caught as a divergence that names the joint; numpy's warnings would only add noise.
@np.errstate(over="ignore", invalid="ignore")
def simulate_batch(runs: Sequence[Run], trajectory: Trajectory, *, duration: float, control_period: float,
                   plant_step: float, progress: Progress | None = None, monitor: Monitor | None = None,
                   threads: int = 1, interruptible: bool = False) -> list[SimulationLog]:
    """Run N scenarios in lockstep on one reference and return one log per scenario.

    A scenario that diverges stops (its log ends at its last finite tick, as a
    single run's does) while the others go on. ``threads``: OpenMP threads of
    the parallel Pinocchio calls (N > 1). ``interruptible``: a Ctrl-C
    (KeyboardInterrupt) ends the run at the tick it is in, and the logs of the
    finished ticks come back with ``meta["interrupted"]`` set (otherwise it
    propagates). See :func:`simulate` for the rest.
    """
    if not runs:
        raise BatchError("a batch needs at least one scenario")
    substeps = substeps_per_tick(control_period, plant_step)
    ticks = tick_count(duration, control_period)
    first = runs[0]
    model = first.plant.model
    size = len(runs)
    for run in runs:
        run.sensor.reset()
        run.controller.reset()
    packed = pack(runs, control_period=control_period, plant_step=plant_step, ticks=ticks)
    state = packed.state
    S, G = state.arrays
    C, T, J, I = state.C, state.T, state.J, state.I  # views of S and G by width
    times = np.arange(ticks) * control_period
    reference = trajectory.sample(times)
    reference_q = model.configurations(reference.position)
    R = np.zeros((ticks, 3, model.nq))  # q_d, and q̇_d, q̈_d in the first nv columns
    R[:, 0], R[:, 1, :model.nv], R[:, 2, :model.nv] = reference_q, reference.velocity, reference.acceleration
    L = np.full((7, ticks, size, model.nq), np.nan)  # framework/layout.py's LOG_* rows

    # The Pinocchio calls, bound to the state rows they read.
    plant_dynamics = Dynamics([run.plant.model for run in runs], threads)
    plant_aba = plant_dynamics.forward(C[SF.QS], T[SF.VS], T[SF.TE])
    observer = first.observer
    sliding_mode = not packed.python_observer and 0 <= I[GF.OBSERVER, 0] <= LEVANT
    if sliding_mode and getattr(observer, "uses_model", False):
        observer_aba = Dynamics([run.observer.model for run in runs], threads).forward(  # type: ignore[attr-defined]
            C[SF.Y], T[SF.X2], T[SF.TAU_NET])
    else:
        zero = np.zeros(size * model.nv)

        def observer_aba() -> np.ndarray:
            return zero
    if packed.python_controller:
        control = _python_controller(first.controller, state, R, control_period)
    else:
        control = Dynamics([controller_model(run.controller) for run in runs], threads).inverse(
            C[SF.Y], T[SF.X2], T[SF.ACMD])

    # The sensor noise of the first block of ticks.
    if not packed.ideal_sensors and any(run.sensor.has_noise for run in runs):
        draw_noise(runs, packed)
    indices, table, psi, weights = packed.indices, packed.table, packed.psi, packed.weights
    readings, noise = packed.readings, packed.noise  # draw_noise refills noise in place
    ideal = packed.ideal_sensors
    # With a Python observer, the front for tick k+1 waits for its update: the fused kernels get no rows of R.
    python_observer = _python_observer(observer, state, control_period) if packed.python_observer else None
    R_tick = R if python_observer is None else R[:0]
    a = plant_aba()
    stage = entry_point(plant_kernels.rk4_stage, S, G, a, 0, 0.0)
    last_of_step = entry_point(plant_kernels.rk4_last_stage, S, G, a, 0.0)
    apply_torque = entry_point(tick_kernels.apply_torque, S, G, a, L, 0, 0.0)
    observe = entry_point(observer_kernels.sliding_mode_step, S, G, a)
    observe_and_stage = entry_point(tick_kernels.observe_and_stage, S, G, a, a, 0.0)
    network = (indices, table, psi, weights)
    finish_tick = entry_point(tick_kernels.finish_tick, S, G, readings, noise, 0, 0, R, 0, *network)
    front = entry_point(controller_kernels.front, S, G, R, 0, *network)
    if ideal:
        end_tick = entry_point(tick_kernels.end_tick_ideal, S, G, a, R, 0, *network)
        C[SF.SAMPLE] = C[SF.Q]
    else:
        end_sampled = entry_point(tick_kernels.end_tick, S, G, a, readings, noise, 0, 0, R, 0, *network)
        sensor_kernels.sample(S, G, readings, noise, 0, 0)
    # The first sample (t = 0), the observer's initial x̂1, and the controller's front for tick 0.
    C[SF.Y] = C[SF.X1] = C[SF.SAMPLE]
    if python_observer is not None:
        python_observer(0)
    front(S, G, R, 0, *network)

    diverged: list[SimulationDiverged | None] = [None] * size
    last_tick = np.full(size, ticks - 1)
    report_every = max(1, ticks // 200)
    early_plant_steps = substeps - 1
    early_observer_steps = observer.substeps - 1 if sliding_mode else 0
    half = 0.5 * plant_step
    block = packed.noise_block
    t_plant = 0.0
    q_first = C[SF.Q, 0]
    interrupted = False
    k = 0
    try:
        for k in range(ticks):
            apply_torque(S, G, control(), L, k, t_plant)
            if monitor is not None:
                monitor(times[k], q_first.copy(), reference_q[k])
            for _ in range(early_plant_steps):  # RK4 steps with τ_k held: stages at t, t + h/2, t + h/2, t + h
                t_half = t_plant + half
                t_plant = t_plant + plant_step
                stage(S, G, plant_aba(), 0, t_half)
                stage(S, G, plant_aba(), 1, t_half)
                stage(S, G, plant_aba(), 2, t_plant)
                last_of_step(S, G, plant_aba(), t_plant)  # bounds checked after the tick's last step
            t_half = t_plant + half
            t_plant = t_plant + plant_step
            if sliding_mode:  # the observer reads y_k, x̂ and τ_k only: it steps before the plant's last step
                for _ in range(early_observer_steps):
                    observe(S, G, observer_aba())
                observe_and_stage(S, G, observer_aba(), plant_aba(), t_half)
            else:
                stage(S, G, plant_aba(), 0, t_half)
            stage(S, G, plant_aba(), 1, t_half)
            stage(S, G, plant_aba(), 2, t_plant)
            if ideal:
                unbounded = end_tick(S, G, plant_aba(), R_tick, k + 1, indices, table, psi, weights)
            else:
                row = (k + 1) % block
                if row == 0:
                    draw_noise(runs, packed)
                unbounded = end_sampled(S, G, plant_aba(), readings, noise, k + 1, row, R_tick, k + 1, indices,
                                        table, psi, weights)
            if unbounded:
                if not _report_divergence(state, model, t_plant, k, diverged, last_tick):
                    break
                sample, row = (-1, 0) if ideal else (k + 1, (k + 1) % block)
                finish_tick(S, G, readings, noise, sample, row, R_tick, k + 1, indices, table, psi, weights)
            if python_observer is not None:
                python_observer(k + 1)
                if k + 1 < ticks:
                    front(S, G, R, k + 1, indices, table, psi, weights)
            if progress is not None and (k + 1) % report_every == 0:
                progress(report_every)

    except KeyboardInterrupt:
        if not interruptible:
            raise
        interrupted = True
        np.minimum(last_tick, k - 1, out=last_tick)  # tick k may be half done: keep the ticks before it

    engine = "kernels"
    if packed.python_observer or packed.python_controller:
        python = [f"{type(b).__name__}" for b, py in ((observer, packed.python_observer),
                                                       (first.controller, packed.python_controller)) if py]
        engine = f"kernels, with {' and '.join(python)} in Python"
    logs = []
    for n, run in enumerate(runs):
        log = _log(L, n, int(last_tick[n]) + 1, times, reference_q, reference.velocity, model, diverged[n])
        log.meta["engine"] = engine
        if interrupted:
            log.meta["interrupted"] = True
        if run.torque_limit is not None:
            log.meta["saturated_ticks"] = J[GF.SATURATED, n].tolist()
        run.sensor.faulty_samples = int(I[GF.FAULTY, n])
        log.meta["faulty_samples"] = run.sensor.faulty_samples
        run.plant.reset(C[SF.Q, n], T[SF.V, n], t_plant)
        network_of = getattr(run.controller, "network", None)
        if network_of is not None and not packed.python_controller:
            network_of.weights = packed.weights[n].copy()
        logs.append(log)
    return logs


def _report_divergence(state: Any, model: Any, time: float, k: int, diverged: list, last_tick: np.ndarray) -> bool:
    """Stop each live scenario whose state left the bound, naming its joint; whether any scenario lives on."""
    C, T, I = state.C, state.T, state.I
    for n in range(state.size):
        if I[GF.ALIVE, n] == 0:
            continue
        q, v = C[SF.Q, n], T[SF.V, n]
        if np.all(np.abs(q) < DIVERGENCE_BOUND) and np.all(np.abs(v) < DIVERGENCE_BOUND):
            continue
        try:
            check_finite(time, q, v, model.dof_names, model.configuration_names)
        except SimulationDiverged as error:
            diverged[n] = error
        I[GF.ALIVE, n], last_tick[n] = 0, k
    return bool(np.any(I[GF.ALIVE] != 0))


def _log(L: np.ndarray, n: int, rows: int, times: np.ndarray, reference_q: np.ndarray,
         reference_velocity: np.ndarray, model: Any, diverged: SimulationDiverged | None) -> SimulationLog:
    """Scenario n's log, each series a contiguous copy (the same layout whatever the batch)."""
    nv = model.nv
    series = [np.ascontiguousarray(L[i, :rows, n, :(model.nq if i in (0, 2) else nv)]) for i in range(7)]
    position, velocity, measured, estimate, uncertainty, torque, error = series
    return SimulationLog(times[:rows].copy(), position, velocity, reference_q[:rows].copy(),
                         reference_velocity[:rows].copy(), measured, estimate, uncertainty, torque, error,
                         model.joint_names, diverged)


def _python_controller(controller: Controller, state: Any, R: np.ndarray,
                       control_period: float) -> Callable[[], np.ndarray]:
    """The generic slot of a controller written in Python: its torque from the state's y and estimate at the
    tick the loop is at (``apply_torque`` then saturates it)."""
    C, T, nv = state.C, state.T, state.nv
    tick = [0]

    def control() -> np.ndarray:
        k = tick[0]
        tick[0] += 1
        estimate = Estimate(C[SF.X1, 0].copy(), T[SF.X2, 0].copy(), T[SF.Z, 0].copy())
        reference = ReferencePoint(R[k, 0].copy(), R[k, 1, :nv].copy(), R[k, 2, :nv].copy())
        return np.asarray(controller.step(C[SF.Y, 0].copy(), estimate, reference, control_period), dtype=float)
    return control


def _python_observer(observer: Observer, state: Any, control_period: float) -> Callable[[int], None]:
    """The generic slot of an observer written in Python: at tick 0 reset on the first sample, at tick k
    updated with the sample y_k and the torque held over the last period; its estimate is written into the
    state."""
    C, T = state.C, state.T

    def store(estimate: Estimate) -> None:
        C[SF.X1, 0], T[SF.X2, 0], T[SF.Z, 0] = estimate.position, estimate.velocity, estimate.uncertainty

    def update(k: int) -> None:
        if k == 0:
            store(observer.reset(C[SF.Y, 0].copy(), T[SF.X2, 0].copy()))
        else:
            store(observer.update(C[SF.Y, 0].copy(), T[SF.TAU, 0].copy(), control_period))
    return update


def simulate_on(plant: Any, loop: Any, *, duration: float, initial_position: np.ndarray,
                initial_velocity: np.ndarray, observer_velocity: np.ndarray | None = None,
                progress: Progress | None = None, monitor: Monitor | None = None,
                interruptible: bool = False) -> SimulationLog:
    """Run a :class:`~framework.control_loop.ControlLoop` against any plant backend
    (framework/plants/: ``reset``, ``step``, ``measure``) and log it as :func:`simulate` does.

    The loop is the one a user's own driver would run: per tick, the
    plant's measurement goes to ``loop.step`` and the torque back to the
    plant for one control period. A plant whose state leaves the bound ends
    the log there, with the divergence named.
    """
    model, dt = loop.model, loop.control_period
    ticks = tick_count(duration, dt)
    times = np.arange(ticks) * dt
    reference = loop.trajectory.sample(times)
    reference_q = model.configurations(reference.position)
    series = {name: np.full((ticks, model.nq if name in ("position", "measured_position") else model.nv), np.nan)
              for name in ("position", "velocity", "measured_position", "velocity_estimate", "uncertainty_estimate",
                           "torque", "tracking_error")}
    plant.reset(initial_position, initial_velocity)
    measured = plant.measure()
    loop.reset(measured, observer_velocity)
    report_every = max(1, ticks // 200)
    diverged, rows, interrupted, k = None, ticks, False, 0
    try:
        for k in range(ticks):
            q = plant.position
            tau = loop.step(measured)
            estimate = loop.estimate
            for name, value in (("position", q), ("velocity", plant.velocity), ("measured_position", measured),
                                ("velocity_estimate", estimate.velocity),
                                ("uncertainty_estimate", estimate.uncertainty), ("torque", tau),
                                ("tracking_error", model.difference(q, reference_q[k]))):
                series[name][k] = value
            if monitor is not None:
                monitor(times[k], q, reference_q[k])
            try:
                plant.step(tau)
            except SimulationDiverged as error:
                diverged, rows = error, k + 1
                break
            measured = plant.measure()
            if progress is not None and (k + 1) % report_every == 0:
                progress(report_every)
    except KeyboardInterrupt:
        if not interruptible:
            raise
        interrupted, rows = True, k

    log = SimulationLog(times[:rows].copy(), series["position"][:rows], series["velocity"][:rows],
                        reference_q[:rows].copy(), reference.velocity[:rows].copy(),
                        series["measured_position"][:rows], series["velocity_estimate"][:rows],
                        series["uncertainty_estimate"][:rows], series["torque"][:rows],
                        series["tracking_error"][:rows], model.joint_names, diverged)
    sampler = getattr(plant, "sampler", None)
    log.meta.update(engine=f"ControlLoop on {type(plant).__name__}", saturated_ticks=loop.saturated_ticks.tolist(),
                    faulty_samples=int(sampler.state.I[GF.FAULTY, 0]) if sampler is not None else 0)
    if interrupted:
        log.meta["interrupted"] = True
    return log
