"""The documentation names only what exists: every module in docs/architecture.md's map, every repository path
the docs and README give."""

from __future__ import annotations

import re

import pytest

from .conftest import ROOT

#: The recipes' and examples' stand-in names (framework/observers/foo.py, robots/NAME.toml, a Drake backend).
PLACEHOLDER = re.compile(r"foo|drake|NAME|HASH|[*<>]")
DOCUMENTS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def _package_map() -> list[str]:
    """The paths docs/architecture.md's file-by-file map names (framework/ and its subfolders)."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text.split("## The package, file by file", 1)[1].split("```", 2)[1]
    found, folder = [], ""
    for line in block.splitlines():
        match = re.match(r"^( +)([\w.]+(?:, [\w.]+)*/?)\s", line + " ")
        if not match:
            continue
        depth, names = len(match.group(1)), match.group(2)
        for name in names.split(", "):
            if depth == 2:
                folder = name if name.endswith("/") else ""
                found.append(f"framework/{name}")
            elif depth == 4 and folder:
                found.append(f"framework/{folder}{name}")
    return found


def test_the_architecture_map_names_existing_modules():
    names = _package_map()
    assert len(names) > 30  # the map was read (a page whose format changed would pass on nothing)
    missing = [name for name in names if not (ROOT / name).exists()]
    assert not missing, missing


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: path.name)
def test_every_repository_path_a_document_gives_exists(document):
    """Paths such as framework/plants/mujoco.py, tests/test_dissipation.py, robots/ur5.toml, urdf/mjcf_arm.xml."""
    text = document.read_text()
    paths = set(re.findall(r"\b((?:framework|tests|benchmarks|demos|robots|urdf)/[\w/.-]*\w)", text))
    missing = sorted(p for p in paths if not (ROOT / p).exists() and not PLACEHOLDER.search(p))
    assert not missing, missing
