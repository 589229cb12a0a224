"""Monte-Carlo sweep: CTC and the proposed controller over random draws of a config's uncertainty.

Each of the ``n`` scenarios takes, from ``numpy.random.default_rng(seed)``
and in this order:

* a friction scale f ~ U[0.5, 1.5] that multiplies every friction
  coefficient of the config (the paper's position friction c, viscous b and
  Coulomb F_c), the robot-scaled defaults included;
* a load scale l ~ U[0.5, 1.5] that multiplies every load-disturbance
  amplitude (the paper's A of A sin(ω q̇), and the n-DOF load A sin(ω t + φ));
* an initial position error per joint, U[−0.05, 0.05] rad (revolute) or
  U[−0.005, 0.005] m (prismatic), added to the config's
  ``initial_state.position_error``.

The controllers (CTC and the proposed one by default) run every scenario
with the observer asked for (TOSM by default), in batches of ``BATCH_SIZE``
scenarios in lockstep (framework/simulation.py's ``simulate_batch``: each
scenario gives the numbers it gives alone, bit for bit). The true and the
nominal model are the config's for all scenarios: payload and mass mismatch
are not drawn. The observer gains are those of the unscaled config (derived
once if it leaves them out): a design made on nominal knowledge, then faced
with the draws.

Writes ``sweep.csv`` and ``sweep.json`` (one entry per scenario and
controller: the draws, tracking and velocity metrics per joint, divergence)
and ``sweep.png`` (distribution of the tracking RMS per joint, CTC vs
proposed).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..exceptions import InputError
from ..log import SimulationLog
from ..metrics import tracking_metrics, velocity_metrics
from ..observers import SosmObserver, TosmObserver
from ..plant import Plant
from ..scenario import Scenario
from ..simulation import simulate_batch, tick_count
from ..uncertainty import LoadDisturbance, PositionQuadraticFriction, VelocitySineDisturbance, ViscousCoulombFriction
from .reproduce import settings_of

CONTROLLERS = ("ctc", "proposed")

#: Scenarios per batch by default: a batch keeps its series (7 × ticks × nq floats per scenario) until the
#: metrics are taken.
BATCH_SIZE = 64

#: Ranges of the draws (module docstring).
FRICTION_SCALE = (0.5, 1.5)
LOAD_SCALE = (0.5, 1.5)
INITIAL_ERROR = {"revolute": 0.05, "prismatic": 0.005}  # half-width [rad or m]


@dataclasses.dataclass(frozen=True)
class Draw:
    """One scenario's random factors."""

    friction_scale: float
    load_scale: float
    initial_error: tuple[float, ...]  # [rad or m] per joint


def draw(n: int, seed: int, kinds: tuple[str, ...]) -> list[Draw]:
    """``n`` draws from ``default_rng(seed)``, for joints of the given kinds ('revolute'/'prismatic')."""
    rng = np.random.default_rng(seed)
    half = np.array([INITIAL_ERROR[kind] for kind in kinds])
    draws = []
    for _ in range(n):
        friction = rng.uniform(*FRICTION_SCALE)
        load = rng.uniform(*LOAD_SCALE)
        error = rng.uniform(-half, half)
        draws.append(Draw(float(friction), float(load), tuple(float(e) for e in error)))
    return draws


def _coefficients(base: Scenario) -> dict[str, np.ndarray]:
    """The base scenario's uncertainty coefficients, the robot-scaled defaults resolved."""
    nv = base.true_model.nv
    terms = {type(term): term for term in base.uncertainty.terms}
    zero = np.zeros(nv)

    def get(kind: type, attribute: str) -> np.ndarray:
        return np.asarray(getattr(terms[kind], attribute), dtype=float) if kind in terms else zero

    return {
        "position_friction": get(PositionQuadraticFriction, "coefficients"),
        "viscous_friction": get(ViscousCoulombFriction, "viscous"),
        "coulomb_friction": get(ViscousCoulombFriction, "coulomb"),
        "velocity_sine_amplitude": get(VelocitySineDisturbance, "amplitude"),
        "load_disturbance": get(LoadDisturbance, "amplitude"),
    }


def _as_tuple(values: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in values)


def scenarios_for(base: Scenario, draws: list[Draw]) -> list[Scenario]:
    """One scenario per draw, all sharing the base scenario's models (and so its mass mismatch)."""
    config = base.config
    coefficients = _coefficients(base)
    plant = Plant(base.true_model, base.uncertainty)
    tosm, sosm = base.observer("tosm", plant), base.observer("sosm", plant)
    assert isinstance(tosm, TosmObserver) and isinstance(sosm, SosmObserver)
    tosm_gains = dataclasses.replace(config.observers.tosm, k1=_as_tuple(tosm.k1), k2=_as_tuple(tosm.k2),
                                     k3=_as_tuple(tosm.k3))
    sosm_gains = dataclasses.replace(config.observers.sosm, k1=_as_tuple(sosm.k1), k2=_as_tuple(sosm.k2))
    observers = dataclasses.replace(config.observers, tosm=tosm_gains, sosm=sosm_gains)
    start_error = base.per_joint(config.initial_state.position_error, "initial_state.position_error")
    scenarios = []
    for d in draws:
        friction: dict[str, Any] = {key: _as_tuple(d.friction_scale * coefficients[key])
                    for key in ("position_friction", "viscous_friction", "coulomb_friction")}
        load: dict[str, Any] = {key: _as_tuple(d.load_scale * coefficients[key])
                for key in ("velocity_sine_amplitude", "load_disturbance")}
        varied = dataclasses.replace(
            config,
            uncertainty=dataclasses.replace(config.uncertainty, **friction, **load),
            initial_state=dataclasses.replace(config.initial_state,
                                              position_error=_as_tuple(start_error + np.array(d.initial_error))),
            observers=observers,
        )
        scenarios.append(Scenario(varied, base.true_model, base.nominal_model))
    return scenarios


def _finite_or_none(values: Sequence[float]) -> list[float | None]:
    return [None if not math.isfinite(x) else x for x in values]


def sweep(config: Config, n: int, out: Path, seed: int = 0, *, duration: float | None = None,
          threads: int | None = None, show_progress: bool = True, controllers: Sequence[str] = CONTROLLERS,
          observer: str = "tosm", batch_size: int = BATCH_SIZE) -> dict:
    """Run the controllers on ``n`` random scenarios; write CSV, JSON and PNG into ``out``.

    Args:
        config: The robot config whose uncertainty is scaled (module docstring).
        n: Number of scenarios (≥ 1).
        out: Output directory (created).
        seed: Seed of the draws; the same seed gives the same files.
        duration: Override of ``simulation.duration`` [s].
        threads: OpenMP threads of the batched Pinocchio calls.
        show_progress: Draw a tqdm bar over all ticks of all batches.
        controllers: The controllers to compare (the first is the baseline of the ratios).
        observer: The observer feeding them.
        batch_size: Scenarios per batch (memory: each keeps its series until its metrics are taken).

    Returns:
        The dictionary written to ``sweep.json``.
    """
    from tqdm import tqdm

    if n < 1:
        raise InputError(f"the sweep needs at least one scenario, got n = {n}")
    if duration is not None and not duration > 0:
        raise InputError(f"--duration must be positive [s], got {duration}")
    if duration is not None:
        config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=duration))
    base = Scenario.from_config(config)
    draws = draw(n, seed, base.true_model.dof_kinds)
    scenarios = scenarios_for(base, draws)
    joints = list(base.true_model.dof_names)
    sim = config.simulation
    ticks = tick_count(sim.duration, sim.control_period)
    chunks = [scenarios[i:i + batch_size] for i in range(0, n, batch_size)]
    bar = tqdm(total=len(controllers) * len(chunks) * ticks, desc=f"sweep {config.name} (n = {n})", unit="tick",
               unit_scale=True, disable=not show_progress, leave=False, mininterval=0.5)
    outcome: dict[str, list] = {}
    with bar:
        for controller in controllers:
            outcome[controller] = []
            for chunk in chunks:
                logs = simulate_batch([s.build(controller, observer) for s in chunk], base.trajectory,
                                      duration=sim.duration, control_period=sim.control_period,
                                      plant_step=sim.plant_step, threads=threads or 1, progress=bar.update)
                outcome[controller] += [_summary_of_run(log, sim.metrics_start) for log in logs]
    engine = "batch"

    rows = []
    for i, d in enumerate(draws):
        for controller in controllers:
            metrics, diverged = outcome[controller][i]
            rows.append({
                "scenario": i, "controller": controller, "friction_scale": d.friction_scale,
                "load_scale": d.load_scale, "initial_error": list(d.initial_error),
                "tracking_rms": metrics["tracking"]["rms"], "tracking_max": metrics["tracking"]["max"],
                "velocity_rms": metrics["velocity"]["rms"], "diverged": diverged,
            })
    result = {
        "robot": config.name, "n": n, "seed": seed, "duration": sim.duration, "joints": joints, "engine": engine,
        "ranges": {"friction_scale": list(FRICTION_SCALE), "load_scale": list(LOAD_SCALE),
                   "initial_error_half_width": INITIAL_ERROR},
        "controllers": list(controllers), "observer": observer,
        "summary": _summary(rows, joints, list(controllers)),
        "scenarios": [{**row, **{k: _finite_or_none(row[k]) for k in ("tracking_rms", "tracking_max",
                                                                        "velocity_rms")}} for row in rows],
        "settings": settings_of(config),
    }
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(out / "sweep.csv", rows, joints)
    (out / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    _figure(rows, joints, n, config.name, out / "sweep.png", list(controllers), observer)
    return result


def _summary_of_run(log: SimulationLog, start: float) -> tuple[dict, str | None]:
    """A single run's metrics in the batch's format (framework.metrics), and its divergence message."""
    return ({"tracking": tracking_metrics(log, start), "velocity": velocity_metrics(log, start)},
            str(log.diverged) if log.diverged else None)


def _summary(rows: list[dict], joints: list[str], controllers: list[str]) -> dict:
    """Median and 90th percentile of the tracking RMS per joint, and how often the last controller beats the
    first (the ratios are last / first: proposed / CTC by default)."""
    by = {c: np.array([r["tracking_rms"] for r in rows if r["controller"] == c]) for c in controllers}
    summary: dict = {}
    for c in controllers:
        summary[c] = {"tracking_rms_median": _finite_or_none(np.nanmedian(by[c], axis=0).tolist()),
                      "tracking_rms_p90": _finite_or_none(np.nanpercentile(by[c], 90, axis=0).tolist()),
                      "diverged": sum(1 for r in rows if r["controller"] == c and r["diverged"])}
    ratio = by[controllers[-1]] / by[controllers[0]]
    summary["tracking_rms_ratio_median"] = _finite_or_none(np.nanmedian(ratio, axis=0).tolist())
    summary["proposed_better_on_every_joint_fraction"] = float(np.mean(np.all(ratio < 1, axis=1)))
    return summary


def _write_csv(path: Path, rows: list[dict], joints: list[str]) -> None:
    per_joint = ("initial_error", "tracking_rms", "tracking_max", "velocity_rms")
    header = ["scenario", "controller", "friction_scale", "load_scale"]
    header += [f"{key}_{joint}" for key in per_joint for joint in joints] + ["diverged"]
    with path.open("w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for r in rows:
            values = [r["scenario"], r["controller"], repr(r["friction_scale"]), repr(r["load_scale"])]
            values += [repr(float(x)) for key in per_joint for x in r[key]]
            writer.writerow(values + [r["diverged"] or ""])


def _figure(rows: list[dict], joints: list[str], n: int, robot: str, path: Path, controllers: list[str],
            observer: str) -> None:
    """Box plots of the tracking RMS per joint, one box per controller, every scenario drawn as a dot."""
    from ..plots import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(1, len(joints), figsize=(2.2 * len(joints) + 1.5, 4.2), squeeze=False)
    fig.suptitle(f"{robot}: tracking RMS over {n} random scenarios ({observer} observer)")
    rng = np.random.default_rng(0)  # jitter of the dots only
    for j, ax in enumerate(axes[0]):
        data = [np.array([r["tracking_rms"][j] for r in rows if r["controller"] == c]) for c in controllers]
        data = [d[np.isfinite(d)] for d in data]
        ax.boxplot(data, widths=0.5, showfliers=False)
        ax.set_xticks(range(1, len(controllers) + 1), controllers)
        for k, d in enumerate(data, start=1):
            ax.plot(k + rng.uniform(-0.12, 0.12, len(d)), d, ".", alpha=0.5, ms=3)
        ax.set_title(joints[j], fontsize="small")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("tracking RMS [rad or m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
