"""A description file's XML as it is written: its elements, the line each starts on, prefixes left as text.

URDFs written for other tools carry attributes and elements of their own
under a prefix the file never declares (``drake:``, ``xacro:``). Pinocchio's,
MuJoCo's and yourdfpy's readers take such a file; a namespace-aware reader
(ElementTree's) refuses it as "unbound prefix". This reader does no namespace
processing: ``drake:mass`` is an attribute name like any other, which no
check here reads. It also records where each element starts, so that a
refusal can name an element that has no name by its line.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from .exceptions import ModelError


@dataclass
class XmlDocument:
    """A parsed file: its root element and the line of each element.

    Attributes:
        path: The file.
        root: Its root element (ElementTree's).
        lines: Each element's first line, by element.
    """

    path: Path
    root: ElementTree.Element
    lines: dict[int, int] = field(default_factory=dict)

    def line(self, element: ElementTree.Element) -> int:
        """The line the element starts on (0 if unknown)."""
        return self.lines.get(id(element), 0)

    def where(self, element: ElementTree.Element) -> str:
        """``<tag name="...">`` where the element has a name, else ``<tag> on line N``."""
        name = element.get("name")
        if name:
            return f"<{element.tag} name=\"{name}\">"
        return f"<{element.tag}> on line {self.line(element)}"


def parse_xml(text: bytes | str, path: Path, what: str = "") -> XmlDocument:
    """The document of ``text`` (the contents of ``path``); a ModelError naming the file and the line of an
    XML error (``what``: the kind of file expected, for the message: "an MJCF")."""
    kind = f"not {what} file: " if what else ""
    builder = ElementTree.TreeBuilder()
    parser = expat.ParserCreate()
    lines: dict[int, int] = {}

    def start(tag: str, attributes: dict[str, str]) -> None:
        element = builder.start(tag, attributes)
        lines[id(element)] = parser.CurrentLineNumber

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    parser.buffer_text = True
    try:
        parser.Parse(text, True)
        root = builder.close()
    except expat.ExpatError as err:
        raise ModelError(f"{path}: {kind}not valid XML ({expat.errors.messages[err.code]}: line {err.lineno}, "
                         f"column {err.offset})") from None
    except (ElementTree.ParseError, AssertionError):  # an empty file: no element was closed
        raise ModelError(f"{path}: {kind}not valid XML (no element)") from None
    return XmlDocument(path, root, lines)  # the root holds every element, so their ids stay theirs


def read_xml(path: Path, what: str = "") -> XmlDocument:
    """The document of the file at ``path``; a ModelError naming the file if it cannot be read or parsed
    (``what`` as for :func:`parse_xml`)."""
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise ModelError(f"{path}: cannot read it ({err.strerror or err})") from None
    return parse_xml(data, Path(path), what)


def to_text(root: ElementTree.Element) -> str:
    """The element's XML text, for a reader of URDF or MJCF (Pinocchio's, MuJoCo's): prefixed attributes and
    elements are written as they were read, which those readers take (they read no namespace)."""
    return ElementTree.tostring(root, encoding="unicode")
