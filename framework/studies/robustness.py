"""The robustness benchmark: CTC and the proposed controller on perturbed plants of every arm, in three sensing modes.

    python -m framework robustness [--robots a,b] [--draws N] [--modes ...] [--duration S]
                                   [--scheduler local:N | tcp://HOST:PORT] [--out DIR] [--quick]
    python -m framework robustness --resume DIR
    python -m framework robustness --identified ...
    python -m framework robustness --controller NAME ...   # NAME against CTC instead of the proposed controller

For each robot (default: every arm ``list-robots`` shows) and sensing mode, a
study (framework/studies/study.py) of N plants drawn around the robot's
description (``[perturbation]``, framework/perturbation.py, with the ranges
``PERTURBATION``; plant i is drawn with ``perturbation.seed = i``), each run
by CTC and by the proposed controller with the TOSM observer, on the robot's
default config otherwise (its n-DOF defaults and the synthetic uncertainty).
The modes (``MODES``): 10 kHz with ideal sensing (the paper's), and 1 kHz and
500 Hz with a 2¹⁶-count encoder and quarter-count noise (the rates of common
arms' real-time interfaces). The studies run together on one backend, their
rows streamed to ``DIR/ROBOT/MODE/sweep.csv``; ``--resume DIR`` finishes an
interrupted benchmark.

What it checks, per draw (a pair of runs, CTC and proposed, on one plant):

* *sound*: neither run diverges or leaves the robot's limits
  (framework/limits.py);
* *every joint*: proposed ≤ ``EVERY_JOINT`` × CTC in tracking RMS on every joint;
* *median joint*: the median over the joints of proposed / CTC ≤ ``MEDIAN_JOINT``;
* per run (both controllers): *velocity*: the TOSM observer's velocity RMS
  error ≤ ``VELOCITY_BOUND`` on every joint; *beats fd*: on the median joint,
  at most the finite difference's error on the run's own samples.

With ``--identified`` each drawn plant is first identified (framework/studies/identify.py: the excitation run
on that plant in the ``IDENTIFICATION_MODE`` sensing, the fit of every link's parameters as well as the
payload's and the drives', since every link of a drawn plant is drawn; the overlay written to
``DIR/ROBOT/identified/plantI.toml``), and both controllers then run with that model overlay, so that the
benchmark measures the controllers on models identified as a user would identify the arm; each draw is its own
study there (``DIR/ROBOT/MODE/plantI/``), as its overlay is its own. A draw that its excitation run cannot
identify is excited again under the proposed controller where CTC's run left a joint still (``identify``'s own
advice), and is otherwise (a joint neither run moves, a motion that leaves a base parameter unexcited: the fit's
own error) a result, not the benchmark's end: its report (``plantI.json``) says why, the run says so, both
controllers run that draw with the description's model (what its user is left with), and ``robustness.json``'s
``identification`` lists it under ``not_identified``.

The ratio checks count the draws where CTC's run stayed sound (a draw where
CTC diverges or leaves the limits has no baseline; it fails *sound*). ``TARGETS`` are the shares to reach.
``robustness.json`` holds the pass rates per arm, per mode and overall,
``robustness.png`` the per-joint proposed / CTC distribution, and ``worst/``
the worst draws as robot configs that ``track --config`` replays.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, PerturbationSection, plant_of, to_toml
from ..exceptions import InputError, StillJoints
from ..json_files import read_json, write_json
from ..memory import check_fits
from ..registry import CONTROLLERS as REGISTERED
from .parameter_sweep import read_rows, run_studies
from .study import Study, check_size, row_bytes, write_study
from .track import config_for, with_overrides, with_plant

#: The sensing modes: rate [Hz] and encoder (None: ideal).
MODES = {"ideal-10k": (10000.0, None), "quantised-1k": (1000.0, 2 ** 16), "quantised-500": (500.0, 2 ** 16)}
#: The plants drawn around each robot's description (framework/perturbation.py states each range).
PERTURBATION = PerturbationSection(mass=0.2, com=0.2, inertia=0.3, tool_mass=0.05, armature=1.0, damping=0.1,
                                   friction=0.05, dissipation=1.0)
#: The framework's plant integrates the drawn plants as MuJoCo's implicitfast does (semi-implicit Euler, the
#: dissipation implicit): a perturbed plant is a model of its own, one Pinocchio call per draw and stage, and
#: one call per step instead of RK4's four is what lets every arm's benchmark end in minutes. Its worst draws
#: replay on the same plant (worst/*.toml); with [plant] integrator = "RK4" they replay on RK4.
PLANT_INTEGRATOR = "implicitfast"
#: The plant's step in the modes slower than 2 kHz [s] (at 10 kHz: the control period): two steps a millisecond,
#: four times finer than MuJoCo's default.
QUANTISED_PLANT_STEP = 5e-4
#: What each check asks (module docstring) and the share of draws or runs that must pass it.
EVERY_JOINT, MEDIAN_JOINT, VELOCITY_BOUND = 1.05, 0.5, 0.02
TARGETS = {"sound": 1.0, "every_joint": 0.95, "median_joint": 0.90, "velocity": 0.95, "beats_fd": 1.0}
#: CTC and the proposed controller, the commands' defaults (framework/registry.py): the ratios are the second's
#: to the first's. ``--controller`` puts another registered controller in the second's place (its results keep
#: the second's keys in robustness.json; ``settings.controller`` names it).
CONTROLLERS = REGISTERED.defaults()
#: The worst draws written as configs.
WORST = 10
#: ``--identified``: the controllers an excitation runs under, the second only for a draw the first leaves a joint
#: still in (the proposed controller adapts the armature and friction that keep it there).
EXCITATION_CONTROLLERS = ("ctc", "proposed")
#: ``--identified``: each drawn plant is identified once, in this sensing mode, from identify's default excitation
#: (20 s), its fit without the bootstrap (the benchmark needs the estimate, not its spread).
IDENTIFICATION_MODE = "quantised-1k"


@dataclasses.dataclass(frozen=True)
class Settings:
    """One benchmark's settings (written to ``settings.json``, read back by ``--resume``)."""

    robots: tuple[str, ...]
    draws: int = 20
    modes: tuple[str, ...] = tuple(MODES)
    duration: float = 5.0
    plant: tuple[str | None, str | None, str | None, float | None] = (None, None, None, None)  # with_plant's
    identified: bool = False  # the controllers run with each drawn plant's identified model (module docstring)
    controller: str = CONTROLLERS[-1]  # the controller compared with CTC (--controller)

    @property
    def controllers(self) -> tuple[str, str]:
        """CTC and the controller compared with it, in the studies' order."""
        return (CONTROLLERS[0], self.controller)


def base_config(robot: str, mode: str, settings: Settings) -> Config:
    """The robot's default config in one sensing mode, with the perturbation's ranges."""
    rate, counts = MODES[mode]
    config = config_for(robot=robot)
    config = with_overrides(config, settings.duration, None, None, rate, counts,
                            None if counts is None else 0.25 * 2 * math.pi / counts)
    if rate < 1.0 / QUANTISED_PLANT_STEP:
        config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation,
                                                                            plant_step=QUANTISED_PLANT_STEP))
    if counts is None:
        config = dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, counts_per_revolution=None,
                                                                        noise=0.0))
    config = dataclasses.replace(config, perturbation=PERTURBATION, name=f"{robot}-{mode}")
    config = with_plant(config, *settings.plant)
    if plant_of(config).engine == "pinocchio" and config.plant.integrator is None:
        config = dataclasses.replace(config, plant=dataclasses.replace(config.plant, integrator=PLANT_INTEGRATOR))
    return config


def study_of(robot: str, mode: str, settings: Settings) -> Study:
    """The study of one robot and mode: the draws as a grid of perturbation seeds."""
    seeds = tuple(float(i) for i in range(settings.draws))
    study = Study(base_config(robot, mode, settings), settings.controllers, ("tosm",), {"perturbation.seed": seeds},
                  {}, 1,
                  0, max(1, settings.draws))
    check_size(study)
    return study


def overlay_path(out: Path, robot: str, seed: int) -> Path:
    """Where ``--identified`` keeps draw ``seed``'s identified model."""
    return Path(out).resolve() / robot / "identified" / f"plant{seed}.toml"


def draw_config(robot: str, mode: str, seed: int, settings: Settings, out: Path) -> Config:
    """Draw ``seed``'s config in ``mode``: the study's scenario, with its identified model under ``--identified``."""
    config = study_of(robot, mode, settings).config(seed)
    if not settings.identified:
        return config
    overlay = overlay_path(out, robot, seed)
    if not overlay.is_file() and not_identified(out, robot, seed) is not None:
        return config  # the fit could not identify this draw: the description's model (module docstring)
    return dataclasses.replace(config, robot=dataclasses.replace(config.robot, overlay=str(overlay)))


def not_identified(out: Path, robot: str, seed: int) -> str | None:
    """Why draw ``seed`` of ``robot`` could not be identified, as its report says (None: it was, or is not yet)."""
    path = overlay_path(out, robot, seed).with_suffix(".json")
    if not path.is_file():
        return None
    report = read_json(path, "draw's identification report")
    return report.get("not_identified") if isinstance(report, dict) else None


def identify_draws(robot: str, settings: Settings, out: Path, show_progress: bool = True) -> None:
    """Identify every drawn plant of ``robot`` without an overlay yet (module docstring): one excitation, run on
    all of them in one batch, one fit each; the overlays and each fit's report go to ``DIR/ROBOT/identified/``."""
    from ..identification.least_squares import FitSettings, fit
    from ..identification.motion import from_log
    from ..identification.regressor import Regressor
    from ..scenario import Scenario, load_robot
    from .identify import ExcitationSettings, design_report, excite, plant_parameters, write_identified

    todo = [i for i in range(settings.draws) if not overlay_path(out, robot, i).with_suffix(".json").is_file()]
    if not todo:
        return
    folder = overlay_path(out, robot, 0).parent
    folder.mkdir(parents=True, exist_ok=True)
    study = study_of(robot, IDENTIFICATION_MODE, settings)
    description = load_robot(study.base)
    excitation, fitting = ExcitationSettings(), FitSettings(bootstrap=0, links=True)
    from ..identification import excitation as excitation_design

    designed = excitation_design.design(description, excitation.period, excitation.harmonics, excitation.candidates,
                                        excitation.refinements, excitation.seed, links=True)
    reference = folder / "excitation.csv"
    excitation_design.write_reference(reference, designed.excitation, excitation.duration, description.dof_names)
    write_json(folder / "excitation.json", design_report(designed, reference, excitation))
    scenarios = [Scenario.from_config(study.config(i)) for i in todo]
    if show_progress:
        print(f"robustness: identifying {len(todo)} drawn plants of {robot}", flush=True)
    regressor = Regressor(description, fitting.friction_smoothing, links=True)

    def fitted_or_error(i: int, log: Any, controller: str) -> Any:
        try:
            motion = from_log(log, description, f"draw {i}'s excitation run under {controller}")
            return motion, fit(description, motion, fitting)
        except InputError as error:
            return error

    results: dict[int, Any] = {}
    remaining = list(range(len(todo)))  # the draws to excite under the next controller
    for controller in EXCITATION_CONTROLLERS:
        logs = excite([scenarios[r] for r in remaining], reference, excitation, controller)
        for r, log in zip(remaining, logs, strict=True):
            result = fitted_or_error(todo[r], log, controller)
            if r not in results or not isinstance(result, InputError):  # the first error is the one reported
                results[r] = result
        # a joint this controller's run leaves still: the excitation again under the next (module docstring)
        remaining = [r for r in remaining if isinstance(results[r], StillJoints)]
        if not remaining:
            break
    for r, (i, scenario) in enumerate(zip(todo, scenarios, strict=True)):
        result = results[r]
        if isinstance(result, InputError):  # the draw's result: it runs with the description's model
            write_json(folder / f"plant{i}.json", {"robot": robot, "draw": i, "not_identified": str(result)})
            if show_progress:
                print(f"robustness: {robot} draw {i} not identified ({result}); both controllers run it with the "
                      "description's model", flush=True)
            continue
        motion, fitted = result
        report = write_identified(folder, f"{robot} draw {i}", description, fitted, motion,
                                  plant_parameters(scenario, regressor), fitting, stem=f"plant{i}")
        write_json(folder / f"plant{i}.json", report)


def _identification_summary(settings: Settings, out: Path) -> dict[str, Any]:
    """Per robot, over its draws: the fit's worst joint's torque residual (a share of its torque RMS), the condition
    number, and, of the parameters the data alone set (the others are parts of base combinations), the tool mass's
    and each armature's error against the drawn plant's; and the draws it could not identify, each with why."""
    from ..identification.least_squares import IDENTIFIED_ALONE

    summary: dict[str, Any] = {}
    for robot in settings.robots:
        residual, condition, tool, armature = [], [], [], []
        failed: list[dict[str, Any]] = []
        for i in range(settings.draws):
            path = overlay_path(out, robot, i).with_suffix(".json")
            if not path.is_file():
                continue
            report = read_json(path, "draw's identification report")
            if "not_identified" in report:
                failed.append({"draw": i, "reason": report["not_identified"]})
                continue
            residual.append(max(r / t for r, t in zip(report["residual_rms"], report["torque_rms"]) if t > 0))
            condition.append(report["condition_number"])
            estimates, errors = report["estimates"], report.get("plant_errors", {})
            if (errors.get("added_mass_relative") is not None
                    and estimates["payload.m"]["identifiable"] > IDENTIFIED_ALONE):
                tool.append(abs(errors["added_mass_relative"]))
            armature += [abs(x) for x, joint in zip(errors.get("armature_relative", []), report["joints"])
                         if x is not None and estimates[f"armature.{joint}"]["identifiable"] > IDENTIFIED_ALONE]

        def median(values: list[float]) -> float | None:
            return float(np.median(values)) if values else None

        summary[robot] = {"draws": len(residual), "residual_share_median": median(residual),
                          "residual_share_max": max(residual) if residual else None,
                          "condition_number_median": median(condition),
                          "tool_mass_error_median": median(tool), "tool_mass_identified_alone": len(tool),
                          "armature_error_median": median(armature), "armatures_identified_alone": len(armature),
                          "not_identified": failed}
    return summary


def robustness(settings: Settings, out: Path, *, scheduler: str | None = None, resume: bool = False,
               show_progress: bool = True) -> dict[str, Any]:
    """Run (or finish) the benchmark into ``out``; returns what ``robustness.json`` holds."""
    out = Path(out)
    for mode in settings.modes:
        if mode not in MODES:
            raise InputError(f'unknown sensing mode "{mode}"; valid modes are {list(MODES)}')
    if settings.draws < 1:
        raise InputError(f"--draws must be at least 1, got {settings.draws}")
    if settings.controller not in REGISTERED or settings.controller == CONTROLLERS[0]:
        raise InputError(f'--controller "{settings.controller}": expected a controller to compare with '
                         f"{CONTROLLERS[0]}, one of {[name for name in REGISTERED if name != CONTROLLERS[0]]}")
    runs = float(settings.draws) * len(settings.robots) * len(settings.modes) * len(CONTROLLERS)
    check_fits(runs * row_bytes(7), f"the benchmark ({runs:,.0f} runs)", "fewer --draws, robots or modes")
    entries: list[tuple[Path | None, Path, bool]] = []
    for robot in settings.robots:
        if settings.identified:
            identify_draws(robot, settings, out, show_progress)
        for mode in settings.modes:
            for folder, study in _studies(robot, mode, settings, out):
                if resume and (folder / "sweep.json").is_file():
                    entries.append((None, folder, True))
                else:
                    entries.append((write_study(study(), folder), folder, False))
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "settings.json", dataclasses.asdict(settings))
    # robustness.png draws every study's ratios: the studies' own figures (16 s for a 23-joint arm) are left out
    run_studies(entries, scheduler=scheduler, show_progress=show_progress, description="robustness", figures=False)
    return evaluate(settings, out)


def _studies(robot: str, mode: str, settings: Settings, out: Path) -> list[tuple[Path, Any]]:
    """The studies of one robot and mode, each (its folder, a function building it): the draws as one grid, or,
    under ``--identified``, one study per draw (its overlay its own)."""
    if not settings.identified:
        return [(out / robot / mode, lambda: study_of(robot, mode, settings))]

    def one(seed: int) -> Any:
        return lambda: Study(draw_config(robot, mode, seed, settings, out), settings.controllers, ("tosm",), {}, {}, 1,
                             0, 1)

    return [(out / robot / mode / f"plant{seed}", one(seed)) for seed in range(settings.draws)]


#: settings.json's keys and what each holds (checked key by key on resume).
SETTINGS_KEYS = ("robots", "draws", "modes", "duration", "plant", "identified", "controller")
#: The most draws per robot and mode a benchmark takes (its memory is checked too, framework/memory.py).
MAX_DRAWS = 10 ** 6
#: The longest run [s] (as --duration).
MAX_DURATION = 1e12


def resume_settings(out: Path) -> Settings:
    """The settings a benchmark in ``out`` was started with, read back from its ``settings.json`` as typed data:
    every key there and of its type and range, or an InputError naming the file and the key."""
    path = Path(out) / "settings.json"
    if not path.is_file():
        raise InputError(f"{out}: nothing to resume (no settings.json)")
    values = read_json(path, "benchmark's settings.json")

    def bad(key: str, expected: str) -> InputError:
        shown = values.get(key) if isinstance(values, dict) else values
        return InputError(f"{path}: key '{key}': expected {expected}, got {json.dumps(shown)}; the benchmark's "
                          "settings.json is damaged: start again with a new --out")

    if not isinstance(values, dict):
        raise InputError(f"{path}: the benchmark's settings.json is damaged (not a JSON object); start again with "
                         "a new --out")
    missing = [key for key in SETTINGS_KEYS if key not in values]
    unknown = sorted(set(values) - set(SETTINGS_KEYS))
    if missing or unknown:
        raise InputError(f"{path}: the benchmark's settings.json is damaged ("
                         + "; ".join(([f"no {missing}"] if missing else []) + ([f"unknown keys {unknown}"] if unknown
                                                                                 else []))
                         + "); start again with a new --out")
    robots, modes = values["robots"], values["modes"]
    if not _names(robots):
        raise bad("robots", "a non-empty list of robot names, none twice")
    if not _names(modes) or any(mode not in MODES for mode in modes):
        raise bad("modes", f"a non-empty list of sensing modes from {list(MODES)}, none twice")
    draws = values["draws"]
    if not isinstance(draws, int) or isinstance(draws, bool) or not 1 <= draws <= MAX_DRAWS:
        raise bad("draws", f"a whole number from 1 to {MAX_DRAWS}")
    duration = values["duration"]
    if not _number(duration) or not 0 < duration <= MAX_DURATION:
        raise bad("duration", f"a number of seconds > 0 and ≤ {MAX_DURATION:g}")
    plant = values["plant"]
    from ..plants import PLANTS

    if not (isinstance(plant, list) and len(plant) == 4 and (plant[0] is None or plant[0] in PLANTS)
            and plant[1] is None and plant[2] is None
            and (plant[3] is None or (_number(plant[3]) and 0 < plant[3] <= 1.0))):
        raise bad("plant", f"[engine, null, null, timestep]: an engine from {list(PLANTS)} or null, and a MuJoCo "
                           "time step > 0 and ≤ 1 [s] or null")
    if not isinstance(values["identified"], bool):
        raise bad("identified", "true or false")
    controller = values["controller"]
    if not (isinstance(controller, str) and controller in REGISTERED and controller != CONTROLLERS[0]):
        raise bad("controller", f"a controller to compare with {CONTROLLERS[0]}, from {list(REGISTERED)}")
    return Settings(tuple(robots), draws, tuple(modes), float(duration),
                    (plant[0], None, None, None if plant[3] is None else float(plant[3])), values["identified"],
                    controller)


def _names(value: Any) -> bool:
    """Whether ``value`` is a non-empty list of non-empty strings, none twice."""
    return (isinstance(value, list) and bool(value) and all(isinstance(x, str) and x.strip() for x in value)
            and len(set(value)) == len(value))


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


# -- reading the results ----------------------------------------------------------------------

def _pairs(folder: Path, controllers: tuple[str, str], seed: int | None = None
           ) -> tuple[list[str], list[tuple[int, dict, dict]]]:
    """The joints and, per draw, (seed, CTC's row, the compared controller's row); ``seed``: the draw of a
    one-draw study (``--identified``)."""
    joints, rows = read_rows(folder)
    by = {(r["scenario"], r["controller"]): r for r in rows}
    seeds = sorted({r["scenario"] for r in rows})
    first, second = controllers
    return joints, [(s if seed is None else seed, by[(s, first)], by[(s, second)]) for s in seeds
                    if (s, first) in by and (s, second) in by]


def _pairs_of(robot: str, mode: str, settings: Settings, out: Path) -> tuple[list[str], list[tuple[int, dict, dict]]]:
    """:func:`_pairs` over the robot and mode's studies."""
    if not settings.identified:
        return _pairs(out / robot / mode, settings.controllers)
    joints: list[str] = []
    pairs: list[tuple[int, dict, dict]] = []
    for seed in range(settings.draws):
        joints, found = _pairs(out / robot / mode / f"plant{seed}", settings.controllers, seed)
        pairs += found
    return joints, pairs


def _sound(row: dict) -> bool:
    return not row["diverged"] and not row["limits"] and all(np.isfinite(row["tracking_rms"]))


def _checks(ctc: dict, proposed: dict) -> dict[str, Any]:
    """The checks of one draw (module docstring): None where a check does not apply."""
    result: dict[str, Any] = {"sound": _sound(proposed) and _sound(ctc)}
    if _sound(ctc) and _sound(proposed):
        ratio = np.array(proposed["tracking_rms"]) / np.maximum(np.array(ctc["tracking_rms"]), 1e-300)
        result.update(ratio=ratio.tolist(), every_joint=bool(np.all(ratio <= EVERY_JOINT)),
                      median_joint=bool(np.median(ratio) <= MEDIAN_JOINT))
    elif _sound(ctc):  # the proposed run failed where CTC's did not
        result.update(ratio=None, every_joint=False, median_joint=False)
    else:
        result.update(ratio=None, every_joint=None, median_joint=None)
    for name, row in (("ctc", ctc), ("proposed", proposed)):
        velocity, fd = np.array(row["velocity_rms"]), np.array(row["fd_velocity_rms"])
        result[f"velocity_{name}"] = bool(_sound(row) and np.all(velocity <= VELOCITY_BOUND))
        result[f"beats_fd_{name}"] = bool(_sound(row) and np.median(velocity) <= np.median(fd))
    return result


def _rate(values: Sequence[bool | None]) -> float | None:
    counted = [v for v in values if v is not None]
    return float(np.mean(counted)) if counted else None


def _rates(checks: list[dict]) -> dict[str, Any]:
    """The share of draws (or runs) passing each check, and the counts."""
    rates: dict[str, Any] = {name: _rate([c[name] for c in checks]) for name in ("sound", "every_joint",
                                                                                 "median_joint")}
    rates["velocity"] = _rate([c[f"velocity_{n}"] for c in checks for n in CONTROLLERS])
    rates["beats_fd"] = _rate([c[f"beats_fd_{n}"] for c in checks for n in CONTROLLERS])
    rates["draws"] = len(checks)
    rates["draws_without_baseline"] = sum(1 for c in checks if c["every_joint"] is None)
    rates["met"] = {name: rates[name] is not None and rates[name] >= target for name, target in TARGETS.items()}
    return rates


def evaluate(settings: Settings, out: Path) -> dict[str, Any]:
    """Read every study's rows in ``out``, write ``robustness.json``, ``robustness.png`` and ``worst/``."""
    per: dict[tuple[str, str], list[dict]] = {}
    draws: list[dict[str, Any]] = []
    for robot in settings.robots:
        for mode in settings.modes:
            joints, pairs = _pairs_of(robot, mode, settings, out)
            per[(robot, mode)] = []
            for seed, ctc, proposed in pairs:
                check = _checks(ctc, proposed)
                per[(robot, mode)].append(check)
                draws.append({"robot": robot, "mode": mode, "seed": seed, "joints": joints, **check,
                              "ctc": {k: ctc[k] for k in ("tracking_rms", "velocity_rms", "limits", "diverged")},
                              "proposed": {k: proposed[k] for k in ("tracking_rms", "velocity_rms", "limits",
                                                                    "diverged")}})
    every = [c for checks in per.values() for c in checks]
    result = {
        "settings": dataclasses.asdict(settings),
        "perturbation": dataclasses.asdict(PERTURBATION),
        "targets": TARGETS, "bounds": {"every_joint": EVERY_JOINT, "median_joint": MEDIAN_JOINT,
                                       "velocity": VELOCITY_BOUND},
        "overall": _rates(every),
        "by_mode": {mode: _rates([c for (_, m), checks in per.items() if m == mode for c in checks])
                    for mode in settings.modes},
        "by_robot": {robot: _rates([c for (r, _), checks in per.items() if r == robot for c in checks])
                     for robot in settings.robots},
        "worst": _write_worst(draws, settings, out),
    }
    if settings.identified:
        result["identification"] = _identification_summary(settings, out)
    write_json(out / "robustness.json", result)
    _figure(draws, settings, out / "robustness.png")
    return result


def _badness(draw: dict) -> float:
    """How bad a draw is: a run that diverged or left the limits first, then the proposed controller's worst
    joint's ratio to CTC."""
    if not draw["sound"]:
        return math.inf
    if draw["ratio"] is None:
        return 0.0
    return float(max(draw["ratio"]))


def _write_worst(draws: list[dict], settings: Settings, out: Path) -> list[dict]:
    """The worst draws as replayable configs in ``out/worst/``; their list."""
    folder = out / "worst"
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.toml"):
        old.unlink()
    worst = sorted(draws, key=_badness, reverse=True)[:WORST]
    listed = []
    for draw in worst:
        config = draw_config(draw["robot"], draw["mode"], int(draw["seed"]), settings, out)
        name = f"{draw['robot']}-{draw['mode']}-plant{int(draw['seed'])}.toml"
        header = (f"# The robustness benchmark's draw {int(draw['seed'])} of {draw['robot']} ({draw['mode']}).\n"
                  f"# Replay: python -m framework track --config {name}\n")
        (folder / name).write_text(header + to_toml(dataclasses.replace(config, name=name[:-5])))
        worst_ratio = None if draw["ratio"] is None else float(max(draw["ratio"]))
        listed.append({"config": f"worst/{name}", "robot": draw["robot"], "mode": draw["mode"],
                       "seed": int(draw["seed"]), "sound": draw["sound"], "worst_joint_ratio": worst_ratio,
                       "ctc_limits": draw["ctc"]["limits"], "ctc_diverged": draw["ctc"]["diverged"],
                       "proposed_limits": draw["proposed"]["limits"],
                       "proposed_diverged": draw["proposed"]["diverged"]})
    return listed


def _figure(draws: list[dict], settings: Settings, path: Path) -> None:
    """Per mode, the per-joint proposed / CTC tracking ratio of every draw, one box per robot (log scale)."""
    from ..plots import _pyplot

    plt = _pyplot()
    modes = list(settings.modes)
    fig, axes = plt.subplots(len(modes), 1, figsize=(max(6.0, 0.55 * len(settings.robots) + 2), 3.2 * len(modes)),
                             squeeze=False)
    for ax, mode in zip(axes[:, 0], modes, strict=True):
        data = []
        for robot in settings.robots:
            ratios = [x for d in draws if d["robot"] == robot and d["mode"] == mode and d["ratio"] is not None
                      for x in d["ratio"]]
            data.append([x for x in ratios if x > 0 and math.isfinite(x)] or [np.nan])
        ax.boxplot(data, widths=0.6, showfliers=True)
        ax.axhline(EVERY_JOINT, color="tab:red", lw=0.8, ls="--", label=f"{EVERY_JOINT:g} × CTC")
        ax.axhline(MEDIAN_JOINT, color="tab:green", lw=0.8, ls=":", label=f"{MEDIAN_JOINT:g} × CTC")
        ax.set_yscale("log")
        ax.set_xticks(range(1, len(settings.robots) + 1), list(settings.robots), rotation=60, ha="right",
                      fontsize="x-small")
        ax.set_ylabel(f"{settings.controller} / CTC, per joint")
        ax.set_title(f"{mode}: tracking RMS ratio over {settings.draws} perturbed plants per arm", fontsize="small")
        ax.grid(alpha=0.3, which="both", axis="y")
        ax.legend(fontsize="x-small", loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
