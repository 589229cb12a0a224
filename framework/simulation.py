"""The closed loop: plant → sensor → observer → controller, one tick at a time.

One control tick k, at time t_k = k · control_period:

1. the controller turns the sample y_k, the observer's estimate and the
   reference at t_k into a torque τ_k;
2. the tick is logged;
3. the plant integrates ``substeps`` RK4 steps with τ_k held;
4. the sensor samples y_{k+1}, and the observer advances to t_{k+1}
   with (y_{k+1}, τ_k).

The control period must be a whole multiple of the plant step.

Two engines run this loop. ``plain`` is the code below, block by block.
``compiled`` (compiled_loop.py) makes the same Pinocchio calls with the
arithmetic between them in numba kernels, and gives the same numbers bit
for bit, several times faster; ``auto`` (the default) takes it whenever it
covers the blocks and says in ``log.meta["engine"]`` which one ran.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .compiled_loop import run_compiled, unsupported_reason
from .controllers.controller import Controller, ReferencePoint
from .exceptions import DIVERGENCE_BOUND, ConfigError, SimulationDiverged
from .observers.observer import Observer
from .plant import Plant
from .sensor import PositionSensor
from .trajectories import Trajectory

#: Engines of the loop (module docstring).
ENGINES = ("auto", "compiled", "plain")


def substeps_per_tick(control_period: float, plant_step: float) -> int:
    """How many plant steps make one control period; an error unless a whole number."""
    if not (control_period > 0 and plant_step > 0):
        raise ConfigError(
            f"control_period ({control_period}) and plant_step ({plant_step}) must be positive",
            key="simulation",
        )
    ratio = control_period / plant_step
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        raise ConfigError(
            f"control_period = {control_period} s is not a whole multiple of "
            f"plant_step = {plant_step} s (ratio {ratio:.9g})",
            key="simulation.control_period",
        )
    return count


@dataclass
class SimulationLog:
    """Time series of one run, one row per control tick."""

    time: np.ndarray  # [s] (T,)
    position: np.ndarray  # true q (T, nq)
    velocity: np.ndarray  # true q̇ [rad/s] (T, nv)
    reference_position: np.ndarray  # q_d (T, nq)
    reference_velocity: np.ndarray  # q̇_d [rad/s] (T, nv)
    measured_position: np.ndarray  # y (T, nq)
    velocity_estimate: np.ndarray  # q̇̂ [rad/s] (T, nv)
    uncertainty_estimate: np.ndarray  # ẑ [rad/s²] (T, nv)
    torque: np.ndarray  # τ [N·m] (T, nv)
    tracking_error: np.ndarray  # q_d ⊖ q [rad] (T, nv)
    joint_names: tuple[str, ...] = ()
    diverged: SimulationDiverged | None = None
    meta: dict = field(default_factory=dict)
    series_block: np.ndarray | None = field(default=None, repr=False)  # see allocate

    @classmethod
    def allocate(cls, ticks: int, nq: int, nv: int, joint_names: tuple[str, ...]) -> "SimulationLog":
        """NaN-filled series for ``ticks`` rows; the seven the loop writes tick by tick are the rows of one
        block (7, ticks, nq), tangent series in its first nv columns (``series_block``), which the
        compiled loop fills directly (compiled_loop.LOG_Q …)."""
        block = np.full((7, ticks, nq), np.nan)
        position, velocity, measured, estimate, uncertainty, torque, error = (
            block[i] if i in (0, 2) else block[i, :, :nv] for i in range(7))
        log = cls(np.full(ticks, np.nan), position, velocity, np.full((ticks, nq), np.nan),
                  np.full((ticks, nv), np.nan), measured, estimate, uncertainty, torque, error, joint_names)
        log.series_block = block
        return log

    def truncate(self, ticks: int) -> None:
        """Keep only the first ``ticks`` rows (after a divergence)."""
        for name in self.array_names():
            setattr(self, name, getattr(self, name)[:ticks])
        self.series_block = None  # no longer the series' storage as a whole

    @staticmethod
    def array_names() -> tuple[str, ...]:
        """Names of the time-series fields."""
        return ("time", "position", "velocity", "reference_position", "reference_velocity",
                "measured_position", "velocity_estimate", "uncertainty_estimate", "torque",
                "tracking_error")

    @property
    def velocity_error(self) -> np.ndarray:
        """Velocity-estimation error q̇ − q̇̂ [rad/s] (T, nv)."""
        return self.velocity - self.velocity_estimate

    def save_npz(self, path: str | Path) -> None:
        """Write every time series, the joint names and the divergence status.

        Uncompressed: zlib shrinks these float series by only about a third
        (a 20 s paper run: 30 MB against 22 MB) and took longer to write
        than the compiled loop takes to simulate them.
        """
        arrays = {name: getattr(self, name) for name in self.array_names()}
        np.savez(
            path,
            **arrays,
            joint_names=np.array(self.joint_names),
            diverged=np.array(self.diverged is not None),
            diverged_message=np.array(str(self.diverged) if self.diverged else ""),
        )


def check_finite(time: float, position: np.ndarray, velocity: np.ndarray, dof_names, q_names) -> None:
    """Raise SimulationDiverged naming the joint if the state is not finite or too large."""
    for quantity, values, names in (("velocity", velocity, dof_names), ("position", position, q_names)):
        bad = ~(np.abs(values) < DIVERGENCE_BOUND)  # also true for NaN
        if bad.any():
            i = int(np.argmax(bad))
            raise SimulationDiverged(time, names[i], quantity, float(values[i]))


def _bounded(values: np.ndarray) -> bool:
    """Whether every |x| < DIVERGENCE_BOUND (False for NaN): the per-tick check, in plain Python,
    which on a handful of entries costs a fifth of the NumPy version."""
    bound = DIVERGENCE_BOUND
    return all(-bound < x < bound for x in values.tolist())


# Overflow and NaN are caught as a divergence that names the joint; numpy's warnings would only add noise.
@np.errstate(over="ignore", invalid="ignore")
def simulate(
    plant: Plant,
    observer: Observer,
    controller: Controller,
    trajectory: Trajectory,
    *,
    duration: float,
    control_period: float,
    plant_step: float,
    initial_position: np.ndarray,
    initial_velocity: np.ndarray,
    observer_velocity: np.ndarray,
    sensor: PositionSensor | None = None,
    progress: Callable[[int], None] | None = None,
    monitor: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
    torque_limit: np.ndarray | None = None,
    engine: str = "auto",
) -> SimulationLog:
    """Run the closed loop for ``duration`` [s] and return its log.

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
        monitor: Called every tick with (t [s], true q, desired q_d), after
            logging: the hook of live viewers (which decide their own frame rate).
        torque_limit: Per-joint actuator limit [N·m or N]; the commanded torque
            is saturated to ±limit and the saturated ticks are counted per
            joint in ``log.meta["saturated_ticks"]``. None: no saturation.
        engine: ``auto``, ``compiled`` or ``plain`` (module docstring); ``compiled``
            is an error naming the reason if the blocks are not covered.

    Returns:
        The log. If the state diverged, the log stops at the last finite tick
        and ``log.diverged`` holds the error (it is not raised).
    """
    if engine not in ENGINES:
        raise ConfigError(f'engine "{engine}" is not one of {list(ENGINES)}', key="simulation.engine")
    substeps = substeps_per_tick(control_period, plant_step)
    ticks = int(math.floor(duration / control_period + 1e-9)) + 1
    model = plant.model
    sensor = sensor or PositionSensor(model)
    why_plain = "asked for" if engine == "plain" else unsupported_reason(plant, observer, controller, sensor)
    if engine == "compiled" and why_plain:
        raise ConfigError(f"the compiled engine cannot run this loop: {why_plain}", key="simulation.engine")
    times = np.arange(ticks) * control_period
    reference = trajectory.sample(times)
    reference_q = model.configurations(reference.position)

    log = SimulationLog.allocate(ticks, model.nq, model.nv, model.joint_names)
    log.time[:] = times  # the rows known before the run; a divergence truncates them with the rest
    log.reference_position[:] = reference_q
    log.reference_velocity[:] = reference.velocity
    plant.reset(initial_position, initial_velocity)
    sensor.reset()
    controller.reset()
    saturated = np.zeros(model.nv, dtype=int)
    log.meta["engine"] = "plain" if why_plain else "compiled"
    if why_plain and engine == "auto":
        log.meta["engine_note"] = why_plain  # why the compiled loop did not run
    if not why_plain:  # the compiled loop takes every sample from t = 0 on and sets the observer's end state
        done, log.diverged = run_compiled(
            plant, observer, controller, sensor, ticks=ticks, times=times, reference_q=reference_q,
            reference_velocity=reference.velocity, reference_acceleration=reference.acceleration,
            substeps=substeps, control_period=control_period, plant_step=plant_step,
            observer_velocity=np.array(observer_velocity, dtype=float), log_block=log.series_block,
            saturated=saturated, torque_limit=torque_limit, progress=progress, monitor=monitor,
            check_state=lambda t, q, v: check_finite(t, q, v, model.dof_names, model.configuration_names))
        if log.diverged is not None:
            log.truncate(done)
        return _finish(log, sensor, saturated, torque_limit)
    measured = sensor.sample(0.0, plant.position)
    estimate = observer.reset(measured, observer_velocity)
    report_every = max(1, ticks // 200)
    k = 0
    try:
        for k in range(ticks):
            t = times[k]
            ref = ReferencePoint(reference_q[k], reference.velocity[k], reference.acceleration[k])
            tau = controller.step(measured, estimate, ref, control_period)
            if torque_limit is not None:
                saturated += np.abs(tau) > torque_limit
                tau = np.clip(tau, -torque_limit, torque_limit)

            log.position[k] = plant.position
            log.velocity[k] = plant.velocity
            log.measured_position[k] = measured
            log.velocity_estimate[k] = estimate.velocity
            log.uncertainty_estimate[k] = estimate.uncertainty
            log.torque[k] = tau
            log.tracking_error[k] = model.difference(plant.position, ref.position)
            if monitor is not None:
                monitor(t, plant.position, ref.position)

            for _ in range(substeps):
                plant.step(tau, plant_step)
            if not (_bounded(plant.velocity) and _bounded(plant.position)):
                check_finite(plant.time, plant.position, plant.velocity, model.dof_names,
                              model.configuration_names)
            measured = sensor.sample((k + 1) * control_period, plant.position)
            estimate = observer.update(measured, tau, control_period)
            if progress is not None and (k + 1) % report_every == 0:
                progress(report_every)
    except SimulationDiverged as err:
        log.diverged = err
        log.truncate(k + 1)
    return _finish(log, sensor, saturated, torque_limit)


def _finish(log: SimulationLog, sensor: PositionSensor, saturated: np.ndarray, torque_limit) -> SimulationLog:
    """The run's counts in ``log.meta``."""
    if torque_limit is not None:
        log.meta["saturated_ticks"] = saturated.tolist()
    log.meta["faulty_samples"] = sensor.faulty_samples
    return log

