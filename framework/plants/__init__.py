"""Plant backends: the framework's own (RK4 on Pinocchio) and MuJoCo, behind one interface (backend.py).

Each backend registers itself (framework/registry.py) in its own module, and this package imports every
module it holds: ``PLANTS`` (the registry) names them all (the config's ``[plant] engine``, the command
line's ``--plant``); :func:`plant_for` is the one place a run's plant is chosen: every command, study and
benchmark gets its backend from it.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Sequence
from typing import Any

from ..config import PlantSection
from ..registry import PLANTS
from .backend import PlantBackend
from .mujoco import MujocoPlant
from .rigid_body import RigidBodyPlant

for _module in pkgutil.iter_modules(__path__):  # every backend's file, so that each registers itself
    importlib.import_module(f"{__name__}.{_module.name}")


def engine_of(section: PlantSection) -> str:
    """The engine ``section`` names; unset, the default plant's (framework/config.py's plant_of decides for a
    config)."""
    return section.engine or PLANTS.defaults()[0]


def plant_for(section: PlantSection, blocks: Sequence[Any], *, control_period: float, plant_step: float,
              threads: int = 1, state: Any = None) -> PlantBackend:
    """The backend ``section`` names, for each scenario's blocks (framework/blocks.py). ``state``: the closed
    loop's packed state, which the framework's own plant shares (the MuJoCo plant keeps its own)."""
    backend = PLANTS[engine_of(section)]  # a ConfigError listing the plants for another name
    return backend.from_blocks(blocks, section, control_period=control_period, plant_step=plant_step,
                               threads=threads, state=state)


__all__ = ["PLANTS", "MujocoPlant", "PlantBackend", "RigidBodyPlant", "engine_of", "plant_for"]
