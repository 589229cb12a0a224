"""Joint springs and ``ref`` offsets, as an MJCF states them: in the controller's kernel, in both plants, once.

The spring k (q − q_s) is a joint torque RNEA leaves out: the controller adds it at the measured position, the
observer's ABA is given τ without it, the framework's plant applies it as a term of its disturbance, and MuJoCo's
plant of the file applies that term in place of the file's own spring. Checked against closed forms: the kernels
against the law, a free oscillation on both plants against θ(t) = q_s + (θ0 − q_s) cos(ω t), ω = √(k / I).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from framework.controllers.computed_torque import ComputedTorqueController
from framework.kernels import controllers
from framework.layout import KF, PF, SF
from framework.model import RobotModel
from framework.uncertainty import JointSpring, Uncertainty, ViscousCoulombFriction

from .utils import state_for

mujoco = pytest.importorskip("mujoco")

#: One body spinning about the vertical axis (no gravity torque) on a spring, with a ref offset and armature.
SPINNER = """<mujoco model="spring_spinner"><compiler angle="radian"/><worldbody>
  <body name="wheel" pos="0 0 0.1"><joint name="spin" type="hinge" axis="0 0 1" ref="0.3" stiffness="2"
      springref="0.5" armature="0.1" range="-3 3"/>
    <geom type="box" pos="0.1 0 0" size="0.1 0.02 0.02" mass="1"/></body></worldbody></mujoco>"""

#: Two hinges and a slide with springs about their springrefs and ref offsets, in gravity.
ARM = """<mujoco model="spring_arm"><compiler angle="radian"/><worldbody>
  <body name="b1" pos="0 0 0.1"><joint name="j1" axis="0 1 0" stiffness="20" springref="0.3" ref="0.2"
      range="-2 2" damping="0.5"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
    <body name="b2" pos="0.3 0 0" quat="0.9 0.1 0.3 0"><joint name="j2" axis="1 1 0" ref="-0.4" range="-2 2"
        stiffness="5" pos="0.02 0 0"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      <body name="b3" pos="0.3 0 0"><joint name="j3" type="slide" axis="1 0 0" ref="0.05" range="-0.1 0.2"
          stiffness="100" springref="0.02"/><geom type="box" size="0.03 0.03 0.03" mass="0.5"/></body>
    </body></body></worldbody></mujoco>"""


@pytest.fixture()
def arm(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(ARM)
    return path, RobotModel.from_mjcf(path)


def test_the_model_knows_each_joints_spring_in_mujocos_units(arm):
    """Stiffness and springref as MuJoCo compiled them (springref in qpos units), none where the file has none."""
    path, robot = arm
    m = mujoco.MjModel.from_xml_path(str(path))
    for joint, k, rest in zip(robot.dof_names, robot.spring_stiffness, robot.spring_reference, strict=True):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
        assert k == m.jnt_stiffness[j] and rest == m.qpos_spring[m.jnt_qposadr[j]]
    q = robot.random_configuration(np.random.default_rng(1))
    np.testing.assert_allclose(robot.spring_torques(q[None])[0], robot.spring_stiffness * (q - robot.spring_reference),
                               rtol=1e-15)


def test_pinocchio_and_mujoco_agree_on_a_file_with_springs_and_ref_offsets(arm):
    """M(q), the bias forces and gravity of the controller's model equal MuJoCo's own compilation of the file,
    read by joint name at MuJoCo's qpos = the model's q, at seeded states (1e-10, relative)."""
    path, robot = arm
    m = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) for name in robot.dof_names]
    qpos, dofs = [m.jnt_qposadr[j] for j in ids], [m.jnt_dofadr[j] for j in ids]
    mass = np.zeros((m.nv, m.nv))
    for _ in range(5):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
        data.qpos[qpos], data.qvel[dofs] = q, v
        mujoco.mj_forward(m, data)
        mujoco.mj_fullM(m, data, mass)
        theirs = mass[np.ix_(dofs, dofs)]
        assert np.max(np.abs(theirs - robot.mass_matrix(q))) <= 1e-10 * np.max(np.abs(theirs))
        bias = data.qfrc_bias[dofs]
        assert np.max(np.abs(bias - robot.nonlinear_effects(q, v))) <= 1e-10 * (1 + np.max(np.abs(bias)))
        data.qvel[:] = 0.0
        mujoco.mj_forward(m, data)
        assert np.max(np.abs(data.qfrc_bias[dofs] - robot.gravity(q))) <= 1e-10 * (1 + np.max(np.abs(bias)))
        frames = robot.model.createData()
        pin.framesForwardKinematics(robot.model, frames, q)
        for body in ("b1", "b2", "b3"):  # the bodies where both put them: the ref offsets are MuJoCo's
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
            frame = robot.model.getFrameId(body, pin.FrameType.BODY)
            np.testing.assert_allclose(frames.oMf[frame].translation, data.xpos[b], atol=1e-12)
            np.testing.assert_allclose(frames.oMf[frame].rotation, data.xmat[b].reshape(3, 3), atol=1e-12)


def test_the_controller_adds_the_spring_at_the_measured_position_and_the_observer_sees_without_it(arm):
    """front and torque: τ = RNEA + c + k (y − q_s), TAU_NET = RNEA (the observer's ABA), whatever the velocity
    estimate; the parameters are the model's, written by the controller's write."""
    _, robot = arm
    state = state_for(robot)
    params = state.params
    ComputedTorqueController(robot, kp=225.0, kd=30.0).write(params, 0, 1e-3)
    C, T = state.C, state.T
    np.testing.assert_array_equal(params.T[PF.STIFFNESS, 0], robot.spring_stiffness)
    np.testing.assert_array_equal(params.T[PF.REST_POSITION, 0], robot.spring_reference)
    assert params.I[KF.JOINT_FRICTION, 0] == 1
    params.T[PF.DAMPING, 0], params.T[PF.FRICTION, 0] = 0.0, 0.0  # the spring alone
    params.T[PF.LIMIT, 0] = 1e9
    rng = np.random.default_rng(8)
    y, qd, vd, ad = rng.normal(size=(4, 3))
    C[SF.Y, 0] = y
    R = np.array([[qd, vd, ad]])
    dummy = np.zeros((1, 1, 1))
    rnea = np.array([1.5, -0.7, 0.2])
    taus = []
    for estimate in ([0.1, 0.2, 0.0], [-30.0, 12.0, 5.0]):
        T[SF.X2, 0] = estimate
        controllers.front(*state.arrays, R, 0, np.zeros((1, 1), np.int64), np.zeros((1, 1, 1, 1)), dummy, dummy)
        controllers.torque(*state.arrays, rnea)
        taus.append(T[SF.TAU, 0].copy())
        spring = robot.spring_stiffness * (y - robot.spring_reference)
        np.testing.assert_allclose(T[SF.TAU, 0], rnea + spring, rtol=1e-14)
        np.testing.assert_allclose(T[SF.TAU_NET, 0], rnea, rtol=0, atol=1e-15 * np.max(np.abs(rnea + spring)))
    assert np.array_equal(taus[0], taus[1])


def test_the_plants_spring_term_equals_its_formula():
    rng = np.random.default_rng(3)
    k, rest = np.array([20.0, 0.0, 100.0]), np.array([0.3, 0.0, 0.02])
    terms = Uncertainty([JointSpring(k, rest), ViscousCoulombFriction([0.4, 0.0, 0.1], [0.0, 0.0, 0.0], 0.01)], 3)
    t, q, v = rng.uniform(0, 10, 40), rng.uniform(-2, 2, (40, 3)), rng.uniform(-3, 3, (40, 3))
    expected = k * (q - rest) + np.array([0.4, 0.0, 0.1]) * v
    np.testing.assert_allclose(terms.torque(t, q, v), expected, rtol=1e-13, atol=1e-13)


@pytest.fixture()
def spinner(tmp_path):
    path = tmp_path / "spinner.xml"
    path.write_text(SPINNER)
    return RobotModel.from_mjcf(path)


def _oscillation(plant, start: float, steps: int) -> np.ndarray:
    plant.reset(np.array([[start]]), np.zeros((1, 1)))
    positions = []
    for _ in range(steps):
        plant.step(np.zeros((1, 1)))
        positions.append(plant.positions()[0, 0])
    return np.array(positions)


def test_both_plants_oscillate_on_the_spring_once_at_its_closed_form(spinner):
    """No torque, released at rest from θ0: θ(t) = q_s + (θ0 − q_s) cos(ω t), ω = √(k / I) with I the joint's
    inertia and armature (M(q)). Counted twice (the file's spring and the framework's term), ω would be √2 times
    that: the MuJoCo plant's error would be of the order of the amplitude, not of its step."""
    from framework.plants import MujocoPlant, RigidBodyPlant

    k, rest = spinner.spring_stiffness[0], spinner.spring_reference[0]
    assert (k, rest) == (2.0, 0.5)
    inertia = spinner.mass_matrix(spinner.neutral())[0, 0]
    omega, start = np.sqrt(k / inertia), -0.4
    times = 1e-3 * np.arange(1, 3001)
    exact = rest + (start - rest) * np.cos(omega * times)
    springs = [Uncertainty([JointSpring(spinner.spring_stiffness, spinner.spring_reference)], 1)]
    ours = RigidBodyPlant([spinner], springs, control_period=1e-3, plant_step=1e-4)
    np.testing.assert_allclose(_oscillation(ours, start, 3000), exact, rtol=0, atol=1e-9)  # RK4 at 0.1 ms
    theirs = MujocoPlant.from_robot([spinner], spinner, control_period=1e-3, timestep=1e-4, uncertainties=springs)
    assert theirs.mj_models[0].jnt_stiffness[0] == 0.0  # the file's own spring left to the framework's term
    # MuJoCo holds the term over each of its steps (0.1 ms): 1.9e-4 rad off at most over these 3 s (counted twice,
    # the spring would put it 1.76 rad off; left out, 1.8 rad).
    np.testing.assert_allclose(_oscillation(theirs, start, 3000), exact, rtol=0, atol=5e-4)


def test_mujocos_joint_value_is_the_controllers_coordinate(spinner):
    """A joint with ref ≠ 0: the MuJoCo plant's qpos is the controller's q (not q − ref), and the body is where
    Pinocchio puts it."""
    from framework.plants import MujocoPlant

    plant = MujocoPlant.from_robot([spinner], spinner, control_period=1e-3, timestep=1e-4)
    for angle in (-1.0, 0.0, 0.3, 2.0):
        plant.reset(np.array([[angle]]), np.zeros((1, 1)))
        data, m = plant.datas[0], plant.mj_models[0]
        assert data.qpos[0] == angle and plant.positions()[0, 0] == angle
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wheel")
        frame = spinner.model.getFrameId("wheel", pin.FrameType.BODY)
        frames = spinner.model.createData()
        pin.framesForwardKinematics(spinner.model, frames, np.array([angle]))
        np.testing.assert_allclose(frames.oMf[frame].rotation, data.xmat[b].reshape(3, 3), atol=1e-12)
