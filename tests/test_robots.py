"""Any fixed-base robot: loading, model kinds, what reaches the plant, limits, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from framework.cli import main
from framework.exceptions import ModelError
from framework.model import RobotModel
from framework.scenario import Scenario, load_robot
from framework.simulation import run_scenario
from framework.studies.track import config_for

ARM = """<?xml version="1.0"?>
<robot name="test_arm">
  <link name="base"/>
  <joint name="j1" type="{type1}">{mimic}
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="50" velocity="2"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0 0 0.2"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{ixx}" iyz="0" izz="{izz}"/></inertial>
  </link>
  <joint name="j2" type="{type2}">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4"/><axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="0.2" effort="50" velocity="1"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0 0 0.1"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
"""


def _urdf(tmp_path, name="arm.urdf", type1="revolute", type2="revolute", mass="2", ixx="0.02",
          izz="0.01", mimic=""):
    path = tmp_path / name
    path.write_text(ARM.format(type1=type1, type2=type2, mass=mass, ixx=ixx, izz=izz, mimic=mimic))
    return path


def test_continuous_joint_model_has_nq_greater_than_nv(tmp_path):
    model = RobotModel.from_urdf(_urdf(tmp_path, type1="continuous"))
    assert (model.nq, model.nv) == (3, 2)
    q = model.configuration(np.array([0.3, 0.1]))
    np.testing.assert_allclose(q[:2], [np.cos(0.3), np.sin(0.3)], atol=1e-15)
    np.testing.assert_allclose(model.difference(model.neutral(), q), [0.3, 0.1], atol=1e-12)


@pytest.mark.parametrize("type1,type2", [("continuous", "revolute"), ("revolute", "prismatic")])
def test_continuous_and_prismatic_joints_track(tmp_path, type1, type2):
    import dataclasses

    config = config_for(urdf=str(_urdf(tmp_path, type1=type1, type2=type2)))
    short = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=1.0,
                                                                       control_period=1e-3, plant_step=1e-4))
    scenario = Scenario.from_config(short)
    for controller in ("ctc", "proposed"):
        log = run_scenario(scenario, controller, "tosm")
        assert log.diverged is None
        assert np.max(np.abs(log.tracking_error)) < 0.05  # [rad or m] over a 1 s run


@pytest.mark.parametrize("kwargs,message", [
    ({"type1": "planar"}, "joint 'j1' is planar .*--lock j1 holds it .*--drop l1"),
    ({"mimic": '<mimic joint="j2"/>'}, "leaves no joint that moves; .*joint 'j1' mimics 'j2': locked"),
    ({"mass": "-1"}, "link 'l1': <mass value=\"-1\">: must be ≥ 0"),
    ({"ixx": "-0.5"}, "link 'l1' has an inertia that is not positive semi-definite"),
    ({"type2": "fixed", "type1": "fixed"}, "has no movable joint"),
])
def test_unsupported_or_unphysical_models_name_the_element(tmp_path, kwargs, message):
    with pytest.raises(ModelError, match=message):
        RobotModel.from_urdf(_urdf(tmp_path, **kwargs))


def test_singular_mass_matrix_names_the_joint(tmp_path):
    text = ARM.format(type1="revolute", type2="revolute", mass="2", ixx="0.02", izz="0.01", mimic="")
    # Joint j2 turns l2 about x; give l2 no mass and no inertia.
    text = text.replace('<mass value="1"/>\n      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>',
                        '<mass value="0"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>')
    path = tmp_path / "singular.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match="joint 'j2'"):
        RobotModel.from_urdf(path)


def test_mismatch_and_payload_reach_plant_not_controller():
    scenario = Scenario.from_config(config_for(robot="ur5"))
    rng = np.random.default_rng(4)
    q = scenario.true_model.random_configuration(rng)
    plant_mass = scenario.true_model.mass_matrix(q)
    controller_mass = scenario.nominal_model.mass_matrix(q)
    assert np.max(np.abs(plant_mass - controller_mass)) > 1e-3 * np.max(np.abs(plant_mass))
    urdf = load_robot(scenario.config)
    np.testing.assert_allclose(scenario.true_model.total_mass, 1.05 * urdf.total_mass, rtol=1e-12)  # 5 % payload
    factors = [scenario.nominal_model.model.inertias[b].mass / urdf.model.inertias[b].mass
               for b in range(1, urdf.model.njoints) if urdf.model.inertias[b].mass > 0]
    assert all(0.9 <= f <= 1.1 for f in factors) and np.ptp(factors) > 0.01  # seeded ±10 % draw
    controller = scenario.controller("ctc")
    assert controller.model is scenario.nominal_model
    uncertainty = scenario.uncertainty
    v = np.full(scenario.true_model.nv, 0.3)
    assert np.all(uncertainty.torque(0.0, q, v)[0] != 0.0)  # friction and load act on every joint


def test_same_seed_same_models_different_seed_different_models():
    import dataclasses
    base = config_for(robot="ur5")
    other = dataclasses.replace(base, simulation=dataclasses.replace(base.simulation, seed=1))
    q = Scenario.from_config(base).true_model.neutral()
    m0 = Scenario.from_config(base).nominal_model.mass_matrix(q)
    assert np.array_equal(m0, Scenario.from_config(base).nominal_model.mass_matrix(q))
    assert not np.allclose(m0, Scenario.from_config(other).nominal_model.mass_matrix(q))


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_default_reference_stays_inside_position_and_velocity_limits(robot):
    scenario = Scenario.from_config(config_for(robot=robot))
    model = scenario.true_model
    reference = scenario.trajectory.sample(np.linspace(0, 30, 30001))
    lower, upper = model.position_limits
    q = np.array([model.configuration(theta) for theta in reference.position])
    assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)
    assert np.all(np.abs(reference.velocity) <= model.velocity_limits)
    np.testing.assert_allclose(reference.velocity[0], 0.0, atol=1e-12)  # starts at rest
    assert len({round(w, 6) for w in scenario.trajectory.angular_frequency}) == model.nv


@pytest.mark.slow
@pytest.mark.figures
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_short_track_run_through_cli(tmp_path, robot):
    out = tmp_path / robot
    assert main(["track", "--robot", robot, "--duration", "0.3", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    nv = 6 if robot == "ur5" else 7
    assert len(metrics["joints"]) == nv
    for controller in ("ctc", "proposed"):
        assert len(metrics["tracking"][controller]["rms"]) == nv
        assert all(np.isfinite(metrics["tracking"][controller]["rms"]))
    assert len(metrics["velocity"]["tosm"]["rms"]) == nv
    for name in ("tracking_error.png", "velocity_error.png", "torque.png", "payload_mass.png", "ctc_tosm.npz",
                 "proposed_tosm.npz"):
        assert (out / name).is_file()
    # the proposed controller's structured adaptation: the payload body's mass, its series in the .npz
    assert metrics["estimates"]["proposed_tosm"]["plant_mass"] > 0
    series = np.load(out / "proposed_tosm.npz")
    rows, names = len(series["parameter_estimate_time"]), len(series["parameter_names"])
    assert series["parameter_estimate"].shape == (rows, names)


def test_unknown_robot_name_lists_close_matches(capsys):
    assert main(["track", "--robot", "ur55", "--out", "/tmp/unused"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot" in err and "ur5" in err and "list-robots" in err


def test_list_robots_includes_arms_and_excludes_floating_bases(capsys):
    assert main(["list-robots"]) == 0
    names = capsys.readouterr().out.split()
    assert "ur5" in names and "solo12" not in names and "anymal" not in names


@pytest.mark.slow  # 5 s runs of both controllers
@pytest.mark.parametrize("robot", ["ur5", "panda", "kinova"])
def test_default_proposed_controller_no_worse_than_ctc_on_every_joint(robot):
    """The n-DOF defaults' bar, on a 5 s run under the default uncertainty.

    Measured (proposed / CTC RMS per joint): ur5 [0.40 0.22 0.36 0.14 0.69 0.15],
    panda [0.32 0.15 0.29 0.16 0.23 0.21 0.21], kinova [0.37 0.14 0.16 0.36 0.21 0.47].
    README lists all 20 arms (python -m framework check-defaults).
    """
    import dataclasses

    config = config_for(robot=robot)
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=5.0))
    scenario = Scenario.from_config(config)
    from framework.metrics import tracking_metrics

    ctc = np.array(tracking_metrics(run_scenario(scenario, "ctc", "tosm"), 1.0)["rms"])
    proposed = np.array(tracking_metrics(run_scenario(scenario, "proposed", "tosm"), 1.0)["rms"])
    assert np.all(proposed <= ctc), proposed / ctc


def test_check_defaults_reports_a_ratio_per_joint(tmp_path, capsys):
    assert main(["check-defaults", "--robots", "asr_twodof,ur5", "--duration", "0.3", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "check_defaults.json").read_text())
    assert [r["robot"] for r in rows] == ["asr_twodof", "ur5"]
    for row in rows:
        ratio = np.array(row["proposed_rms"]) / np.array(row["ctc_rms"])
        np.testing.assert_allclose(row["ratio"], ratio, rtol=1e-12)
        assert row["worst_ratio"] == max(row["ratio"])
    assert "proposed ≤ CTC on every joint" in capsys.readouterr().out
