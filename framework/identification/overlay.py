"""A model overlay: what identification found, as a file the controller's model reads.

A TOML file with up to two tables (``python -m framework identify`` writes both)::

    [payload]                        # the last moving joint's body: its link and whatever it carries
    joint = "panda_joint7"           # the joint that moves it (the robot's last)
    mass = 1.32                      # [kg]
    center_of_mass = [0.0, 0.0, 0.1] # in the joint's frame [m]
    inertia = [0.01, 0.01, 0.005, 0.0, 0.0, 0.0]  # Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the centre of mass [kg·m²]

    [links.panda_joint3]             # any other body identified (identify --links all), by its joint: the
    mass = 2.1                       # same keys as [payload] but joint
    center_of_mass = [...]
    inertia = [...]

    [drives]
    joints = ["panda_joint1", ...]   # every joint of the robot once, in any order
    armature = [...]                 # rotor inertia [kg·m² or kg]
    damping = [...]                  # viscous [N·m·s/rad or N·s/m]
    friction = [...]                 # Coulomb [N·m or N]

A config names it with ``[robot] overlay = "identified.toml"`` (relative to the config), ``track`` with
``--overlay FILE``: the controller's model (the scenario's nominal model, after any ``mass_mismatch``) then has
these bodies in place of its own and these drive terms in place of the description's, which its controllers
use as they use a description's (RNEA takes the armature; the damping and friction are compensated,
framework/controllers/dissipation.py). The plant is not changed. Every value is checked: an unknown key, a
joint the robot does not have or lacks, a body no matter makes (a pseudo-inertia that is not positive
semidefinite) or a negative drive term is a ConfigError naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..config import Config, read_toml
from ..exceptions import ConfigError
from ..model import RobotModel
from .regressor import DRIVE_TERMS, pseudo_inertia

PAYLOAD_KEYS = ("joint", "mass", "center_of_mass", "inertia")
LINK_KEYS = ("mass", "center_of_mass", "inertia")
DRIVE_KEYS = ("joints", *DRIVE_TERMS)
#: A pseudo-inertia's eigenvalue may fall this far below 0, relative to its largest, and still count as ⪰ 0 (the
#: file's numbers are rounded).
ROUNDING = 1e-9


@dataclass(frozen=True)
class Payload:
    """The last body (``[payload]``): mass [kg], centre of mass in its joint's frame [m], rotational inertia about
    the centre of mass (3 × 3) [kg·m²]."""

    joint: str
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray

    @classmethod
    def from_parameters(cls, joint: str, pi: np.ndarray) -> Payload:
        """The body of ten inertial parameters in Pinocchio's order (regressor.py)."""
        inertia = pin.Inertia.FromDynamicParameters(np.asarray(pi, dtype=float))
        return cls(joint, float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia))


@dataclass(frozen=True)
class Drives:
    """Each joint's drive terms (``[drives]``), in the order of ``joints``."""

    joints: tuple[str, ...]
    armature: np.ndarray | None = None
    damping: np.ndarray | None = None
    friction: np.ndarray | None = None


@dataclass(frozen=True)
class Overlay:
    """A parsed overlay file."""

    path: Path
    payload: Payload | None = None
    drives: Drives | None = None
    links: tuple[Payload, ...] = ()


def _number(value: Any, path: Path, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"expected a finite number, got {value!r}", file=path, key=key)
    return float(value)


def _numbers(value: Any, path: Path, key: str, length: int | None = None) -> np.ndarray:
    if not isinstance(value, list) or (length is not None and len(value) != length):
        what = f"a list of {length} numbers" if length is not None else "a list of numbers"
        raise ConfigError(f"expected {what}, got {value!r}", file=path, key=key)
    return np.array([_number(x, path, key) for x in value])


def _table(table: dict, name: str, keys: tuple[str, ...], path: Path, prefix: str = "") -> dict:
    section = table[name]
    if not isinstance(section, dict):
        raise ConfigError(f"expected a table, got {section!r}", file=path, key=prefix + name)
    unknown = sorted(set(section) - set(keys))
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in [{prefix}{name}]; valid keys are {sorted(keys)}", file=path,
                          key=f"{prefix}{name}.{unknown[0]}")
    return section


def _body(section: dict, joint: str, where: str, path: Path) -> Payload:
    """A body's mass, centre of mass and inertia, checked: a positive mass and a body matter makes."""
    missing = [key for key in LINK_KEYS if key not in section]
    if missing:
        raise ConfigError("missing: a body states its mass, center_of_mass and inertia", file=path,
                          key=f"{where}.{missing[0]}")
    mass = _number(section["mass"], path, f"{where}.mass")
    if not mass > 0:
        raise ConfigError(f"must be positive [kg], got {mass!r}", file=path, key=f"{where}.mass")
    com = _numbers(section["center_of_mass"], path, f"{where}.center_of_mass", 3)
    ixx, iyy, izz, ixy, ixz, iyz = _numbers(section["inertia"], path, f"{where}.inertia", 6)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    eig = np.linalg.eigvalsh(pseudo_inertia(pin.Inertia(mass, com, inertia).toDynamicParameters()))
    if eig[0] < -ROUNDING * eig[-1]:
        moments = np.linalg.eigvalsh(inertia)
        raise ConfigError(f"no rigid body has this inertia (principal moments {moments.round(9).tolist()}: each ≥ 0 "
                          "and none above the sum of the other two)", file=path, key=f"{where}.inertia")
    return Payload(joint, mass, com, inertia)


def read_overlay(path: str | Path) -> Overlay:
    """Read and check an overlay file (module docstring); its joints are checked against a robot by
    :func:`apply_overlay`."""
    path = Path(path)
    table = read_toml(path, "model overlay")
    unknown = sorted(set(table) - {"payload", "links", "drives"})
    if unknown:
        raise ConfigError(f"unknown table(s) {unknown}; an overlay has [payload], [links.JOINT] and [drives]",
                          file=path, key=unknown[0])
    if not table:
        raise ConfigError("an empty overlay: give [payload], [links.JOINT], [drives] or several", file=path)
    payload = drives = None
    if "payload" in table:
        section = _table(table, "payload", PAYLOAD_KEYS, path)
        if "joint" not in section:
            raise ConfigError("missing: a payload states its joint, mass, center_of_mass and inertia", file=path,
                              key="payload.joint")
        if not isinstance(section["joint"], str):
            raise ConfigError(f"expected a joint name, got {section['joint']!r}", file=path, key="payload.joint")
        payload = _body(section, section["joint"], "payload", path)
    links: list[Payload] = []
    if "links" in table:
        if not isinstance(table["links"], dict) or not table["links"]:
            raise ConfigError(f"expected tables [links.JOINT], got {table['links']!r}", file=path, key="links")
        for joint in table["links"]:
            section = _table(table["links"], joint, LINK_KEYS, path, prefix="links.")
            links.append(_body(section, joint, f"links.{joint}", path))
    if "drives" in table:
        section = _table(table, "drives", DRIVE_KEYS, path)
        joints = section.get("joints")
        if not (isinstance(joints, list) and joints and all(isinstance(j, str) for j in joints)):
            raise ConfigError(f"expected a non-empty list of joint names, got {joints!r}", file=path,
                              key="drives.joints")
        repeated = sorted({j for j in joints if joints.count(j) > 1})
        if repeated:
            raise ConfigError(f"joint '{repeated[0]}' is given twice", file=path, key="drives.joints")
        values: dict[str, np.ndarray] = {}
        for term in DRIVE_TERMS:
            if term in section:
                values[term] = _numbers(section[term], path, f"drives.{term}", len(joints))
                if np.any(values[term] < 0):
                    raise ConfigError(f"must be ≥ 0 on every joint, got {section[term]!r}", file=path,
                                      key=f"drives.{term}")
        if not values:
            raise ConfigError(f"gives no drive term: give one or more of {list(DRIVE_TERMS)}", file=path,
                              key="drives")
        drives = Drives(tuple(joints), **values)
    return Overlay(path, payload, drives, tuple(links))


def apply_overlay(model: RobotModel, overlay: Overlay) -> RobotModel:
    """A copy of ``model`` with the overlay's last body and drive terms (module docstring)."""
    pm = model.model.copy()
    path = overlay.path
    if overlay.payload is not None:
        last = model._last_body
        joint = pm.names[last]
        if not model.is_serial_chain:
            raise ConfigError("a payload is the last link's, and this robot is a branched tree (no one last link)",
                              file=path, key="payload")
        if overlay.payload.joint != joint:
            raise ConfigError(f"the payload is the body joint '{overlay.payload.joint}' moves, and the robot's last "
                              f"joint is '{joint}'", file=path, key="payload.joint")
        pm.inertias[last] = pin.Inertia(overlay.payload.mass, overlay.payload.center_of_mass, overlay.payload.inertia)
    for link in overlay.links:
        if not pm.existJointName(link.joint) or pm.joints[pm.getJointId(link.joint)].nv == 0:
            raise ConfigError(f"'{link.joint}' is not a joint of the robot; its joints are {list(model.dof_names)}",
                              file=path, key=f"links.{link.joint}")
        pm.inertias[pm.getJointId(link.joint)] = pin.Inertia(link.mass, link.center_of_mass, link.inertia)
    if overlay.drives is not None:
        names = model.dof_names
        given = overlay.drives.joints
        unknown = [j for j in given if j not in names]
        missing = [j for j in names if j not in given]
        if unknown or missing:
            what = f"joint '{unknown[0]}' is not the robot's" if unknown else f"joint '{missing[0]}' is missing"
            raise ConfigError(f"{what}; the robot's joints are {list(names)}", file=path, key="drives.joints")
        order = [given.index(name) for name in names]
        for term in DRIVE_TERMS:
            values = getattr(overlay.drives, term)
            if values is not None:
                getattr(pm, term)[:] = np.asarray(values)[order]
    return RobotModel(pm, model.source)


def _toml_key(name: str) -> str:
    """A TOML key for a joint's name: bare where it can be, else quoted."""
    import json
    import re

    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else json.dumps(name)


def _toml_list(values: Any) -> str:
    return "[" + ", ".join(repr(float(x)) for x in values) + "]"


def overlay_text(model: RobotModel, theta: np.ndarray, layout: Any, header: str = "") -> str:
    """An overlay file's text for the parameters θ (regressor.py's layout) on ``model``'s joints."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    for body, joint in zip(layout.bodies, layout.body_joints, strict=True):
        if body == layout.payload:
            continue
        link = Payload.from_parameters(joint, theta[body])
        I = link.inertia
        lines += ["", f"[links.{_toml_key(joint)}]  # the body joint '{joint}' moves",
                  f"mass = {link.mass!r}  # [kg]",
                  f"center_of_mass = {_toml_list(link.center_of_mass)}  # in the joint's frame [m]",
                  f"inertia = {_toml_list([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}  "
                  "# Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the centre of mass [kg·m²]"]
    if layout.has_payload:
        payload = Payload.from_parameters(model.model.names[model._last_body], theta[layout.payload])
        I = payload.inertia
        lines += ["", "[payload]  # the last joint's body: its link and what it carries",
                  f'joint = "{payload.joint}"',
                  f"mass = {payload.mass!r}  # [kg]",
                  f"center_of_mass = {_toml_list(payload.center_of_mass)}  # in the joint's frame [m]",
                  f"inertia = {_toml_list([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}  "
                  "# Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the centre of mass [kg·m²]"]
    joints = ", ".join(f'"{name}"' for name in model.dof_names)
    lines += ["", "[drives]", f"joints = [{joints}]",
              f"armature = {_toml_list(theta[layout.armature])}  # [kg·m² or kg]",
              f"damping = {_toml_list(theta[layout.damping])}  # viscous [N·m·s/rad or N·s/m]",
              f"friction = {_toml_list(theta[layout.friction])}  # Coulomb [N·m or N]"]
    return "\n".join(lines) + "\n"


def with_overlay(config: Config, path: str | Path | None) -> Config:
    """``config`` with ``[robot] overlay`` set to ``path`` (as given on the command line: made absolute), or as it
    is for None."""
    if path is None:
        return config
    return dataclasses.replace(config, robot=dataclasses.replace(config.robot, overlay=str(Path(path).resolve())))
