"""Sensing and observers at realistic rates: one table over every combination.

For each robot config, at 1 kHz and 10 kHz, with ideal and quantised
sensing, every observer {TOSM, SOSM, finite difference, true velocity} feeds
every controller {CTC, CTC + ẑ, proposed}. Rows go to ``compare.json``:
``{"robot", "rate_hz", "sensing", "observer", "controller", "velocity_rms",
"tracking_rms"}`` (per-joint lists), plus a bar chart per robot.

Choices, stated once here:

* "quantised" is the config's ``[sensor]`` encoder if it sets
  ``counts_per_revolution``, else 2^16 counts per revolution with noise of
  a quarter count (σ = 2π / 2^18 rad);
* the plant step is min(0.1 ms, control period);
* observer gains follow Levant's balanced rule from the bound L (the config's
  ``observers.uncertainty_bound`` or the one derived from the robot). A
  config that gives explicit TOSM gains (the paper's K1..K3) is also run
  with them, as observer ``tosm-config-gains``, to show what they do at each
  rate.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..config import Config, with_child
from ..json_files import write_json
from ..metrics import tracking_metrics, velocity_metrics
from ..registry import CONTROLLERS as REGISTERED
from ..registry import OBSERVERS as REGISTERED_OBSERVERS
from .runner import Job, run_jobs

if TYPE_CHECKING:  # matplotlib is imported only to draw
    from matplotlib.axes import Axes

RATES_HZ = (1000, 10000)
SENSINGS = ("ideal", "quantised")
#: Every registered observer but those of samples alone that need no comparing (framework/registry.py), and
#: every registered controller.
OBSERVERS = tuple(name for name in REGISTERED_OBSERVERS if name != "levant")
CONTROLLERS = tuple(REGISTERED)
DEFAULT_COUNTS = 2**16
DEFAULT_NOISE_COUNTS = 0.25


def variant(config: Config, rate_hz: float, sensing: str, balanced_gains: bool, duration: float | None) -> Config:
    """The config at one rate and sensing, with balanced or the config's own observer gains."""
    period = 1.0 / rate_hz
    simulation = dataclasses.replace(config.simulation, control_period=period, plant_step=min(1e-4, period),
                                     duration=duration or config.simulation.duration)
    if sensing == "ideal":
        sensor = dataclasses.replace(config.sensor, counts_per_revolution=None, linear_resolution=None,
                                     noise=0.0, delay=0)
    elif config.sensor.counts_per_revolution is not None:
        sensor = config.sensor
    else:
        step = 2 * np.pi / DEFAULT_COUNTS
        sensor = dataclasses.replace(config.sensor, counts_per_revolution=DEFAULT_COUNTS,
                                     noise=DEFAULT_NOISE_COUNTS * step)
    observers = config.observers
    if balanced_gains:
        observers = with_child(observers, "tosm", dataclasses.replace(observers.tosm, k1=None, k2=None, k3=None))
        observers = with_child(observers, "sosm", dataclasses.replace(observers.sosm, k1=None, k2=None))
    return dataclasses.replace(config, simulation=simulation, sensor=sensor, observers=observers)


def compare(configs: Sequence[Config], out: Path, duration: float | None = None,
            workers: int | None = None, show_progress: bool = True) -> list[dict]:
    """Run the whole grid for each config; write compare.json and one PNG per robot."""
    jobs, keys = [], {}
    for config in configs:
        own_gains = config.observers.tosm.k1 is not None
        for rate in RATES_HZ:
            for sensing in SENSINGS:
                balanced = variant(config, rate, sensing, True, duration)
                plain = variant(config, rate, sensing, False, duration)
                for controller in CONTROLLERS:
                    for observer in OBSERVERS + (("tosm-config-gains",) if own_gains else ()):
                        label = f"{config.name}|{rate}|{sensing}|{observer}|{controller}"
                        use = plain if observer == "tosm-config-gains" else balanced
                        jobs.append(Job(label, use, controller, observer.removesuffix("-config-gains")))
                        keys[label] = (config, rate, sensing, observer, controller)
    logs = run_jobs(jobs, workers=workers, show_progress=show_progress, description="compare")
    rows = []
    for label, (config, rate, sensing, observer, controller) in keys.items():
        log, start = logs[label], config.simulation.metrics_start
        rows.append({
            "robot": config.name, "rate_hz": rate, "sensing": sensing, "observer": observer,
            "controller": controller,
            "velocity_rms": velocity_metrics(log, start)["rms"],
            "tracking_rms": tracking_metrics(log, start)["rms"],
            "diverged": str(log.diverged) if log.diverged else None,
        })
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "compare.json", rows)
    for config in configs:
        _figure([r for r in rows if r["robot"] == config.name], out / f"compare_{config.name}.png")
    return rows


def _bars(ax: Axes, rows: list[dict], cases: list[tuple[int, str]], series: list[str], field: str, metric: str,
          fixed: dict[str, str]) -> None:
    width = 0.8 / len(series)
    for i, name in enumerate(series):
        values = []
        for rate, sensing in cases:
            chosen = [r for r in rows if r["rate_hz"] == rate and r["sensing"] == sensing and r[field] == name
                      and all(r[k] == v for k, v in fixed.items())]
            values.append(max(chosen[0][metric]) if chosen else np.nan)
        ax.bar(np.arange(len(cases)) + i * width, values, width, label=name)
    ax.set_xticks(np.arange(len(cases)) + 0.4 - width / 2,
                  [f"{rate // 1000} kHz\n{sensing}" for rate, sensing in cases])
    ax.set_yscale("log")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize="small")


def _figure(rows: list[dict], path: Path) -> None:
    """Left: velocity error of each observer (proposed controller); right: tracking error of each
    controller (TOSM observer). Worst joint, log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.8))
    cases = [(rate, sensing) for rate in RATES_HZ for sensing in SENSINGS]
    observers = [o for o in OBSERVERS + ("tosm-config-gains",) if any(r["observer"] == o for r in rows)]
    _bars(left, rows, cases, observers, "observer", "velocity_rms", {"controller": "proposed"})
    left.set_ylabel("worst-joint velocity RMS error [rad/s]")
    left.set_title(f"{rows[0]['robot']}: velocity estimation (proposed controller)")
    _bars(right, rows, cases, list(CONTROLLERS), "controller", "tracking_rms", {"observer": "tosm"})
    right.set_ylabel("worst-joint tracking RMS error [rad]")
    right.set_title(f"{rows[0]['robot']}: tracking (TOSM observer)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
