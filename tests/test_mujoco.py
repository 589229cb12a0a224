"""MuJoCo as an independent plant: the cross-check against the framework's plant, and bad plant input."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from framework.config import load_config
from framework.metrics import tracking_metrics, velocity_metrics
from framework.scenario import Scenario

from .conftest import ROOT

UR5_JOINT_MAP = ("shoulder_pan_joint=joint1,shoulder_lift_joint=joint2,elbow_joint=joint3,wrist_1_joint=joint4,"
                 "wrist_2_joint=joint5,wrist_3_joint=joint6")


def _config(robot: str, exact: bool):
    """The robot's config at 10 kHz for 2 s: either the exact model (no synthetic uncertainty) with a 0.05 rad
    start error, metrics from t = 0, or the config's synthetic uncertainty, metrics from t = 1 s."""
    config = load_config(ROOT / "robots" / f"{robot}.toml")
    simulation = dataclasses.replace(config.simulation, duration=2.0, control_period=1e-4, plant_step=1e-4,
                                     metrics_start=0.0 if exact else 1.0)
    config = dataclasses.replace(config, simulation=simulation)
    if exact:
        none = dict(position_friction=0.0, velocity_sine_amplitude=0.0, viscous_friction=0.0, coulomb_friction=0.0,
                    load_disturbance=0.0, payload_mass=0.0, mass_mismatch=0.0)
        config = dataclasses.replace(config, uncertainty=dataclasses.replace(config.uncertainty, **none),
                                     initial_state=dataclasses.replace(config.initial_state, position_error=0.05))
    return config


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["paper_2dof", "ur5", "panda"])
@pytest.mark.parametrize("exact,tolerance", [(True, 0.02), (False, 0.05)])
def test_the_same_urdf_tracks_alike_on_mujoco_and_on_the_framework_plant(robot, exact, tolerance):
    config = _config(robot, exact)
    ours = Scenario.from_config(config).run("ctc", "tosm")
    mujoco_config = dataclasses.replace(config, plant=dataclasses.replace(config.plant, engine="mujoco"))
    theirs = Scenario.from_config(mujoco_config).run("ctc", "tosm")
    assert theirs.meta["engine"] == "ControlLoop on MujocoPlant" and theirs.diverged is None
    start = config.simulation.metrics_start
    ratio = np.array(tracking_metrics(theirs, start)["rms"]) / np.array(tracking_metrics(ours, start)["rms"])
    assert np.all(np.abs(ratio - 1.0) <= tolerance), ratio


def test_a_plant_model_of_its_own_runs_with_a_joint_map_and_reports_per_joint():
    config = load_config(ROOT / "robots" / "ur5.toml")
    config = dataclasses.replace(
        config, simulation=dataclasses.replace(config.simulation, duration=0.3, control_period=1e-3),
        plant=dataclasses.replace(config.plant, engine="mujoco", model=str(ROOT / "urdf" / "ur5_mujoco_plant.xml"),
                                  joint_map=tuple(UR5_JOINT_MAP.split(","))))
    scenario = Scenario.from_config(config)
    assert scenario.true_model.total_mass == scenario.nominal_model.total_mass  # no synthetic payload
    assert not scenario.uncertainty.terms  # nor synthetic forces: the plant model is the plant
    log = scenario.run("ctc", "fd")
    assert log.diverged is None and len(velocity_metrics(log, 0.0)["rms"]) == 6


def _track(*arguments, tmp_path, capsys):
    from framework.cli import main

    code = main(["track", "--robot", "ur5", "--duration", "0.01", "--controller", "ctc", "--out",
                 str(tmp_path / "out"), "--workers", "1", *arguments])
    return code, capsys.readouterr().err


FREE_BODY = """<mujoco><worldbody><body name="b"><freejoint name="float"/><geom size="0.1"/></body></worldbody>
</mujoco>"""
PAPER_MJCF = """<mujoco><worldbody><body name="l1"><joint name="joint1" axis="0 1 0"/><geom size="0.1" mass="1"/>
<body name="l2" pos="1 0 0"><joint name="joint2" axis="0 1 0"/><geom size="0.1" mass="1"/></body></body>
</worldbody></mujoco>"""


@pytest.mark.parametrize("write,arguments,message", [
    (("plant.txt", "just text"), ["--plant-model", "{file}"], "not an MJCF or URDF file"),
    (("plant.xml", "<scene/>"), ["--plant-model", "{file}"], "root element is <scene>, expected <mujoco> or <robot>"),
    (("free.xml", FREE_BODY), ["--plant-model", "{file}"], "joint 'float' is a free joint"),
    (("arm.xml", PAPER_MJCF), ["--plant-model", "{file}"], r"its joints \['joint1', 'joint2'\] do not match"),
    (None, ["--plant", "mujoco", "--joint-map", "elbow=joint3"], r"\['elbow'\] are not joints of the controller"),
    (None, ["--plant", "mujoco", "--joint-map", "elbow_joint"], "expected CONTROLLER_JOINT=PLANT_JOINT"),
    (None, ["--plant-model", "missing.xml"], "plant model file not found"),
])
def test_bad_plant_input_exits_2_naming_the_file_or_joint(tmp_path, capsys, write, arguments, message):
    import re

    file = ""
    if write:
        file = tmp_path / write[0]
        file.write_text(write[1])
    code, err = _track(*[a.format(file=file) for a in arguments], tmp_path=tmp_path, capsys=capsys)
    assert code == 2 and re.search(message, err), err


def test_without_mujoco_installed_the_plant_says_how_to_install_it(monkeypatch):
    import builtins

    from framework.exceptions import InputError
    from framework.plants import mujoco as plant_module

    real_import = builtins.__import__

    def no_mujoco(name, *args, **kwargs):
        if name == "mujoco":
            raise ImportError("No module named 'mujoco'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mujoco)
    with pytest.raises(InputError, match=r"pip install 'onn-tosm-framework\[mujoco\]'"):
        plant_module._mujoco()


@pytest.mark.slow
def test_the_mujoco_loop_demo_runs():
    result = subprocess.run([sys.executable, str(ROOT / "demos" / "mujoco_loop.py"), "--duration", "0.2"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "tracking RMS over the second half [rad]:" in result.stdout
