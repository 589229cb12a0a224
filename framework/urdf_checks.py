"""Checks of a URDF as a document (its XML, then yourdfpy), so errors can name the joint or link.

Pinocchio would build models the framework cannot control correctly (a
floating base, mimic joints), fail with messages that do not say which
element is at fault, read a NaN as a number, or crash the interpreter (joints
that form a cycle, a chain of thousands of joints); these checks run first
and raise :class:`ModelError`:

* the tree: every link and joint named once, every joint's parent and child
  a link of the file, every link the child of one joint at most, one root,
  every link reached from it (no cycle), at most ``MAX_JOINTS`` joints;
* the numbers: every number of a link or joint (origins, axes, masses,
  inertias, limits, dynamics, mimic factors, geometry sizes) finite and at
  most ``MAX_MAGNITUDE`` in magnitude; an ``<inertial>`` has its ``<mass>``
  and all six ``<inertia>`` moments; masses, effort and velocity limits,
  damping and friction are ≥ 0, masses and inertias at most
  ``PHYSICAL_BOUND``; a moving joint's axis is a direction (not 0 0 0);
* then, on the robot's links (framework/urdf_robot.py: ``--root``,
  ``--drop``, a floating base held, objects left out): the joint types and
  limits, that some link states an inertia, and each inertia's positive
  semi-definiteness.

The XML is read as written (framework/description_xml.py): attributes and
elements under a prefix the file does not declare (``drake:``) are read past,
as Pinocchio's reader reads past them.

What the file states and a run can still use is returned, not refused
(:class:`Document`): its mimic joints (locked where their rule puts them,
framework/model.py; a ``<mimic>`` on a fixed joint moves nothing and is
ignored with a note) and the links whose principal moments break the
triangle inequality (kept as stated with a note, or balanced on request:
:func:`balanced_urdf`); links welded to the world take no part in the
dynamics and are not checked for it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .description_xml import read_xml, to_text
from .exceptions import ModelError
from .inertia import breaks_triangle_inequality
from .urdf_robot import robot_tree

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")
MOVING = ("revolute", "continuous", "prismatic")

#: The most joints (moving and fixed) a robot description may have: the largest humanoids with hands have
#: about a hundred; a chain of thousands overflows the stack of Pinocchio's URDF parser (a crash, no message).
MAX_JOINTS = 512

#: No number of a description is larger than this in magnitude (SI units; as for a config, framework/config.py).
MAX_MAGNITUDE = 1e12
#: No mass [kg] or inertia [kg·m²] of a description is larger: a thousand tonnes; beyond, the mass matrix's
#: condition number alone makes its dynamics rounding.
PHYSICAL_BOUND = 1e6

#: Attributes that hold numbers, by element (space-separated vectors included).
NUMBERS = {"origin": ("xyz", "rpy"), "axis": ("xyz",), "mass": ("value",),
           "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
           "limit": ("lower", "upper", "effort", "velocity"), "dynamics": ("damping", "friction"),
           "mimic": ("multiplier", "offset"), "safety_controller": ("soft_lower_limit", "soft_upper_limit",
                                                                    "k_position", "k_velocity"),
           "calibration": ("rising", "falling"), "box": ("size",), "cylinder": ("radius", "length"),
           "sphere": ("radius",), "mesh": ("scale",)}
#: Attributes that must also be ≥ 0.
NON_NEGATIVE = {("mass", "value"), ("limit", "effort"), ("limit", "velocity"), ("dynamics", "damping"),
                ("dynamics", "friction")}
#: Attributes at most PHYSICAL_BOUND in magnitude.
PHYSICAL = {("mass", "value"), *(("inertia", a) for a in NUMBERS["inertia"])}


@dataclass
class Document:
    """What a checked URDF states that the model's loader acts on.

    Attributes:
        mimic: Each mimic joint: (the joint it follows, multiplier, offset).
        triangle: Each link breaking the triangle inequality: its principal moments (ascending).
        ranges: Each revolute or prismatic joint's (lower, upper) limits.
        notes: What reading it did that no error says (a base held fixed, links left out, a mimic ignored).
        text: The robot's URDF for Pinocchio where it differs from the file (links left out, a base fixed),
            else None.
        massless: The moving links that state no <inertial>.
        kinds: Each joint of the robot: its type.
        base_held: The links of a free base held fixed (framework/urdf_robot.py).
    """

    mimic: dict[str, tuple[str, float, float]] = field(default_factory=dict)
    triangle: dict[str, np.ndarray] = field(default_factory=dict)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    text: str | None = None
    massless: list[str] = field(default_factory=list)
    kinds: dict[str, str] = field(default_factory=dict)
    base_held: tuple[str, ...] = ()


def check_urdf(path: Path, locked_joints: tuple[str, ...] = (), root: str | None = None,
               drop: tuple[str, ...] = ()) -> Document:
    """Raise ModelError naming the element if the URDF is not a robot we support; return what it states that
    loading acts on (:class:`Document`).

    ``locked_joints`` are the joints the loader will hold fixed (a locked mimic joint is not reported);
    ``root`` and ``drop`` choose the robot's links (framework/urdf_robot.py).
    """
    import yourdfpy

    xml = read_xml(path)
    if xml.root.tag != "robot":
        raise ModelError(f"{path}: valid XML but not a URDF: the root element is <{xml.root.tag}>, expected <robot>")
    _check_tree(path, xml.root)
    _check_numbers(path, xml.root)
    logger = logging.getLogger("yourdfpy")  # it logs an undeclared prefix as an error, then reads past it
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False, build_collision_scene_graph=False)
    except Exception as err:  # yourdfpy raises lxml, ValueError, KeyError...: all mean "not a URDF"
        raise ModelError(f"{path}: not a readable URDF ({type(err).__name__}: {err})") from None
    finally:
        logger.setLevel(level)
    tree = robot_tree(xml.root, path, root, drop, locked_joints)
    robot = tree.root
    joints = robot.findall("joint")
    kinds = {joint.get("name", ""): joint.get("type", "") for joint in joints}
    document = Document(notes=list(tree.notes), text=to_text(robot) if tree.changed else None, kinds=kinds,
                        base_held=tree.base_held)
    moving = []
    for joint in joints:
        name, kind = joint.get("name", ""), joint.get("type", "")
        if kind not in SUPPORTED_JOINTS:
            raise ModelError(f"{path}: joint '{name}' has type '{kind}'; supported types are {list(SUPPORTED_JOINTS)}")
        mimic = joint.find("mimic")
        if mimic is not None and name not in locked_joints:
            leader = mimic.get("joint", "")
            if kind == "fixed":
                document.notes.append(f"{path.name}: joint '{name}' is fixed: its <mimic> of '{leader}' has nothing "
                                      "to move and is ignored")
            elif leader not in kinds and leader not in {j.get("name") for j in xml.root.findall("joint")}:
                raise ModelError(f"{path}: joint '{name}' mimics '{leader}', which is not a joint of the file")
            else:
                document.mimic[name] = (leader, float(mimic.get("multiplier", "1")), float(mimic.get("offset", "0")))
        if kind in ("revolute", "prismatic"):
            limit = joint.find("limit")
            if limit is None or limit.get("lower") is None or limit.get("upper") is None:
                raise ModelError(f"{path}: joint '{name}' is {kind} but has no <limit lower=... upper=...>: URDF "
                                 "requires limits on revolute and prismatic joints (use type 'continuous' for an "
                                 "unbounded revolute joint)")
            lower, upper = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
            if lower > upper:
                raise ModelError(f"{path}: joint '{name}' has lower limit {lower:g} above its upper limit {upper:g}")
            document.ranges[name] = (lower, upper)
        if kind != "fixed":
            moving.append(joint)
    if not moving:
        raise ModelError(f"{path}: the robot '{robot.get('name')}' has no movable joint")
    welded = _welded_to_world(robot)
    stated = False
    for link in robot.findall("link"):
        if link.get("name") in welded:
            continue  # fixed to the world: no part of the dynamics
        moments = _check_inertial(path, link)
        if link.find("inertial") is None:
            document.massless.append(link.get("name", ""))
        else:
            stated = True
        if moments is not None:
            document.triangle[link.get("name", "")] = moments
    if not stated:
        raise ModelError(f"{path}: no moving link states an <inertial> (mass and inertia): the file describes "
                         "kinematics only, and the dynamics need every moving link's mass and inertia")
    return document


def _welded_to_world(robot: Any) -> set[str]:
    """The root link and the links fixed joints weld to it."""
    joints = robot.findall("joint")
    children = {j.find("child").get("link") for j in joints}
    welded = {link.get("name") for link in robot.findall("link") if link.get("name") not in children}
    grown = True
    while grown:
        grown = False
        for joint in joints:
            child = joint.find("child").get("link")
            if joint.get("type") == "fixed" and joint.find("parent").get("link") in welded and child not in welded:
                welded.add(child)
                grown = True
    return welded


def balanced_urdf(text_root: Any, links: tuple[str, ...]) -> str:
    """The URDF's text (of its ``<robot>`` element) with each of ``links``' inertia balanced as MuJoCo's
    ``balanceinertia`` does: its three principal moments set to their mean (the trace kept), so ixx = iyy = izz
    and no products (the inertia is then the same in every frame, the <inertial>'s rotation included)."""
    import copy

    root = copy.deepcopy(text_root)
    for link in root.findall("link"):
        if link.get("name") not in links:
            continue
        inertia = link.find("inertial/inertia")
        assert inertia is not None  # a link with moments has an <inertia> (checked)
        mean = sum(float(inertia.get(a, "0")) for a in ("ixx", "iyy", "izz")) / 3.0
        for attribute in ("ixx", "iyy", "izz"):
            inertia.set(attribute, repr(mean))
        for attribute in ("ixy", "ixz", "iyz"):
            inertia.set(attribute, "0")
    return to_text(root)


def check_urdf_numbers(path: Path, root: Any) -> None:
    """The tree and number checks alone (module docstring), for a URDF MuJoCo reads as a plant."""
    _check_tree(path, root)
    _check_numbers(path, root)


def robot_element(path: Path, root: str | None = None, drop: tuple[str, ...] = (),
                  locked_joints: tuple[str, ...] = ()) -> Any:
    """The ``<robot>`` element of the robot in the URDF (framework/urdf_robot.py), for a reader of its text."""
    return robot_tree(read_xml(path).root, path, root, drop, locked_joints).root


def _names(path: Path, elements: list[Any], tag: str) -> set[str]:
    """The names of the <link> or <joint> elements; a ModelError for one without a name or a name given twice."""
    names: set[str] = set()
    for i, element in enumerate(elements):
        name = element.get("name")
        if not name:
            raise ModelError(f"{path}: <{tag}> number {i + 1} has no name")
        if name in names:
            raise ModelError(f"{path}: two {tag}s are named '{name}'")
        names.add(name)
    return names


def _check_tree(path: Path, root: Any) -> None:  # root: the <robot> element
    """Names, parents and children, one root, no cycle, not too many joints (module docstring)."""
    links, joints = root.findall("link"), root.findall("joint")
    if len(joints) > MAX_JOINTS:
        raise ModelError(f"{path}: {len(joints)} joints; at most {MAX_JOINTS} are supported (the largest robots "
                         "have about a hundred)")
    names = _names(path, links, "link")
    _names(path, joints, "joint")
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint in joints:
        name = joint.get("name")
        if not joint.get("type"):
            raise ModelError(f"{path}: joint '{name}' has no type")
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            link = element.get("link") if element is not None else None
            if not link:
                raise ModelError(f"{path}: joint '{name}' has no <{end} link=...>")
            if link not in names:
                raise ModelError(f"{path}: joint '{name}' names {end} link '{link}', which is not a link of the file")
            ends[end] = link
        if ends["child"] in parent_of:
            raise ModelError(f"{path}: link '{ends['child']}' is the child of joints '{parent_of[ends['child']]}' and "
                             f"'{name}': a URDF is a tree (each link has one parent joint)")
        parent_of[ends["child"]] = name
        children.setdefault(ends["parent"], []).append(ends["child"])
    roots = [link.get("name") for link in links if link.get("name") not in parent_of]
    if len(roots) != 1:
        cycle = " (its other links form a cycle)" if not roots else ""
        raise ModelError(f"{path}: expected one root link, found {len(roots)}: {roots}{cycle}")
    reached, frontier = {roots[0]}, [roots[0]]
    while frontier:
        frontier = [child for link in frontier for child in children.get(link, ()) if child not in reached]
        reached.update(frontier)
    if len(reached) != len(names):
        cut_off = sorted(names - reached)
        raise ModelError(f"{path}: links {cut_off[:10]} are not reached from the root link '{roots[0]}': their "
                         "joints form a cycle (a URDF is a tree)")


def _check_numbers(path: Path, root: Any) -> None:
    """Every number of every link and joint (module docstring)."""
    for owner in (*root.findall("link"), *root.findall("joint")):
        what = f"{owner.tag} '{owner.get('name')}'"
        for element in owner.iter():
            for attribute in NUMBERS.get(element.tag, ()):
                text = element.get(attribute)
                if text is None:
                    continue
                where = f"{path}: {what}: <{element.tag} {attribute}=\"{text}\">"
                try:
                    values = [float(x) for x in text.split()]
                except ValueError:
                    raise ModelError(f"{where}: not a number") from None
                if not values:
                    raise ModelError(f"{where}: empty")
                if not all(math.isfinite(x) and abs(x) <= MAX_MAGNITUDE for x in values):
                    raise ModelError(f"{where}: not a finite number of at most {MAX_MAGNITUDE:g} in magnitude")
                if (element.tag, attribute) in NON_NEGATIVE and values[0] < 0:
                    raise ModelError(f"{where}: must be ≥ 0")
                if (element.tag, attribute) in PHYSICAL and abs(values[0]) > PHYSICAL_BOUND:
                    raise ModelError(f"{where}: beyond {PHYSICAL_BOUND:g} (SI units): no robot's part has such a "
                                     "value")
                if element.tag == "axis" and not any(values) and owner.get("type") in MOVING:
                    raise ModelError(f"{where}: not a direction (give the axis of motion, e.g. 0 0 1)")
        if owner.tag == "link":
            inertial = owner.find("inertial")
            if inertial is not None:
                mass, inertia = inertial.find("mass"), inertial.find("inertia")
                if mass is None or mass.get("value") is None:
                    raise ModelError(f"{path}: {what}: its <inertial> has no <mass value=...>")
                missing = [a for a in NUMBERS["inertia"] if inertia is None or inertia.get(a) is None]
                if missing:
                    raise ModelError(f"{path}: {what}: its <inertial> has no <inertia> {' '.join(missing)}")


def _check_inertial(path: Path, link: Any) -> np.ndarray | None:  # link: a <link> element (numbers checked)
    """A ModelError if the inertia is not positive semi-definite; its principal moments if they break the
    triangle inequality, else None."""
    element = link.find("inertial/inertia")
    if element is None:
        return None
    xx, xy, xz, yy, yz, zz = (float(element.get(a, "0")) for a in NUMBERS["inertia"])
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    eig = np.linalg.eigvalsh(inertia)
    scale = float(np.max(np.abs(eig))) + 1e-12
    if eig[0] < -1e-6 * scale:  # a relative tolerance for rounding in the file
        raise ModelError(f"{path}: link '{link.get('name')}' has an inertia that is not positive semi-definite "
                         f"(eigenvalues {eig.tolist()})")
    return eig if breaks_triangle_inequality(eig) else None
