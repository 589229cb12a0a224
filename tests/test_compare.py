"""The comparison study: its rows, and the observers' accuracy at 1 kHz on the paper arm."""

from __future__ import annotations

import numpy as np
import pytest

from framework.config import load_config
from framework.metrics import tracking_metrics, velocity_metrics
from framework.scenario import Scenario
from framework.simulation import run_scenario
from framework.studies.compare import CONTROLLERS, OBSERVERS, compare, variant

from .conftest import PAPER_CONFIG

pytestmark = pytest.mark.slow  # every observer × controller at two rates and two sensors


def test_compare_writes_one_row_per_combination(tmp_path):
    rows = compare([load_config(PAPER_CONFIG)], tmp_path, duration=0.05, show_progress=False)
    # 2 rates × 2 sensings × every controller × (every observer + the paper's own TOSM gains)
    assert len(rows) == 2 * 2 * len(CONTROLLERS) * (len(OBSERVERS) + 1)
    assert {row["controller"] for row in rows} == set(CONTROLLERS) >= {"ctc", "proposed"}
    assert {row["observer"] for row in rows} == set(OBSERVERS) | {"tosm-config-gains"}
    keys = {"robot", "rate_hz", "sensing", "observer", "controller", "velocity_rms", "tracking_rms"}
    assert all(keys <= set(row) and len(row["velocity_rms"]) == 2 for row in rows)
    assert {row["sensing"] for row in rows} == {"ideal", "quantised"}
    assert (tmp_path / "compare.json").is_file() and (tmp_path / "compare_paper_2dof.png").is_file()


@pytest.fixture(scope="module")
def one_khz_quantised():
    config = variant(load_config(PAPER_CONFIG), 1000, "quantised", True, 10.0)
    assert config.sensor.counts_per_revolution == 2**16
    scenario = Scenario.from_config(config)
    return {(c, o): run_scenario(scenario, c, o) for c, o in
            [("proposed", "tosm"), ("proposed", "sosm"), ("proposed", "fd"), ("ctc", "tosm")]}


def test_tosm_at_1khz_quantised_is_accurate_and_beats_sosm_and_fd(one_khz_quantised):
    velocity = {o: np.array(velocity_metrics(one_khz_quantised[("proposed", o)], 1.0)["rms"])
                for o in ("tosm", "sosm", "fd")}
    assert np.all(velocity["tosm"] <= 0.01), velocity  # [rad/s]: 2^16 counts at 1 kHz; measured ≈ 0.002
    assert np.all(velocity["tosm"] < velocity["sosm"]) and np.all(velocity["tosm"] < velocity["fd"]), velocity


def test_proposed_still_halves_ctc_at_1khz_quantised(one_khz_quantised):
    proposed = np.array(tracking_metrics(one_khz_quantised[("proposed", "tosm")], 1.0)["rms"])
    ctc = np.array(tracking_metrics(one_khz_quantised[("ctc", "tosm")], 1.0)["rms"])
    assert np.all(proposed <= 0.5 * ctc), (proposed, ctc)


def test_compare_command_line(tmp_path, capsys):
    from framework.cli import main

    assert main(["compare", "--config", str(PAPER_CONFIG), "--duration", "0.02", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "tosm-config-gains" in out and (tmp_path / "compare.json").is_file()
