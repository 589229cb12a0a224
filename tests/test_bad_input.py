"""Bad input, faults and divergence through the command line: clear errors, nothing silent.

Every case checks the exit code (2 bad input, 3 diverged) and that the
message names the file, key, joint or value at fault, without a traceback.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from framework.cli import main
from framework.config import load_config
from framework.metrics import tracking_metrics
from framework.scenario import Scenario
from framework.simulation import run_scenario

from .conftest import PAPER_CONFIG, PAPER_URDF


def _run(capsys, *argv) -> tuple[int, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return code, captured.out + captured.err


def _config(tmp_path) -> str:
    """The paper config, pointing at the paper URDF, shortened to 0.5 s."""
    text = PAPER_CONFIG.read_text().replace('urdf = "../urdf/paper_2dof.urdf"', f'urdf = "{PAPER_URDF}"')
    path = tmp_path / "robot.toml"
    path.write_text(text.replace("duration = 20.0", "duration = 0.5"))
    return str(path)


def _urdf(tmp_path, text: str, name: str = "bad.urdf") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# -- 1-5: robot descriptions -------------------------------------------------

def test_missing_urdf(tmp_path, capsys):
    code, out = _run(capsys, "track", "--urdf", str(tmp_path / "none.urdf"), "--out", str(tmp_path))
    assert code == 2 and "URDF file not found" in out and "none.urdf" in out


def test_not_xml(tmp_path, capsys):
    code, out = _run(capsys, "track", "--urdf", _urdf(tmp_path, "this is <not xml"), "--out", str(tmp_path))
    assert code == 2 and "bad.urdf" in out and "not valid XML" in out and "line 1" in out


def test_xml_but_not_urdf(tmp_path, capsys):
    code, out = _run(capsys, "track", "--urdf", _urdf(tmp_path, "<?xml version='1.0'?><html><body/></html>"),
                     "--out", str(tmp_path))
    assert code == 2 and "bad.urdf" in out and "root element is <html>, expected <robot>" in out


ONE_JOINT = """<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <joint name="hinge" type="{type}">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>{limit}
  </joint>
  <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>{extra}
</robot>
"""
LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'


@pytest.mark.parametrize("kwargs,expected", [
    ({"type": "banana"}, "joint 'hinge' has type 'banana'"),
    ({"type": "revolute", "limit": ""}, "joint 'hinge'"),
    ({"type": "revolute", "extra": '<link name="loose"/>'}, "expected one root link, found 2"),
])
def test_bad_joints_and_trees_name_the_element(tmp_path, capsys, kwargs, expected):
    values = {"type": "revolute", "limit": LIMIT, "extra": ""} | kwargs
    path = _urdf(tmp_path, ONE_JOINT.format(**values))
    code, out = _run(capsys, "track", "--urdf", path, "--out", str(tmp_path))
    assert code == 2 and expected in out, out


def test_unknown_robot_name(capsys, tmp_path):
    code, out = _run(capsys, "track", "--robot", "pandda", "--out", str(tmp_path))
    assert code == 2 and "panda" in out and "list-robots" in out


# -- 6: configs ---------------------------------------------------------------

def test_config_unknown_key_through_cli(tmp_path, capsys):
    path = _config(tmp_path)
    text = open(path).read().replace("k3 = 50.0", "k3 = 50.0\nk4 = 1.0")
    open(path, "w").write(text)
    code, out = _run(capsys, "track", "--config", path, "--out", str(tmp_path))
    assert code == 2 and path in out and "'observers.tosm.k4'" in out and "valid keys are" in out


@pytest.mark.parametrize("old,new,key,message", [
    ("kp = 20.0", "kp = \"stiff\"", "controller.kp", "expected a number"),
    ("kd = 100.0", "kd = -100.0", "controller.kd", "must be positive"),
    ("k2 = 20.0", "k2 = 0.0", "observers.tosm.k2", "must be positive"),
    ("control_period = 1e-4", "control_period = 2.5e-4", "simulation.control_period", "whole multiple"),
    ("offset = [-1.0, 0.0]", "offset = [-7.0, 0.0]", "trajectory", "leaves the limits of joint 'joint1'"),
])
def test_config_errors_name_key_and_file(tmp_path, capsys, old, new, key, message):
    path = _config(tmp_path)
    text = open(path).read()
    assert old in text
    open(path, "w").write(text.replace(old, new))
    code, out = _run(capsys, "track", "--config", path, "--controller", "ctc", "--out", str(tmp_path / "o"))
    assert code == 2 and f"'{key}'" in out and message in out, out
    assert path in out or key == "simulation.control_period"


# -- 8: divergence ------------------------------------------------------------

def test_divergence_stops_names_time_and_joint_and_keeps_partial_results(tmp_path, capsys):
    path = _config(tmp_path)
    text = open(path).read().replace("kp = 20.0", "kp = 1e9").replace("kd = 100.0", "kd = 1e5")
    text = text.replace("control_period = 1e-4", "control_period = 1e-3")
    open(path, "w").write(text)
    out_dir = tmp_path / "diverged"
    code, out = _run(capsys, "track", "--config", path, "--controller", "ctc", "--observer", "true",
                     "--out", str(out_dir))
    assert code == 3
    assert "diverged at t = " in out and "on joint 'joint" in out
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert "ctc_true" in metrics["diverged"]
    series = np.load(out_dir / "ctc_true.npz")
    assert bool(series["diverged"]) and 0 < len(series["time"]) < 501  # stopped early, rows kept
    assert np.all(np.isfinite(series["position"]))


# -- 10: measurement faults ------------------------------------------------------

@pytest.fixture(scope="module")
def fault_runs():
    config = load_config(PAPER_CONFIG)
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=5.0))

    def rms(sensor_changes):
        changed = dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, **sensor_changes))
        log = run_scenario(Scenario.from_config(changed), "proposed", "tosm")
        assert log.diverged is None
        return np.array(tracking_metrics(log, 1.0)["rms"]), log.meta["faulty_samples"]

    return rms


def test_stuck_sensor_run_goes_on_and_error_grows_boundedly(fault_runs):
    clean, _ = fault_runs({})
    stuck, count = fault_runs({"stuck_start": 3.0, "stuck_duration": 0.05})
    assert count == 500  # 50 ms at 10 kHz
    ratio = stuck / clean
    assert np.all(ratio < 3.0), ratio  # stated bound: a 50 ms freeze at most triples the RMS error


def test_outlier_spike_run_goes_on_and_error_grows_boundedly(fault_runs):
    clean, _ = fault_runs({})
    spiked, count = fault_runs({"spike_time": 3.0, "spike": 0.05})
    assert count == 1
    assert np.all(spiked / clean < 1.5), spiked / clean  # stated bound: one 0.05 rad outlier, < +50 %


# -- 11: torque limits ----------------------------------------------------------

def test_torque_limits_saturate_and_are_counted(tmp_path, capsys):
    urdf = PAPER_URDF.read_text().replace('effort="200"', 'effort="15"')
    urdf_path = tmp_path / "weak.urdf"
    urdf_path.write_text(urdf)
    path = _config(tmp_path)
    text = open(path).read().replace(str(PAPER_URDF), str(urdf_path)).replace(
        "torque_limits = false", "torque_limits = true")
    open(path, "w").write(text)
    config = load_config(path)
    log = run_scenario(Scenario.from_config(config), "ctc", "tosm")
    assert np.max(np.abs(log.torque)) <= 15.0 + 1e-12
    saturated = log.meta["saturated_ticks"]
    assert saturated[0] > 0  # gravity alone needs about 2·9.81·cos(q1) ≈ 19.6 N·m at joint 1
    out_dir = tmp_path / "cli"
    code, out = _run(capsys, "track", "--config", path, "--controller", "ctc",
                     "--torque-limits", "--out", str(out_dir))
    assert code == 0 and "saturated [% ticks]" in out
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert metrics["saturation"]["ctc_tosm"]["ticks"] == saturated


# -- 12: determinism --------------------------------------------------------------

@pytest.mark.slow
def test_same_seed_byte_identical_metrics_different_seed_different_draw(tmp_path, capsys):
    args = ["track", "--robot", "ur5", "--duration", "0.2", "--controller", "ctc"]
    for name, seed in (("a", "3"), ("b", "3"), ("c", "4")):
        assert main(args + ["--seed", seed, "--out", str(tmp_path / name)]) == 0
    capsys.readouterr()
    a, b, c = ((tmp_path / n / "metrics.json").read_bytes() for n in "abc")
    assert a == b
    ma, mc = json.loads(a), json.loads(c)
    assert ma["tracking"]["ctc"]["rms"] != mc["tracking"]["ctc"]["rms"]
