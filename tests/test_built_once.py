"""A command builds what it runs once: a track of two runs on two processes loads its robot once, builds each
run's blocks once, and its workers run on what the parent built (they inherit it through the fork)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import framework.scenario as scenario_module
import framework.simulation as simulation_module
import framework.studies.runner as runner_module
from framework.config import load_config
from framework.studies.track import track, with_overrides

from .conftest import PAPER_CONFIG


def _counted(monkeypatch: pytest.MonkeyPatch, record: Path, owner: object, name: str) -> None:
    """Wrap ``owner.name`` so that every call, in this process or a forked worker, appends a line to ``record``."""
    original = getattr(owner, name)

    def counted(*args, **kwargs):
        with open(record, "a") as f:
            f.write(f"{name} {os.getpid()}\n")
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, counted)


def test_a_track_of_two_runs_loads_its_robot_once_and_builds_each_run_once(tmp_path, monkeypatch):
    record = tmp_path / "calls.txt"
    record.touch()
    _counted(monkeypatch, record, scenario_module, "load_robot")
    _counted(monkeypatch, record, scenario_module.Scenario, "_build")
    _counted(monkeypatch, record, simulation_module, "plant_for")
    _counted(monkeypatch, record, runner_module, "run_scenario")
    config = with_overrides(load_config(PAPER_CONFIG), duration=0.05)
    metrics = track(config, tmp_path / "out", ["ctc", "proposed"], ["tosm"], workers=2, show_progress=False)
    assert set(metrics["tracking"]) >= {"ctc_tosm", "proposed_tosm"}
    calls = [line.split() for line in record.read_text().splitlines()]
    count = {name: sum(1 for n, _ in calls if n == name) for name in ("load_robot", "_build", "plant_for",
                                                                       "run_scenario")}
    parent = str(os.getpid())
    assert count["load_robot"] == 1 and all(pid == parent for n, pid in calls if n == "load_robot")
    assert count["_build"] == 2 and all(pid == parent for n, pid in calls if n == "_build")  # one per run
    assert count["run_scenario"] == 2
    assert any(pid != parent for n, pid in calls if n == "run_scenario")  # the second run ran in a worker
    # one plant per run, and the one the checks before any run build (to load and match it) and close
    assert count["plant_for"] == 3
