"""Shared fixtures: the repository's paths and the paper's model."""

from __future__ import annotations

from pathlib import Path

import pytest

from framework.model import RobotModel

ROOT = Path(__file__).resolve().parents[1]
PAPER_URDF = ROOT / "urdf" / "paper_2dof.urdf"
PAPER_CONFIG = ROOT / "robots" / "paper_2dof.toml"


@pytest.fixture(scope="session")
def paper_model() -> RobotModel:
    return RobotModel.from_urdf(PAPER_URDF)


@pytest.fixture(autouse=True)
def _figures_where_they_are_checked(request, monkeypatch):
    """A track run in this process leaves its figures undrawn (most of a short run's time), except in a test
    marked ``figures``, which checks them; commands run as subprocesses draw theirs."""
    if request.node.get_closest_marker("figures") is None:
        monkeypatch.setattr("framework.studies.track.draw_figures", lambda figures: [])
