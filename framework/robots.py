"""Where robots come from: a URDF file or a name from example-robot-data.

example-robot-data's loaders (package ``example-robot-data-loaders``) know
each robot's URDF and package directory; we read those and build the model
ourselves with :meth:`RobotModel.from_urdf`, without loading meshes, so the
same checks apply to every source. Robots whose loader adds a floating base
(legged and mobile robots) are not fixed-base manipulators and are refused.
"""

from __future__ import annotations

import dataclasses
import difflib
from functools import lru_cache
from pathlib import Path

from .exceptions import InputError, ModelError
from .model import RobotModel


def _loaders() -> dict:
    from example_robot_data.robots_loader import ROBOTS

    return ROBOTS


def example_robot_urdf(name: str) -> tuple[Path, tuple[Path, ...]]:
    """URDF path and package directories of an example-robot-data robot."""
    from example_robot_data.robots_loader import getModelPath

    loaders = _loaders()
    if name not in loaders:
        close = difflib.get_close_matches(name, list(loaders), n=5, cutoff=0.5)
        hint = f"; close matches: {close}" if close else ""
        raise InputError(f'unknown robot "{name}"{hint}; run "python -m framework list-robots" '
                         "for the robots that load")
    loader = loaders[name]
    if not loader.urdf_filename:
        raise ModelError(f'robot "{name}" is described in SDF, not URDF; it is not supported')
    relative = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
    model_path = Path(loader.model_path or getModelPath(relative))
    if loader.free_flyer:
        raise ModelError(f'robot "{name}" has a floating base (a legged or mobile robot): list-robots lists the '
                         f"fixed-base arms; --urdf {model_path / relative} runs it with its root link fixed to the "
                         "world")
    return model_path / relative, ((model_path / "../..").resolve(),)


def load_example_robot(name: str, locked_joints: tuple[str, ...] | dict[str, float] = (),
                       balance_inertia: bool = False, root: str | None = None,
                       drop: tuple[str, ...] = ()) -> RobotModel:
    """The model of a named example-robot-data robot (``locked_joints``, ``balance_inertia``, ``root`` and
    ``drop`` as for :meth:`RobotModel.from_urdf`)."""
    urdf, package_dirs = example_robot_urdf(name)
    robot = RobotModel.from_urdf(urdf, package_dirs, locked_joints, balance_inertia, root, drop)
    return RobotModel(robot.model, dataclasses.replace(robot.source, name=name))


@lru_cache(maxsize=1)
def fixed_base_robots() -> tuple[str, ...]:
    """Names of the example-robot-data robots that load as fixed-base manipulators (not those whose free base the
    model holds fixed)."""
    names = []
    for name in sorted(_loaders()):
        try:
            robot = load_example_robot(name)
        except (InputError, ModelError, OSError, ValueError, AttributeError, ImportError):
            continue
        if not robot.source.base_held:
            names.append(name)
    return tuple(names)
