"""Which links of a URDF are the robot: its base fixed to the world, the objects and the links dropped left out.

A URDF is one tree; a file written for a scene or a legged robot holds more
than a fixed-base arm. The robot here is that tree with three changes, each
said in a note, made in one place so that the controller's model, the
framework's plant, MuJoCo's plant of the file and the viewer read the same
robot (:func:`robot_tree`):

* ``root`` (``--root LINK``): the links from LINK down are the robot; LINK is
  fixed to the world where the file's origins put it with every joint above
  it at 0;
* ``drop`` (``--drop LINK,...``): each LINK and the links below it are left
  out (their masses with them);
* a ``floating`` joint (a free body): one that carries moving joints is the
  robot's base, held where its origin puts it (the framework's controllers
  drive fixed-base arms); one that carries none is an object of the scene,
  left out. A ``planar`` joint is refused unless locked (held at its origin)
  or dropped.

A URDF that states no joint to the world is, as URDF defines, fixed at its
root link; where that link carries several moving branches (the legs of a
legged robot, the fingers of a hand, a mobile base's wheels and arms) a note
says so.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import ModelError

#: Joints with more than one degree of freedom, which the robot holds fixed (or drops) rather than drives.
MULTI_DOF = ("floating", "planar")


@dataclass(frozen=True)
class RobotTree:
    """The robot's part of a URDF.

    Attributes:
        root: The ``<robot>`` element of the robot (a copy, where anything changed; else the file's own).
        changed: Whether it differs from the file.
        notes: What was left out or held fixed, one sentence each.
        left_out: The links left out.
        base_held: The links of a free base held fixed (a floating joint's child that carries moving joints).
    """

    root: ElementTree.Element
    changed: bool
    notes: tuple[str, ...]
    left_out: tuple[str, ...]
    base_held: tuple[str, ...] = ()


def _end(joint: ElementTree.Element, which: str) -> str:
    """The link a joint's <parent> or <child> names (urdf_checks checked that there is one)."""
    element = joint.find(which)
    return element.get("link", "") if element is not None else ""


def _origin(joint: ElementTree.Element) -> np.ndarray:
    """The joint's <origin> as a 4 × 4 transform."""
    import pinocchio as pin

    element = joint.find("origin")
    xyz = [float(x) for x in (element.get("xyz", "0 0 0") if element is not None else "0 0 0").split()]
    rpy = [float(x) for x in (element.get("rpy", "0 0 0") if element is not None else "0 0 0").split()]
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = pin.rpy.rpyToMatrix(*rpy), xyz
    return transform


def robot_tree(root: ElementTree.Element, path: Path, link_root: str | None = None, drop: Iterable[str] = (),
               locked: Iterable[str] = ()) -> RobotTree:
    """The robot's links of the ``<robot>`` element ``root`` of ``path`` (module docstring); ``locked`` are the
    joints the loader holds fixed (a locked floating or planar joint is held at its origin)."""
    drop, locked = tuple(drop), set(locked)
    joints = root.findall("joint")
    links = [link.get("name", "") for link in root.findall("link")]
    parent_joint: dict[str, ElementTree.Element] = {_end(j, "child"): j for j in joints}
    children: dict[str, list[ElementTree.Element]] = {}
    for joint in joints:
        children.setdefault(_end(joint, "parent"), []).append(joint)
    top = next(link for link in links if link not in parent_joint)  # one root: checked by urdf_checks

    def below(link: str) -> list[str]:
        found, frontier = [link], [link]
        while frontier:
            frontier = [_end(j, "child") for x in frontier
                        for j in children.get(x, ())]
            found += frontier
        return found

    def moving_below(link: str) -> list[str]:
        return [parent_joint[x].get("name", "") for x in below(link)[1:] if parent_joint[x].get("type") != "fixed"]

    for name in (*drop, *([link_root] if link_root else [])):
        if name not in links:
            option = "--root" if name == link_root else "--drop"
            raise ModelError(f"{path}: {option} {name}: not a link of the file; its links are {links[:40]}")
    notes: list[str] = []
    removed: list[str] = []
    held: dict[str, str] = {}  # joint → why it is made fixed where its origin puts it
    base_held: list[str] = []
    base = top
    if link_root and link_root != top:
        base = link_root
        kept = set(below(link_root))
        removed += [link for link in links if link not in kept]
        above = []
        link = link_root
        while link in parent_joint:
            joint = parent_joint[link]
            if joint.get("type") != "fixed":
                above.append(joint.get("name", ""))
            link = _end(joint, "parent")
        notes.append(f"{path.name}: the robot is link '{link_root}' and the links below it (--root), fixed to the "
                     "world where the file's origins put it" + (f" with joints {above} above it at 0" if above else "")
                     + f"; {len(removed)} other link(s) left out")
    for name in drop:
        if name in removed:
            continue
        gone = below(name)
        removed += gone
        notes.append(f"{path.name}: link '{name}'" + (f" and the {len(gone) - 1} link(s) below it" if len(gone) > 1
                                                        else "") + " left out of the robot (--drop)")
    for joint in joints:
        child = _end(joint, "child")
        kind, name = joint.get("type"), joint.get("name", "")
        if kind not in MULTI_DOF or child in removed:
            continue
        if name in locked:
            held[name] = "locked"
            continue
        if kind == "planar":
            raise ModelError(f"{path}: joint '{name}' is planar (three degrees of freedom): the framework's "
                             f"controllers drive one-degree-of-freedom joints; --lock {name} holds it where its origin "
                             f"puts it, --drop {child} leaves out what it carries")
        carried = moving_below(child)
        if carried:
            held[name] = "base"
            base_held.append(child)
            notes.append(f"{path.name}: joint '{name}' is floating (a free base): the robot runs with link '{child}' "
                         "fixed where its origin puts it (the framework's controllers drive fixed-base robots; "
                         "--root LINK fixes another link)")
        else:
            gone = below(child)
            removed += gone
            notes.append(f"{path.name}: link '{child}' hangs from the floating joint '{name}' and carries no moving "
                         "joint: an object of the scene, left out of the robot (--root or --drop choose otherwise)")
    if not link_root and not held:
        welded = [top]
        frontier = [top]
        while frontier:
            frontier = [_end(j, "child") for x in frontier
                        for j in children.get(x, ()) if j.get("type") == "fixed"]
            welded += frontier
        branches = [j for x in welded for j in children.get(x, ())
                    if j.get("type") != "fixed" and _end(j, "child") not in removed]
        if len(branches) > 1:
            notes.append(f"{path.name}: the robot is fixed to the world at its root link '{top}', which carries "
                         f"{len(branches)} moving branches (a URDF states no joint to the world: a legged or mobile "
                         "robot runs with its base held still; --root LINK fixes another link)")
    if not removed and not held and base == top:
        return RobotTree(root, False, tuple(notes), (), tuple(base_held))
    tree = copy.deepcopy(root)
    out = set(removed)
    for element in list(tree.findall("link")):
        if element.get("name") in out:
            tree.remove(element)
    for joint in list(tree.findall("joint")):
        child = _end(joint, "child")
        parent = _end(joint, "parent")
        if child in out or parent in out:
            tree.remove(joint)
        elif joint.get("name") in held:
            joint.set("type", "fixed")
            for element in list(joint):
                if element.tag not in ("origin", "parent", "child"):
                    joint.remove(element)
    if base != top:
        _fix_to_world(tree, root, base, parent_joint)
    return RobotTree(tree, True, tuple(notes), tuple(removed), tuple(base_held))


def _fix_to_world(tree: ElementTree.Element, original: ElementTree.Element, base: str,
                  parent_joint: dict[str, ElementTree.Element]) -> None:
    """Add a world link with a fixed joint to ``base`` where the file's origins put it (joints above at 0)."""
    import pinocchio as pin

    transform = np.eye(4)
    link = base
    while link in parent_joint:
        joint = parent_joint[link]
        transform = _origin(joint) @ transform
        link = _end(joint, "parent")
    names = {element.get("name") for element in original.iter() if element.tag in ("link", "joint")}
    world, joint_name = "world", "world_to_" + base
    while world in names:
        world = "_" + world
    while joint_name in names:
        joint_name = "_" + joint_name
    ElementTree.SubElement(tree, "link", name=world)
    joint = ElementTree.SubElement(tree, "joint", name=joint_name, type="fixed")
    ElementTree.SubElement(joint, "parent", link=world)
    ElementTree.SubElement(joint, "child", link=base)
    rpy = pin.rpy.matrixToRpy(transform[:3, :3])
    ElementTree.SubElement(joint, "origin", xyz=" ".join(repr(float(x)) for x in transform[:3, 3]),
                           rpy=" ".join(repr(float(x)) for x in rpy))
