"""Plant backends: the framework's own (RK4 on Pinocchio) and MuJoCo, behind one interface (backend.py).

``PLANTS`` names them (the config's ``[plant] engine``, the command line's
``--plant``); :func:`plant_for` is the one place a run's plant is chosen:
every command, study and benchmark gets its backend from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..config import PlantSection
from ..exceptions import ConfigError
from .backend import PlantBackend
from .mujoco import MujocoPlant
from .rigid_body import RigidBodyPlant

#: The plant backends by the names a config's ``[plant] engine`` and ``--plant`` use.
PLANTS: dict[str, Any] = {"pinocchio": RigidBodyPlant, "mujoco": MujocoPlant}


def plant_for(section: PlantSection, blocks: Sequence[Any], *, control_period: float, plant_step: float,
              threads: int = 1, state: Any = None) -> PlantBackend:
    """The backend ``section`` names, for each scenario's blocks (framework/blocks.py). ``state``: the closed
    loop's packed state, which the framework's own plant shares (the MuJoCo plant keeps its own)."""
    engine = section.engine or "pinocchio"  # unset: framework/config.py's plant_of decides for a config
    if engine not in PLANTS:
        raise ConfigError(f'plant engine "{engine}" is not one of {list(PLANTS)}', key="plant.engine")
    backend = PLANTS[engine]
    return backend.from_blocks(blocks, section, control_period=control_period, plant_step=plant_step,
                               threads=threads, state=state)


__all__ = ["PLANTS", "MujocoPlant", "PlantBackend", "RigidBodyPlant", "plant_for"]
