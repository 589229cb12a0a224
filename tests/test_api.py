"""The public API: a config from what the user has, a run, its numbers (framework/api.py)."""

from __future__ import annotations

import numpy as np
import pytest

import framework
from framework.metrics import tracking_metrics, window_start

from .conftest import PAPER_CONFIG, ROOT


@pytest.mark.parametrize("source", [PAPER_CONFIG, ROOT / "urdf" / "paper_2dof.urdf", ROOT / "urdf" / "mjcf_arm.xml",
                                    "paper_2dof"])
def test_a_config_from_a_file_of_each_kind_or_a_name(source):
    config = framework.robot_config(source, duration=0.5, seed=3, rate_hz=1000.0)
    assert (config.simulation.duration, config.simulation.seed, config.simulation.control_period) == (0.5, 3, 1e-3)
    model = framework.Scenario.from_config(config).nominal_model
    assert model.nv >= 2


def test_what_is_not_a_robot_is_refused_by_name(tmp_path):
    with pytest.raises(framework.InputError, match="notes.txt: not a robot config"):
        framework.robot_config(tmp_path / "notes.txt")
    with pytest.raises(framework.FrameworkError, match="no-such-robot"):
        framework.Scenario.from_config(framework.robot_config("no-such-robot"))


def test_a_run_and_its_metrics_over_the_configs_window():
    config = framework.robot_config(PAPER_CONFIG, duration=2.5)
    log = framework.run(config, "ctc", "tosm")
    assert log.diverged is None and log.meta["controller"] == "ctc"
    start = window_start(config.simulation.metrics_start, config.simulation.duration)
    assert start == 1.0
    np.testing.assert_array_equal(framework.tracking_metrics(log)["rms"], tracking_metrics(log, start)["rms"])
    assert framework.tracking_metrics(log, 2.0)["rms"] != framework.tracking_metrics(log)["rms"]
    assert len(framework.velocity_metrics(log)["rms"]) == 2
