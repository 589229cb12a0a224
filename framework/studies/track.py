"""Track the reference on any robot: controllers × observers, metrics, plots, time series."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..config import Config, check, load_config, pairs, plant_of
from ..controllers import CONTROLLERS
from ..descriptions import kinds as description_kinds
from ..exceptions import InputError
from ..log import SimulationLog
from ..metrics import tracking_metrics, velocity_metrics, window_start
from ..observers import OBSERVERS
from ..plots import (
    decimate,
    payload_mass_figure,
    prepare_figures,
    torque_figure,
    tracking_error_figure,
    velocity_error_figure,
)
from ..scenario import Scenario, check_names
from .reproduce import settings_of
from .runner import (
    Job,
    Monitor,
    blocks_used,
    diverged_runs,
    draw_figures,
    limits_left,
    limits_of,
    mark_interrupted,
    run_jobs,
    series_every,
    write_results,
)


def config_for(config: str | None = None, **given: str | None) -> Config:
    """The config of a run: a config file, or the robot of one kind of description named as its command-line
    option names it (framework/descriptions.py; the keyword is the option's, ``robot="ur5"`` for ``--robot``,
    ``urdf=`` and ``mjcf=`` for files); an InputError unless exactly one is given."""
    kinds = {kind.dest(): kind for kind in description_kinds()}
    unknown = sorted(set(given) - set(kinds))
    if unknown:
        raise TypeError(f"no kind of robot description is named {unknown}; the kinds' options are {list(kinds)}")
    named = [(kinds[dest], value) for dest, value in given.items() if value is not None]
    if len(named) + (config is not None) != 1:
        options = ", ".join(kind.option for kind in kinds.values())
        raise InputError(f"give exactly one of {options} and --config")
    if config is not None:
        return load_config(config)
    kind, value = named[0]
    return kind.config(value)


def with_robot(config: Config, lock: str | None = None, balance_inertia: bool | None = None,
               root: str | None = None, drop: str | None = None) -> Config:
    """The config with the command line's robot options: ``--lock JOINT[=VALUE],...`` (added to the
    config's ``robot.locked_joints``; a joint given in both takes the command line's value),
    ``--balance-inertia`` / ``--no-balance-inertia``, ``--root BODY`` and ``--drop BODY,...`` (for
    ``robot.root`` and ``robot.drop``)."""
    changes: dict[str, Any] = {}
    if lock is not None:
        given = pairs(tuple(e for e in lock.split(",") if e.strip()), "--lock", float)
        if not given:
            raise InputError("--lock: give JOINT or JOINT=VALUE entries, comma-separated")
        kept = {name: value for name, value in pairs(config.robot.locked_joints, "robot.locked_joints",
                                                      float, config.path).items() if name not in given}
        changes["locked_joints"] = tuple(f"{n}={v!r}" for n, v in {**kept, **given}.items())
    if balance_inertia is not None:
        changes["balance_inertia"] = balance_inertia
    if root is not None:
        if not root.strip():
            raise InputError("--root: give a body or link name")
        changes["root"] = root.strip()
    if drop is not None:
        bodies = tuple(b.strip() for b in drop.split(",") if b.strip())
        if not bodies:
            raise InputError("--drop: give body or link names, comma-separated")
        changes["drop"] = bodies
    if not changes:
        return config
    return dataclasses.replace(config, robot=dataclasses.replace(config.robot, **changes))


def with_overrides(config: Config, duration: float | None = None, seed: int | None = None,
                   torque_limits: bool | None = None, rate_hz: float | None = None,
                   counts_per_revolution: int | None = None, noise: float | None = None,
                   delay: int | None = None) -> Config:
    """The config with the command line's overrides applied.

    ``rate_hz`` sets the sampling and control rate; the plant step becomes the
    largest step not above the config's that divides the new period.
    ``counts_per_revolution``, ``noise`` [rad] and ``delay`` [samples] set the encoder.
    """
    simulation: dict[str, Any] = {}
    if duration is not None:
        if not duration > 0:
            raise InputError(f"--duration must be positive [s], got {duration}")
        simulation["duration"] = duration
    if seed is not None:
        simulation["seed"] = seed
    if rate_hz is not None:
        if not rate_hz > 0:
            raise InputError(f"--rate must be positive, got {rate_hz}")
        period = 1.0 / rate_hz
        simulation["control_period"] = period
        simulation["plant_step"] = period / math.ceil(period / config.simulation.plant_step - 1e-9)
    if simulation:
        config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, **simulation))
    if torque_limits is not None:
        config = dataclasses.replace(config, controller=dataclasses.replace(config.controller,
                                                                            torque_limits=torque_limits))
    given = (("counts_per_revolution", counts_per_revolution), ("noise", noise), ("delay", delay))
    sensor: dict[str, Any] = {key: value for key, value in given if value is not None}
    if sensor:
        if counts_per_revolution is not None and counts_per_revolution < 1:
            raise InputError(f"--counts-per-rev must be a positive whole number, got {counts_per_revolution}")
        if noise is not None and noise < 0:
            raise InputError(f"--noise must be ≥ 0 [rad], got {noise}")
        config = dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, **sensor))
    return check(config)


def with_plant(config: Config, engine: str | None = None, model: str | None = None,
               joint_map: str | None = None, timestep: float | None = None) -> Config:
    """The config with the command line's plant: ``--plant``, ``--plant-model`` (a path as given, made
    absolute: the config's own ``[plant] model`` is relative to the config file), ``--joint-map`` and
    ``--plant-timestep`` (MuJoCo's step [s])."""
    from ..plants import PLANTS

    changes: dict = {}
    if engine is not None:
        check_names([engine], PLANTS, "plant")
        changes["engine"] = engine
        if engine != "mujoco":  # the command line chose the framework's plant: the MuJoCo plant's keys go
            changes.update(model=None, joint_map=(), timestep=None, integrator=None)
    if model is not None:
        changes["model"] = str(Path(model).resolve())
        changes.setdefault("engine", "mujoco")
    if joint_map is not None:
        entries = tuple(e.strip() for e in joint_map.split(",") if e.strip())
        changes["joint_map"] = tuple(f"{a}={b}" for a, b in pairs(entries, "--joint-map").items())
    if timestep is not None:  # checked with the rest of [plant] below
        changes["timestep"] = float(timestep)
    mujoco_only = model is not None or joint_map is not None or timestep is not None
    if mujoco_only and changes.get("engine", plant_of(config).engine) != "mujoco":
        raise InputError("--plant-model, --joint-map and --plant-timestep describe a MuJoCo plant: use them with "
                         "--plant mujoco")
    return check(dataclasses.replace(config, plant=dataclasses.replace(config.plant, **changes))) if changes else config


def measured(log: SimulationLog, start: float, every: int) -> SimulationLog:
    """A run's metrics on every tick (``meta``: ``tracking``, ``velocity``, ``ticks``) and its every
    ``every``-th tick: what a worker sends back (a long 7-DOF run is then 1/10 of the data to move)."""
    light = decimate(log, every) if every > 1 else log
    light.meta = dict(log.meta, tracking=tracking_metrics(log, start), velocity=velocity_metrics(log, start),
                      ticks=len(log.time))
    return light


def not_following(logs: dict[str, SimulationLog], joints: Sequence[str]) -> dict[str, list[str]]:
    """Label → the joints whose tracking RMS is at or above their reference's own RMS motion, for each run with
    such a joint (metrics.tracking_metrics: ``follows``); a run that diverged is reported as that."""
    found = {}
    for label, log in logs.items():
        if log.diverged:
            continue
        names = [name for name, follows in zip(joints, log.meta["tracking"]["follows"]) if not follows]
        if names:
            found[label] = names
    return found


def as_described(config: Config) -> Config:
    """The config with none of the synthetic uncertainty: the plant is the description as it is (no payload,
    friction, load, armature or mass mismatch; the description's own damping and friction as stated)."""
    section = config.uncertainty
    zero: dict[str, Any] = {name: 0.0 for name in ("position_friction", "velocity_sine_amplitude", "viscous_friction",
                                   "coulomb_friction", "load_disturbance", "payload_mass", "mass_mismatch",
                                   "armature", "damping", "dry_friction")}
    return check(dataclasses.replace(config, uncertainty=dataclasses.replace(section, described_dissipation=1.0,
                                                                              **zero)))


def live_run(controllers: Sequence[str], observers: Sequence[str]) -> str:
    """The run a monitor watches: the proposed controller if it runs, else the first, with the first observer."""
    controller = "proposed" if "proposed" in controllers else controllers[0]
    return f"{controller}_{observers[0]}"


def track(config: Config, out: Path, controllers: Sequence[str] = CONTROLLERS.defaults(),
          observers: Sequence[str] = OBSERVERS.defaults(), workers: int | None = None,
          show_progress: bool = True, monitor: Monitor | None = None, series: str = "decimated",
          announce: Callable[[str], None] | None = None) -> dict:
    """Run every controller with every observer; write metrics.json, plots and time series.

    metrics.json follows the reproduction's schema: ``tracking`` has one entry
    per controller (with the first observer) and one per ``controller_observer``
    pair, ``velocity`` one per observer (with the last controller), each a list
    per joint, plus ``joints`` and ``settings``.

    ``monitor`` (a live viewer) watches the run :func:`live_run` names, which
    then runs in this process while the others run in workers. ``series``:
    which rows of the time series to write (``write_results``). ``announce`` is given the run's header line
    (the plant, and what it has that the controller's model does not) before the runs start. A Ctrl-C ends
    the runs where they are: what they finished is written,
    ``metrics["interrupted"]`` set.
    """
    check_names(controllers, CONTROLLERS, "controller")
    check_names(observers, OBSERVERS, "observer")
    scenario = Scenario.from_config(config)  # fails early, in this process, on a bad robot or config
    scenario.build(controllers[0], observers[0])  # the trajectory, the sensor, the blocks (run_jobs checks the rest
    # on this scenario, and every run, here or in a worker, runs on it)
    if announce is not None:
        announce(f"{config.name} on the {plant_of(config).engine} plant: {scenario.uncertainty_summary()}")
    jobs = [Job(f"{c}_{o}", config, c, o) for c in controllers for o in observers]
    start = config.simulation.metrics_start
    # (with no series written, the figures still get theirs)
    every = series_every(config.simulation.control_period, "decimated" if series == "none" else series)
    prepare_figures()  # matplotlib imported now, once, not after a signal asked to stop
    # Each run's metrics are measured where it ran, on every tick; what comes back is its series as written.
    logs = run_jobs(jobs, [scenario], workers=workers, show_progress=show_progress, description=f"track {config.name}",
                    monitors={live_run(controllers, observers): monitor} if monitor is not None else None,
                    summarise=functools.partial(measured, start=start, every=every), keep_interrupted=True)
    tracking = {c: logs[f"{c}_{observers[0]}"].meta["tracking"] for c in controllers
                if f"{c}_{observers[0]}" in logs}
    tracking.update({label: log.meta["tracking"] for label, log in logs.items()})
    velocity = {o: logs[f"{controllers[-1]}_{o}"].meta["velocity"] for o in observers
                if f"{controllers[-1]}_{o}" in logs}
    velocity.update({label: log.meta["velocity"] for label, log in logs.items()})
    metrics = {
        "robot": config.name,
        "joints": list(scenario.nominal_model.dof_names),
        "metrics_from_s": window_start(start, config.simulation.duration),
        "tracking": tracking,
        "velocity": velocity,
        "uncertainty_bound": scenario.uncertainty_bound.tolist(),
        "diverged": diverged_runs(logs),
        "limits": limits_of(logs),
        "limits_left": limits_left(logs),
        "blocks": blocks_used(logs),
        "plant": plant_of(config).engine,
        "does_not_follow": not_following(logs, scenario.nominal_model.dof_names),
        "uncertainty": scenario.uncertainty_summary(),
        "notes": sorted({note for log in logs.values() for note in log.meta.get("notes", [])}),
        "settings": settings_of(config),
    }
    saturated = {label: {"ticks": log.meta["saturated_ticks"],
                         "fraction": [n / log.meta["ticks"] for n in log.meta["saturated_ticks"]]}
                 for label, log in logs.items() if "saturated_ticks" in log.meta}
    if saturated:  # the torque was limited at the effort limits: how often each joint was held there
        metrics["saturation"] = saturated
    estimates = {label: log.meta["estimates"] for label, log in logs.items() if log.meta.get("estimates")}
    if estimates:  # an adaptive controller's: the payload's mass estimated, beside the description's and the plant's
        metrics["estimates"] = estimates
    mark_interrupted(metrics, logs, [job.label for job in jobs])
    write_results(out, metrics, logs, series, every)
    if not logs:  # a signal came before any run's first tick: metrics.json says so, and there is nothing to draw
        return metrics
    every = max(1, max(len(log.time) for log in logs.values()) // 4000)
    light = {label: decimate(log, every) for label, log in logs.items()}
    figures = [(draw, (light, out / name), out / name) for draw, name in (
        (tracking_error_figure, "tracking_error.png"), (velocity_error_figure, "velocity_error.png"),
        (torque_figure, "torque.png"))]
    if estimates:  # an adaptive run's payload mass over time
        figures.append((payload_mass_figure, (light, out / "payload_mass.png"), out / "payload_mass.png"))
    metrics["figures_left_out"] = [path.name for path in draw_figures(figures)]  # (after a stop, past its budget)
    return metrics
