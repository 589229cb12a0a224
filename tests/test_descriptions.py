"""Robot descriptions as users have them: MJCF, mimic and coupled joints, locked joints, inertias no body has.

Each description is checked through the model it gives (Pinocchio's reading against MuJoCo's compilation of
the same file, to rounding) and through the real command line.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from framework.cli import main
from framework.config import from_dict, load_config
from framework.exceptions import ModelError
from framework.model import RobotModel
from framework.robots import example_robot_urdf

from .conftest import ROOT
from .test_mujoco import UR5_JOINT_MAP

mujoco = pytest.importorskip("mujoco")

MJCF_ARM = ROOT / "urdf" / "mjcf_arm.xml"

#: Two links in a plane; link2's principal moments break the triangle inequality (0.00306 + 0.0236 < 0.0269),
#: as some published URDFs' do.
NOT_A_BODY = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0 0 0.15"/><mass value="2"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.12 0 0"/><mass value="1.2"/>
    <inertia ixx="0.00306" iyy="0.0236" izz="0.0269" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="60" velocity="3"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="30" velocity="3"/></joint>
</robot>
"""


def _mujoco_matrices(m, q, v):
    data = mujoco.MjData(m)
    data.qpos[:], data.qvel[:] = q, v
    mujoco.mj_forward(m, data)
    mass = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, data, mass)
    return mass, data.qfrc_bias.copy()


def _track(tmp_path, capsys, *arguments):
    code = main(["track", *arguments, "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    metrics = tmp_path / "out" / "metrics.json"
    return code, captured.err, json.loads(metrics.read_text()) if metrics.is_file() else None


# -- MJCF as the robot ----------------------------------------------------------------------------------

def test_an_mjcf_robot_has_the_dynamics_its_file_states():
    """Pinocchio's reading of the MJCF: each joint's damping, friction loss and armature as the file's
    <default> and joints state them, effort limits from its motors' control ranges, the coupled fingers locked."""
    robot = RobotModel.from_mjcf(MJCF_ARM)
    assert robot.joint_names == ("shoulder_yaw", "shoulder_pitch", "elbow")
    np.testing.assert_array_equal(robot.model.damping, [0.5, 1.0, 0.5])
    np.testing.assert_array_equal(robot.model.friction, [0.2, 0.2, 0.1])
    np.testing.assert_array_equal(robot.model.armature, [0.05, 0.05, 0.05])
    np.testing.assert_array_equal(robot.effort_limits, [40.0, 40.0, 20.0])
    assert any("couples joints: locked 'finger_left' at 0 and 'finger_right' at 0" in n for n in robot.source.notes)


@pytest.mark.parametrize("locks", [{}, {"finger_left": 0.03, "finger_right": 0.0}])
def test_pinocchio_and_mujoco_read_an_mjcf_alike(locks):
    """M(q) and the bias forces of Pinocchio's model (its locked joints held by a reduced model) equal
    MuJoCo's on the plant made of the same file (the locked joints welded where they are held), to rounding,
    at random states: inertias from geoms, joint anchors, armature and the locks agree."""
    from framework.mjcf import compile_spec, plant_spec

    robot = RobotModel.from_mjcf(MJCF_ARM, locks)
    m = compile_spec(plant_spec(MJCF_ARM, robot.source.locks, False), MJCF_ARM)
    assert m.nv == robot.nv == 3
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = robot.random_configuration(rng), rng.normal(size=3)
        mass, bias = _mujoco_matrices(m, q, v)
        assert np.max(np.abs(mass - robot.mass_matrix(q))) <= 1e-12 * np.max(np.abs(mass))
        assert np.max(np.abs(bias - robot.nonlinear_effects(q, v))) <= 1e-12 * (1 + np.max(np.abs(bias)))


#: Joints placed off their bodies' origins, about tilted axes, in tilted bodies.
OFFSET_JOINTS = """<mujoco model="offsets"><compiler angle="radian"/><worldbody>
  <body name="b1" pos="0 0 0.1" quat="0.9 0.1 0.2 0.3"><joint name="j1" type="hinge" axis="0 1 0" pos="0.05 0.02 0"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
    <body name="b2" pos="0.3 0 0" quat="0.8 0.3 0 0.1"><joint name="j2" type="hinge" axis="1 1 0" pos="0.1 0 0.03"/>
      <geom type="box" pos="0.1 0.02 0" size="0.1 0.02 0.03" mass="2"/></body></body></worldbody></mujoco>"""


@pytest.mark.parametrize("file,locks", [("offsets", {}), ("arm", {"finger_left": 0.03, "finger_right": 0.0})])
def test_the_mujoco_plant_of_an_mjcf_robot_has_its_models_dynamics(tmp_path, file, locks):
    """The robot's own MuJoCo plant (its inertias set from Pinocchio's model, each in its body's frame: a joint
    off its body's origin is not at the body's frame) has Pinocchio's M(q) and bias forces, to rounding."""
    from framework.plants.mujoco import MujocoPlant

    path = MJCF_ARM
    if file == "offsets":
        path = tmp_path / "offsets.xml"
        path.write_text(OFFSET_JOINTS)
    robot = RobotModel.from_mjcf(path, locks)
    m = MujocoPlant.from_robot([robot], robot, control_period=1e-3, timestep=1e-4).mj_models[0]
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        mass, bias = _mujoco_matrices(m, q, v)
        assert np.max(np.abs(mass - robot.mass_matrix(q))) <= 1e-10 * np.max(np.abs(mass))
        assert np.max(np.abs(bias - robot.nonlinear_effects(q, v))) <= 1e-10 * (1 + np.max(np.abs(bias)))


def test_a_locked_position_moves_the_links_it_carries():
    """The lock's value is used: a finger held open changes M(q), on both readings."""
    q = np.array([0.3, 0.4, -0.5])
    closed = RobotModel.from_mjcf(MJCF_ARM).mass_matrix(q)
    opened = RobotModel.from_mjcf(MJCF_ARM, {"finger_left": 0.04, "finger_right": 0.0}).mass_matrix(q)
    assert np.max(np.abs(opened - closed)) > 1e-6


def test_track_an_mjcf_arm_on_both_plants_and_the_proposed_controller_beats_ctc(tmp_path, capsys):
    """``track --mjcf``: MuJoCo on the same file by default, the framework's plant on request; the two plants
    agree within 2 % per joint, and the proposed controller's error is below CTC's on every joint."""
    results = {}
    for plant in ("mujoco", "pinocchio"):
        arguments = ["--mjcf", str(MJCF_ARM), "--duration", "3", "--rate", "2000"]
        if plant == "pinocchio":
            arguments += ["--plant", "pinocchio"]
        code, err, metrics = _track(tmp_path / plant, capsys, *arguments)
        assert code == 0, err
        assert metrics["plant"] == plant
        assert "equality constraint 1 couples joints" in err  # the note: the fingers are locked
        results[plant] = metrics
    for plant, metrics in results.items():
        ctc, proposed = (np.array(metrics["tracking"][f"{c}_tosm"]["rms"]) for c in ("ctc", "proposed"))
        assert np.all(proposed < ctc), (plant, proposed / ctc)
    ours, theirs = (np.array(results[p]["tracking"]["proposed_tosm"]["rms"]) for p in ("pinocchio", "mujoco"))
    np.testing.assert_allclose(theirs, ours, rtol=0.02)


def test_the_viewer_shows_an_mjcf_robots_geoms_on_its_joints():
    """Every geom of the file is drawn (base, three links, hand, two fingers), on the dynamics model's joints,
    the locked fingers carried where they are held."""
    from framework.viz.geometry import load_viewer_models

    robot = RobotModel.from_mjcf(MJCF_ARM, {"finger_left": 0.03, "finger_right": 0.0})
    viewer = load_viewer_models(robot)
    assert viewer.visual.ngeoms == 7
    names = tuple(viewer.model.names[j] for j in range(1, viewer.model.njoints))
    assert names == robot.joint_names and viewer.model.nq == robot.nq


MJCF_TEMPLATE = """<mujoco model="m"><compiler angle="radian"/><worldbody>{world}
  <body name="b1"><joint name="j1" type="hinge" axis="0 1 0" {joint}/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
  <body name="b2" pos="0.3 0 0" {body}><joint name="j2" type="hinge" axis="0 1 0"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/><site name="s2" pos="0.3 0 0"/></body>
  <site name="s1"/></body></worldbody>{tail}</mujoco>"""


@pytest.mark.parametrize("fields,message", [
    ({"tail": '<equality><connect body1="b2" body2="world" anchor="0 0 0"/></equality>'},
     "equality constraint 1 ties bodies of the robot"),
    ({"tail": '<tendon><spatial name="cable" stiffness="10"><site site="s1"/><site site="s2"/></spatial></tendon>'},
     "tendon 'cable' is spatial"),
    ({"tail": '<actuator><motor joint="nosuch"/></actuator>'}, "MuJoCo cannot compile it"),
    ({"tail": "<worldbody>"}, "not an MJCF file"),
])
def test_what_an_mjcf_states_and_no_plant_here_simulates_is_refused_by_name(tmp_path, capsys, fields, message):
    path = tmp_path / "m.xml"
    path.write_text(MJCF_TEMPLATE.format(**{"joint": "", "body": "", "world": "", "tail": "", **fields}))
    with pytest.raises(ModelError, match=message):
        RobotModel.from_mjcf(path)
    assert main(["track", "--mjcf", str(path), "--out", str(tmp_path / "out")]) == 2
    assert message.split(" ")[0] in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# -- mimic joints and locks ------------------------------------------------------------------------------

def test_track_a_urdf_with_mimic_fingers_as_it_is_and_with_lock(tmp_path, capsys):
    """example-robot-data's Panda URDF (its fingers a mimic pair) runs from --urdf: the pair is locked with a
    note; --lock holds it open instead, on the framework's plant and on MuJoCo's."""
    urdf = str(example_robot_urdf("panda")[0])
    code, err, metrics = _track(tmp_path / "as_is", capsys, "--urdf", urdf, "--duration", "0.5", "--rate", "1000")
    assert code == 0, err
    assert "joint 'panda_finger_joint2' mimics 'panda_finger_joint1': locked 'panda_finger_joint1' at 0" in err
    assert metrics["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    code, err, metrics = _track(tmp_path / "locked", capsys, "--urdf", urdf, "--lock", "panda_finger_joint1=0.03",
                                "--plant", "mujoco", "--duration", "0.5", "--rate", "1000")
    assert code == 0, err
    assert "locked 'panda_finger_joint2' at 0.03" in err and len(metrics["joints"]) == 7


def test_a_lock_on_the_command_line_is_the_config_key(tmp_path):
    """--lock JOINT=VALUE gives the robot that robot.locked_joints gives, in its list and its table forms."""
    from framework.scenario import load_robot
    from framework.studies.track import config_for, with_robot

    urdf = str(example_robot_urdf("panda")[0]).replace("\\", "/")
    robots = {}
    for form, key in (("list", 'locked_joints = ["panda_finger_joint1=0.02", "panda_finger_joint2=0.03"]'),
                      ("table", "locked_joints = { panda_finger_joint1 = 0.02, panda_finger_joint2 = 0.03 }")):
        path = tmp_path / f"{form}.toml"
        path.write_text(f'[robot]\nurdf = "{urdf}"\n{key}\n')
        robots[form] = load_robot(load_config(path))
    option = with_robot(config_for(urdf=urdf), "panda_finger_joint1=0.02,panda_finger_joint2=0.03")
    robots["option"] = load_robot(option)
    q = robots["list"].random_configuration(np.random.default_rng(2))
    masses = {form: robot.mass_matrix(q) for form, robot in robots.items()}
    assert all(robot.source.locks == {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.03}
               for robot in robots.values())
    assert np.array_equal(masses["list"], masses["table"]) and np.array_equal(masses["list"], masses["option"])


def test_a_urdf_lock_holds_the_mujoco_plant_where_the_model_holds_it():
    """The MuJoCo plant made of a URDF with a joint locked at a value (folded into its origin) has the mass
    matrix and bias forces of Pinocchio's reduced model, to rounding."""
    from framework.plants.mujoco import dynamics_only_urdf, set_inertias

    urdf = example_robot_urdf("ur5")[0]
    robot = RobotModel.from_urdf(urdf, locked_joints={"wrist_2_joint": 0.7, "elbow_joint": -1.1})
    m = mujoco.MjModel.from_xml_string(dynamics_only_urdf(urdf, robot.source.locks))
    set_inertias(m, robot)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        mass, bias = _mujoco_matrices(m, q, v)
        assert np.max(np.abs(mass - robot.mass_matrix(q))) <= 1e-8 * np.max(np.abs(mass))
        assert np.max(np.abs(bias - robot.nonlinear_effects(q, v))) <= 1e-8 * (1 + np.max(np.abs(bias)))


@pytest.mark.parametrize("lock,message", [
    ("nosuch", r"locked joint\(s\) \['nosuch'\] not in the model"),
    ("panda_joint1=9", "joint 'panda_joint1' locked at 9, outside its limits"),
    ("panda_joint1=abc", "the value must be a finite number"),
    ("=1", "is not of the form"),
])
def test_a_bad_lock_names_the_joint_or_entry(tmp_path, capsys, lock, message):
    import re

    urdf = str(example_robot_urdf("panda")[0])
    assert main(["track", "--urdf", urdf, "--lock", lock, "--out", str(tmp_path / "out")]) == 2
    assert re.search(message, capsys.readouterr().err)


# -- inertias no rigid body has --------------------------------------------------------------------------

def test_a_link_breaking_the_triangle_inequality_runs_with_a_note_or_balanced(tmp_path, capsys):
    """The framework's plant and MuJoCo's plant of the URDF run the link as stated, with a note naming it;
    MuJoCo compiling the file itself refuses it, and the option its message names repairs it as MuJoCo's
    balanceinertia does."""
    urdf = tmp_path / "two.urdf"
    urdf.write_text(NOT_A_BODY)
    for plant in ("pinocchio", "mujoco"):
        code, err, _ = _track(tmp_path / plant, capsys, "--urdf", str(urdf), "--plant", plant, "--duration", "0.5",
                              "--rate", "1000")
        assert code == 0, err
        assert "link 'link2' breaks the triangle inequality of principal moments (0.00306 + 0.0236 < 0.0269)" in err
    code, err, _ = _track(tmp_path / "file", capsys, "--urdf", str(urdf), "--plant-model", str(urdf),
                          "--plant-timestep", "1e-4", "--duration", "0.5")
    assert code == 2 and "--balance-inertia" in err and "link2" in err
    code, err, metrics = _track(tmp_path / "balanced", capsys, "--urdf", str(urdf), "--plant-model", str(urdf),
                                "--plant-timestep", "1e-4", "--balance-inertia", "--duration", "0.5")
    assert code == 0, err
    assert "balanced to 0.0178533 each" in err


def test_balancing_is_mujocos_balanceinertia():
    """The balanced model's inertia of link2 is MuJoCo's own balanceinertia of the same link: the three principal
    moments at their mean; mass and centre of mass kept."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        urdf = Path(folder) / "two.urdf"
        urdf.write_text(NOT_A_BODY)
        balanced = RobotModel.from_urdf(urdf, balance_inertia=True)
        as_stated = RobotModel.from_urdf(urdf)
        spec = mujoco.MjSpec.from_file(str(urdf))
        spec.compiler.balanceinertia = True
        m = spec.compile()
    inertia = balanced.model.inertias[balanced.model.getJointId("joint2")]
    link = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link2")
    np.testing.assert_allclose(np.linalg.eigvalsh(inertia.inertia), np.sort(m.body_inertia[link]), rtol=1e-12)
    np.testing.assert_allclose(m.body_inertia[link], (0.00306 + 0.0236 + 0.0269) / 3, rtol=1e-12)
    stated = as_stated.model.inertias[as_stated.model.getJointId("joint2")]
    assert inertia.mass == stated.mass and np.array_equal(inertia.lever, stated.lever)
    assert any("breaks the triangle inequality" in note for note in as_stated.source.notes)


def test_an_mjcf_body_no_body_can_be_is_refused_naming_the_option_and_balanced_with_it(tmp_path):
    """MuJoCo refuses an MJCF body whose stated inertia breaks the triangle inequality: so does the framework,
    naming --balance-inertia; with it, the body's moments are their mean in Pinocchio's model, as MuJoCo's."""
    path = tmp_path / "m.xml"
    body = '<inertial pos="0.15 0 0" mass="1" diaginertia="0.00306 0.0236 0.0269"/>'
    path.write_text(MJCF_TEMPLATE.format(joint="", body="", world="", tail="").replace(
        '<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/><site name="s2"',
        body + '<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/><site name="s2"'))
    with pytest.raises(ModelError, match=r"body 'b2' \(0.00306 \+ 0.0236 < 0.0269\).*--balance-inertia"):
        RobotModel.from_mjcf(path)
    robot = RobotModel.from_mjcf(path, balance_inertia=True)
    inertia = robot.model.inertias[robot.model.getJointId("j2")]
    np.testing.assert_allclose(np.linalg.eigvalsh(inertia.inertia), (0.00306 + 0.0236 + 0.0269) / 3, rtol=1e-9)
    assert any("body 'b2' breaks the triangle inequality" in note and "balanced" in note
               for note in robot.source.notes)


# -- the plant's options --------------------------------------------------------------------------------

def test_a_joint_map_table_is_the_joint_map_list():
    pairs = dict(entry.split("=") for entry in UR5_JOINT_MAP.split(","))
    as_list = from_dict({"plant": {"engine": "mujoco", "joint_map": UR5_JOINT_MAP.split(",")}})
    as_table = from_dict({"plant": {"engine": "mujoco", "joint_map": pairs}})
    assert as_table == as_list


def test_a_joint_map_table_and_plant_timestep_run_through_the_command(tmp_path, capsys):
    """A config's [plant] joint_map as a TOML table renames the joints of a plant file of its own; without
    --plant-timestep, a plant step that does not divide the control period is refused naming the option."""
    plant = ROOT / "urdf" / "ur5_mujoco_plant.xml"
    table = "{ " + ", ".join(f'{a} = "{b}"' for a, b in (e.split("=") for e in UR5_JOINT_MAP.split(","))) + " }"
    path = tmp_path / "ur5.toml"
    path.write_text(f'[robot]\nexample_robot_data = "ur5"\n[simulation]\nduration = 0.3\ncontrol_period = 1e-3\n'
                    f'[plant]\nengine = "mujoco"\nmodel = "{plant.as_posix()}"\njoint_map = {table}\n')
    code, err, metrics = _track(tmp_path / "table", capsys, "--config", str(path))
    assert code == 0, err
    assert metrics["plant"] == "mujoco"
    code, err, _ = _track(tmp_path / "step", capsys, "--config", str(path), "--plant-timestep", "3e-4")
    assert code == 2 and "does not divide the control period" in err and "--plant-timestep" in err
    code, err, _ = _track(tmp_path / "step2", capsys, "--config", str(path), "--plant-timestep", "5e-4")
    assert code == 0, err
    config = load_config(path)
    assert dict(e.split("=") for e in config.plant.joint_map)["shoulder_pan_joint"] == "joint1"


@pytest.mark.slow  # several command runs: the full suite's
def test_every_combination_is_refused_before_the_first_tick(tmp_path):
    """A refusal of a plant for a run of a long command comes before any run starts: exit 2, nothing written
    (a run of 600 s would take minutes; the subprocess is given 120 s)."""
    plant = ROOT / "urdf" / "ur5_mujoco_plant.xml"
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "framework", "track", "--robot", "ur5", "--controller",
                             "ctc,proposed", "--observer", "tosm,true,fd", "--plant-model", str(plant),
                             "--duration", "600", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "do not match the controller's" in result.stderr and "--joint-map" in result.stderr
    assert not out.exists()


#: One file of each kind the repository holds, and the robot example-robot-data names, by registered kind.
SOURCES = {"urdf": str(ROOT / "urdf" / "paper_2dof.urdf"), "mjcf": str(MJCF_ARM), "example-robot-data": "ur5"}


def test_each_kind_of_description_is_one_config_key_one_option_and_its_loader():
    """Every registered kind: its option is in track's, sweep's and view's command line; the option's value becomes
    the config's [robot] key of that kind alone; that config loads the robot of the kind's own loader; a file's
    suffix names its kind to the public API."""
    from framework.api import robot_config
    from framework.cli import build_parser
    from framework.descriptions import kinds
    from framework.scenario import load_robot
    from framework.studies.track import config_for

    assert sorted(kind.name for kind in kinds()) == sorted(SOURCES)
    parser = build_parser()
    for kind in kinds():
        for command in ("track", "sweep", "view"):
            assert getattr(parser.parse_args([command, kind.option, SOURCES[kind.name]]), kind.dest()) == \
                SOURCES[kind.name], (kind.name, command)
        config = config_for(**{kind.dest(): SOURCES[kind.name]})
        named = {other.key(): getattr(config.robot, other.key()) for other in kinds()}
        assert [key for key, value in named.items() if value is not None] == [kind.key()]
        robot = load_robot(config)
        assert robot.joint_names == kind.load(getattr(config.robot, kind.key()), config).joint_names
        assert robot.nv > 0
        if kind.file:  # the public API tells the kind by the file's suffix
            assert Path(SOURCES[kind.name]).suffix in kind.suffixes
            assert robot_config(SOURCES[kind.name]).robot == config.robot


def test_one_source_exactly_on_the_command_line_and_in_a_config(tmp_path):
    """Two options, or none, is an InputError naming every kind's option; a config naming two kinds a ConfigError
    naming every kind's key."""
    from framework.descriptions import kinds
    from framework.exceptions import ConfigError, InputError
    from framework.scenario import load_robot
    from framework.studies.track import config_for

    for given in ({"urdf": SOURCES["urdf"], "robot": "ur5"}, {}):
        with pytest.raises(InputError) as error:
            config_for(**given)
        assert all(kind.option in str(error.value) for kind in kinds()) and "--config" in str(error.value)
    path = tmp_path / "two.toml"
    path.write_text(f'[robot]\nurdf = "{SOURCES["urdf"]}"\nmjcf = "{SOURCES["mjcf"]}"\n')
    with pytest.raises(ConfigError) as error:
        load_robot(load_config(path))
    assert all(f"'{kind.key()}'" in str(error.value) for kind in kinds()) and "two.toml" in str(error.value)
