"""Checks of a URDF as a document (yourdfpy), so errors can name the joint or link.

Pinocchio would build models the framework cannot control correctly (a
floating base, mimic joints) or fail with messages that do not say which
element is at fault; these checks run first and raise :class:`ModelError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ModelError

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")


def check_urdf(path: Path, locked_joints: tuple[str, ...] = ()) -> None:
    """Raise ModelError naming the element if the URDF is not a fixed-base arm we support.

    Joints named in ``locked_joints`` are held at zero before the dynamics
    are built, so a mimic joint among them is accepted.
    """
    import xml.etree.ElementTree as ElementTree

    import yourdfpy

    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as err:
        raise ModelError(f"{path}: not valid XML ({err})") from None
    if root.tag != "robot":
        raise ModelError(f"{path}: valid XML but not a URDF: the root element is <{root.tag}>, expected <robot>")
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                                  build_collision_scene_graph=False)
    except Exception as err:  # yourdfpy raises lxml, ValueError, KeyError...: all mean "not a URDF"
        raise ModelError(f"{path}: not a readable URDF ({type(err).__name__}: {err})") from None
    robot = urdf.robot
    moving = []
    for joint in robot.joints:
        if joint.type == "floating":
            raise ModelError(f"{path}: joint '{joint.name}' is floating: floating-base models are "
                             "not supported (fix the base to the world)")
        if joint.type not in SUPPORTED_JOINTS:
            raise ModelError(f"{path}: joint '{joint.name}' has type '{joint.type}'; supported types "
                             f"are {list(SUPPORTED_JOINTS)}")
        if joint.mimic is not None and joint.name not in locked_joints:
            raise ModelError(f"{path}: joint '{joint.name}' mimics '{joint.mimic.joint}': mimic joints "
                             "are not supported; lock them with robot.locked_joints in a robot config "
                             "(robots/panda.toml locks the Panda's fingers)")
        if joint.type in ("revolute", "prismatic"):
            limit = joint.limit
            if limit is None or limit.lower is None or limit.upper is None:
                raise ModelError(f"{path}: joint '{joint.name}' is {joint.type} but has no <limit lower=... "
                                 "upper=...>: URDF requires limits on revolute and prismatic joints "
                                 "(use type 'continuous' for an unbounded revolute joint)")
            if limit.lower > limit.upper:
                raise ModelError(f"{path}: joint '{joint.name}' has lower limit {limit.lower} above its "
                                 f"upper limit {limit.upper}")
        if joint.type != "fixed":
            moving.append(joint)
    if not moving:
        raise ModelError(f"{path}: the robot '{robot.name}' has no movable joint")
    children = {joint.child for joint in robot.joints}
    roots = [link.name for link in robot.links if link.name not in children]
    if len(roots) != 1:
        raise ModelError(f"{path}: expected one root link, found {len(roots)}: {roots}")
    for link in robot.links:
        _check_inertial(path, link)


def _check_inertial(path: Path, link: Any) -> None:  # link: a yourdfpy Link
    inertial = link.inertial
    if inertial is None:
        return
    if inertial.mass < 0:
        raise ModelError(f"{path}: link '{link.name}' has negative mass {inertial.mass}")
    inertia = np.asarray(inertial.inertia, dtype=float)
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    scale = float(np.max(np.abs(eig))) + 1e-12
    if eig[0] < -1e-6 * scale:  # a relative tolerance for rounding in the file
        raise ModelError(f"{path}: link '{link.name}' has an inertia that is not positive semi-definite "
                         f"(eigenvalues {eig.tolist()})")
    a, b, c = eig
    if c > a + b + 1e-6 * scale:
        raise ModelError(f"{path}: link '{link.name}' violates the triangle inequality of principal "
                         f"moments ({a:.6g} + {b:.6g} < {c:.6g})")
