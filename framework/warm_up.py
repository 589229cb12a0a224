"""Compile the kernels ahead of a run, and tell whether numba's on-disk cache already holds them.

The first run after installing compiles every kernel (20–60 s); later
runs load them from numba's cache. A command line that knows this can say
so before its progress bar starts, and compiling in the parent process before
forking workers lets the workers share the result instead of each compiling.
"""

from __future__ import annotations

import os

from .kernels import controllers, observers, rk4, sensor, tick


def compiled() -> bool:
    """Whether numba's cache holds the tick's kernels (True if the cache cannot be inspected)."""
    try:
        for kernel in (tick.apply_torque, tick.end_tick_ideal, tick.end_tick, tick.observe_and_stage, tick.record,
                       tick.take_sample, tick.stage, rk4.rk4_stage, observers.sliding_mode_step, controllers.front,
                       sensor.sample):
            if not os.path.exists(kernel._cache._cache_file._index_path):
                return False
    except AttributeError:  # another numba's internals: no message, the run compiles what it needs
        return True
    return True


def warm_up() -> None:
    """Compile (or load) every kernel a run calls: a few ticks of the paper arm, ideal and quantised."""
    import dataclasses

    from .config import load_config
    from .resources import ROBOTS_DIR
    from .scenario import Scenario
    from .simulation import run_scenario

    config = load_config(ROBOTS_DIR / "paper_2dof.toml")
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=3e-4))
    run_scenario(Scenario.from_config(config), "proposed", "tosm")
    quantised = dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, counts_per_revolution=4096))
    run_scenario(Scenario.from_config(quantised), "ctc", "fd")
