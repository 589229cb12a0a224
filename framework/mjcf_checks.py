"""An MJCF file's numbers checked as written, before MuJoCo compiles it (a robot's file or a plant's).

MuJoCo reads a NaN as a number and, where a value is "not given", falls
back on a default: a geom's ``mass="nan"`` becomes a mass from its density,
``range="nan 2.4"`` a range of [0, 6.95e-310]; a reversed range, a negative
damping or friction loss, a zero time step compile and run. So the XML is
read first, the files it ``<include>``s with it, and each refusal is one
line naming the file, the element (by its name, else its line) and the
value:

* every attribute whose text is numbers (a vector: each of them) is finite
  and at most ``MAX_MAGNITUDE`` in magnitude; names and other strings are
  not numbers;
* masses, densities, inertias, joint damping, friction loss, armature and
  stiffness, geom and site sizes, and gains ``kv`` are ≥ 0; masses and
  inertias at most ``PHYSICAL_BOUND`` (SI units: no arm's link is a thousand
  tonnes; damping, friction loss, armature and stiffness have the general
  bound only, as published files hold joints still with a damping of 10¹¹);
* ranges (``range``, ``ctrlrange``, ``forcerange``, ``actrange``,
  ``actuatorfrcrange``, ``lengthrange``) are ordered, lower ≤ upper;
* ``<option>``: the time step > 0 and at most 1 s, gravity at most
  ``GRAVITY_BOUND`` per axis.

The rest (a zero axis or quaternion, an unknown attribute, a name given twice)
MuJoCo's compiler refuses with a message of its own, which
:func:`one_line` reduces to one line.
"""

from __future__ import annotations

import math
from pathlib import Path

from .description_xml import XmlDocument, read_xml
from .exceptions import ModelError
from .urdf_checks import MAX_MAGNITUDE, PHYSICAL_BOUND

#: The largest gravity per axis [m/s²] (a hundred times the Earth's).
GRAVITY_BOUND = 1e3
#: The longest time step [s].
MAX_TIMESTEP = 1.0
#: Includes deeper than this are not followed (MuJoCo refuses a file that includes itself).
MAX_INCLUDE_DEPTH = 20

#: Attributes that hold names or words, never numbers (a body called "1" or "inf" is a name).
STRINGS = frozenset(("name", "class", "childclass", "file", "joint", "joint1", "joint2", "body", "body1", "body2",
                     "site", "site1", "site2", "geom", "geom1", "geom2", "tendon", "tendon1", "tendon2", "mesh",
                     "material", "texture", "hfield", "target", "objname", "objtype", "refname", "reftype",
                     "prefix", "content_type", "model", "meshdir", "texturedir", "assetdir", "key", "actuator",
                     "cranksite", "slidersite", "jointinparent", "plugin", "instance", "skin", "flex", "mode",
                     "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback", "builtin", "mark",
                     "info", "data", "user"))
#: Attributes whose every value is ≥ 0.
NON_NEGATIVE = frozenset(("mass", "density", "diaginertia", "damping", "frictionloss", "armature", "stiffness", "kv"))
#: Attributes ≥ 0 on these elements only (elsewhere the name means something else).
NON_NEGATIVE_ON = {"size": frozenset(("geom", "site"))}
#: Attributes at most PHYSICAL_BOUND in magnitude.
PHYSICAL = frozenset(("mass", "diaginertia", "fullinertia"))
#: Attributes that are (lower, upper) ranges.
RANGES = frozenset(("range", "ctrlrange", "forcerange", "actrange", "actuatorfrcrange", "lengthrange"))


def one_line(message: object) -> str:
    """MuJoCo's message (several lines: what, then where) as one line that keeps every part of it."""
    parts = [line.strip() for line in str(message).splitlines() if line.strip()]
    return "; ".join(parts) if parts else "no message"


def check_mjcf_numbers(path: Path) -> None:
    """Raise ModelError naming the file, the element and the value for the first number of the MJCF (or a file
    it includes) that is not one a description can mean (module docstring)."""
    _check(read_xml(path), Path(path).parent, 0)


def _check(document: XmlDocument, directory: Path, depth: int) -> None:
    for element in document.root.iter():
        for attribute, text in element.attrib.items():
            _check_attribute(document, element, attribute, text)
        if element.tag == "include" and element.get("file") and depth < MAX_INCLUDE_DEPTH:
            for base in (directory, document.path.parent):  # MuJoCo's: the main file's folder
                included = base / element.get("file", "")
                if included.is_file():
                    _check(read_xml(included), directory, depth + 1)
                    break
            # a file that is not there: MuJoCo's compiler names it


def _numbers(text: str) -> list[float] | None:
    """The text's numbers, or None if it is not a list of numbers."""
    tokens = text.split()
    if not tokens:
        return None
    try:
        return [float(token) for token in tokens]
    except ValueError:
        return None


def _check_attribute(document: XmlDocument, element: object, attribute: str, text: str) -> None:
    if attribute in STRINGS or ":" in attribute:  # a prefixed attribute belongs to another tool
        return
    values = _numbers(text)
    if values is None:
        return
    tag = element.tag  # type: ignore[attr-defined]
    where = f"{document.path}: {document.where(element)} {attribute}=\"{text}\""  # type: ignore[arg-type]
    if not all(math.isfinite(x) and abs(x) <= MAX_MAGNITUDE for x in values):
        raise ModelError(f"{where}: not a finite number of at most {MAX_MAGNITUDE:g} in magnitude")
    non_negative = attribute in NON_NEGATIVE or tag in NON_NEGATIVE_ON.get(attribute, ())
    if non_negative and min(values) < 0:
        raise ModelError(f"{where}: must be ≥ 0")
    if attribute in PHYSICAL and max(abs(x) for x in values) > PHYSICAL_BOUND:
        raise ModelError(f"{where}: beyond {PHYSICAL_BOUND:g} (SI units): no robot's part has such a value")
    if attribute in RANGES and len(values) == 2 and values[0] > values[1]:
        raise ModelError(f"{where}: the lower end is above the upper end")
    if tag == "option":
        if attribute == "timestep" and not 0 < values[0] <= MAX_TIMESTEP:
            raise ModelError(f"{where}: the time step must be > 0 and at most {MAX_TIMESTEP:g} s")
        if attribute == "gravity" and max(abs(x) for x in values) > GRAVITY_BOUND:
            raise ModelError(f"{where}: beyond {GRAVITY_BOUND:g} m/s² on an axis")
