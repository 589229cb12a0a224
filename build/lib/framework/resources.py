"""Where the robot configs (``robots/``) and robot descriptions (``urdf/``) are.

In a source tree (a clone, an editable install) they are the repository's
top-level folders; an installed wheel carries the same files as
``framework/data/robots`` and ``framework/data/urdf`` (pyproject.toml maps
the folders in), so that ``robots/paper_2dof.toml``'s ``../urdf/`` path
holds in both layouts.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_SOURCE = _PACKAGE.parent


def _data_dir(name: str) -> Path:
    source = _SOURCE / name
    if source.is_dir() and (_SOURCE / "pyproject.toml").is_file():  # the repository itself
        return source
    return _PACKAGE / "data" / name


#: The robot configs, one TOML file per robot.
ROBOTS_DIR = _data_dir("robots")
#: The robot descriptions the configs and demos use.
URDF_DIR = _data_dir("urdf")
