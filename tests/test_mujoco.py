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
from framework.simulation import run_scenario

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
    ours = run_scenario(Scenario.from_config(config), "ctc", "tosm")
    mujoco_config = dataclasses.replace(config, plant=dataclasses.replace(config.plant, engine="mujoco"))
    theirs = run_scenario(Scenario.from_config(mujoco_config), "ctc", "tosm")
    assert theirs.meta["plant"] == "mujoco" and ours.meta["plant"] == "pinocchio" and theirs.diverged is None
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
    log = run_scenario(scenario, "ctc", "fd")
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
    (("free.xml", FREE_BODY), ["--plant-model", "{file}"], r"its joints \['float'\] do not match"),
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


# -- the plant a config names reaches every command that runs scenarios ---------------------------

def _mujoco_base(tmp_path, duration=0.05):
    """ur5's config on the MuJoCo plant, short runs at 1 kHz, in tmp_path/base.toml (paths made absolute)."""
    from framework.config import to_toml

    config = load_config(ROOT / "robots" / "ur5.toml")
    config = dataclasses.replace(config, simulation=dataclasses.replace(
        config.simulation, duration=duration, control_period=1e-3, plant_step=1e-4, metrics_start=0.02),
        plant=dataclasses.replace(config.plant, engine="mujoco"))
    path = tmp_path / "base.toml"
    path.write_text(to_toml(config))
    return path


def _track_rms(config, controller):
    """What track reports for one scenario of the config: its log's tracking RMS per joint."""
    log = run_scenario(Scenario.from_config(config), controller, "tosm")
    assert log.meta["plant"] == config.plant.engine
    return tracking_metrics(log, config.simulation.metrics_start)["rms"]


def _csv_rms(path, joints):
    import csv

    with path.open() as stream:
        return {(int(r["scenario"]), r["controller"]): [float(r[f"tracking_rms_{j}"]) for j in joints]
                for r in csv.DictReader(stream)}


def test_a_study_and_a_monte_carlo_sweep_on_a_mujoco_config_give_mujocos_numbers_equal_to_track(tmp_path):
    from framework.studies.parameter_sweep import run_study
    from framework.studies.study import load_study
    from framework.studies.sweep import monte_carlo_study, monte_carlo_sweep

    base = _mujoco_base(tmp_path)
    (tmp_path / "study.toml").write_text('[sweep]\nbase = "base.toml"\ncontrollers = ["ctc", "proposed"]\n'
                                         '[sweep.grid]\n"controller.kp" = [225.0, 400.0]\n')
    study = load_study(tmp_path / "study.toml")
    run_study(tmp_path / "study.toml", tmp_path / "study", show_progress=False)
    joints = Scenario.from_config(study.config(0)).nominal_model.dof_names
    rows = _csv_rms(tmp_path / "study" / "sweep.csv", joints)
    for (i, controller), rms in rows.items():
        assert rms == _track_rms(study.config(i), controller)  # MuJoCo's numbers, to the last bit
    on_rk4 = dataclasses.replace(study.config(0), plant=dataclasses.replace(study.config(0).plant, engine="pinocchio"))
    assert rows[(0, "ctc")] != _track_rms(on_rk4, "ctc")  # and not the framework plant's

    config = load_config(base)
    monte_carlo_sweep(config, 2, tmp_path / "mc", seed=3, show_progress=False)
    drawn = monte_carlo_study(config, 2, 3)
    for (i, controller), rms in _csv_rms(tmp_path / "mc" / "sweep.csv", joints).items():
        assert rms == _track_rms(drawn.config(i), controller)


def test_check_defaults_on_the_mujoco_plant_gives_tracks_numbers(tmp_path):
    from framework.studies.check_defaults import check_defaults
    from framework.studies.track import config_for, with_overrides, with_plant

    rows = check_defaults(["ur5"], tmp_path, duration=0.05, workers=1, show_progress=False,
                          plant=("mujoco", None, None))
    config = with_plant(with_overrides(config_for(robot="ur5"), 0.05), "mujoco")
    assert rows[0]["ctc_rms"] == _track_rms(config, "ctc")
    assert rows[0]["proposed_rms"] == _track_rms(config, "proposed")


@pytest.mark.slow  # several command runs: the full suite's
def test_an_unstable_mujoco_run_exits_3_naming_the_joint_and_leaves_no_file_behind(tmp_path):
    """kp = 1e11 without torque limits: MuJoCo meets a huge acceleration in its first steps and would reset the
    state and go on (finite, wrong numbers), writing MUJOCO_LOG.TXT into the working directory. The run ends as
    a divergence instead, naming the joint and the time; nothing is written outside --out."""
    config = tmp_path / "unstable.toml"
    config.write_text('name = "ur5_unstable"\n[robot]\nexample_robot_data = "ur5"\n[controller]\nkp = 1e11\n'
                      '[plant]\nengine = "mujoco"\n[simulation]\nduration = 0.05\n')
    work = tmp_path / "work"
    work.mkdir()
    result = subprocess.run([sys.executable, "-m", "framework", "track", "--config", str(config), "--out", "out",
                             "--controller", "ctc", "--no-torque-limits", "--workers", "1"], cwd=work,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 3, result.stderr
    assert "simulation diverged at t = " in result.stderr and "mjWARN_BADQACC" in result.stderr
    assert "on joint 'shoulder_lift_joint'" in result.stderr and "Traceback" not in result.stderr
    assert sorted(p.name for p in work.iterdir()) == ["out"]
    metrics = (work / "out" / "metrics.json").read_text()
    assert "NaN" not in metrics and "Infinity" not in metrics
    assert "ctc_tosm" in __import__("json").loads(metrics)["diverged"]
    assert "DIVERGED" in result.stdout and "nan" not in result.stdout
