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
  damping and friction are ≥ 0; a moving joint's axis is a direction (not 0 0 0);
* then, through yourdfpy: the joint types and limits, and each inertia's
  positive semi-definiteness.

What the file states and a run can still use is returned, not refused
(:class:`Document`): its mimic joints (locked where their rule puts them,
framework/model.py) and the links whose principal moments break the triangle
inequality (kept as stated with a note, or balanced on request:
:func:`balanced_urdf`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ModelError
from .inertia import breaks_triangle_inequality

SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")
MOVING = ("revolute", "continuous", "prismatic")

#: The most joints (moving and fixed) a robot description may have: the largest humanoids with hands have
#: about a hundred; a chain of thousands overflows the stack of Pinocchio's URDF parser (a crash, no message).
MAX_JOINTS = 512

#: No number of a description is larger than this in magnitude (SI units; as for a config, framework/config.py).
MAX_MAGNITUDE = 1e12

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


@dataclass
class Document:
    """What a checked URDF states that the model's loader acts on.

    Attributes:
        mimic: Each mimic joint: (the joint it follows, multiplier, offset).
        triangle: Each link breaking the triangle inequality: its principal moments (ascending).
        ranges: Each revolute or prismatic joint's (lower, upper) limits.
    """

    mimic: dict[str, tuple[str, float, float]] = field(default_factory=dict)
    triangle: dict[str, np.ndarray] = field(default_factory=dict)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)


def check_urdf(path: Path, locked_joints: tuple[str, ...] = ()) -> Document:
    """Raise ModelError naming the element if the URDF is not a fixed-base arm we support; return what
    it states that loading acts on (:class:`Document`).

    ``locked_joints`` are the joints the loader will hold fixed (a locked mimic joint is not reported).
    """
    import xml.etree.ElementTree as ElementTree

    import yourdfpy

    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as err:
        raise ModelError(f"{path}: not valid XML ({err})") from None
    if root.tag != "robot":
        raise ModelError(f"{path}: valid XML but not a URDF: the root element is <{root.tag}>, expected <robot>")
    _check_tree(path, root)
    _check_numbers(path, root)
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                                  build_collision_scene_graph=False)
    except Exception as err:  # yourdfpy raises lxml, ValueError, KeyError...: all mean "not a URDF"
        raise ModelError(f"{path}: not a readable URDF ({type(err).__name__}: {err})") from None
    robot = urdf.robot
    document = Document()
    names = {joint.name for joint in robot.joints}
    moving = []
    for joint in robot.joints:
        if joint.type == "floating":
            raise ModelError(f"{path}: joint '{joint.name}' is floating: floating-base models are "
                             "not supported (fix the base to the world)")
        if joint.type not in SUPPORTED_JOINTS:
            raise ModelError(f"{path}: joint '{joint.name}' has type '{joint.type}'; supported types "
                             f"are {list(SUPPORTED_JOINTS)}")
        if joint.mimic is not None and joint.name not in locked_joints:
            if joint.mimic.joint not in names:
                raise ModelError(f"{path}: joint '{joint.name}' mimics '{joint.mimic.joint}', which is not a joint "
                                 "of the file")
            document.mimic[joint.name] = (joint.mimic.joint, float(joint.mimic.multiplier or 1.0),
                                          float(joint.mimic.offset or 0.0))
        if joint.type in ("revolute", "prismatic"):
            limit = joint.limit
            if limit is None or limit.lower is None or limit.upper is None:
                raise ModelError(f"{path}: joint '{joint.name}' is {joint.type} but has no <limit lower=... "
                                 "upper=...>: URDF requires limits on revolute and prismatic joints "
                                 "(use type 'continuous' for an unbounded revolute joint)")
            if limit.lower > limit.upper:
                raise ModelError(f"{path}: joint '{joint.name}' has lower limit {limit.lower} above its "
                                 f"upper limit {limit.upper}")
            document.ranges[joint.name] = (float(limit.lower), float(limit.upper))
        if joint.type != "fixed":
            moving.append(joint)
    if not moving:
        raise ModelError(f"{path}: the robot '{robot.name}' has no movable joint")
    for link in robot.links:
        moments = _check_inertial(path, link)
        if moments is not None:
            document.triangle[link.name] = moments
    return document


def balanced_urdf(path: Path, links: tuple[str, ...]) -> str:
    """The URDF's text with each of ``links``' inertia balanced as MuJoCo's ``balanceinertia`` does: its
    three principal moments set to their mean (the trace kept), so ixx = iyy = izz and no products (the
    inertia is then the same in every frame, the <inertial>'s rotation included)."""
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.parse(path).getroot()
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
    return ElementTree.tostring(root, encoding="unicode")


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


def _check_inertial(path: Path, link: Any) -> np.ndarray | None:  # link: a yourdfpy Link
    """A ModelError if the inertia is not positive semi-definite; its principal moments if they break the
    triangle inequality, else None."""
    inertial = link.inertial
    if inertial is None:
        return None
    inertia = np.asarray(inertial.inertia, dtype=float)
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    scale = float(np.max(np.abs(eig))) + 1e-12
    if eig[0] < -1e-6 * scale:  # a relative tolerance for rounding in the file
        raise ModelError(f"{path}: link '{link.name}' has an inertia that is not positive semi-definite "
                         f"(eigenvalues {eig.tolist()})")
    return eig if breaks_triangle_inequality(eig) else None
