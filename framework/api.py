"""The public API in three calls: a config from what the user has, a run, its numbers.

::

    import framework

    config = framework.robot_config("ur5", duration=5.0)    # a name, a URDF or MJCF path, or a config file
    log = framework.run(config, "proposed", "tosm")          # one closed loop on the config's plant
    print(framework.tracking_metrics(log)["rms"])            # per joint, after the config's metrics_start

Everything else (the blocks, the batched :class:`~framework.simulation.Simulation`, a
:class:`~framework.control_loop.ControlLoop` on a plant of one's own, the studies) is reached from the
package's own modules; these three are what README's example and the demos use.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .config import Config
from .descriptions import kinds
from .exceptions import InputError
from .log import SimulationLog
from .metrics import tracking_metrics as _tracking
from .metrics import velocity_metrics as _velocity
from .scenario import Scenario
from .simulation import Monitor, run_scenario

#: What a path's suffix says it is: a robot config, or a kind of description (framework/descriptions.py) by the
#: keyword of its command-line option.
SUFFIXES = {".toml": "config", **{suffix: kind.dest() for kind in kinds() for suffix in kind.suffixes}}


def robot_config(source: str | os.PathLike[str], *, duration: float | None = None, seed: int | None = None,
                 rate_hz: float | None = None) -> Config:
    """The config of a robot, with the defaults derived from its description (docs/robots.md).

    Args:
        source: A robot config file (``.toml``), a URDF (``.urdf``), an MJCF (``.xml`` or ``.mjcf``), or a
            robot's name: the repository's ``robots/NAME.toml`` where there is one, else an
            example-robot-data robot (``python -m framework list-robots``).
        duration: The run's length [s] (default: the config's).
        seed: The seed of every draw (default: the config's).
        rate_hz: The sampling and control rate (default: the config's).
    """
    from .studies.track import config_for, with_overrides

    text = os.fspath(source)
    named = SUFFIXES.get(Path(text).suffix.lower())
    if named is None and (os.sep in text or Path(text).suffix):
        files = ", ".join(f"{k.name.upper()} ({', '.join(k.suffixes)})" for k in kinds() if k.suffixes)
        raise InputError(f"{text}: not a robot config (.toml) or {files} file, nor a robot's name")
    if named is None:  # a name: the kind of description that is not a file (example-robot-data's)
        named = next(k.dest() for k in kinds() if not k.file)
    config = config_for(**{named: text})
    return with_overrides(config, duration=duration, seed=seed, rate_hz=rate_hz)


def run(robot: Config | Scenario, controller: str = "proposed", observer: str = "tosm", *,
        monitor: Monitor | None = None) -> SimulationLog:
    """One closed loop: the named controller fed by the named observer (``framework.CONTROLLERS``,
    ``framework.OBSERVERS``), on the plant the config names, for the config's duration.

    ``robot`` is a config, or a :class:`~framework.scenario.Scenario` built from one (to run several
    controllers on one loaded robot). ``monitor`` is called every tick with (t, q, q_d). The log's
    ``diverged`` says when and on which joint a run that diverged stopped.
    """
    scenario = robot if isinstance(robot, Scenario) else Scenario.from_config(robot)
    return run_scenario(scenario, controller, observer, monitor=monitor)


def _start(log: SimulationLog, start: float | None) -> float:
    return float(log.meta.get("metrics_start", 0.0)) if start is None else start


def tracking_metrics(log: SimulationLog, start: float | None = None) -> dict[str, Any]:
    """Per joint, the RMS and the largest |q_d ⊖ q| [rad or m], the reference's own RMS motion and whether
    the joint follows it (framework/metrics.py), from ``start`` [s] (default: the run's config's
    ``simulation.metrics_start``; the run's second half if it is shorter than twice that) to the end."""
    return _tracking(log, _start(log, start))


def velocity_metrics(log: SimulationLog, start: float | None = None) -> dict[str, Any]:
    """Per joint, the RMS, the largest and the chattering of the velocity-estimation error [rad/s or m/s]
    from ``start`` [s] (default as :func:`tracking_metrics`) to the end."""
    return _velocity(log, _start(log, start))
