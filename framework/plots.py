"""Figures of runs (matplotlib, imported here only, with the Agg back-end)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from types import ModuleType

import numpy as np

from .log import SimulationLog

Series = Callable[[SimulationLog], np.ndarray]

#: Panels of a per-joint figure, at most (a humanoid's 30 joints would make a figure 70 inches tall).
MAX_PANELS = 12


def _pyplot() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def prepare_figures() -> None:
    """Import matplotlib now (about half a second), so that the figures of a run cut short are drawn at once."""
    _pyplot()


def per_joint_figure(logs: Mapping[str, SimulationLog], series: Series, unit: str, path: Path,
                     title: str, reference: SimulationLog | None = None,
                     reference_series: Series | None = None) -> None:
    """One panel per joint with ``series(log)[:, j]`` of every labelled log; for a robot of more than
    ``MAX_PANELS`` joints, the ``MAX_PANELS`` joints where the series reach furthest from zero (the title says
    so; every joint is in the time series and the metrics).

    Args:
        logs: Label → run.
        series: Which (T, nv) array of a run to draw.
        unit: Y-axis unit.
        path: PNG file to write.
        title: Figure title.
        reference: Optional run drawn first in thick black (for example the true velocity).
        reference_series: Which array of ``reference`` to draw.
    """
    plt = _pyplot()
    first = next(iter(logs.values()))
    names = first.joint_names
    shown = list(range(len(names)))
    if len(names) > MAX_PANELS:
        with np.errstate(invalid="ignore"):
            reach = np.max([np.nan_to_num(np.nanmax(np.abs(series(log)), axis=0, initial=0.0))
                            for log in logs.values()], axis=0)
        shown = sorted(np.argsort(-reach, kind="stable")[:MAX_PANELS].tolist())
        title += f" (the {MAX_PANELS} of {len(names)} joints where it is largest)"
    height = 2.3 * len(shown) + 0.8  # [in]
    fig, axes = plt.subplots(len(shown), 1, figsize=(9, height), sharex=True, squeeze=False)
    # Margins in inches (the title's, the time axis's and the y labels'), set once: matplotlib's tight layout
    # measures every tick label of every panel again and doubles the figure's cost.
    fig.subplots_adjust(left=1.05 / 9, right=1 - 0.2 / 9, top=1 - 0.55 / height, bottom=0.5 / height, hspace=0.12)
    fig.suptitle(title)
    for j, ax in zip(shown, axes[:, 0], strict=True):
        if reference is not None:
            assert reference_series is not None  # given with reference
            ax.plot(reference.time, reference_series(reference)[:, j], "k-", lw=2.2, label="true")
        for label, log in logs.items():
            ax.plot(log.time, series(log)[:, j], lw=1.0, label=label)
        ax.set_ylabel(f"{names[j]} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", ncol=len(logs) + 1, fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def velocity_figure(true_log: SimulationLog, estimates: Mapping[str, SimulationLog], path: Path) -> None:
    """Fig. 4: true joint velocity and each observer's estimate."""
    per_joint_figure(estimates, lambda log: log.velocity_estimate, "rad/s", path,
                     "Joint velocity: true and estimated", true_log, lambda log: log.velocity)


def velocity_error_figure(logs: Mapping[str, SimulationLog], path: Path) -> None:
    """Velocity-estimation error q̇ − q̇̂ of each observer."""
    per_joint_figure(logs, lambda log: log.velocity_error, "rad/s", path, "Velocity-estimation error")


def tracking_error_figure(logs: Mapping[str, SimulationLog], path: Path) -> None:
    """Fig. 5: tracking error q_d ⊖ q of each controller."""
    per_joint_figure(logs, lambda log: log.tracking_error, "rad", path, "Joint position tracking error")


def torque_figure(logs: Mapping[str, SimulationLog], path: Path) -> None:
    """Commanded torque of each controller."""
    per_joint_figure(logs, lambda log: log.torque, "N·m", path, "Joint torque")


def payload_mass_figure(logs: Mapping[str, SimulationLog], path: Path) -> None:
    """The payload body's mass as each adaptive run estimated it over time, beside the controller's model's
    (dashed) and the plant's (dotted), for the runs whose estimates name it (``payload.m``)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 3.6))
    fig.subplots_adjust(left=0.9 / 9, right=1 - 0.2 / 9, top=1 - 0.5 / 3.6, bottom=0.55 / 3.6)
    for label, log in logs.items():
        names = log.meta.get("parameter_names", [])
        found = log.meta.get("estimates", {})
        if log.parameter_estimate is None or "payload.m" not in names:
            continue
        times = log.time if log.parameter_estimate_time is None else log.parameter_estimate_time
        line, = ax.plot(times, log.parameter_estimate[:, names.index("payload.m")], lw=1.2, label=label)
        ax.axhline(found.get("model_mass", np.nan), color=line.get_color(), ls="--", lw=0.8)
        if found.get("plant_mass") is not None:
            ax.axhline(found["plant_mass"], color=line.get_color(), ls=":", lw=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("payload body's mass [kg]")
    ax.set_title("Payload body's mass: estimated (solid), the model's (dashed), the plant's (dotted)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def decimate(log: SimulationLog, every: int) -> SimulationLog:
    """Every ``every``-th row, to keep figures light (metrics use the full log)."""
    kept = {name: getattr(log, name)[::every] for name in log.array_names()}
    estimate, times = log.parameter_estimate, log.parameter_estimate_time
    if estimate is not None and times is None:  # tick by tick: decimated with the series
        estimate = estimate[::every]
    return SimulationLog(**kept, joint_names=log.joint_names, diverged=log.diverged, meta=log.meta,
                         parameter_estimate=estimate, parameter_estimate_time=times)
