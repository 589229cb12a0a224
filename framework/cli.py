"""Command line: ``python -m framework <command>`` (also installed as ``framework``).

Exit codes: 0 success, 2 bad input (file, config key, value, name),
3 a run diverged, 1 any other framework error, 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import endings
from .cli_types import names, number, numbers, scheduler, whole
from .config import Config
from .controllers import CONTROLLERS
from .descriptions import kinds
from .exceptions import FrameworkError, InputError
from .observers import OBSERVERS
from .output_lock import output_lock
from .plants import PLANTS

#: --duration: a run's length [s] (its cost against memory is checked where the run is built).
DURATION = number(0, strict=True, high=1e12, unit=" [s]")
#: --plant-timestep: MuJoCo's step [s] (at most a second: no arm's dynamics are resolved by a longer one).
PLANT_TIMESTEP = number(0, strict=True, high=1.0, unit=" [s]")
#: --rate at most [Hz] (no robot's control loop runs faster; beyond, the plant step underflows).
MAX_RATE = 1e6
#: The most worker processes or threads an option asks for.
MAX_PROCESSES = 1024

EPILOG = ("exit codes: 0 success, 1 other framework error, 2 bad input, 3 a run diverged or left the robot's limits, "
          "130 / 143 / 129 stopped by SIGINT (Ctrl-C) / SIGTERM / SIGHUP, the finished part written")


def _g(x: float | None, spec: str = ".3g") -> str:
    """A number for a table: "—" where there is none (None, NaN, ±inf: a run that diverged has no RMS)."""
    import math

    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def _series_written(series: str) -> str:
    return "" if series == "none" else " and one .npz time series per run"


def _format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(str(x)) for x in column) for column in zip(header, *rows)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(header, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(str(x).ljust(w) for x, w in zip(row, widths)) for row in rows]
    return "\n".join(lines)


def _exit_code(metrics: dict, out: str) -> int:
    """130 if a Ctrl-C cut the runs short (their finished part is written), 3 (and a message per run) if any
    run diverged or left the robot's limits (framework/limits.py), else 0."""
    for label, message in metrics["diverged"].items():
        print(f"error: run {label}: {message}", file=sys.stderr)
    for label, messages in metrics.get("limits_left", {}).items():
        for message in messages:
            print(f"error: run {label} left the robot's limits: {message}", file=sys.stderr)
    if metrics.get("figures_left_out"):
        print(f"note: {', '.join(metrics['figures_left_out'])} not drawn: the {endings.ENDING_BUDGET:g} s a stopped "
              "command takes to end ran out (the metrics and series are written)", file=sys.stderr)
    if metrics.get("interrupted"):
        not_started = metrics.get("runs_not_started") or []
        print(f"interrupted ({endings.signal_name()}): wrote the finished part of the runs to {out}"
              + (f" (not started: {', '.join(not_started)})" if not_started else ""), file=sys.stderr)
        return endings.exit_code()
    if endings.stop_requested():  # the signal came once the runs had ended: all of it was written first
        print(f"interrupted ({endings.signal_name()}) after the runs had ended: wrote all of them to {out}",
              file=sys.stderr)
        return endings.exit_code()
    return 3 if metrics["diverged"] or metrics.get("limits_left") else 0


def _add_series_option(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--every-tick", dest="series", action="store_const", const="every-tick", default="decimated",
                       help="write every control tick to the .npz series (default: at 1 kHz at most; the metrics "
                            "use every tick either way)")
    group.add_argument("--no-series", dest="series", action="store_const", const="none",
                       help="write no .npz series")


def _kernels_ready(*configs: Config) -> None:
    """Say once, on the first run after installing, that the kernels are being compiled (the progress bar
    would sit at 0 % meanwhile), and compile them; before that, load each of ``configs``' robot and reference,
    so that a bad description or config is refused now, not after the compiling."""
    from .warm_up import compiled, warm_up

    if not compiled():
        from .scenario import Scenario

        for config in configs:
            Scenario.from_config(config).trajectory  # noqa: B018 (its checks are the point)
        print("compiling the simulation kernels (once after installing, 20–60 s)...", file=sys.stderr,
              flush=True)
        warm_up()


def _viewer_session(args: argparse.Namespace, config: Any, title: str) -> Any:
    """The live view and/or replay the viewer options ask for (None if none); started before any run."""
    live = args.viz or args.zmq_url is not None
    if args.realtime_factor is not None and not live:
        raise InputError("--realtime-factor paces the live view; add --viz")
    if not live and args.html is None:
        return None
    from .scenario import load_robot
    from .viz import ViewerSession

    factor = 1.0 if args.realtime_factor is None else args.realtime_factor
    return ViewerSession(load_robot(config), live=live, zmq_url=args.zmq_url, realtime_factor=factor,
                         html=args.html, title=title)


def _add_sensing_options(parser: argparse.ArgumentParser) -> None:
    sensing = parser.add_argument_group("sensing (override the config's [simulation] and [sensor])")
    sensing.add_argument("--rate", type=number(0, strict=True, high=MAX_RATE, unit=" [Hz]"), metavar="HZ",
                         help="sampling and control rate [Hz]")
    sensing.add_argument("--counts-per-rev", type=whole(1), metavar="N", help="encoder counts per revolution")
    sensing.add_argument("--noise", type=number(0, high=1.0, unit=" [rad]"), metavar="RAD",
                         help="encoder noise standard deviation [rad]")
    sensing.add_argument("--delay", type=whole(0), metavar="SAMPLES", help="measurement delay [samples]")


def _reproduce(args: argparse.Namespace) -> int:
    from .config import load_config
    from .studies.reproduce import LIVE_RUN, PAPER_CONFIG, reproduce

    config_path = Path(args.config) if args.config else PAPER_CONFIG
    config = load_config(config_path)
    session = _viewer_session(args, config, f"reproduce: {LIVE_RUN}")
    try:
        _kernels_ready(config)
        metrics = reproduce(Path(args.out), config_path, duration=args.duration, workers=args.workers,
                            monitor=session.monitor if session else None, series=args.series)
    finally:
        if session:
            session.close()
    joints = metrics["joints"]
    rows = []
    for label, key in (("CTC (TOSM)", "ctc"), ("proposed (TOSM)", "proposed")):
        if key in metrics["tracking"]:
            rows.append([f"tracking rms [rad] {label}"] + [_g(x, ".4g") for x in metrics["tracking"][key]["rms"]])
    for label, key in (("TOSM", "tosm"), ("SOSM", "sosm")):
        if key not in metrics["velocity"]:
            continue
        v = metrics["velocity"][key]
        rows.append([f"velocity rms [rad/s] {label}"] + [_g(x, ".4g") for x in v["rms"]])
        rows.append([f"chattering [rad/s] {label}"] + [_g(x, ".4g") for x in v["chattering"]])
    print(_format_table([f"metric (t ≥ {metrics['metrics_from_s']:g} s)"] + joints, rows))
    print(f"wrote {args.out}/metrics.json, velocity.png, velocity_error.png, tracking_error.png"
          + _series_written(args.series))
    return _exit_code(metrics, args.out)


def _gamma_sweep(args: argparse.Namespace) -> int:
    from .studies.gamma_sweep import gamma_sweep

    rows = gamma_sweep(Path(args.out), args.values, workers=args.workers)
    table = [[("—" if r["gamma"] is None else f"{r['gamma']:g}"), r["controller"]]
             + [_g(x, ".4g") for x in r["rms"]] + [" ".join(_g(x, ".3f") for x in r["ratio_to_ctc"])]
             for r in rows]
    print(_format_table(["Γ [1/s]", "controller", "rms joint1 [rad]", "rms joint2 [rad]", "ratio to CTC"],
                        table))
    print(f"wrote {args.out}/gamma_sweep.json, and the study's own sweep.csv, sweep.json and sweep.png")
    return 0


def _track(args: argparse.Namespace) -> int:
    from .identification.overlay import with_overlay
    from .studies.track import as_described, live_run, track, with_overrides, with_plant

    config = with_overrides(_robot_config(args), args.duration, args.seed,
                            args.torque_limits, args.rate, args.counts_per_rev, args.noise, args.delay)
    config = with_plant(config, args.plant, args.plant_model, args.joint_map, args.plant_timestep)
    if args.as_described:
        config = as_described(config)
    config = with_overlay(config, args.overlay)
    controllers, observers = args.controller, args.observer
    session = _viewer_session(args, config, f"track {config.name}: {live_run(controllers, observers)}")
    try:
        _kernels_ready(config)
        metrics = track(config, Path(args.out), controllers, observers, workers=args.workers,
                        monitor=session.monitor if session else None, series=args.series,
                        announce=lambda line: print(line, file=sys.stderr))
    finally:
        if session:
            session.close()
    joints = metrics["joints"]
    rows = []
    for c in controllers:
        for o in observers:
            label = f"{c}_{o}"
            if label not in metrics["tracking"]:
                continue
            if label in metrics["diverged"]:  # its numbers are not results: see the error below
                rows.append([f"{c} + {o}", "DIVERGED (see below)"] + ["—"] * len(joints))
                continue
            tracking = metrics["tracking"][label]
            rows.append([f"{c} + {o}", "tracking rms [rad]"] + [_g(x) for x in tracking["rms"]])
            if label in metrics["does_not_follow"]:
                rows.append([f"{c} + {o}", "follows the reference"]
                            + ["yes" if f else "NO" for f in tracking["follows"]])
            rows.append([f"{c} + {o}", "velocity rms [rad/s]"]
                        + [_g(x, ".3g") for x in metrics["velocity"][label]["rms"]])
            saturation = metrics.get("saturation", {}).get(label)
            if saturation and any(saturation["ticks"]):
                rows.append([f"{c} + {o}", "saturated [% ticks]"] + [_g(100 * x) for x in saturation["fraction"]])
            limits = metrics["limits"][label]
            for name, key in (("peak |q̇| / limit", "peak_velocity_ratio"), ("peak |τ| / limit", "peak_torque_ratio")):
                rows.append([f"{c} + {o}", name] + [_g(x) for x in limits[key]])
            if label in metrics["limits_left"]:
                rows.append([f"{c} + {o}", "LEFT THE LIMITS"] + ["see below"] * len(joints))
    print(_format_table(["run", f"metric (t ≥ {metrics['metrics_from_s']:g} s)"] + list(joints), rows))
    for label, found in metrics.get("estimates", {}).items():
        plant = "" if found["plant_mass"] is None else f", the plant's {found['plant_mass']:.4g} kg"
        print(f"{label.replace('_', ' + ', 1)}: the mass of the body '{found['payload_joint']}' moves estimated "
              f"{found['estimated_mass']:.4g} kg at the end (the controller's model's {found['model_mass']:.4g} kg"
              f"{plant})")
    for label, lagging in metrics["does_not_follow"].items():
        tracking = metrics["tracking"][label]
        ratios = [tracking["rms"][joints.index(n)] / tracking["reference_rms"][joints.index(n)] for n in lagging]
        listed = ", ".join(f"'{n}' ({r:.2g} ×)" for n, r in zip(lagging, ratios))
        print(f"note: {label.replace('_', ' + ', 1)}: {listed} do{'es' if len(lagging) == 1 else ''} not follow the "
              "reference (tracking RMS at or above the reference's own RMS motion, ratio in brackets)", file=sys.stderr)
    for note in metrics["notes"]:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {args.out}/metrics.json, tracking_error.png, velocity_error.png, torque.png"
          + (", payload_mass.png" if metrics.get("estimates") else "") + _series_written(args.series))
    return _exit_code(metrics, args.out)


def _identify(args: argparse.Namespace) -> int:
    from .identification.least_squares import FitSettings
    from .studies.identify import ExcitationSettings, identify
    from .studies.track import as_described, with_overrides, with_plant

    config = with_overrides(_robot_config(args), None, args.seed, None, args.rate, args.counts_per_rev, args.noise,
                            args.delay)
    config = with_plant(config, *_plant_options(args))
    if args.as_described:
        config = as_described(config)
    excitation = ExcitationSettings(args.duration, args.period, args.harmonics, args.candidates,
                                    seed=args.excitation_seed)
    settings = FitSettings(window=args.window, bootstrap=args.bootstrap, trim=args.trim, seed=args.excitation_seed,
                           links=args.all_links)
    if args.log is None and not args.excitation_only:
        _kernels_ready()
    report = identify(config, Path(args.out), log=None if args.log is None else Path(args.log), excitation=excitation,
                      settings=settings, controller=args.controller, observer=args.observer,
                      excitation_only=args.excitation_only, series=args.series,
                      announce=lambda line: print(line, file=sys.stderr))
    joints = report["joints"]
    if args.excitation_only:
        design = report["excitation"]
        print(_format_table(["excitation", *joints], [
            ["position / half-range", *(_g(x, ".2f") for x in design["peak_position_fraction"])],
            ["velocity / limit", *(_g(x, ".2f") for x in design["peak_velocity_fraction"])],
            ["torque / effort limit", *(_g(x, ".2f") for x in design["peak_torque_fraction"])]]))
        print(f"condition number {design['condition_number']:.3g}; wrote {args.out}/excitation.csv and "
              "identification.json")
        return 0
    rows = []
    units = {"armature": "[kg·m²]", "damping": "[N·m·s/rad]", "friction": "[N·m]"}
    for term, drive in report["drives"].items():
        rows.append([f"{term} {units[term]}"] + [f"{_g(x, '.4g')} ± {_g(e, '.2g')}"
                                                 for x, e in zip(drive["value"], drive["spread"])])
        if "plant" in drive:
            rows.append([f"  the plant's {term}"] + [_g(x, ".4g") for x in drive["plant"]])
    rows.append(["residual / torque RMS"] + [f"{_g(r, '.3g')} / {_g(t, '.3g')}"
                                             for r, t in zip(report["residual_rms"], report["torque_rms"])])
    print(_format_table(["drive terms", *joints], rows))
    links = report.get("links")
    if links:
        from .identification.least_squares import IDENTIFIED_ALONE

        alone = {joint: report["estimates"].get(f"link.{joint}.m", {}).get("identifiable", 1.0) > IDENTIFIED_ALONE
                 for joint in links}
        rows = [["identified mass [kg]", *(_g(link["mass"], ".4g") if alone[joint] else "(combination)"
                                           for joint, link in links.items())],
                ["described mass [kg]", *(_g(link["described_mass"], ".4g") for link in links.values())]]
        if all("plant_mass" in link for link in links.values()):
            rows.append(["the plant's mass [kg]", *(_g(link["plant_mass"], ".4g") for link in links.values())])
        print(_format_table(["links", *links], rows))
        if not all(alone.values()):
            print("note: a mass marked (combination) enters the torques only in base combinations with other "
                  "parameters: the data set those combinations, not the mass itself (its value in "
                  "identification.json and identified.toml is one of many that give the same torques)",
                  file=sys.stderr)
    payload = report.get("payload")
    if payload is not None:
        spread = payload["spread"]["mass"]
        plant = f" (the plant's: {payload['plant_mass']:.5g} kg)" if "plant_mass" in payload else ""
        print(f"payload at '{payload['joint']}': {payload['mass']:.5g} ± {_g(spread, '.2g')} kg{plant}, "
              f"{payload['added_mass']:+.4g} kg on the description's {payload['described_mass']:.4g} kg; centre of "
              f"mass {', '.join(f'{x:.4g}' for x in payload['center_of_mass'])} m")
    print(f"condition number {report['condition_number']:.3g} ({report['base_parameters']} base parameters of "
          f"{report['parameters']}); {report['rows']} samples from {report['source']}"
          + ("; the least-squares estimate was projected onto physically consistent values" if report["projected"]
             else ""))
    for other in report.get("plant_terms_not_identified", []):
        print(f"note: the plant also has a {other} term, which no drive term states", file=sys.stderr)
    print(f"wrote {args.out}/identified.toml (track --overlay), identification.json"
          + (", plant.toml" if "plant.toml" in report["files"] else "")
          + ("" if args.log is not None else ", excitation.csv" + (", excitation.npz" if args.series != "none"
                                                                  else "")))
    return 0


def _check_defaults(args: argparse.Namespace) -> int:
    from .studies.check_defaults import check_defaults

    robots = args.robots or _known_robots()
    _one_plant_model(args, len(robots), "--robots names")
    rows = check_defaults(robots, Path(args.out), duration=args.duration, workers=args.workers,
                          mismatch=args.mismatch, plant=_plant_options(args))
    realistic = args.mismatch == "realistic"
    table = []
    for r in rows:
        row = [r["robot"], str(len(r["joints"])), _g(max(r["ctc_rms"])), _g(r["worst_ratio"], ".3f"),
               _g(r["median_ratio"], ".3f"), _g(r["worst_velocity_rms"]["ctc"]),
               _g(r["worst_velocity_rms"]["proposed"])]
        if realistic:  # the median joint's velocity error, TOSM / finite difference, per controller
            row += [f"{_g(r['median_velocity_rms'][c])} / {_g(r['fd_median_velocity_rms'][c])}"
                    for c in ("ctc", "proposed")]
        table.append(row + ["yes" if r["diverged"] else "no",
                            "yes" if r["worst_ratio"] <= 1 and not r["diverged"] else "NO"])
    head = ["robot", "joints", "CTC rms, worst joint [rad]", "proposed/CTC, worst joint", "median joint",
            "velocity rms, worst [rad/s] CTC", "proposed"]
    if realistic:
        head += ["median joint, TOSM / fd: CTC", "proposed"]
    print(_format_table(head + ["diverged", "proposed ≤ CTC on every joint"], table))
    name = "check_defaults.json" if args.mismatch == "none" else f"check_defaults_{args.mismatch}.json"
    print(f"wrote {args.out}/{name}")
    return 3 if any(r["diverged"] for r in rows) else 0


def _is_study(path: str | None) -> bool:
    """Whether a --config file is a study (it has a [sweep] table) rather than a robot config."""
    import tomllib

    if path is None or not Path(path).is_file():
        return False
    try:
        return "sweep" in tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
        return False  # not a study: reading it as a robot config says what is wrong with it


def _stopped_study(out: str | Path, command: str) -> int:
    """A study stopped by a signal keeps its streamed rows: say so, and how to finish it; the exit code."""
    print(f"interrupted ({endings.signal_name()}): the rows of the finished tasks are in {out}; finish with "
          f"python -m framework {command} --resume {out}", file=sys.stderr)
    return endings.exit_code()


def _refuse_options(args: argparse.Namespace, reason: str, names: Sequence[str]) -> None:
    """An InputError naming the options of ``names`` that were given (not None or False): they would not be
    used (``reason`` says why)."""
    given = [f"--{name.replace('_', '-')}" for name in names if getattr(args, name, None) is not None
             and (getattr(args, name) is not False or name == "balance_inertia")]
    if given:
        raise InputError(f"{', '.join(given)}: not used here ({reason}); leave {'it' if len(given) == 1 else 'them'} "
                         "out")


def _print_study(meta: dict, out: str) -> int:
    rows = [[", ".join(f"{k}={v:g}" for k, v in row["grid"].items()) or "all", row["ratio"], row["scenarios"]]
            + [f"{_g(m)} [{_g(lo)}, {_g(hi)}]" for m, lo, hi in zip(row["median"], row["p10"], row["p90"],
                                                                   strict=True)]
            + [f"{100 * row['better_on_every_joint']:.0f} %"] for row in meta["summary"] if row["scenarios"]]
    if meta["diverged"]:
        print(f"{meta['diverged']} runs diverged (sweep.csv names them; the ratios leave their scenarios out)",
              file=sys.stderr)
    if rows:
        print(_format_table(["grid point", "ratio", "n"] + [f"{j} median [p10, p90]" for j in meta["joints"]]
                            + ["better on every joint"], rows))
    print(f"wrote {out}/sweep.csv, sweep.json and sweep.png ({meta['runs']} runs, {meta['backend']})")
    if endings.stop_requested():  # the signal came once every task was in: the results were written first
        print(f"interrupted ({endings.signal_name()}) after the study's last task: its results in {out} are "
              "complete", file=sys.stderr)
        return endings.exit_code()
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .studies.parameter_sweep import run_study
    from .studies.sweep import monte_carlo_sweep
    from .studies.track import check_names, with_overrides, with_plant

    threads = 1 if args.threads is None else args.threads
    if args.resume is not None or _is_study(args.config):
        _refuse_options(args, "a study file sets them in its [sweep] table and its base config",
                        ("lock", "balance_inertia", "n", "seed", "duration", "controller", "observer", "rate",
                         "counts_per_rev", "noise", "delay", "plant", "plant_model", "joint_map", "plant_timestep"))
        _kernels_ready()
        out = args.resume or args.out
        try:
            meta = run_study(Path(args.config) if args.config else None, Path(out), scheduler=args.scheduler,
                             resume=args.resume is not None, threads=threads)
        except KeyboardInterrupt:
            return _stopped_study(out, "sweep")
        return _print_study(meta, out)
    if args.n is None:
        raise InputError("--n is needed for a draw over the config's uncertainty (or give a study file)")
    config = with_overrides(_robot_config(args), args.duration, None, None, args.rate,
                            args.counts_per_rev, args.noise, args.delay)
    config = with_plant(config, *_plant_options(args))
    controllers = args.controller or list(CONTROLLERS.defaults())
    observer = args.observer or OBSERVERS.defaults()[0]
    check_names(controllers, CONTROLLERS, "controller")
    check_names([observer], OBSERVERS, "observer")
    if len(controllers) < 2:
        raise InputError(f"--controller needs at least two controllers to compare, got {controllers}")
    _kernels_ready(config)
    try:
        meta = monte_carlo_sweep(config, args.n, Path(args.out), seed=args.seed or 0, controllers=controllers,
                                 observer=observer, scheduler=args.scheduler, threads=threads)
    except KeyboardInterrupt:
        return _stopped_study(args.out, "sweep")
    return _print_study(meta, args.out)


def _robustness(args: argparse.Namespace) -> int:
    from .studies.robustness import MODES, TARGETS, Settings, resume_settings, robustness

    if args.resume is not None:
        _refuse_options(args, "a resume runs with the settings the benchmark in DIR started with",
                        ("robots", "draws", "modes", "duration", "quick", "plant", "plant_timestep", "identified",
                         "controller"))
        settings, out = resume_settings(Path(args.resume)), Path(args.resume)
    else:
        quick = args.quick
        robots = (args.robots if args.robots else
                  (["ur5", "panda", "double_pendulum"] if quick else _known_robots()))
        modes = args.modes or list(MODES)
        draws = args.draws if args.draws is not None else (2 if quick else 20)
        duration = args.duration if args.duration is not None else (1.0 if quick else 5.0)
        settings = Settings(tuple(robots), draws, tuple(modes), duration, _plant_options(args), args.identified,
                            args.controller or CONTROLLERS.defaults()[-1])
        out = Path(args.out)
    _kernels_ready()
    try:
        result = robustness(settings, out, scheduler=args.scheduler, resume=args.resume is not None)
    except KeyboardInterrupt:
        return _stopped_study(out, "robustness")
    targets = list(TARGETS)
    head = ["", "draws"] + [f"{name} (≥ {100 * TARGETS[name]:.0f} %)" for name in targets]

    def row(label: str, rates: dict) -> list[str]:
        return [label, str(rates["draws"])] + [
            "—" if rates[name] is None else f"{100 * rates[name]:.0f} %" + ("" if rates["met"][name] else " NO")
            for name in targets]

    table = [row(robot, rates) for robot, rates in result["by_robot"].items()]
    table += [row(f"mode {mode}", rates) for mode, rates in result["by_mode"].items()]
    table.append(row("overall", result["overall"]))
    print(_format_table(head, table))
    identification = result.get("identification")
    if identification:
        rows = [[robot, str(r["draws"]),
                 f"{_g(r['residual_share_median'], '.1%')} ({_g(r['residual_share_max'], '.1%')})",
                 _g(r["condition_number_median"], ".3g"),
                 f"{_g(r['tool_mass_error_median'], '.1%')} ({r['tool_mass_identified_alone']})",
                 f"{_g(r['armature_error_median'], '.1%')} ({r['armatures_identified_alone']})"]
                for robot, r in identification.items()]
        print(_format_table(["identified models", "draws", "torque residual, worst joint: median (max)",
                             "condition number", "tool mass error (draws)", "armature error (joints)"], rows))
        for robot, r in identification.items():
            for failed in r.get("not_identified", []):
                print(f"note: {robot} draw {failed['draw']} was not identified ({failed['reason']}): both "
                      "controllers ran it with the description's model")
    print(f"wrote {out}/robustness.json, robustness.png, worst/ ({len(result['worst'])} configs to replay with "
          "track --config) and each robot's and mode's study in ROBOT/MODE/")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from .config import load_config
    from .studies.compare import compare
    from .studies.track import with_plant

    _one_plant_model(args, len(args.config), "--config is given")
    configs = [with_plant(load_config(path), *_plant_options(args)) for path in args.config]
    rows = compare(configs, Path(args.out), duration=args.duration, workers=args.workers)
    table = [[r["robot"], f"{r['rate_hz'] // 1000} kHz", r["sensing"], r["observer"], r["controller"],
              _g(max(r["velocity_rms"])), _g(max(r["tracking_rms"]))] for r in rows]
    print(_format_table(["robot", "rate", "sensing", "observer", "controller", "velocity rms (worst joint)",
                         "tracking rms (worst joint)"], table))
    figures = ", ".join(f"compare_{config.name}.png" for config in configs)
    print(f"wrote {args.out}/compare.json and {figures}")
    diverged = [r for r in rows if r["diverged"]]
    for r in diverged:
        print(f"error: {r['robot']} {r['rate_hz']} Hz {r['sensing']} {r['observer']} {r['controller']}: "
              f"{r['diverged']}", file=sys.stderr)
    return 3 if diverged else 0


def _view(args: argparse.Namespace) -> int:
    from .scenario import load_robot
    from .viz import show_model

    robot = load_robot(_robot_config(args))
    for note in robot.source.notes:
        print(f"note: {note}", file=sys.stderr)
    show_model(robot, zmq_url=args.zmq_url, wait=not args.no_wait, html=args.html)
    return 0


def _add_viewer_options(parser: argparse.ArgumentParser, watched: str) -> None:
    group = parser.add_argument_group(
        "live view and replay", f"The run shown and recorded is {watched}; it runs in this process while "
                                "the others run in worker processes.")
    group.add_argument("--viz", action="store_true",
                       help="show the run live in meshcat (starts a server and prints the URL to open)")
    group.add_argument("--zmq-url", metavar="URL",
                       help="use the meshcat server at this ZeroMQ address, e.g. tcp://127.0.0.1:6000 "
                            "(implies --viz)")
    group.add_argument("--realtime-factor", type=number(0), metavar="X",
                       help="simulated seconds per wall-clock second of the live run (default: 1; "
                            "0: as fast as possible)")
    group.add_argument("--html", metavar="FILE",
                       help="write a standalone HTML replay of the run (opens offline in a browser)")


def _known_robots() -> list[str]:
    """example-robot-data arms that load as they are, and those a robots/NAME.toml makes load."""
    from .resources import ROBOTS_DIR
    from .robots import fixed_base_robots

    configured = {p.stem for p in ROBOTS_DIR.glob("*.toml") if p.stem != "paper_2dof" and not _is_study(str(p))}
    return sorted(set(fixed_base_robots()) | configured)


def _list_robots(args: argparse.Namespace) -> int:
    from .resources import ROBOTS_DIR

    for name in _known_robots():
        note = f"  (robots/{name}.toml)" if (ROBOTS_DIR / f"{name}.toml").is_file() else ""
        print(f"{name}{note}")
    return 0


def _robot_config(args: argparse.Namespace) -> Config:
    """The config the command line's robot options name: one description's option (--urdf, --mjcf, --robot:
    framework/descriptions.py) or --config, with --lock, --balance-inertia, --root and --drop."""
    from .studies.track import config_for, with_robot

    config = config_for(args.config, **{kind.dest(): getattr(args, kind.dest()) for kind in kinds()})
    return with_robot(config, args.lock, args.balance_inertia, args.root, args.drop)


def _plant_options(args: argparse.Namespace) -> tuple:
    """--plant, --plant-model, --joint-map and --plant-timestep, in the order with_plant takes them."""
    return args.plant, getattr(args, "plant_model", None), getattr(args, "joint_map", None), args.plant_timestep


def _one_plant_model(args: argparse.Namespace, robots: int, what: str) -> None:
    """--plant-model and --joint-map describe one robot's plant: refused for a command over several robots."""
    if robots > 1 and (args.plant_model is not None or args.joint_map is not None):
        raise InputError(f"--plant-model and --joint-map describe one robot's plant, and {what} {robots} robots; "
                         "give one robot, or set [plant] model in each robot's config")


def _add_plant_options(parser: argparse.ArgumentParser, model: bool = True) -> None:
    """--plant and --plant-timestep; with ``model``, --plant-model and --joint-map too."""
    plant = parser.add_argument_group("plant (override the config's [plant])")
    engines = PLANTS.choices() if model else " or ".join(PLANTS) + ", on the robot's description"
    plant.add_argument("--plant", choices=tuple(PLANTS),
                       help=f"the simulated robot: {engines} (default: the config's, {PLANTS.defaults()[0]})")
    if model:
        plant.add_argument("--plant-model", metavar="FILE",
                           help="MuJoCo: an MJCF or URDF of the plant, used as it is (default: the robot's URDF)")
        plant.add_argument("--joint-map", metavar="A=B,...",
                           help="MuJoCo: controller joint A is the plant model's joint B")
    plant.add_argument("--plant-timestep", type=PLANT_TIMESTEP, metavar="SECONDS",
                       help="MuJoCo: its integration step [s], dividing the control period (default: the config's "
                            "[plant] timestep; else the plant model's own, or the framework's plant step)")


def _add_output_options(parser: argparse.ArgumentParser, default_out: str) -> None:
    parser.add_argument("--out", default=default_out, help="output directory (default: %(default)s)")
    parser.add_argument("--workers", type=whole(1, MAX_PROCESSES), help="processes to use (default: all cores)")


def _add_descriptions(group: Any) -> None:
    """One option per kind of robot description (framework/descriptions.py): --urdf, --mjcf, --robot."""
    for kind in kinds():
        group.add_argument(kind.option, metavar="FILE" if kind.file else "NAME", help=kind.help)


def _add_robot_source(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    _add_descriptions(source)
    source.add_argument("--config", help="a robot config (TOML)")
    _add_robot_options(parser)


def _add_robot_options(parser: argparse.ArgumentParser) -> None:
    robot = parser.add_argument_group("robot description (override the config's [robot])")
    robot.add_argument("--lock", metavar="JOINT[=VALUE],...",
                       help="hold these joints fixed (at 0, or at VALUE [rad or m]) and remove them from the model, "
                            "as robot.locked_joints does")
    robot.add_argument("--balance-inertia", action=argparse.BooleanOptionalAction, default=None,
                       help="set the principal moments of a link that breaks the triangle inequality to their mean, "
                            "as MuJoCo's balanceinertia (default: the config's, off: kept as stated, with a note; "
                            "a MuJoCo plant then refuses an MJCF such a link is in)")
    robot.add_argument("--root", metavar="BODY",
                       help="the body (MJCF) or link (URDF) the robot starts from, fixed where the file places it; "
                            "the rest is the scene, left out of the controller's model (default: an MJCF's tree of "
                            "actuated joints, a URDF's root link), as robot.root does")
    robot.add_argument("--drop", metavar="BODY,...",
                       help="leave these bodies or links, and everything below them, out of the robot and its "
                            "plants, as robot.drop does")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="framework",
        description="CTC + Chebyshev ONN + TOSM observer for robot manipulators (Pinocchio).",
        epilog=EPILOG,
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    reproduce = commands.add_parser(
        "reproduce", help="reproduce the paper's simulation (Figs. 4-5, metrics.json)", epilog=EPILOG,
        description="Run CTC and the proposed controller with the TOSM and SOSM observers on the "
                    "paper's 2-DOF arm and write metrics.json, velocity.png, velocity_error.png, "
                    "tracking_error.png and the time series of every run.")
    reproduce.add_argument("--out", default="results/reproduce", help="output directory (default: %(default)s)")
    reproduce.add_argument("--config", help="robot config (default: robots/paper_2dof.toml)")
    reproduce.add_argument("--duration", type=DURATION, help="override the run length [s]")
    reproduce.add_argument("--workers", type=whole(1, MAX_PROCESSES), help="processes to use (default: all cores)")
    _add_series_option(reproduce)
    _add_viewer_options(reproduce, "the proposed controller with the TOSM observer (proposed_tosm)")
    reproduce.set_defaults(handler=_reproduce)

    sweep = commands.add_parser("gamma-sweep", help="tracking error of the proposed controller against Γ",
                                epilog=EPILOG)
    sweep.add_argument("--values", type=numbers(0, high=1e12, unit=" [1/s]"), default="0.1,1,5,20,50,100,200,500",
                       help="comma-separated Γ values [1/s]")
    _add_output_options(sweep, "results/gamma_sweep")
    sweep.set_defaults(handler=_gamma_sweep)

    track = commands.add_parser(
        "track", help="track a reference on any fixed-base robot", epilog=EPILOG,
        description="Run the controllers with the observers on a robot (default: CTC and the proposed "
                    "controller with the TOSM observer, under the robot-scaled default uncertainty) and "
                    "write metrics.json, plots and time series.")
    _add_robot_source(track)
    track.add_argument("--controller", type=names, default=",".join(CONTROLLERS.defaults()),
                       help=f"{CONTROLLERS.choices()}; or several comma-separated (default: %(default)s)")
    track.add_argument("--torque-limits", action=argparse.BooleanOptionalAction, default=None,
                       help="saturate the torque at the URDF's effort limits and report how often (default: the "
                            "config's, on); --no-torque-limits: command any torque (the limit is then checked: "
                            "framework/limits.py)")
    track.add_argument("--observer", type=names, default=",".join(OBSERVERS.defaults()),
                       help=f"{OBSERVERS.choices()}; or several comma-separated (default: %(default)s)")
    track.add_argument("--duration", type=DURATION, help="run length [s] (default: the config's, 10 s)")
    track.add_argument("--seed", type=whole(0), help="seed of the uncertainty draw (default: the config's, 0)")
    track.add_argument("--as-described", action="store_true",
                       help="simulate the description as it is: no payload, friction, load, armature or mass "
                            "mismatch (the run's header says what the plant has otherwise)")
    track.add_argument("--overlay", metavar="FILE",
                       help="a model overlay for the controller's model (identify's identified.toml: the payload and "
                            "each joint's armature, damping and friction), as [robot] overlay does")
    _add_sensing_options(track)
    _add_plant_options(track)
    _add_output_options(track, "results/track")
    _add_series_option(track)
    _add_viewer_options(track, "the proposed controller (else the first one given) with the first observer")
    track.set_defaults(handler=_track)

    view = commands.add_parser(
        "view", help="show a robot in meshcat at its neutral configuration", epilog=EPILOG,
        description="Load a robot's URDF visuals into meshcat at the neutral configuration, print the URL "
                    "and keep serving until Ctrl-C (to check a URDF before simulating it).")
    _add_robot_source(view)
    view.add_argument("--zmq-url", metavar="URL", help="use this meshcat server instead of starting one "
                                                        "(the command then returns at once)")
    view.add_argument("--html", metavar="FILE", help="also write the scene as a standalone HTML file")
    view.add_argument("--no-wait", action="store_true", help="return after loading instead of serving until Ctrl-C")
    view.set_defaults(handler=_view)

    check = commands.add_parser(
        "check-defaults", help="CTC against the proposed controller on every arm, with the n-DOF defaults",
        epilog=EPILOG)
    check.add_argument("--robots", type=names, help="comma-separated names (default: every robot list-robots shows)")
    check.add_argument("--duration", type=DURATION, default=5.0, help="run length [s] (default: %(default)s)")
    check.add_argument("--mismatch", choices=("none", "realistic"), default="none",
                       help="realistic: armature 0.1, damping 1 and dry friction 1 on every joint, 1 kHz, a 2^16-count "
                            "encoder with quarter-count noise (default: %(default)s)")
    _add_plant_options(check)
    _add_output_options(check, "results/check_defaults")
    check.set_defaults(handler=_check_defaults)

    sweep = commands.add_parser(
        "sweep", help="parameter studies: a study file's grid and draws, or a Monte-Carlo draw of the uncertainty",
        epilog=EPILOG,
        description="With --config STUDY.toml (a file with a [sweep] table, docs/studies.md): every scenario "
                    "of its grid and draws, in batches, in this process or on a Dask cluster (--scheduler), "
                    "streaming rows to sweep.csv (--resume DIR finishes an interrupted one). With --robot, "
                    "--urdf or a robot config and --n N: N scenarios with friction and load scaled in "
                    "[0.5, 1.5] and initial errors within ±0.05 rad. Both write sweep.csv, sweep.json, sweep.png.")
    source = sweep.add_mutually_exclusive_group()
    _add_descriptions(source)
    source.add_argument("--config", help="a robot config, or a study file (with a [sweep] table)")
    source.add_argument("--resume", metavar="DIR", help="finish the interrupted study sweep in DIR")
    _add_robot_options(sweep)
    sweep.add_argument("--scheduler", type=scheduler, metavar="local:N|tcp://HOST:PORT",
                       help="study files: run on a Dask LocalCluster of N worker processes, or on the scheduler "
                            "at that address (default: in this process)")
    sweep.add_argument("--n", type=whole(1), help="number of scenarios of a Monte-Carlo draw")
    sweep.add_argument("--seed", type=whole(0), help="seed of the draws (default: 0)")
    sweep.add_argument("--duration", type=DURATION, help="run length [s] (default: the config's)")
    sweep.add_argument("--threads", type=whole(1, MAX_PROCESSES),
                       help="OpenMP threads of the batched calls (default: 1)")
    sweep.add_argument("--controller", type=names,
                       help="controllers to compare, comma-separated; ratios are last / first "
                            f"(default: {','.join(CONTROLLERS.defaults())})")
    sweep.add_argument("--observer",
                       help=f"the observer feeding them: one of {', '.join(OBSERVERS)} "
                            f"(default: {OBSERVERS.defaults()[0]})")
    _add_sensing_options(sweep)
    _add_plant_options(sweep)
    sweep.add_argument("--out", default="results/sweep", help="output directory (default: %(default)s)")
    sweep.set_defaults(handler=_sweep)

    compare = commands.add_parser(
        "compare", help="observers × controllers at 1 and 10 kHz, ideal and quantised sensing", epilog=EPILOG,
        description="For each config: TOSM, SOSM, finite difference and true velocity feeding CTC, CTC + ẑ "
                    "and the proposed controller, at 1 kHz and 10 kHz, with ideal and quantised sensing; "
                    "a config that gives its own TOSM gains is also run with them, as observer "
                    "tosm-config-gains; writes compare.json and one figure per robot.")
    compare.add_argument("--config", action="append", required=True, help="robot config (repeat for several)")
    compare.add_argument("--duration", type=DURATION, help="run length [s] (default: each config's)")
    _add_plant_options(compare)
    _add_output_options(compare, "results/compare")
    compare.set_defaults(handler=_compare)

    ident = commands.add_parser(
        "identify", help="identify the payload and each joint's armature, damping and friction from a logged motion",
        epilog=EPILOG,
        description="Design an excitation (a Fourier series per joint within the joint limits, chosen for a "
                    "well-conditioned regressor), run it on the config's plant (or read a log: a run's .npz or a "
                    "CSV of time, position:JOINT and torque:JOINT columns), fit the payload and the drive terms by "
                    "weighted least squares, physically consistent, and write identified.toml (a model overlay: "
                    "track --overlay FILE, [robot] overlay) and identification.json (the fit report; "
                    "docs/identification.md).")
    _add_robot_source(ident)
    ident.add_argument("--log", metavar="FILE",
                       help="identify from this log (a run's .npz, or an arm's CSV) instead of an excitation run")
    ident.add_argument("--excitation-only", action="store_true",
                       help="write the excitation (excitation.csv, a CSV reference an arm can play) and stop")
    ident.add_argument("--duration", type=DURATION, default=20.0, help="the excitation's length [s] (default: "
                                                                        "%(default)s)")
    ident.add_argument("--period", type=number(0, strict=True, high=1e6, unit=" [s]"), default=5.0,
                       help="the excitation's base period [s] (default: %(default)s)")
    ident.add_argument("--harmonics", type=whole(2, 100), default=5,
                       help="harmonics per joint (default: %(default)s)")
    ident.add_argument("--candidates", type=whole(1, 100000), default=24,
                       help="excitations drawn, the best-conditioned kept (default: %(default)s)")
    ident.add_argument("--excitation-seed", type=whole(0), default=0,
                       help="seeds the excitation's draws and the bootstrap (default: %(default)s)")
    ident.add_argument("--window", type=number(0, strict=True, high=1e3, unit=" [s]"), default=0.2,
                       help="the Savitzky-Golay smoothing window [s] (default: %(default)s)")
    ident.add_argument("--bootstrap", type=whole(0, 100000), default=100,
                       help="block-bootstrap resamples for each estimate's spread (default: %(default)s)")
    ident.add_argument("--trim", type=number(0, high=1e12, unit=" [s]"), default=0.0,
                       help="seconds of the log left out at its start (default: %(default)s)")
    ident.add_argument("--all-links", action="store_true",
                       help="identify every link's ten inertial parameters too (the robot's base parameters), not only "
                            "the payload's; the overlay then has them all")
    ident.add_argument("--controller", default=CONTROLLERS.defaults()[0],
                       help=f"the excitation run's controller: {CONTROLLERS.choices()} (default: %(default)s)")
    ident.add_argument("--observer", default=OBSERVERS.defaults()[0],
                       help=f"its observer: {OBSERVERS.choices()} (default: %(default)s)")
    ident.add_argument("--seed", type=whole(0), help="the config's seed (the sensor noise, a perturbed plant's draw; "
                                                     "default: the config's)")
    ident.add_argument("--as-described", action="store_true",
                       help="the excitation run's plant is the description as it is, plus any [perturbation] (no "
                            "synthetic payload, friction, load, armature or mass mismatch)")
    _add_sensing_options(ident)
    _add_plant_options(ident)
    ident.add_argument("--out", default="results/identify", help="output directory (default: %(default)s)")
    _add_series_option(ident)
    ident.set_defaults(handler=_identify)

    robust = commands.add_parser(
        "robustness", help="CTC against the proposed controller on perturbed plants of every arm, three sensing modes",
        epilog=EPILOG,
        description="For each robot and sensing mode (10 kHz ideal, 1 kHz and 500 Hz with a 2^16-count encoder), "
                    "N plants drawn around the robot's description ([perturbation]: link inertias, a tool added "
                    "or removed, armature, damping and dry friction scaled to each joint), each run by CTC and the "
                    "proposed controller; pass rates per arm and overall in robustness.json, the per-joint ratio's "
                    "distribution in robustness.png, the worst draws as configs in worst/ (docs/robustness.md).")
    robust.add_argument("--robots", type=names, help="comma-separated names (default: every robot list-robots shows)")
    robust.add_argument("--draws", type=whole(1), help="perturbed plants per robot and mode (default: 20)")
    robust.add_argument("--modes", type=names,
                        help="comma-separated sensing modes (default: ideal-10k,quantised-1k,quantised-500)")
    robust.add_argument("--duration", type=DURATION, help="run length [s] (default: 5)")
    robust.add_argument("--quick", action="store_true",
                        help="a short form for a first look and for CI: ur5, panda and the double pendulum, 2 draws, "
                             "1 s runs")
    robust.add_argument("--scheduler", type=scheduler, metavar="local:N|tcp://HOST:PORT",
                        help="run on a Dask LocalCluster of N worker processes, or on the scheduler at that address "
                             "(default: in this process)")
    robust.add_argument("--resume", metavar="DIR", help="finish the interrupted benchmark in DIR, with its settings")
    robust.add_argument("--identified", action="store_true",
                        help="identify each drawn plant first (identify's excitation at 1 kHz with the 2^16-count "
                             "encoder) and run both controllers with its identified model (docs/identification.md)")
    robust.add_argument("--controller", choices=[name for name in CONTROLLERS if name != CONTROLLERS.defaults()[0]],
                        help=f"the controller compared with {CONTROLLERS.defaults()[0]} on every draw (default: "
                             f"{CONTROLLERS.defaults()[-1]}); robustness.json keeps its results under the default's "
                             "keys")
    _add_plant_options(robust, model=False)  # a plant file is one robot's, used as it is: nothing to perturb
    robust.add_argument("--out", default="results/robustness", help="output directory (default: %(default)s)")
    robust.set_defaults(handler=_robustness)

    listing = commands.add_parser("list-robots", help="example-robot-data robots that load as fixed-base arms")
    listing.set_defaults(handler=_list_robots)
    return parser


def _check_output_directory(out: str) -> None:
    """An InputError naming --out unless it is a directory this process can write into, or one it can make
    (nothing is created here: a command refused later leaves no directory behind)."""
    if not out.strip():
        raise InputError("--out is empty: give an output directory")
    path = Path(out).absolute()
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"--out {out}: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: cannot write into {existing} (permission denied)")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for an option argparse refuses, after its usage message).

    Called as the program (``argv`` None) and stopped by a signal, the process ends as soon as its results are
    written: the interpreter's own teardown (0.5–1 s on a loaded machine) is not waited for."""
    code = _main(argv)
    if argv is None and endings.stop_requested():
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)
    return code


def _main(argv: Sequence[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # argparse's own ending: --help (0) or a bad option (2)
        return stop.code if isinstance(stop.code, int) else 2
    try:
        out, option = getattr(args, "resume", None), "--resume"
        if out is None and getattr(args, "out", None) is not None:
            _check_output_directory(args.out)  # before the first tick, not after the last
            out, option = args.out, "--out"
        command = " ".join(["framework", *(sys.argv[1:] if argv is None else argv)])
        with contextlib.ExitStack() as stack:
            if out is not None:  # one directory, one command writing there (framework/output_lock.py)
                for note in stack.enter_context(output_lock(out, command, option)):
                    print(f"note: {note}", file=sys.stderr)
            with endings.stopping_on_signals():  # SIGINT, SIGTERM, SIGHUP stop the runs where they are
                return args.handler(args)
    except FrameworkError as err:
        print(f"error: {err}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print(f"interrupted ({endings.signal_name()}): nothing was written", file=sys.stderr)
        return endings.exit_code()
    except BrokenPipeError:
        # The reader of our output went away (| head): stop quietly, as command-line tools do; point stdout at
        # /dev/null so that the interpreter's own flush at exit does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as err:  # a file the command writes or reads (a full disk, a file system that refuses)
        print(f"error: {err.filename or 'a file'}: {err.strerror or err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
