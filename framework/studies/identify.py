"""Identify a robot's payload and drives: excite it, log it (or read a log), fit, and write the model overlay.

    python -m framework identify --robot panda [--duration 20] [--rate 1000 --counts-per-rev 65536 --noise N]
    python -m framework identify --config arm.toml --log arm_log.csv
    python -m framework identify --robot panda --excitation-only

Without ``--log``: an excitation (framework/identification/excitation.py) is designed on the robot's
description and written as ``excitation.csv``; the config's plant (the framework's or MuJoCo, with whatever
``[uncertainty]`` and ``[perturbation]`` give it: the plant ``track`` runs with the same config, its terms drawn
for the config's own reference) runs it under the named controller and observer through the normal run
machinery (``simulate_scenarios``), and the run's encoder samples and commanded torques are what the fit
reads. With ``--log``: a run's ``.npz`` or an arm's CSV (framework/identification/motion.py). The fit
(least_squares.py) gives the payload and each joint's armature, damping and friction; ``identified.toml`` is
the model overlay (overlay.py) that ``track --overlay`` and ``[robot] overlay`` run with, and
``identification.json`` the fit report. Where the plant is the framework's own, its own values are known: the
report sets them beside the estimates and ``plant.toml`` holds them as an overlay (the controller's model made
the plant's: ``track --overlay plant.toml`` is CTC with the true model).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, check, check_for_robot, plant_of
from ..controllers import CONTROLLERS
from ..exceptions import InputError, StillJoints
from ..identification import excitation as excitation_design
from ..identification.least_squares import Fit, FitSettings, fit
from ..identification.motion import Motion, from_log, read_motion
from ..identification.overlay import Payload, overlay_text
from ..identification.regressor import Regressor
from ..json_files import write_json
from ..model import RobotModel
from ..observers import OBSERVERS
from ..scenario import Scenario, check_names, load_robot
from ..uncertainty import DryFriction, ViscousCoulombFriction

#: The excitation's defaults: its length, base period and harmonics.
DURATION, PERIOD, HARMONICS = 20.0, 5.0, 5


@dataclasses.dataclass(frozen=True)
class ExcitationSettings:
    """The excitation's settings (excitation.py's ``design``)."""

    duration: float = DURATION
    period: float = PERIOD
    harmonics: int = HARMONICS
    candidates: int = 24
    refinements: int = 48
    seed: int = 0


def excitation_config(config: Config, reference: Path, duration: float) -> Config:
    """``config`` running the CSV reference ``reference`` for ``duration`` seconds, metrics from the start."""
    trajectory = dataclasses.replace(config.trajectory, kind="csv", file=str(reference.resolve()), amplitude=None,
                                     angular_frequency=None, via_points=None)
    simulation = dataclasses.replace(config.simulation, duration=duration,
                                     metrics_start=min(config.simulation.metrics_start, duration))
    return check(dataclasses.replace(config, trajectory=trajectory, simulation=simulation))


def plant_parameters(scenario: Scenario, regressor: Regressor) -> tuple[np.ndarray, list[str]] | None:
    """θ of a scenario's plant where it is the framework's own (its true model's last body and armature, and the
    damping and friction its uncertainty terms apply), and what else the plant has that no drive term states;
    None for a plant model of its own (MuJoCo's file is its own description)."""
    if scenario.plant.engine != "pinocchio" or scenario.plant.model is not None:
        return None
    damping, friction = np.zeros(scenario.true_model.nv), np.zeros(scenario.true_model.nv)
    others = []
    for term in scenario.uncertainty.terms:
        if isinstance(term, ViscousCoulombFriction):
            damping, friction = damping + term.viscous, friction + term.coulomb
        elif isinstance(term, DryFriction):
            friction = friction + term.limit
        else:
            others.append(type(term).__name__)
    return regressor.parameters(scenario.true_model, damping=damping, friction=friction), others


def _payload_summary(model: RobotModel, theta: np.ndarray, fit_: Fit) -> dict[str, Any]:
    """The identified last body: mass, centre of mass, inertia about it, what it adds to the description's, and
    each one's spread over the bootstrap."""
    layout = fit_.regressor.layout
    joint = model.model.names[model._last_body]
    body = Payload.from_parameters(joint, theta[layout.payload])
    described = Payload.from_parameters(joint, fit_.prior[layout.payload])
    samples = [Payload.from_parameters(joint, s[layout.payload]) for s in fit_.samples]

    def spread(values: list[Any]) -> Any:
        return np.std(np.array(values), axis=0, ddof=1).tolist() if len(values) > 1 else None

    return {"joint": joint, "mass": body.mass, "center_of_mass": body.center_of_mass.tolist(),
            "inertia": body.inertia.tolist(), "added_mass": body.mass - described.mass,
            "described_mass": described.mass, "described_center_of_mass": described.center_of_mass.tolist(),
            "spread": {"mass": spread([s.mass for s in samples]),
                       "center_of_mass": spread([s.center_of_mass for s in samples]),
                       "inertia": spread([s.inertia for s in samples])}}


def report_of(model: RobotModel, fit_: Fit, motion: Motion, plant: tuple[np.ndarray, list[str]] | None) -> dict:
    """identification.json's fit report (docs/identification.md)."""
    layout = fit_.regressor.layout
    joints = list(model.dof_names)
    report: dict[str, Any] = {
        "robot": model.source.name, "joints": joints, "source": motion.source,
        "samples": len(motion.time), "duration_s": float(motion.time[-1] - motion.time[0]),
        "rate_hz": 1.0 / motion.step, "rows": fit_.rows, "kept": fit_.kept.tolist(),
        "condition_number": fit_.condition_number, "base_parameters": fit_.rank, "parameters": layout.size,
        "projected": fit_.projected,
        "residual_rms": fit_.residual_rms.tolist(), "torque_rms": fit_.torque_rms.tolist(),
        "estimates": {name: {"value": float(fit_.theta[i]), "spread": float(fit_.spread[i]),
                             "least_squares": float(fit_.unconstrained[i]), "description": float(fit_.prior[i]),
                             "identifiable": float(fit_.identifiable[i])}
                      for i, name in enumerate(layout.names)},
        "drives": {term: {"value": fit_.theta[getattr(layout, term)].tolist(),
                          "spread": fit_.spread[getattr(layout, term)].tolist(),
                          "description": fit_.prior[getattr(layout, term)].tolist()}
                   for term in ("armature", "damping", "friction")},
    }
    if layout.has_payload:
        report["payload"] = _payload_summary(model, fit_.theta, fit_)
    links = [(body, joint) for body, joint in zip(layout.bodies, layout.body_joints, strict=True)
             if body != layout.payload]
    if links:
        report["links"] = {joint: {"mass": float(fit_.theta[body][0]), "described_mass": float(fit_.prior[body][0]),
                                   "spread": float(fit_.spread[body][0])} for body, joint in links}
    if plant is not None:
        values, others = plant
        for i, name in enumerate(layout.names):
            report["estimates"][name]["plant"] = float(values[i])
        for term in ("armature", "damping", "friction"):
            report["drives"][term]["plant"] = values[getattr(layout, term)].tolist()
        errors: dict[str, Any] = {}
        armature = values[layout.armature]
        with np.errstate(divide="ignore", invalid="ignore"):
            errors["armature_relative"] = np.where(armature > 0, (fit_.theta[layout.armature] - armature) / armature,
                                                   np.nan).tolist()
        if layout.has_payload:
            last = Payload.from_parameters(report["payload"]["joint"], values[layout.payload])
            report["payload"]["plant_mass"] = last.mass
            tool = last.mass - report["payload"]["described_mass"]
            report["payload"]["plant_added_mass"] = tool
            errors["mass"] = report["payload"]["mass"] - last.mass
            errors["added_mass_relative"] = errors["mass"] / tool if tool != 0 else None
        for body, joint in links:
            report["links"][joint]["plant_mass"] = float(values[body][0])
        report["plant_errors"] = errors
        report["plant_terms_not_identified"] = others
    return report


def excitation_scenario(scenario: Scenario, reference: Path, duration: float) -> Scenario:
    """``scenario``'s plant (its true model and its uncertainty terms, drawn for the config's own reference, as
    ``track`` runs it) and controller's model, running the CSV reference ``reference`` for ``duration`` seconds."""
    run = Scenario(excitation_config(scenario.config, reference, duration), scenario.true_model,
                   scenario.nominal_model, scenario.perturbation, scenario.payload, scenario.mass_mismatch)
    # The plant's terms as drawn for the config's reference: a default friction scaled to that reference's torques
    # is the plant's friction, whatever motion excites it (Scenario.uncertainty is a cached property).
    run.__dict__["uncertainty"] = scenario.uncertainty
    return run


def design_report(designed: excitation_design.Design, reference: Path, excitation: ExcitationSettings) -> dict:
    """What identification.json says of the excitation."""
    return {"file": reference.name, "duration_s": excitation.duration, "period_s": excitation.period,
            "harmonics": excitation.harmonics, "condition_number": designed.condition_number,
            "peak_position_fraction": designed.peak_position.tolist(),
            "peak_velocity_fraction": designed.peak_velocity.tolist(),
            "peak_torque_fraction": designed.peak_torque.tolist(), "candidates": designed.evaluated,
            "sine": designed.excitation.sine.tolist(), "cosine": designed.excitation.cosine.tolist(),
            "centre": designed.excitation.centre.tolist()}


def excite(scenarios: list[Scenario], reference: Path, excitation: ExcitationSettings, controller: str = "ctc",
           observer: str = "tosm", progress: Callable[[int], None] | None = None) -> list[Any]:
    """The excitation in ``reference`` run on each scenario's plant (in one batch where they share the robot and
    the sensing), one log each; a run that diverged raises its SimulationDiverged."""
    from ..simulation import simulate_scenarios

    runs = [excitation_scenario(s, reference, excitation.duration) for s in scenarios]
    logs = simulate_scenarios(runs, controller, observer, progress=progress)
    for log in logs:
        if log.diverged is not None:
            raise log.diverged
    return logs


def identify(config: Config, out: Path, *, log: Path | None = None, excitation: ExcitationSettings | None = None,
             settings: FitSettings | None = None, controller: str = "ctc", observer: str = "tosm",
             excitation_only: bool = False, series: str = "decimated", show_progress: bool = True,
             announce: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Excite (or read a log), fit and write (module docstring); returns the report identification.json holds.
    ``series``: the excitation run's ``excitation.npz``, as ``track`` writes its series (decimated to 1 kHz, every
    tick, or none); the fit reads every tick either way."""
    excitation = excitation or ExcitationSettings()
    settings = settings or FitSettings()
    check_names([controller], CONTROLLERS, "controller")
    check_names([observer], OBSERVERS, "observer")
    description = load_robot(config)
    check_for_robot(config, description.nv)
    out = Path(out)
    timings: dict[str, float] = {}
    plant = None
    designed_report: dict[str, Any] | None = None
    if log is not None:
        if excitation_only:
            raise InputError("--excitation-only designs a motion to log; --log reads one: give one of them")
        motion = read_motion(log, description)
    else:
        if not excitation.duration > 0:
            raise InputError(f"--duration must be positive [s], got {excitation.duration}")
        scenario = None if excitation_only else Scenario.from_config(config)  # a bad config fails before the design
        started = time.perf_counter()
        designed = excitation_design.design(description, excitation.period, excitation.harmonics,
                                            excitation.candidates, excitation.refinements, excitation.seed,
                                            links=settings.links)
        timings["excitation_design_s"] = time.perf_counter() - started
        out.mkdir(parents=True, exist_ok=True)
        reference = out / "excitation.csv"
        excitation_design.write_reference(reference, designed.excitation, excitation.duration, description.dof_names)
        designed_report = design_report(designed, reference, excitation)
        if scenario is None:
            result = {"robot": config.name, "joints": list(description.dof_names), "excitation": designed_report,
                      "timings": timings}
            write_json(out / "identification.json", result)
            return result
        if announce is not None:
            announce(f"{config.name}: the excitation on the {plant_of(config).engine} plant: "
                     f"{scenario.uncertainty_summary()}")
        started = time.perf_counter()
        bar = _progress_bar(config, excitation.duration, show_progress)
        try:
            (run,) = excite([scenario], reference, excitation, controller, observer,
                            progress=bar.update if bar is not None else None)
        finally:
            if bar is not None:
                bar.close()
        timings["excitation_run_s"] = time.perf_counter() - started
        if series != "none":
            from ..plots import decimate
            from .runner import series_every

            every = series_every(config.simulation.control_period, series)
            (decimate(run, every) if every > 1 else run).save_npz(out / "excitation.npz")
        motion = from_log(run, description, "the excitation run")
        plant = plant_parameters(scenario, Regressor(description, settings.friction_smoothing, links=settings.links))
    started = time.perf_counter()
    try:
        fitted = fit(description, motion, settings)
    except StillJoints as error:
        if log is not None or controller == "proposed":
            raise
        # our own excitation run under a controller that does not adapt the drives: say what moves such a joint
        raise StillJoints(f"{error} (the {controller} controller did not move them along the excitation on this "
                          "plant, which may have far more inertia or friction there than the description states: "
                          "--controller proposed adapts the armature and friction on line)", error.joints) from None
    timings["fit_s"] = time.perf_counter() - started
    report = write_identified(out, config.name, description, fitted, motion, plant, settings)
    if designed_report is not None:
        report["excitation"] = designed_report
    report["timings"] = timings
    report["files"] = sorted(p.name for p in out.iterdir() if p.name in ("excitation.csv", "excitation.npz",
                                                                          "identified.toml", "plant.toml"))
    write_json(out / "identification.json", report)
    return report


def write_identified(out: Path, name: str, description: RobotModel, fitted: Fit, motion: Motion,
                     plant: tuple[np.ndarray, list[str]] | None, settings: FitSettings,
                     stem: str = "identified") -> dict[str, Any]:
    """``STEM.toml`` (the overlay) and, where the plant's values are known, ``plant.toml`` (``STEM_plant.toml``
    for another stem) into ``out``; returns the fit's report."""
    report = report_of(description, fitted, motion, plant)
    report["robot"] = name
    report["settings"] = dataclasses.asdict(settings)
    out.mkdir(parents=True, exist_ok=True)
    header = (f"The controller's model of {name}, identified from {motion.source} (python -m framework identify).\n"
              f"A config runs with it by [robot] overlay = \"{stem}.toml\", track by --overlay {stem}.toml.")
    (out / f"{stem}.toml").write_text(overlay_text(description, fitted.theta, fitted.regressor.layout, header),
                                      encoding="utf-8")
    if plant is not None:
        plant_file = "plant.toml" if stem == "identified" else f"{stem}_plant.toml"
        header = (f"The plant's own values in {name}'s excitation run: track --overlay {plant_file} runs the "
                  "controller on the plant's model (what identification aims at).")
        (out / plant_file).write_text(overlay_text(description, plant[0], fitted.regressor.layout, header),
                                      encoding="utf-8")
    return report


def _progress_bar(config: Config, duration: float, show: bool) -> Any:
    if not show:
        return None
    from tqdm import tqdm

    from ..simulation import tick_count

    return tqdm(total=tick_count(duration, config.simulation.control_period),
                desc=f"identify {config.name}: excitation", unit="tick", unit_scale=True, leave=False)
