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
