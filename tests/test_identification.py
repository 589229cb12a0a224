"""Identification: the regressor against RNEA, the least squares, the consistency projection, the readers, the
overlay and the command end to end."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from framework.config import load_config
from framework.exceptions import ConfigError, InputError
from framework.identification import (
    FitSettings,
    FourierExcitation,
    Motion,
    Regressor,
    design,
    fit,
    is_consistent,
    parameters_of_pseudo_inertia,
    project,
    pseudo_inertia,
    read_csv,
    read_motion,
    read_npz,
    write_reference,
)
from framework.identification.excitation import POSITION_FRACTION, TORQUE_FRACTION, VELOCITY_FRACTION, at_rest
from framework.identification.least_squares import running_minimum, solve
from framework.identification.motion import from_log, write_csv
from framework.identification.overlay import apply_overlay, overlay_text, read_overlay
from framework.identification.smoothing import smooth
from framework.log import SimulationLog
from framework.model import RobotModel
from framework.robots import load_example_robot
from framework.scenario import Scenario
from framework.trajectories import read_csv_trajectory

from .conftest import PAPER_URDF
from .utils import with_drives

#: Two arms on one torso: a branched tree (no one last link).
BRANCHED = """<?xml version="1.0"?>
<robot name="branched">
  <link name="torso"/>
  <joint name="left" type="revolute"><parent link="torso"/><child link="l"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <link name="l"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="right" type="revolute"><parent link="torso"/><child link="r"/><axis xyz="1 0 0"/>
    <origin xyz="0 0.3 0"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <link name="r"><inertial><origin xyz="0 0.1 0"/><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>
"""


def random_body(rng: np.random.Generator) -> np.ndarray:
    """A rigid body's ten parameters: positive second moments of its mass along random principal axes (so the
    triangle inequality holds), a random mass and centre of mass."""
    spread = rng.uniform(1e-3, 0.1, 3)
    axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    inertia = axes @ np.diag(np.sum(spread) - spread) @ axes.T
    return pin.Inertia(rng.uniform(0.1, 5.0), rng.normal(scale=0.1, size=3), inertia).toDynamicParameters()


@pytest.fixture(scope="module")
def ur5() -> RobotModel:
    return load_example_robot("ur5", (), False)


@pytest.fixture(scope="module")
def paper() -> RobotModel:
    return RobotModel.from_urdf(PAPER_URDF)


# -- the regressor ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["ur5", "double_pendulum_continuous", "branched"])
def test_the_regressor_times_the_parameters_is_rnea_with_the_drive_terms(name, tmp_path):
    """τ_known + Y θ = RNEA (armature included) + b q̇ + F tanh(q̇ / ε), to rounding, at seeded states: a
    serial arm, continuous joints, and a branched tree (drive columns only)."""
    if name == "branched":
        path = tmp_path / "branched.urdf"
        path.write_text(BRANCHED)
        robot = RobotModel.from_urdf(path)
    else:
        robot = load_example_robot(name, (), False)
    rng = np.random.default_rng(1)
    model = with_drives(robot, rng)
    regressor = Regressor(model)
    assert regressor.payload == robot.is_serial_chain
    theta = regressor.parameters()
    data = model.model.createData()
    for _ in range(5):
        q = model.random_configuration(rng)
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        expected = (pin.rnea(model.model, data, q, v, a) + model.model.damping * v
                    + model.model.friction * np.tanh(v / regressor.friction_smoothing))
        got = regressor.known_torque(q, v, a) + regressor.matrix(q, v, a) @ theta
        assert np.max(np.abs(got - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


def test_the_payload_columns_are_the_last_bodys_columns_of_pinocchios_regressor(ur5):
    """The ten payload columns equal the last body's block of computeJointTorqueRegressor, and the sign columns
    are sign(q̇) with ε = 0."""
    rng = np.random.default_rng(2)
    regressor = Regressor(ur5, friction_smoothing=0.0)
    q, v, a = ur5.random_configuration(rng), rng.normal(size=ur5.nv), rng.normal(size=ur5.nv)
    full = pin.computeJointTorqueRegressor(ur5.model, ur5.model.createData(), q, v, a)
    Y = regressor.matrix(q, v, a)
    assert np.array_equal(Y[:, :10], full[:, -10:])
    assert np.array_equal(Y[:, 10 + 2 * ur5.nv:], np.diag(np.sign(v)))


def test_pseudo_inertia_round_trips_and_is_positive_semidefinite_for_real_bodies():
    """J(π) and π(J) are inverse; a point mass has a rank-one J, a rigid body's J is positive definite, and a body
    breaking the triangle inequality has an eigenvalue below 0."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        pi = random_body(rng)
        assert np.allclose(parameters_of_pseudo_inertia(pseudo_inertia(pi)), pi, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(pseudo_inertia(pi))[0] > 0
    point = pin.Inertia(2.0, rng.normal(size=3), np.zeros((3, 3))).toDynamicParameters()
    eig = np.linalg.eigvalsh(pseudo_inertia(point))
    assert abs(eig[0]) < 1e-12 and np.sum(eig > 1e-9) == 1
    broken = pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, 0.3])).toDynamicParameters()  # 0.1 + 0.1 < 0.3
    assert np.linalg.eigvalsh(pseudo_inertia(broken))[0] < 0


# -- the physical-consistency projection ------------------------------------------------------------------------

def test_the_projection_keeps_a_consistent_estimate(ur5):
    """A consistent θ̂ comes back unchanged (to the solver's tolerance in the metric)."""
    rng = np.random.default_rng(4)
    regressor = Regressor(with_drives(ur5, rng))
    theta = regressor.parameters()
    A = rng.normal(size=(60, theta.size))
    H = A.T @ A
    x = project(theta, H, regressor.layout, tolerance=1e-12)
    assert 0.5 * (x - theta) @ H @ (x - theta) <= 1e-11 * np.trace(H) / len(H)
    assert is_consistent(x, regressor.layout)


def test_the_projection_of_drive_terms_alone_is_the_clipped_estimate():
    """With a diagonal metric and no payload, the nearest θ ≥ 0 is max(θ̂, 0) (closed form)."""
    from framework.identification.regressor import layout_of

    layout = layout_of(("a", "b", "c"), payload=False)
    rng = np.random.default_rng(5)
    theta = rng.normal(size=layout.size)
    weights = rng.uniform(0.5, 2.0, layout.size)
    x = project(theta, np.diag(weights), layout, tolerance=1e-12)
    assert np.max(np.abs(x - np.maximum(theta, 0.0))) < 1e-5


def test_the_projection_of_an_inconsistent_estimate_is_consistent_and_optimal(ur5):
    """An estimate with a negative mass and negative drive terms is moved to a consistent θ* that no consistent
    point beats: ⟨H (θ* − θ̂), y − θ*⟩ ≥ 0 for every consistent y (the convex problem's optimality condition),
    checked on 200 seeded consistent points."""
    rng = np.random.default_rng(6)
    regressor = Regressor(with_drives(ur5, rng))
    layout = regressor.layout
    theta = regressor.parameters()
    bad = theta.copy()
    bad[0] = -0.5  # a negative mass
    bad[layout.armature.start] = -0.1
    bad[layout.friction.start + 1] = -0.3
    A = rng.normal(size=(80, theta.size))
    H = A.T @ A
    x = project(bad, H, layout, tolerance=1e-12)
    assert not is_consistent(bad, layout) and is_consistent(x, layout)
    gradient = H @ (x - bad)
    scale = float(np.abs(gradient) @ np.abs(x)) + 1e-12
    for _ in range(200):
        body = random_body(rng)
        y = np.concatenate([body, rng.uniform(0.0, 1.0, theta.size - 10)])
        assert gradient @ (y - x) >= -1e-6 * scale


# -- smoothing and least squares --------------------------------------------------------------------------------

def test_savitzky_golay_is_exact_on_polynomials_of_its_degree():
    """Value, first and second derivative of a quartic come through exactly (to rounding)."""
    t = np.linspace(0.0, 2.0, 401)
    step = t[1] - t[0]
    x = 1.0 - 2.0 * t + 0.5 * t**2 + 0.3 * t**3 - 0.2 * t**4
    dx = -2.0 + t + 0.9 * t**2 - 0.8 * t**3
    ddx = 1.0 + 1.8 * t - 2.4 * t**2
    half = 10
    value, velocity, acceleration = smooth(x, step, half)
    inner = slice(half, len(t) - half)
    assert np.max(np.abs(value[:, 0] - x[inner])) < 1e-10
    assert np.max(np.abs(velocity[:, 0] - dx[inner])) < 1e-8
    assert np.max(np.abs(acceleration[:, 0] - ddx[inner])) < 1e-6


def test_the_running_minimum_is_the_windows_minimum():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(300, 2))
    for half in (1, 4, 13, 64):
        padded = np.pad(x, ((half, half), (0, 0)), mode="edge")
        expected = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=0).min(axis=-1)
        assert np.array_equal(running_minimum(x, half), expected)


def test_least_squares_recover_known_parameters_from_a_noiseless_motion_exactly(ur5):
    """Exact states and torques of a known plant (another payload, armature, damping, friction) give back its θ
    to 1e-7 of each group's size: the base is the whole parameter vector on a 6-joint arm."""
    rng = np.random.default_rng(8)
    description = ur5
    plant = with_drives(ur5.with_payload(1.5, np.array([0.0, 0.05, 0.1])), rng)
    regressor = Regressor(description)
    excitation = design(description, period=4.0, harmonics=4, candidates=4, refinements=0).excitation
    times = np.arange(0.0, 4.0, 0.01)
    ref = excitation.sample(times)
    q = description.configurations(ref.position)
    truth = regressor.parameters(plant)
    tau = regressor.torque(q, ref.velocity, ref.acceleration, truth)
    result = solve(regressor, q, ref.velocity, ref.acceleration, tau, settings=FitSettings(rate=100.0, bootstrap=0))
    assert result.rank == regressor.layout.size
    layout = regressor.layout
    for group in (layout.payload, layout.armature, layout.damping, layout.friction):
        size = float(np.max(np.abs(truth[group])))
        assert np.max(np.abs(result.theta[group] - truth[group])) <= 1e-7 * size
    assert np.max(result.residual_rms) < 1e-8 * np.max(result.torque_rms)


def test_a_planar_arms_payload_keeps_the_description_where_no_motion_tells(paper):
    """On a planar arm only some of the payload's ten parameters reach the torques: the base is smaller than θ,
    the parameters outside it keep the description's values exactly, and the rest are recovered."""
    rng = np.random.default_rng(9)
    plant = with_drives(paper.with_payload(0.7, np.array([0.05, 0.02, 0.0])), rng)
    regressor = Regressor(paper)
    excitation = design(paper, period=4.0, harmonics=4, candidates=4, refinements=0).excitation
    times = np.arange(0.0, 4.0, 0.01)
    ref = excitation.sample(times)
    q = paper.configurations(ref.position)
    truth = regressor.parameters(plant)
    tau = regressor.torque(q, ref.velocity, ref.acceleration, truth)
    result = solve(regressor, q, ref.velocity, ref.acceleration, tau, settings=FitSettings(rate=100.0, bootstrap=0))
    assert result.rank < regressor.layout.size
    unseen = result.identifiable < 1e-9
    assert np.any(unseen)
    assert np.allclose(result.unconstrained[unseen], result.prior[unseen], rtol=0, atol=1e-12)
    assert np.max(result.residual_rms) < 1e-8 * np.max(result.torque_rms)
    assert abs(result.theta[0] - truth[0]) < 1e-7 * truth[0]  # the mass is in the base


# -- the excitation ---------------------------------------------------------------------------------------------

def test_the_excitation_starts_at_rest_within_the_limits_and_is_written_as_a_reference(ur5, tmp_path):
    """q̇(0) = q̈(0) = 0; the motion stays within the position, velocity and torque fractions of the limits; the
    CSV reads back as the framework's reference, equal to the series at its samples."""
    designed = design(ur5, period=5.0, harmonics=4, candidates=6, refinements=6)
    series = designed.excitation
    start = series.sample(np.array([0.0]))
    assert np.max(np.abs(start.velocity)) < 1e-12 and np.max(np.abs(start.acceleration)) < 1e-12
    assert np.all(designed.peak_position <= POSITION_FRACTION + 1e-9)
    assert np.all(designed.peak_velocity <= VELOCITY_FRACTION + 1e-9)
    stated = np.isfinite(designed.peak_torque)
    assert np.all(designed.peak_torque[stated] <= TORQUE_FRACTION * 1.02)  # evaluated on a coarser grid
    later = series.sample(np.array([1.3, 1.3 + series.period]))
    assert np.allclose(later.position[0], later.position[1], atol=1e-12)  # periodic
    path = tmp_path / "excitation.csv"
    write_reference(path, series, 5.0, ur5.dof_names)
    reference = read_csv_trajectory(path, ur5.dof_names)
    times = np.arange(0.0, 5.0, 0.005)
    assert np.max(np.abs(reference.sample(times).position - series.sample(times).position)) < 1e-12


def test_the_kept_excitation_is_the_best_conditioned_of_its_candidates(paper):
    """More candidates never give a worse condition number (the first ones are among them)."""
    few = design(paper, period=4.0, harmonics=4, candidates=2, refinements=0, seed=3)
    more = design(paper, period=4.0, harmonics=4, candidates=12, refinements=0, seed=3)
    assert more.condition_number <= few.condition_number


def test_at_rest_projects_onto_zero_start_velocity_and_acceleration():
    rng = np.random.default_rng(10)
    sine, cosine = at_rest(rng.normal(size=(3, 5)), rng.normal(size=(3, 5)))
    series = FourierExcitation(2.0, sine, cosine, np.zeros(3))
    start = series.sample(np.array([0.0]))
    assert np.max(np.abs(start.velocity)) < 1e-12 and np.max(np.abs(start.acceleration)) < 1e-12


# -- the readers ------------------------------------------------------------------------------------------------

def a_motion(model: RobotModel, samples: int = 50) -> Motion:
    t = np.arange(samples) * 1e-3
    position = np.column_stack([np.sin(t * (j + 1)) for j in range(model.nv)])
    torque = np.column_stack([np.cos(t * (j + 2)) for j in range(model.nv)])
    return Motion(t, position, torque, "test")


def test_a_csv_log_reads_back_what_was_written_and_jitter_is_evened_out(paper, tmp_path):
    motion = a_motion(paper)
    path = tmp_path / "arm.csv"
    write_csv(path, motion, paper.dof_names)
    read = read_csv(path, paper)
    assert np.array_equal(read.time, motion.time) and np.array_equal(read.position, motion.position)
    assert np.array_equal(read.torque, motion.torque)
    lines = path.read_text().splitlines()  # columns in another order, a comment line, jittered times
    header = lines[0].split(",")
    order = [0, 3, 4, 1, 2]
    rows = [[row.split(",")[i] for i in order] for row in lines[1:]]
    for k, row in enumerate(rows):
        row[0] = repr(float(motion.time[k]) + (2e-5 if k % 2 else 0.0))
    text = ",".join(header[i] for i in order) + "\n# a comment\n" + "\n".join(",".join(r) for r in rows) + "\n"
    path.write_text(text)
    even = read_csv(path, paper)
    steps = np.diff(even.time)
    assert np.ptp(steps) < 1e-12 and abs(steps[0] - 1e-3) < 2e-5 / len(steps) + 1e-12
    assert np.max(np.abs(even.position - motion.position[:len(even.time)])) < 1e-4


@pytest.mark.parametrize("edit, message", [
    (lambda lines: [lines[0].replace("torque:joint2", "torque:elbow")] + lines[1:], "unknown column 'torque:elbow'"),
    (lambda lines: [lines[0].replace(",torque:joint2", "")] + [r.rsplit(",", 1)[0] for r in lines[1:]],
     "no column 'torque:joint2'"),
    (lambda lines: [lines[0].replace("torque:joint2", "torque:joint1")] + lines[1:], "given twice"),
    (lambda lines: lines[:5] + ["0.004,x,1,2,3"] + lines[6:], "line 6: not a number"),
    (lambda lines: lines[:5] + ["0.001,1,1,2,3"] + lines[6:], "line 6: time must increase strictly"),
    (lambda lines: lines[:5] + lines[8:], "a gap"),
    (lambda lines: lines[:4], "identification needs at least"),
    (lambda lines: lines[:5] + ["0.004,1,1,2"] + lines[6:], "line 6: expected 5 values, got 4"),
    (lambda lines: lines[:5] + ["0.004,nan,1,2,3"] + lines[6:], "line 6: a position that is not a finite number"),
    (lambda lines: lines[:1], "a header and no samples"),
])
def test_a_bad_csv_log_is_refused_naming_the_file_and_what_is_wrong(paper, tmp_path, edit, message):
    path = tmp_path / "arm.csv"
    write_csv(path, a_motion(paper), paper.dof_names)
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    with pytest.raises(InputError) as error:
        read_csv(path, paper)
    assert str(path) in str(error.value) and message in str(error.value)


def a_log(model: RobotModel, samples: int = 50) -> SimulationLog:
    motion = a_motion(model, samples)
    q = model.configurations(motion.position)
    zeros = np.zeros_like(motion.position)
    return SimulationLog(motion.time, q, zeros, q, zeros, q, zeros, zeros, motion.torque, zeros,
                         joint_names=model.dof_names)


def test_a_runs_npz_reads_back_its_encoder_samples_and_torques(tmp_path):
    """A continuous joint's (cos θ, sin θ) comes back as its unwrapped angle."""
    robot = load_example_robot("double_pendulum_continuous", (), False)
    log = a_log(robot, 400)
    log.measured_position = robot.configurations(np.column_stack([np.linspace(0, 3 * np.pi, 400)] * 2))
    path = tmp_path / "run.npz"
    log.save_npz(path)
    motion = read_npz(path, robot)
    assert np.allclose(motion.position[:, 0], np.linspace(0, 3 * np.pi, 400), atol=1e-12)
    assert np.array_equal(motion.torque, log.torque)
    assert np.array_equal(read_motion(path, robot).position, motion.position)


@pytest.mark.parametrize("change, message", [
    ("names", "the run's joints ['a', 'b'] are not the robot's"),
    ("diverged", "the run diverged"),
    ("missing", "not a run's series: no ['torque']"),
    ("shape", "expected time (T,), measured_position (T, 2) and torque (T, 2)"),
    ("garbage", "not a readable .npz"),
])
def test_a_bad_npz_is_refused_by_name(paper, tmp_path, change, message):
    from framework.exceptions import SimulationDiverged

    log = a_log(paper)
    path = tmp_path / "run.npz"
    if change == "names":
        log.joint_names = ("a", "b")
    if change == "diverged":
        log.diverged = SimulationDiverged(0.01, "joint1", "velocity", 1e9)
    log.save_npz(path)
    if change in ("missing", "shape"):
        arrays = dict(np.load(path))
        if change == "missing":
            del arrays["torque"]
        else:
            arrays["torque"] = arrays["torque"][:, :1]
        np.savez(path, **arrays)
    if change == "garbage":
        path.write_bytes(b"not a zip file")
    with pytest.raises(InputError) as error:
        read_npz(path, paper)
    assert str(path) in str(error.value) and message in str(error.value)


def test_a_log_of_another_kind_or_missing_is_refused_by_name(paper, tmp_path):
    with pytest.raises(InputError, match="a log is a run's .npz or a .csv"):
        read_motion(tmp_path / "log.txt", paper)
    with pytest.raises(InputError, match="log file not found"):
        read_motion(tmp_path / "missing.csv", paper)


# -- the overlay ------------------------------------------------------------------------------------------------

def test_an_overlay_round_trips_into_the_controllers_model_only(ur5, tmp_path):
    """overlay_text → read_overlay → apply_overlay gives the model those parameters; a scenario with [robot]
    overlay has them in its nominal model and not in its plant."""
    rng = np.random.default_rng(11)
    regressor = Regressor(ur5)
    target = with_drives(ur5.with_payload(0.8, np.array([0.0, 0.0, 0.05])), rng)
    theta = regressor.parameters(target)
    path = tmp_path / "identified.toml"
    path.write_text(overlay_text(ur5, theta, regressor.layout, "a test"))
    applied = apply_overlay(ur5, read_overlay(path))
    assert np.allclose(regressor.parameters(applied), theta, rtol=1e-14, atol=1e-15)
    config_path = tmp_path / "arm.toml"
    config_path.write_text('[robot]\nexample_robot_data = "ur5"\noverlay = "identified.toml"\n'
                           '[uncertainty]\nmass_mismatch = 0.0\n')
    scenario = Scenario.from_config(load_config(config_path))
    assert np.allclose(regressor.parameters(scenario.nominal_model), theta, rtol=1e-14, atol=1e-15)
    assert np.array_equal(scenario.true_model.model.damping, ur5.model.damping)
    assert any("overlay" in note for note in scenario.notes())


def payload_table(joint="wrist_3_joint", mass="1.0", com="[0, 0, 0]", inertia="[0.1, 0.1, 0.1, 0, 0, 0]") -> str:
    return f'[payload]\njoint = "{joint}"\nmass = {mass}\ncenter_of_mass = {com}\ninertia = {inertia}\n'


@pytest.mark.parametrize("text, key", [
    (payload_table(inertia="[0.1, 0.1, 0.3, 0, 0, 0]"), "payload.inertia"),
    (payload_table(mass="-1.0"), "payload.mass"),
    (payload_table(joint="elbow_joint"), "payload.joint"),
    (payload_table(com="[0, 0]"), "payload.center_of_mass"),
    ('[drives]\njoints = ["shoulder_pan_joint"]\ndamping = [1.0]\n', "drives.joints"),
    ('[drives]\njoints = ["a", "a"]\ndamping = [1.0, 1.0]\n', "drives.joints"),
    ('[drives]\njoints = ["a"]\ndamping = [-1.0]\n', "drives.damping"),
    ('[drives]\njoints = ["a"]\nstiffness = [1.0]\n', "drives.stiffness"),
    ('[tool]\nmass = 1.0\n', "tool"),
])
def test_a_bad_overlay_is_refused_naming_the_file_and_the_key(ur5, tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        apply_overlay(ur5, read_overlay(path))
    assert error.value.key == key and str(path) in str(error.value)


# -- a simulated, noisy run, and the command end to end -----------------------------------------------------------

SMALL = f"""name = "small"
[robot]
urdf = "{PAPER_URDF}"
[simulation]
control_period = 1e-3
plant_step = 5e-4
seed = 2
[sensor]
counts_per_revolution = 65536
noise = 2.4e-5
[uncertainty]
payload_mass = 0.0
viscous_friction = 0.0
coulomb_friction = 0.0
load_disturbance = 0.0
mass_mismatch = 0.0
[perturbation]
tool_mass = 0.05
armature = 1.0
damping = 0.1
friction = 0.05
"""


def framework(*arguments, cwd=None):
    return subprocess.run([sys.executable, "-m", "framework", *arguments], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


@pytest.mark.slow  # several command runs: the full suite's
def test_identify_end_to_end_recovers_a_perturbed_plant_and_track_runs_with_it(tmp_path):
    """On a drawn plant (tool, armature, damping, friction) sampled at 1 kHz through a 2^16-count encoder with
    noise: the tool mass within 5 % and each armature within 10 % of the drawn values (the command's own report
    of the plant's values, checked here against the drawn plant itself); the overlay reads back, the run's .npz
    gives the same fit as the run, and track runs CTC with the overlay within 1.2 × CTC with the plant's model."""
    config = tmp_path / "small.toml"
    config.write_text(SMALL)
    out = tmp_path / "id"
    result = framework("identify", "--config", str(config), "--duration", "10", "--period", "5", "--candidates",
                       "6", "--bootstrap", "10", "--every-tick", "--out", str(out))
    assert result.returncode == 0, result.stderr
    report = json.loads((out / "identification.json").read_text())
    scenario = Scenario.from_config(load_config(config))
    drawn = scenario.perturbation
    assert report["payload"]["plant_added_mass"] == pytest.approx(drawn.tool_mass, rel=1e-12)
    assert abs(report["payload"]["added_mass"] - drawn.tool_mass) <= 0.05 * abs(drawn.tool_mass)
    armature = np.array(report["drives"]["armature"]["value"])
    assert np.allclose(report["drives"]["armature"]["plant"], scenario.true_model.model.armature, rtol=1e-12)
    assert np.all(np.abs(armature - drawn.armature) <= 0.10 * drawn.armature)
    assert all(np.isfinite(report["drives"]["armature"]["spread"]))
    overlay = read_overlay(out / "identified.toml")
    assert overlay.payload is not None and overlay.payload.mass == pytest.approx(report["payload"]["mass"])
    again = framework("identify", "--config", str(config), "--log", str(out / "excitation.npz"), "--bootstrap", "0",
                      "--out", str(tmp_path / "again"))
    assert again.returncode == 0, again.stderr
    second = json.loads((tmp_path / "again" / "identification.json").read_text())
    assert second["drives"]["armature"]["value"] == report["drives"]["armature"]["value"]
    rms = {}
    for name in ("identified", "plant"):
        run = framework("track", "--config", str(config), "--controller", "ctc", "--duration", "10", "--overlay",
                        str(out / f"{name}.toml"), "--no-series", "--out", str(tmp_path / name))
        assert run.returncode == 0, run.stderr
        rms[name] = np.array(json.loads((tmp_path / name / "metrics.json").read_text())["tracking"]["ctc"]["rms"])
    assert np.all(rms["identified"] <= 1.2 * rms["plant"])


def test_identify_with_every_link_reports_the_plants_value_of_every_estimate(tmp_path):
    """identify with every link unknown (``--all-links``) on the framework's plant: the report gives the plant's
    value beside each of the 2 × 10 link parameters and 6 drive terms, the plant's own (its true model's inertias
    and armature, the drawn damping and friction), and the overlay reads back with every link."""
    from framework.identification.least_squares import FitSettings
    from framework.studies.identify import ExcitationSettings, identify

    config = tmp_path / "small.toml"
    config.write_text(SMALL)
    report = identify(load_config(config), tmp_path / "id", settings=FitSettings(bootstrap=0, links=True),
                      excitation=ExcitationSettings(duration=4.0, period=2.0, candidates=2, refinements=0),
                      show_progress=False)
    scenario = Scenario.from_config(load_config(config))
    true = scenario.true_model.model
    names = list(report["estimates"])
    assert len(names) == 2 * 10 + 3 * 2
    expected = np.concatenate([true.inertias[j].toDynamicParameters() for j in (1, 2)])
    found = np.array([report["estimates"][name]["plant"] for name in names[:20]])
    np.testing.assert_allclose(found, expected, rtol=1e-12, atol=1e-15)
    assert report["drives"]["armature"]["plant"] == pytest.approx(true.armature.tolist(), rel=1e-12)
    assert len(read_overlay(tmp_path / "id" / "identified.toml").links) >= 1


def test_identify_prints_a_link_mass_only_where_the_data_set_it_alone(tmp_path, capsys):
    """identify --all-links on a log: the links table prints a mass where the report's identifiable share is above
    IDENTIFIED_ALONE, "(combination)" elsewhere, with a note saying what that means."""
    from framework.cli import main
    from framework.identification.least_squares import IDENTIFIED_ALONE
    from framework.studies.identify import ExcitationSettings, identify

    config = tmp_path / "small.toml"
    config.write_text(SMALL)
    identify(load_config(config), tmp_path / "run", excitation=ExcitationSettings(duration=4.0, period=2.0,
                                                                                 candidates=2, refinements=0),
             show_progress=False)
    capsys.readouterr()
    assert main(["identify", "--config", str(config), "--log", str(tmp_path / "run" / "excitation.npz"),
                 "--all-links", "--bootstrap", "0", "--out", str(tmp_path / "id")]) == 0
    printed = capsys.readouterr()
    report = json.loads((tmp_path / "id" / "identification.json").read_text())
    (line,) = [x for x in printed.out.splitlines() if x.startswith("identified mass")]
    cells = line.split()[3:]
    alone = [report["estimates"][f"link.{joint}.m"]["identifiable"] > IDENTIFIED_ALONE for joint in report["links"]]
    assert len(cells) == len(alone) >= 1
    for cell, joint, known in zip(cells, report["links"], alone):
        assert (cell == "(combination)") != known
        if known:
            assert float(cell) == pytest.approx(report["links"][joint]["mass"], rel=1e-3)
    assert ("(combination) enters the torques only in base combinations" in printed.err) == (not all(alone))


@pytest.mark.slow  # a 20 s excitation of a 6-joint arm
def test_an_excitation_that_leaves_a_joint_still_is_refused_naming_it_and_what_moves_it(tmp_path):
    """kinova's robustness draw 1 (quantised, 1 kHz), whose drawn joint 4 has a rotor inertia and a dry friction
    that CTC with the description's model never overcomes: identify refuses the run naming that joint and, the
    motion being its own excitation run, says which controller did not move it and that the proposed controller
    adapts the armature and friction on line; StillJoints carries the joint."""
    from framework.exceptions import StillJoints
    from framework.identification.least_squares import FitSettings
    from framework.studies.identify import identify
    from framework.studies.robustness import Settings, study_of

    config = study_of("kinova", "quantised-1k", Settings(("kinova",), 2, ("quantised-1k",), 5.0)).config(1)
    with pytest.raises(StillJoints) as refused:  # every link unknown, as robustness --identified fits it
        identify(config, tmp_path / "id", settings=FitSettings(bootstrap=0, links=True), show_progress=False)
    assert refused.value.joints == ("j2s6s200_joint_4",)
    message = str(refused.value)
    assert "['j2s6s200_joint_4'] never move" in message and "the ctc controller did not move them" in message
    assert "--controller proposed" in message


@pytest.mark.slow  # several command runs: the full suite's
def test_identify_refuses_a_bad_log_by_name_and_writes_an_excitation_alone(tmp_path):
    config = tmp_path / "small.toml"
    config.write_text(SMALL)
    bad = tmp_path / "arm.csv"
    bad.write_text("time,position:joint1\n0,0\n")
    result = framework("identify", "--config", str(config), "--log", str(bad), "--out", str(tmp_path / "x"))
    assert result.returncode == 2 and str(bad) in result.stderr and "Traceback" not in result.stderr
    only = framework("identify", "--config", str(config), "--excitation-only", "--duration", "4", "--period", "2",
                     "--candidates", "2", "--out", str(tmp_path / "design"))
    assert only.returncode == 0, only.stderr
    assert read_csv_trajectory(tmp_path / "design" / "excitation.csv", ("joint1", "joint2")).times[-1] == \
        pytest.approx(4.0)


def test_the_fit_of_a_simulated_run_matches_its_noiseless_twin(tmp_path):
    """The same plant and excitation with and without the encoder's quantisation and noise: the noisy fit's
    armature within 5 % of the noiseless one's (what the sensing costs at 1 kHz and 2^16 counts)."""
    from framework.studies.identify import ExcitationSettings, excite

    config = tmp_path / "small.toml"
    config.write_text(SMALL)
    noisy = load_config(config)
    ideal = dataclasses.replace(noisy, sensor=dataclasses.replace(noisy.sensor, counts_per_revolution=None,
                                                                  noise=0.0))
    description = RobotModel.from_urdf(PAPER_URDF)
    series = design(description, period=4.0, harmonics=4, candidates=4, refinements=0).excitation
    reference = tmp_path / "excitation.csv"
    write_reference(reference, series, 8.0, description.dof_names)
    armature = []
    for config_ in (ideal, noisy):
        (log,) = excite([Scenario.from_config(config_)], reference, ExcitationSettings(duration=8.0))
        result = fit(description, from_log(log, description), FitSettings(bootstrap=0))
        armature.append(result.theta[result.regressor.layout.armature])
    assert np.all(np.abs(armature[1] - armature[0]) <= 0.05 * armature[0])


# -- every link: the robot's base parameters ---------------------------------------------------------------------

def test_with_every_link_the_regressor_is_pinocchios_whole_regressor_and_rnea(ur5):
    """links=True: Y's body columns are all of computeJointTorqueRegressor's (the payload's last), τ_known is 0
    but for nothing, and Y θ = RNEA + the drive terms at seeded states."""
    rng = np.random.default_rng(12)
    model = with_drives(ur5, rng)
    regressor = Regressor(model, links=True)
    assert regressor.layout.size == 10 * ur5.nv + 3 * ur5.nv
    theta = regressor.parameters()
    data = model.model.createData()
    for _ in range(3):
        q, v, a = model.random_configuration(rng), rng.normal(size=model.nv), rng.normal(size=model.nv)
        full = pin.computeJointTorqueRegressor(model.model, data, q, v, a)
        assert np.array_equal(regressor.payload_columns(q, v, a), full)
        expected = (pin.rnea(model.model, data, q, v, a) + model.model.damping * v
                    + model.model.friction * np.tanh(v / regressor.friction_smoothing))
        got = regressor.known_torque(q, v, a) + regressor.matrix(q, v, a) @ theta
        assert np.max(np.abs(got - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


def test_with_every_link_least_squares_reproduce_the_plants_torques_and_the_overlay_carries_them(ur5, tmp_path):
    """A plant whose every link differs from the description: a noiseless motion's fit reproduces its torques
    exactly (the base parameters are recovered, whatever part of θ the data leave to the description), every body
    stays physically consistent, and the overlay with its [links] gives a model with those torques."""
    rng = np.random.default_rng(13)
    plant_model = ur5.with_scaled_inertias(rng.uniform(0.8, 1.2, ur5.nv))
    plant = with_drives(plant_model.with_payload(1.0, np.array([0.0, 0.0, 0.05])), rng)
    regressor = Regressor(ur5, links=True)
    excitation = design(ur5, period=4.0, harmonics=4, candidates=4, refinements=0, links=True).excitation
    ref = excitation.sample(np.arange(0.0, 4.0, 0.01))
    q = ur5.configurations(ref.position)
    tau = regressor.torque(q, ref.velocity, ref.acceleration, regressor.parameters(plant))
    result = solve(regressor, q, ref.velocity, ref.acceleration, tau, settings=FitSettings(rate=100.0, bootstrap=0))
    assert result.rank < regressor.layout.size  # a 6-joint arm's links are not all identifiable one by one
    assert np.max(result.residual_rms) < 1e-6 * np.max(result.torque_rms)
    assert is_consistent(result.theta, regressor.layout)
    path = tmp_path / "identified.toml"
    path.write_text(overlay_text(ur5, result.theta, regressor.layout))
    overlay = read_overlay(path)
    assert len(overlay.links) == ur5.nv - 1
    applied = apply_overlay(ur5, overlay)
    again = Regressor(applied, links=True)
    assert np.max(np.abs(again.torque(q, ref.velocity, ref.acceleration, again.parameters()) - tau)) < \
        1e-6 * np.max(np.abs(tau))


def test_robustness_runs_its_drawn_plants_against_their_identified_models(tmp_path):
    """--identified: each draw's overlay is written and read by both controllers' runs, and the report sums up the
    fits."""
    from framework.studies.robustness import Settings, overlay_path, robustness

    settings = Settings(("double_pendulum",), 1, ("quantised-1k",), 0.5, identified=True)
    result = robustness(settings, tmp_path, show_progress=False)
    overlay = overlay_path(tmp_path, "double_pendulum", 0)
    assert overlay.is_file() and read_overlay(overlay).links
    assert result["overall"]["draws"] == 1
    assert result["identification"]["double_pendulum"]["draws"] == 1
    base = (tmp_path / "double_pendulum" / "quantised-1k" / "plant0" / "base.toml").read_text()
    assert str(overlay) in base
    worst = (tmp_path / result["worst"][0]["config"]).read_text()
    assert str(overlay) in worst


def test_a_draw_the_fit_cannot_identify_is_reported_and_runs_with_the_description(tmp_path, monkeypatch):
    """--identified, two draws, the second's fit refused (as a motion that leaves a base parameter unexcited makes
    it): the benchmark ends, that draw's report says why, its runs use the description's model (no overlay in its
    study), the first draw's use its overlay, and robustness.json lists the second under not_identified."""
    from framework.identification import least_squares
    from framework.studies.robustness import Settings, overlay_path, robustness

    real, calls = least_squares.fit, []

    def fit_refusing_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise InputError("draw 1's excitation run: the motion does not excite the base parameters")
        return real(*args, **kwargs)

    monkeypatch.setattr(least_squares, "fit", fit_refusing_the_second)
    settings = Settings(("double_pendulum",), 2, ("quantised-1k",), 0.5, identified=True)
    result = robustness(settings, tmp_path, show_progress=False)
    assert result["overall"]["draws"] == 2
    found = result["identification"]["double_pendulum"]
    assert found["draws"] == 1
    assert found["not_identified"] == [{"draw": 1, "reason": "draw 1's excitation run: the motion does not excite "
                                                               "the base parameters"}]
    assert overlay_path(tmp_path, "double_pendulum", 0).is_file()
    assert not overlay_path(tmp_path, "double_pendulum", 1).is_file()
    first, second = ((tmp_path / "double_pendulum" / "quantised-1k" / f"plant{i}" / "base.toml").read_text()
                     for i in (0, 1))
    assert str(overlay_path(tmp_path, "double_pendulum", 0)) in first and "overlay" not in second


def test_a_draw_whose_ctc_excitation_leaves_a_joint_still_is_excited_again_under_the_proposed_controller(
        tmp_path, monkeypatch):
    """--identified, two draws, the fit of draw 1's CTC excitation refused as StillJoints: that draw alone is excited
    again under the proposed controller, whose run is fitted and written as its overlay (nothing under
    not_identified)."""
    from framework.exceptions import StillJoints
    from framework.identification import least_squares
    from framework.studies import identify as identify_module
    from framework.studies.robustness import Settings, overlay_path, robustness

    real_fit, real_excite, calls, excited = least_squares.fit, identify_module.excite, [], []

    def fit_refusing_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise StillJoints("draw 1's excitation run: joint(s) ['joint2'] never move", ("joint2",))
        return real_fit(*args, **kwargs)

    def recorded_excite(scenarios, reference, excitation, controller="ctc", *args, **kwargs):
        excited.append((controller, len(scenarios)))
        return real_excite(scenarios, reference, excitation, controller, *args, **kwargs)

    monkeypatch.setattr(least_squares, "fit", fit_refusing_the_second)
    monkeypatch.setattr(identify_module, "excite", recorded_excite)
    result = robustness(Settings(("double_pendulum",), 2, ("quantised-1k",), 0.5, identified=True), tmp_path,
                        show_progress=False)
    assert excited == [("ctc", 2), ("proposed", 1)] and len(calls) == 3
    assert result["identification"]["double_pendulum"]["not_identified"] == []
    assert result["identification"]["double_pendulum"]["draws"] == 2
    assert overlay_path(tmp_path, "double_pendulum", 1).is_file()


def test_the_identification_summary_of_a_robot_without_a_payload_counts_its_armatures(tmp_path):
    """A draw's report without payload parameters (a branched tree identifies none): the summary counts its
    armatures the data set alone and leaves the tool mass out, instead of failing on the missing payload.m."""
    from framework.studies.robustness import Settings, _identification_summary, overlay_path

    settings = Settings(("baxter",), 1, ("quantised-1k",), 0.5, identified=True)
    path = overlay_path(tmp_path, "baxter", 0).with_suffix(".json")
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({
        "joints": ["a", "b"], "residual_rms": [0.1, 0.2], "torque_rms": [1.0, 2.0], "condition_number": 30.0,
        "estimates": {"armature.a": {"identifiable": 1.0}, "armature.b": {"identifiable": 0.5}},
        "plant_errors": {"added_mass_relative": None, "armature_relative": [0.02, 0.03]}}))
    found = _identification_summary(settings, tmp_path)["baxter"]
    assert found["draws"] == 1 and found["tool_mass_identified_alone"] == 0
    assert found["armatures_identified_alone"] == 1 and found["armature_error_median"] == pytest.approx(0.02)
    assert found["residual_share_max"] == pytest.approx(0.1)
