"""The kinds of robot description (URDF, MJCF, example-robot-data), each registered in ``DESCRIPTIONS``.

A kind is the key of the config's ``[robot]`` table that names such a robot
(``robot.urdf``, ``robot.mjcf``, ``robot.example_robot_data``: its entry's
``key``, framework/registry.py), the command line's option that names one
instead of a config (``--urdf``, ``--mjcf``, ``--robot``) and the loader of
its robot. A config names exactly one (:func:`described`, which
framework/scenario.py loads), a command line exactly one of those options or
``--config`` (framework/studies/track.py); the command line's options are
made from these entries (framework/cli.py).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .config import Config, RobotSection, from_dict, load_config, pairs
from .exceptions import ConfigError
from .registry import DESCRIPTIONS
from .resources import ROBOTS_DIR

if TYPE_CHECKING:
    from .model import RobotModel


class Description:
    """One kind of robot description (a registered class, never instantiated).

    Class attributes:
        option: The command line's option that names such a robot instead of a config.
        help: That option's help.
        file: Whether the value is a file (relative to the config file; made absolute when the command line
            gives it).
        suffixes: The file names' suffixes that say a file is of this kind (framework/api.py's robot_config).
    """

    name: str
    summary: str
    option: str
    help: str
    file: bool = True
    suffixes: tuple[str, ...] = ()

    @classmethod
    def load(cls, value: str, config: Config) -> RobotModel:
        """The robot ``value`` names, with the config's ``[robot]`` options."""
        raise NotImplementedError

    @classmethod
    def dest(cls) -> str:
        """The attribute of the parsed command line that holds the option's value."""
        return cls.option.lstrip("-").replace("-", "_")

    @classmethod
    def key(cls) -> str:
        """The key of the config's [robot] table that names such a robot."""
        return DESCRIPTIONS.entry(cls.name).table

    @classmethod
    def config(cls, value: str) -> Config:
        """The config of the command line's ``option value``: the defaults with this robot (a file made
        absolute), named after it."""
        name = value
        if cls.file:
            path = Path(value).resolve()
            value, name = str(path), path.stem
        robot: dict[str, Any] = {cls.key(): value}
        return dataclasses.replace(from_dict({}), robot=RobotSection(**robot), name=name)


def _options(config: Config) -> tuple[dict[str, float], bool, str | None, tuple[str, ...]]:
    """The locks, inertia balancing, root and drop of the config's [robot]."""
    section = config.robot
    return (pairs(section.locked_joints, "robot.locked_joints", float, config.path), section.balance_inertia,
            section.root, section.drop)


def _base(config: Config) -> Path:
    return config.path.parent if config.path else Path.cwd()


@DESCRIPTIONS.register("urdf", "a URDF file", key="urdf")
class Urdf(Description):
    option, help, suffixes = "--urdf", "a URDF file", (".urdf",)

    @classmethod
    def load(cls, value: str, config: Config) -> RobotModel:
        from .model import RobotModel

        base = _base(config)
        dirs = tuple(base / d for d in config.robot.package_dirs)
        return RobotModel.from_urdf(base / value, dirs, *_options(config))


@DESCRIPTIONS.register("mjcf", "an MJCF file (MuJoCo's XML)", key="mjcf")
class Mjcf(Description):
    option, help = "--mjcf", "an MJCF file (MuJoCo's XML); its default plant is MuJoCo on the same file"
    suffixes = (".xml", ".mjcf")

    @classmethod
    def load(cls, value: str, config: Config) -> RobotModel:
        from .model import RobotModel

        if config.robot.package_dirs:
            raise ConfigError("is read for a URDF's package:// paths; an MJCF names its own mesh folder "
                              "(<compiler meshdir=...>)", file=config.path, key="robot.package_dirs")
        return RobotModel.from_mjcf(_base(config) / value, *_options(config))


@DESCRIPTIONS.register("example-robot-data", "a robot of example-robot-data, by name", key="example_robot_data")
class ExampleRobot(Description):
    option, help = "--robot", "example-robot-data name (see list-robots); uses robots/NAME.toml if present"
    file = False

    @classmethod
    def config(cls, value: str) -> Config:
        """The robot's own config, robots/NAME.toml, if there is one; else the defaults with it."""
        own = ROBOTS_DIR / f"{value}.toml"
        return load_config(own) if own.is_file() else super().config(value)

    @classmethod
    def load(cls, value: str, config: Config) -> RobotModel:
        from .robots import load_example_robot

        return load_example_robot(value, *_options(config))


def kinds() -> tuple[type[Description], ...]:
    """Every kind of description, in the order they registered."""
    return tuple(e.cls for e in DESCRIPTIONS.entries())


def described(config: Config) -> tuple[type[Description], str]:
    """The kind of the one description the config's [robot] names, and its value; a ConfigError unless it
    names exactly one."""
    given = [(kind, getattr(config.robot, kind.key())) for kind in kinds() if getattr(config.robot, kind.key())
             is not None]
    if len(given) != 1:
        keys = " and ".join(", ".join(f"'{kind.key()}'" for kind in kinds()).rsplit(", ", 1))
        raise ConfigError(f"give exactly one of {keys}", file=config.path, key="robot")
    return given[0]
