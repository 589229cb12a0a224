"""Robot descriptions as published files write them, each built small here and run through the real command.

Each kind either runs, saying what it did in a note, or exits 2 with one line naming the file and the option
that gets past it, and then runs with that option; none ends in a traceback. MJCF kinds: a scene (an object on a
free joint, a target on slide joints, a mocap body), joint springs and ref offsets, a tendon equality, unnamed
joints and bodies, an include, a frame, a non-unit axis-angle, Euler angles in degrees in the compiler's sequence,
xyaxes and zaxis, gravity disabled, a floating base, a ball joint, a weld to a scene body. URDF kinds: mimic on a
fixed joint, a link and a joint of one name, an undeclared attribute prefix, massless fingers, no inertials, a
floating base. And the refusals come before the kernels compile.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from framework.cli import main
from framework.model import RobotModel

mujoco = pytest.importorskip("mujoco")

SHORT = ("--duration", "0.1", "--rate", "1000", "--controller", "ctc", "--workers", "1", "--no-series")


@pytest.fixture(autouse=True)
def _no_figures(monkeypatch):
    """The runs here are checked by their exit, notes and metrics; their figures, which take most of a short run's
    time, are left undrawn (tests/test_robots.py checks the figures track draws)."""
    monkeypatch.setattr("framework.studies.track.draw_figures", lambda figures: [])

#: A two-link arm (actuated) of bodies l1, l2 on base; {scene} adds bodies to the world, {joint1} attributes to j1.
ARM = """<mujoco model="{name}"><compiler angle="radian"/>{option}<worldbody>{scene}
  <body name="base" pos="0 0 0.1"><geom type="cylinder" size="0.05 0.05" mass="1"/>
    <body name="l1"><joint name="j1" axis="0 0 1" range="-2 2" {joint1}/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      <body name="l2" pos="0.3 0 0"><joint name="j2" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>{tip}</body></body></body>
</worldbody>{tail}<actuator><motor joint="j1"/><motor joint="j2"/></actuator></mujoco>"""

SCENE = """<geom name="floor" type="plane" size="2 2 0.1"/>
  <body name="object" pos="0.5 0 0.05"><freejoint name="objjoint"/><geom type="box" size="0.03 0.03 0.03" mass="0.2"/>
  </body>
  <body name="target" pos="0.4 0.2 0.05"><joint name="target_x" type="slide" axis="1 0 0"/>
    <joint name="target_y" type="slide" axis="0 1 0"/><geom type="sphere" size="0.02" mass="0.01"/></body>
  <body name="goal" mocap="true" pos="0.3 0 0.2"><geom type="sphere" size="0.02" contype="0" conaffinity="0"/></body>"""

FINGERS = """<body name="f1" pos="0.3 0 0"><joint name="fj1" type="slide" axis="0 1 0" range="0 0.04"/>
          <geom type="box" size="0.01 0.01 0.01" mass="0.05"/></body>
        <body name="f2" pos="0.3 0 0"><joint name="fj2" type="slide" axis="0 -1 0" range="0 0.04"/>
          <geom type="box" size="0.01 0.01 0.01" mass="0.05"/></body>"""

#: Every orientation form MuJoCo takes, angles in degrees with the compiler's zyx Euler sequence, unnamed
#: joints and bodies, a body placed by a <frame>, gravity disabled.
FORMS = """<mujoco model="forms"><compiler angle="degree" eulerseq="zyx" autolimits="true"/>
<option><flag gravity="disable"/></option><worldbody>
  <body pos="0 0 0.1" axisangle="1 1 0 30"><joint axis="0 0 2" range="-90 90"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
    <frame pos="0.3 0 0" euler="10 20 30">
      <body xyaxes="0 1 0 -1 0 0"><joint axis="0 1 0" range="-90 90" ref="15"/>
        <joint axis="1 0 0" range="-45 45" pos="0.02 0 0"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
        <body zaxis="0 1 1" pos="0.3 0 0"><joint type="slide" axis="1 0 0" range="-0.1 0.1"/>
          <geom type="box" size="0.03 0.03 0.03" mass="0.3"/></body></body></frame></body></worldbody></mujoco>"""

INCLUDED = """<mujoco><body name="l3" pos="0.3 0 0"><joint name="j3" axis="0 1 0" range="-2 2"/>
  <geom type="box" size="0.05 0.02 0.02" pos="0.05 0 0" mass="0.5"/></body></mujoco>"""


def _mjcf(tmp_path, name="arm", scene="", joint1="", tip="", tail="", option=""):
    path = tmp_path / f"{name}.xml"
    path.write_text(ARM.format(name=name, scene=scene, joint1=joint1, tip=tip, tail=tail, option=option))
    return path


def _track(tmp_path, capsys, kind, path, *arguments, out="out"):
    code = main(["track", f"--{kind}", str(path), *SHORT, *arguments, "--out", str(tmp_path / out)])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    metrics = tmp_path / out / "metrics.json"
    return code, err, json.loads(metrics.read_text()) if code == 0 else None


@pytest.mark.parametrize("plant", ["mujoco", "pinocchio"])
def test_a_scene_runs_the_arm_and_names_what_it_leaves_out(tmp_path, capsys, plant):
    """An object on a free joint, a target on slide joints and a mocap body are left out of the controller's model
    with a note naming them; the MuJoCo plant keeps them (they are the scene's joints there)."""
    path = _mjcf(tmp_path, scene=SCENE)
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--plant", plant)
    assert code == 0, err
    assert metrics["joints"] == ["j1", "j2"]
    assert "bodies 'object' (free joint), 'target' (slide joints), 'goal' (mocap) are not part of the robot" in err
    robot = RobotModel.from_mjcf(path)
    assert robot.joint_names == ("j1", "j2")
    if plant == "mujoco":
        from framework.plants.mujoco import MujocoPlant

        m = MujocoPlant.from_robot([robot], robot, control_period=1e-3, timestep=1e-4).mj_model
        assert {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)} == {
            "j1", "j2", "objjoint", "target_x", "target_y"}


def test_root_and_drop_choose_the_robot_where_no_actuator_says(tmp_path, capsys):
    """Without actuators, every tree of hinges and slides not under a free joint is the robot (the target's slides
    too), with a note naming the options; --drop target or --root base leaves the target out."""
    path = tmp_path / "bare.xml"
    path.write_text(ARM.format(name="bare", scene=SCENE, joint1="", tip="", tail="", option="").replace(
        '<actuator><motor joint="j1"/><motor joint="j2"/></actuator>', ""))
    assert RobotModel.from_mjcf(path).joint_names == ("target_x", "target_y", "j1", "j2")
    assert any("no actuator says which bodies are the robot" in n and "--drop BODY" in n
               for n in RobotModel.from_mjcf(path).source.notes)
    for option in (("--drop", "target"), ("--root", "base")):
        code, err, metrics = _track(tmp_path, capsys, "mjcf", path, *option, out=option[0][2:])
        assert code == 0, err
        assert metrics["joints"] == ["j1", "j2"]
    code, err, _ = _track(tmp_path, capsys, "mjcf", path, "--root", "nosuch", out="bad")
    assert code == 2 and "bare.xml: --root nosuch: not a body of the file" in err


@pytest.mark.parametrize("plant", ["mujoco", "pinocchio"])
def test_springs_and_ref_offsets_run_on_both_plants_and_the_controller_knows_them(tmp_path, capsys, plant):
    """The description as it is (no synthetic uncertainty): the controller compensates the springs exactly, so
    both plants track to 1e-5 rad (tests/test_springs.py checks the terms against closed forms)."""
    path = _mjcf(tmp_path, name="springs", joint1='stiffness="20" springref="0.3" ref="0.2"')
    text = path.read_text().replace('<joint name="j2" axis="0 1 0" range="-2 2"/>',
                                    '<joint name="j2" axis="0 1 0" range="-2 2" stiffness="5" ref="-0.4"/>')
    path.write_text(text)
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--plant", plant, "--as-described")
    assert code == 0, err
    assert max(metrics["tracking"]["ctc"]["rms"]) < 1e-5, metrics["tracking"]["ctc"]["rms"]
    robot = RobotModel.from_mjcf(path)
    assert list(robot.spring_stiffness) == [20.0, 5.0] and list(robot.spring_reference) == [0.3, 0.0]


def test_a_tendon_equality_locks_the_joints_it_couples(tmp_path, capsys):
    path = _mjcf(tmp_path, name="tendon", tip=FINGERS, tail=(
        '<tendon><fixed name="split"><joint joint="fj1" coef="0.5"/><joint joint="fj2" coef="-0.5"/></fixed>'
        '</tendon><equality><tendon name="coupling" tendon1="split"/></equality>'))
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path)
    assert code == 0, err
    assert "equality constraint 'coupling' couples joints: locked 'fj1' at 0 and 'fj2' at 0" in err
    assert metrics["joints"] == ["j1", "j2"]
    code, err, _ = _track(tmp_path, capsys, "mjcf", path, "--lock", "fj1=0.02,fj2=0.02", out="held")
    assert code == 0, err


def test_every_form_mujoco_takes_is_modelled_as_mujoco_compiles_it(tmp_path, capsys):
    """Unnamed joints and bodies get names (BODY_joint, body_N), a <frame>, axisangle with a non-unit axis, Euler
    angles in degrees in the zyx sequence, xyaxes, zaxis, a ref in degrees, two joints in one body, gravity
    disabled: the controller's model agrees with MuJoCo's (checked at load) and has no gravity either."""
    path = tmp_path / "forms.xml"
    path.write_text(FORMS)
    robot = RobotModel.from_mjcf(path)
    assert robot.joint_names == ("body_1_joint", "body_2_joint", "body_2_joint2", "body_3_joint")
    assert np.array_equal(robot.gravity_vector, np.zeros(3))
    q = robot.random_configuration(np.random.default_rng(2))
    assert np.max(np.abs(robot.gravity(q))) == 0.0
    for plant in ("mujoco", "pinocchio"):
        code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--plant", plant, out=plant)
        assert code == 0, err
        assert metrics["joints"] == list(robot.joint_names)
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--lock", "body_2_joint2=0.3", out="locked")
    assert code == 0, err
    assert metrics["joints"] == ["body_1_joint", "body_2_joint", "body_3_joint"]
    from framework.plants.mujoco import MujocoPlant

    for locks in ({"body_2_joint": -0.7}, {"body_2_joint": 1.2, "body_2_joint2": -0.5}, {"body_3_joint": 0.08}):
        held = RobotModel.from_mjcf(path, locks)  # checked against MuJoCo's compilation of the file, locks set
        MujocoPlant.from_robot([held], held, control_period=1e-3, timestep=1e-4)  # and against its plant (welded)


def test_a_body_brought_in_by_an_include_is_part_of_the_robot(tmp_path, capsys):
    (tmp_path / "l3.xml").write_text(INCLUDED)
    path = _mjcf(tmp_path, name="included", tip='<include file="l3.xml"/>')
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path)
    assert code == 0, err
    assert metrics["joints"] == ["j1", "j2", "j3"]


def test_a_floating_base_is_held_where_the_file_places_it(tmp_path, capsys):
    path = _mjcf(tmp_path, name="floating")
    path.write_text(path.read_text().replace('<body name="base" pos="0 0 0.1">',
                                             '<body name="base" pos="0 0 0.1"><freejoint name="root"/>'))
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path)
    assert code == 0, err
    assert "joint 'root' of body 'base' is a free joint (a floating base): the robot runs with that body fixed" in err
    assert metrics["joints"] == ["j1", "j2"]


def test_a_ball_joint_is_refused_naming_the_lock_that_runs_it(tmp_path, capsys):
    path = _mjcf(tmp_path, name="ball", tip='<body name="wrist" pos="0.3 0 0"><joint name="wrist_ball" type="ball"/>'
                                          '<geom type="sphere" size="0.03" mass="0.2" pos="0.03 0 0"/></body>')
    code, err, _ = _track(tmp_path, capsys, "mjcf", path)
    assert code == 2 and "ball.xml: joint 'wrist_ball' is a ball joint" in err and "--lock wrist_ball" in err
    for plant in ("mujoco", "pinocchio"):
        code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--lock", "wrist_ball", "--plant", plant, out=plant)
        assert code == 0, err


def test_a_weld_to_a_body_of_the_scene_is_refused_naming_the_drop_that_runs_it(tmp_path, capsys):
    path = _mjcf(tmp_path, name="weld", scene=SCENE, tip='<site name="grip" pos="0.3 0 0"/>',
                 tail='<equality><weld name="follow" body1="goal" body2="l2"/></equality>')
    code, err, _ = _track(tmp_path, capsys, "mjcf", path)
    assert code == 2 and "weld.xml: equality constraint 'follow' ties the robot's body 'l2' to 'goal'" in err
    assert "--drop goal" in err
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--drop", "goal", out="dropped")
    assert code == 0, err


def test_a_joint_no_actuator_drives_is_driven_with_a_note(tmp_path, capsys):
    path = _mjcf(tmp_path, name="passive")
    path.write_text(path.read_text().replace('<motor joint="j2"/>', ""))
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path)
    assert code == 0, err
    assert "joints ['j2'] have no actuator in the file: the controller drives them" in err
    code, err, metrics = _track(tmp_path, capsys, "mjcf", path, "--lock", "j2", out="locked")
    assert code == 0 and metrics["joints"] == ["j1"], err


# -- URDF ------------------------------------------------------------------------------------------

LINK = """<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"""
JOINT = """<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz}"/>
  <axis xyz="{axis}"/><limit lower="{lower}" upper="{upper}" effort="50" velocity="3"/>{extra}</joint>"""


def _urdf(tmp_path, name, links, joints, head=""):
    text = f'<robot name="{name}" {head}><link name="base"/>'
    text += "".join(LINK.format(name=n, mass=m) if m is not None else f'<link name="{n}"/>' for n, m in links)
    for j in joints:
        j = {"kind": "revolute", "xyz": "0 0 0.1", "axis": "0 1 0", "lower": "-2", "upper": "2", "extra": "", **j}
        text += JOINT.format(**j)
    path = tmp_path / f"{name}.urdf"
    path.write_text(text + "</robot>")
    return path


ARM_JOINTS = [{"name": "j1", "parent": "base", "child": "l1", "axis": "0 0 1"},
              {"name": "j2", "parent": "l1", "child": "l2"}]


def test_mimic_on_a_fixed_joint_is_ignored_with_a_note(tmp_path, capsys):
    path = _urdf(tmp_path, "mimicfixed", [("l1", 1), ("l2", 1), ("pad", None)], ARM_JOINTS + [
        {"name": "pad_joint", "kind": "fixed", "parent": "l2", "child": "pad", "extra": '<mimic joint="j2"/>'}])
    code, err, metrics = _track(tmp_path, capsys, "urdf", path)
    assert code == 0, err
    assert "joint 'pad_joint' is fixed: its <mimic> of 'j2' has nothing to move and is ignored" in err
    assert metrics["joints"] == ["j1", "j2"]


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_a_link_and_a_joint_of_one_name_lock(tmp_path, capsys, plant):
    path = _urdf(tmp_path, "shared", [("l1", 1), ("gripper", 0.3), ("tip", None)], [
        ARM_JOINTS[0], {"name": "gripper", "parent": "l1", "child": "gripper"},
        {"name": "tip_joint", "kind": "fixed", "parent": "gripper", "child": "tip"}])
    code, err, metrics = _track(tmp_path, capsys, "urdf", path, "--lock", "gripper", "--plant", plant)
    assert code == 0, err
    assert metrics["joints"] == ["j1"]


def test_an_undeclared_attribute_prefix_is_read_past(tmp_path, capsys):
    path = _urdf(tmp_path, "drake", [("l1", 1), ("l2", 1)], ARM_JOINTS)
    path.write_text(path.read_text().replace('<link name="l1">', '<link name="l1" drake:acceleration="1">')
                    .replace("<link name=\"base\"/>", '<link name="base"/><drake:collision_filter_group name="g"/>'))
    code, err, metrics = _track(tmp_path, capsys, "urdf", path)
    assert code == 0, err
    assert metrics["joints"] == ["j1", "j2"]


def test_massless_fingers_are_refused_naming_the_file_and_the_lock_that_runs_them(tmp_path, capsys):
    path = _urdf(tmp_path, "gripper", [("l1", 1), ("finger1", None), ("finger2", None)], [
        ARM_JOINTS[0], {"name": "finger1_joint", "kind": "prismatic", "parent": "l1", "child": "finger1",
                        "lower": "0", "upper": "0.04"},
        {"name": "finger2_joint", "kind": "prismatic", "parent": "l1", "child": "finger2", "axis": "0 -1 0",
         "lower": "0", "upper": "0.04"}])
    code, err, _ = _track(tmp_path, capsys, "urdf", path)
    assert code == 2 and "gripper.urdf: the mass matrix is singular" in err
    assert "--lock finger1_joint,finger2_joint" in err and "no <inertial>: ['finger1', 'finger2']" in err
    code, err, metrics = _track(tmp_path, capsys, "urdf", path, "--lock", "finger1_joint,finger2_joint", out="locked")
    assert code == 0, err
    assert metrics["joints"] == ["j1"]


def test_a_file_with_no_inertials_says_so(tmp_path, capsys):
    path = _urdf(tmp_path, "kinematic", [("l1", None), ("l2", None)], ARM_JOINTS)
    code, err, _ = _track(tmp_path, capsys, "urdf", path)
    assert code == 2 and "kinematic.urdf: no moving link states an <inertial> (mass and inertia)" in err


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_a_floating_base_urdf_runs_fixed_at_its_base_and_leaves_a_floating_object_out(tmp_path, capsys, plant):
    path = _urdf(tmp_path, "floating", [("trunk", 5), ("l1", 1), ("l2", 1), ("box", 0.2)], [
        {"name": "base_free", "kind": "floating", "parent": "base", "child": "trunk"},
        {"name": "j1", "parent": "trunk", "child": "l1"}, {"name": "j2", "parent": "l1", "child": "l2"},
        {"name": "box_free", "kind": "floating", "parent": "base", "child": "box", "xyz": "1 0 0"}])
    code, err, metrics = _track(tmp_path, capsys, "urdf", path, "--plant", plant)
    assert code == 0, err
    assert "joint 'base_free' is floating (a free base): the robot runs with link 'trunk' fixed" in err
    assert "link 'box' hangs from the floating joint 'box_free'" in err
    assert metrics["joints"] == ["j1", "j2"]
    code, err, metrics = _track(tmp_path, capsys, "urdf", path, "--plant", plant, "--root", "l1", out="rooted")
    assert code == 0 and metrics["joints"] == ["j2"], err


def test_a_legged_robots_urdf_says_its_root_is_held(tmp_path, capsys):
    path = _urdf(tmp_path, "legged", [("trunk", 5), ("leg1", 1), ("leg2", 1)], [
        {"name": "trunk_joint", "kind": "fixed", "parent": "base", "child": "trunk"},
        {"name": "hip1", "parent": "trunk", "child": "leg1"}, {"name": "hip2", "parent": "trunk", "child": "leg2"}])
    code, err, _ = _track(tmp_path, capsys, "urdf", path)
    assert code == 0, err
    assert "the robot is fixed to the world at its root link 'base', which carries 2 moving branches" in err


def test_a_named_robot_with_a_floating_base_names_the_urdf_that_runs_it(tmp_path, capsys):
    code = main(["track", "--robot", "b1", *SHORT, "--out", str(tmp_path / "named")])
    err = capsys.readouterr().err
    assert code == 2 and 'robot "b1" has a floating base' in err, err
    path = err.split("--urdf ", 1)[1].split(" runs it", 1)[0]
    code, err, metrics = _track(tmp_path, capsys, "urdf", path)
    assert code == 0, err
    assert len(metrics["joints"]) == 12


@pytest.mark.parametrize("kind", ["urdf", "mjcf"])
def test_lock_accepts_only_the_descriptions_joints_never_universe(tmp_path, capsys, kind):
    path = _urdf(tmp_path, "arm", [("l1", 1), ("l2", 1)], ARM_JOINTS) if kind == "urdf" else _mjcf(tmp_path)
    for name in ("universe", "nosuch", "l1"):
        code, err, _ = _track(tmp_path, capsys, kind, path, "--lock", name, out=name)
        assert code == 2 and f"locked joint(s) ['{name}'] not in the model" in err and path.name in err


# -- refused before the kernels compile ------------------------------------------------------------

@pytest.mark.parametrize("case", ["missing", "massless"])
def test_a_refused_description_is_refused_before_the_kernels_compile(tmp_path, case):
    """With an empty kernel cache (a fresh install), the command exits 2 naming the file without compiling."""
    path = tmp_path / "missing.urdf"
    if case == "massless":
        path = _urdf(tmp_path, "massless", [("l1", None), ("l2", None)], ARM_JOINTS)
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "framework", "track", "--urdf", str(path), "--out",
                             str(tmp_path / "out")], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    elapsed = time.monotonic() - start
    assert result.returncode == 2, result.stderr
    assert path.name in result.stderr and "compiling the simulation kernels" not in result.stderr
    assert elapsed < 30, elapsed  # the compiling alone takes 10–30 s (70 s in a loaded test run)
