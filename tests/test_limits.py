"""The robot's limits in every run: the report against closed forms, a run that leaves them, the saturation default."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from framework.config import from_dict, load_config
from framework.limits import EFFORT_FACTOR, POSITION_MARGIN, VELOCITY_FACTOR, limit_report
from framework.scenario import Scenario
from framework.simulation import run_scenario
from framework.studies.track import config_for

from .conftest import PAPER_CONFIG


def test_the_report_gives_each_joints_peaks_and_time_outside_in_closed_form(paper_model):
    """The paper arm's limits: ±2π rad, 10 rad/s, 200 N·m on both joints."""
    dt, ticks = 1e-3, 1001
    time = dt * np.arange(ticks)
    position = np.zeros((ticks, 2))
    position[100:300, 1] = 2 * np.pi + 0.05  # 200 ticks beyond the upper limit, by 0.05 rad (within the margin)
    velocity = np.zeros((ticks, 2))
    velocity[500, 0] = -12.0  # 1.2 × the limit: reported, not left
    torque = np.zeros((ticks, 2))
    torque[700, 1] = 650.0  # 3.25 × the limit
    report = limit_report(paper_model, time, position, velocity, torque, saturated=False)
    assert report["peak_velocity_ratio"] == [pytest.approx(1.2), 0.0]
    assert report["peak_torque_ratio"] == [0.0, pytest.approx(3.25)]
    assert report["time_outside_position_limits"] == [0.0, pytest.approx(200 * dt)]
    assert report["position_limit_excess"][1] == pytest.approx(0.05)
    assert len(report["left"]) == 1 and "joint 'joint2' passed 3 × its effort limit (200 N·m) at t = 0.7 s" in \
        report["left"][0]
    assert limit_report(paper_model, time, position, velocity, torque, saturated=True)["left"] == []
    position[400, 0] = -2 * np.pi - 0.11  # beyond the margin of 0.1 rad
    velocity[600, 1] = 15.5  # beyond 1.5 × 10 rad/s
    left = limit_report(paper_model, time, position, velocity, torque, saturated=True)["left"]
    assert any("joint 'joint1' passed its position limits" in m and "by more than 0.1 rad at t = 0.4 s" in m
               for m in left)
    assert any("joint 'joint2' passed 1.5 × its velocity limit (10 rad/s) at t = 0.6 s" in m for m in left)
    assert (VELOCITY_FACTOR, EFFORT_FACTOR, POSITION_MARGIN["revolute"]) == (1.5, 3.0, 0.1)


def test_every_run_reports_its_limits_and_a_sound_run_leaves_none():
    config = from_dict({"robot": {"example_robot_data": "ur5"}, "simulation": {"duration": 0.2}})
    log = run_scenario(Scenario.from_config(config), "proposed", "tosm")
    report = log.meta["limits"]
    assert len(report["peak_velocity_ratio"]) == 6 and all(0 < r < 1 for r in report["peak_velocity_ratio"])
    assert all(0 <= r <= 1 for r in report["peak_torque_ratio"])  # saturated at the effort limits by default
    assert report["left"] == [] and log.meta["saturated_ticks"] == [0] * 6


@pytest.mark.slow  # several command runs: the full suite's
def test_a_run_that_leaves_the_limits_exits_3_naming_the_joint_and_the_limit(tmp_path):
    """A start at 5 rad/s on every joint of ur5 (limits 3.15–3.2 rad/s): a real arm's drives would trip."""
    config = tmp_path / "fast.toml"
    config.write_text('[robot]\nexample_robot_data = "ur5"\n[simulation]\nduration = 0.05\n'
                      '[initial_state]\nvelocity = 5.0\n')
    result = subprocess.run([sys.executable, "-m", "framework", "track", "--config", str(config), "--controller",
                             "ctc", "--out", str(tmp_path / "out"), "--workers", "1"], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 3, result.stderr
    assert "left the robot's limits: joint 'shoulder_pan_joint' passed 1.5 × its velocity limit (3.15 rad/s) at " \
           "t = 0 s" in result.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["limits_left"]["ctc_tosm"] and metrics["limits"]["ctc_tosm"]["peak_velocity_ratio"][0] > 1.5
    assert "LEFT THE LIMITS" in result.stdout


def test_named_robots_saturate_at_their_effort_limits_unless_those_cannot_carry_the_reference():
    """The default (controller.torque_limits unset): a real drive saturates; a description whose limits are below
    what its own reference needs is run unsaturated, and the run says so. The paper's config turns it off."""
    ur5 = Scenario.from_config(config_for(robot="ur5"))
    assert np.array_equal(ur5.torque_limit(), ur5.true_model.effort_limits) and not ur5.notes()
    bravo = Scenario.from_config(config_for(robot="bravo7_no_ee"))  # an underwater arm: 9 N·m on joint2
    assert bravo.torque_limit() is None and "joint 'joint2' (9) is below" in bravo.notes()[0]
    forced = Scenario.from_config(from_dict({"robot": {"example_robot_data": "bravo7_no_ee"},
                                             "controller": {"torque_limits": True}}))
    assert forced.torque_limit() is not None and not forced.notes()
    assert Scenario.from_config(load_config(PAPER_CONFIG)).torque_limit() is None
