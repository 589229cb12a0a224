"""docs/config.md, generated from the config dataclasses: every key, its type, default and meaning.

    python -m framework.config_reference > docs/config.md

The meaning is each field's comment in its section's source (framework/config.py,
and the file of each block that has a table of its own: the text after ``#`` on
its line); tests/test_config.py checks that docs/config.md is current.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing
from typing import Any

from . import controllers, observers, plants  # noqa: F401 - the registries filled, every block's table in them
from .config import Config, _describe, block_sections
from .registry import REGISTRIES


def _comments(cls: type) -> dict[str, str]:
    """Field name → the comment on its line in the class's source, and on the comment-only lines right
    below it (a long meaning continues there)."""
    comments: dict[str, str] = {}
    last = None
    for line in inspect.getsource(cls).splitlines():
        match = re.match(r"\s+(\w+):[^#]*#\s*(.*)$", line)
        more = re.match(r"\s+#\s*(.*)$", line)
        if match:
            last = match.group(1)
            comments[last] = match.group(2).strip()
        elif more and last is not None:
            comments[last] += " " + more.group(1).strip()
        else:
            last = None
    return comments


def _default(field: dataclasses.Field) -> str:
    if field.default is not dataclasses.MISSING:
        value = field.default
    elif field.default_factory is not dataclasses.MISSING:
        value = field.default_factory()
    else:
        return "(required)"
    if value is None:
        return "unset"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple):
        return "[" + ", ".join(f'"{v}"' if isinstance(v, str) else repr(v) for v in value) + "]"
    return repr(value)


def markdown() -> str:
    """The reference page."""
    lines = ["# Config reference", "",
             "Every key of a robot config (`robots/*.toml`), by table. A key left out takes its default;",
             "\"unset\" means the key has no value unless given, and where the framework then derives one",
             "(from the robot, the reference or other keys) the comment says how. A number where a per-joint",
             "list is allowed applies to every joint.",
             "An unknown key or a wrong type is an error naming the file and the key.", "",
             "Generated from `framework/config.py`, the blocks' own tables and the registries",
             "(`framework/registry.py`) by `python -m framework.config_reference`.", ""]
    lines += ["## The blocks", "",
              "What `--observer`, `--controller` and `--plant` (`[plant] engine`) take, each with the table of its",
              "own settings where it has one.", "", "| kind | name | what it is | its table |", "|---|---|---|---|"]
    for registry in REGISTRIES.values():
        for entry in registry.entries():
            table = f"`[{registry.parent}.{entry.table}]`" if registry.parent and entry.section else "—"
            lines.append(f"| {registry.what} | `{entry.name}` | {entry.summary} | {table} |")
    lines.append("")
    hints = typing.get_type_hints(Config)
    top = [f for f in dataclasses.fields(Config) if not dataclasses.is_dataclass(hints[f.name]) and f.name != "path"]
    lines += ["## Top level", "", "| key | type | default | meaning |", "|---|---|---|---|"]
    comments = _comments(Config)
    for field in top:
        lines.append(f"| `{field.name}` | {_describe(hints[field.name])} | {_default(field)} | "
                     f"{comments.get(field.name, '')} |")
    lines.append("")
    sections = [(f.name, hints[f.name]) for f in dataclasses.fields(Config) if dataclasses.is_dataclass(hints[f.name])]
    queue = list(sections)
    while queue:
        name, cls = queue.pop(0)
        lines += [f"## [{name}]", "", (inspect.getdoc(cls) or "").splitlines()[0], "",
                  "| key | type | default | meaning |", "|---|---|---|---|"]
        comments, hints_of = _comments(cls), typing.get_type_hints(cls, vars(inspect.getmodule(cls)))
        nested: list[tuple[str, Any]] = [(f"{name}.{key}", section)
                                         for key, section in sorted(block_sections(cls).items())]
        for field in dataclasses.fields(cls):
            if field.name == "blocks":
                continue
            hint = hints_of[field.name]
            if dataclasses.is_dataclass(hint):
                nested.append((f"{name}.{field.name}", hint))
                continue
            kind = _describe(hint)
            choices = field.metadata.get("choices") or (tuple(REGISTRIES[field.metadata["registry"]])
                                                        if "registry" in field.metadata else ())
            if choices:
                kind = " \\| ".join(f'"{c}"' for c in choices)
            lines.append(f"| `{field.name}` | {kind} | {_default(field)} | "
                         f"{comments.get(field.name, '').replace('|', chr(92) + '|')} |")
        lines.append("")
        queue[:0] = nested
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown())
