"""Monte-Carlo sweep: CTC and the proposed controller over random draws of a config's uncertainty, as a study.

``sweep --robot NAME --n N`` (or ``--urdf``, or a robot ``--config``) is a
study (framework/studies/study.py) with ``n`` seeded draws of three keys, run
like any study: in batches, in this process or on a Dask cluster
(``--scheduler``), resumable, on the plant the config names. Each scenario
takes, from ``numpy.random.default_rng(seed)`` and in this order:

* ``uncertainty.friction_scale`` ~ U[0.5, 1.5], which multiplies every
  friction coefficient of the config (the paper's position friction c,
  viscous b and Coulomb F_c), the robot-scaled defaults included;
* ``uncertainty.load_scale`` ~ U[0.5, 1.5], which multiplies every
  load-disturbance amplitude (the paper's A of A sin(ω q̇), and the n-DOF
  load A sin(ω t + φ));
* ``initial_state.position_error``, per joint, the config's value plus
  U[−0.05, 0.05] rad (revolute) or U[−0.005, 0.005] m (prismatic).

The study and its base config are written into the output directory
(``study.toml``, ``base.toml``) before it runs, so ``sweep --resume DIR``
finishes an interrupted one and the files say exactly what ran. Its results
are the study's: ``sweep.csv``, ``sweep.json`` and ``sweep.png``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..config import Config
from ..exceptions import InputError
from ..registry import CONTROLLERS as REGISTERED
from ..scenario import load_robot
from .study import Study, check_size, write_study

#: The controllers a Monte-Carlo draw compares by default (framework/registry.py): CTC and the proposed one.
CONTROLLERS = REGISTERED.defaults()

#: Scenarios per batch: a batch keeps its series (7 × ticks × nq floats per scenario) until its metrics are taken.
BATCH_SIZE = 32

#: Ranges of the draws (module docstring).
FRICTION_SCALE = (0.5, 1.5)
LOAD_SCALE = (0.5, 1.5)
INITIAL_ERROR = {"revolute": 0.05, "prismatic": 0.005}  # half-width [rad or m]


def monte_carlo_study(config: Config, n: int, seed: int = 0, *, controllers: Sequence[str] = CONTROLLERS,
                      observer: str = "tosm", batch_size: int = BATCH_SIZE) -> Study:
    """The study of ``n`` draws of ``config``'s uncertainty (module docstring)."""
    if n < 1:
        raise InputError(f"the sweep needs at least one scenario, got --n {n}")
    model = load_robot(config)
    half = np.array([INITIAL_ERROR[kind] for kind in model.dof_kinds])
    error = config.initial_state.position_error
    if isinstance(error, tuple) and len(error) != model.nv:
        raise InputError(f"initial_state.position_error has {len(error)} entries; the robot has {model.nv} joints")
    centre = np.broadcast_to(np.asarray(error, dtype=float), (model.nv,))
    draw = {
        "uncertainty.friction_scale": ("uniform", *FRICTION_SCALE, False),
        "uncertainty.load_scale": ("uniform", *LOAD_SCALE, False),
        "initial_state.position_error": ("uniform", tuple(float(x) for x in centre - half),
                                         tuple(float(x) for x in centre + half), True),
    }
    study = Study(config, tuple(controllers), (observer,), {}, draw, n, seed, batch_size, None, model.nv)
    check_size(study)  # before the draws are made
    return study


def monte_carlo_sweep(config: Config, n: int, out: Path, seed: int = 0, *, controllers: Sequence[str] = CONTROLLERS,
                      observer: str = "tosm", scheduler: str | None = None, threads: int = 1,
                      show_progress: bool = True) -> dict:
    """Write the study of ``n`` draws into ``out`` and run it there; returns what ``sweep.json`` holds."""
    from .parameter_sweep import run_study

    study_file = write_study(monte_carlo_study(config, n, seed, controllers=controllers, observer=observer), out)
    return run_study(study_file, out, scheduler=scheduler, threads=threads, show_progress=show_progress)
