"""What the framework's blocks are called: every observer, controller and plant backend registers itself here, once
(and so does every kind of robot description, framework/descriptions.py).

A block declares itself with a class decorator beside its code::

    @OBSERVERS.register("tosm", "the paper's third-order sliding-mode observer", section=TosmSection)
    class TosmObserver(SlidingModeObserver):
        ...

and its package imports every module it holds (framework/observers/__init__.py
and the others), so that a new file is found without a line anywhere else.
Everything that names blocks reads these registries: the command line's
choices and help (``--observer``, ``--controller``, ``--plant``), the config's
tables for a block's own settings (``[observers.tosm]``: its ``section``, a
frozen dataclass of the config's kind), the generated docs/config.md, and the
studies' default sets (``default``). No other module keeps a list of names.

This module imports nothing of the framework but its exceptions: the config
(framework/config.py) reads the registries to check a file's tables, and the
blocks, above it, fill them in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from .exceptions import ConfigError

T = TypeVar("T")


@dataclass(frozen=True)
class Entry:
    """One registered block.

    Attributes:
        name: What configs, studies and the command line call it.
        cls: Its class.
        summary: What it is, in a line (the command line's help).
        section: The config table of its own settings (a frozen dataclass), or None.
        key: That table's key under the registry's parent table (default: the name).
        default: Whether the commands run it by default (``track``'s ``--controller``, ``--observer``).
    """

    name: str
    cls: type
    summary: str
    section: type | None = None
    key: str | None = None
    default: bool = False

    @property
    def table(self) -> str:
        """The key of its config table."""
        return self.key or self.name


class Registry(Mapping[str, Any]):
    """Name → class of one kind of block, in the order they register (a read-only mapping).

    Args:
        what: The kind, for messages ("observer").
        parent: The config table that holds the blocks' own tables (``observers``), or None.
    """

    def __init__(self, what: str, parent: str | None = None):
        self.what, self.parent = what, parent
        self._entries: dict[str, Entry] = {}

    def register(self, name: str, summary: str, *, section: type | None = None, key: str | None = None,
                 default: bool = False) -> Callable[[T], T]:
        """A class decorator that registers the class under ``name`` (see :class:`Entry`) and gives it the class
        attributes ``name`` and ``summary``."""

        def decorate(cls: T) -> T:
            known = self._entries.get(name)
            if known is not None and known.cls is not cls:
                raise ValueError(f"{self.what} '{name}' is registered twice: by {known.cls.__qualname__} and "
                                 f"{getattr(cls, '__qualname__', cls)}")
            self._entries[name] = Entry(name, cls, summary, section, key, default)  # type: ignore[arg-type]
            cls.name = name  # type: ignore[attr-defined]  # the class knows what it is called, stated once
            cls.summary = summary  # type: ignore[attr-defined]
            return cls

        return decorate

    # -- the mapping -------------------------------------------------------------------

    def __getitem__(self, name: str) -> Any:
        entry = self._entries.get(name)
        if entry is None:
            raise ConfigError(f'unknown {self.what} "{name}"; valid {self.what}s are {list(self._entries)}')
        return entry.cls

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    # -- what the rest reads -------------------------------------------------------------

    def entry(self, name: str) -> Entry:
        """The entry of ``name`` (a ConfigError listing the valid names if there is none)."""
        self[name]
        return self._entries[name]

    def entries(self) -> tuple[Entry, ...]:
        """Every entry, in the order they registered."""
        return tuple(self._entries.values())

    def defaults(self) -> tuple[str, ...]:
        """The names the commands run by default."""
        return tuple(e.name for e in self._entries.values() if e.default)

    def sections(self) -> dict[str, type]:
        """Table key → section class, of the entries that have a config table."""
        return {e.table: e.section for e in self._entries.values() if e.section is not None}

    def choices(self) -> str:
        """The names with their summaries, for a command-line help text."""
        return "; ".join(f"{e.name} ({e.summary})" for e in self._entries.values())


#: The observers (framework/observers/), their tables under [observers].
OBSERVERS = Registry("observer", parent="observers")
#: The controllers (framework/controllers/), their own tables under [controller].
CONTROLLERS = Registry("controller", parent="controller")
#: The plant backends (framework/plants/): the config's ``[plant] engine``.
PLANTS = Registry("plant")
#: The kinds of robot description (framework/descriptions.py): each the key of ``[robot]`` that names the robot.
DESCRIPTIONS = Registry("robot description")
#: The registries by the config table that holds their blocks' tables, and by kind.
BY_TABLE = {r.parent: r for r in (OBSERVERS, CONTROLLERS) if r.parent is not None}
REGISTRIES = {r.what: r for r in (OBSERVERS, CONTROLLERS, PLANTS)}
