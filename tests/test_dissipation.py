"""The description's own damping and friction: compensated so that a plant with less or more stays stable, stiff
descriptions integrated implicitly, and runs that say which joints do not follow."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from framework.config import from_dict
from framework.controllers.dissipation import JointEnvelope, compensation
from framework.model import RobotModel
from framework.plants import MujocoPlant, RigidBodyPlant
from framework.scenario import Scenario
from framework.simulation import simulate_scenarios
from framework.studies.track import as_described, with_overrides
from framework.uncertainty import Uncertainty, ViscousCoulombFriction

from .utils import SPINNER

#: A heavy shoulder and a light wrist about vertical axes (no gravity torque), the wrist's description stating
#: damping and friction that dominate its inertia (b / M ≈ 7·10³ 1/s, as on a published 7-DOF arm's last joint).
LIGHT_WRIST = """<?xml version="1.0"?>
<robot name="light_wrist">
  <link name="base"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="40" velocity="3.14"/><dynamics damping="0.5" friction="0.2"/></joint>
  <link name="upper"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="wrist" type="revolute"><parent link="upper"/><child link="hand"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="20" velocity="3.14"/>
    <dynamics damping="2" friction="1"/></joint>
  <link name="hand"><inertial><origin xyz="0 0 0"/><mass value="0.2"/>
    <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/></inertial></link>
</robot>
"""


@pytest.fixture()
def light_wrist(tmp_path):
    path = tmp_path / "light_wrist.urdf"
    path.write_text(LIGHT_WRIST)
    return path


def _scenario(urdf, rate: float, share: float, **sections) -> Scenario:
    config = from_dict({"robot": {"urdf": str(urdf)}, "simulation": {"duration": 3.0},
                        "uncertainty": {"described_dissipation": share}, **sections})
    counts = None if rate >= 1e4 else 2 ** 16
    return Scenario.from_config(with_overrides(config, rate_hz=rate, counts_per_revolution=counts))


@pytest.mark.parametrize("rate", [1000.0, 500.0])
@pytest.mark.parametrize("share", [0.0, 1.0, 2.0])
def test_a_light_joint_stays_within_its_limits_whatever_the_plant_dissipates(light_wrist, rate, share):
    """Plants with none, the described and twice the described damping and friction, sampled at 1 kHz and
    500 Hz through a 2¹⁶-count encoder: neither controller diverges or leaves the robot's limits
    (framework/limits.py). Compensating at the velocity estimate ran away on the plant without it."""
    scenario = _scenario(light_wrist, rate, share)
    for controller in ("ctc", "proposed"):
        log = simulate_scenarios([scenario], controller, "tosm")[0]
        assert log.diverged is None, (controller, str(log.diverged))
        assert not log.meta["limits"]["left"], (controller, log.meta["limits"]["left"])


def test_with_the_plant_as_described_the_light_joint_follows_at_10_khz(light_wrist):
    """Compensated at q̇_r, the described damping works with the controller: every joint's error is a small
    fraction of its motion."""
    scenario = _scenario(light_wrist, 1e4, 1.0)
    log = simulate_scenarios([scenario], "ctc", "tosm")[0]
    from framework.metrics import tracking_metrics

    tracking = tracking_metrics(log, 1.0)
    assert all(tracking["follows"])
    assert max(np.array(tracking["rms"]) / np.array(tracking["reference_rms"])) < 0.2


@pytest.mark.parametrize("share", [0.0, 2.0])
def test_the_error_from_a_damping_mismatch_follows_the_closed_form(tmp_path, share):
    """One joint, no gravity, the true velocity, 10 kHz: with the plant's damping b_p against the described b,
    M ë + (M K_v + b_p) ė + (M K_e + λ b) e = −(b − b_p) q̇_d, so a reference A sin ωt leaves an error of
    amplitude |b − b_p| A ω / |M (K_e − ω²) + λ b + i ω (M K_v + b_p)|; measured over the last period, within 2 %."""
    urdf = tmp_path / "spinner.urdf"
    urdf.write_text(SPINNER.replace('velocity="100"/>', 'velocity="100"/><dynamics damping="0.5"/>'))
    amplitude, omega = 0.5, 2.0
    config = from_dict({"robot": {"urdf": str(urdf)}, "simulation": {"duration": 12.0},
                        "trajectory": {"kind": "sinusoid", "amplitude": amplitude, "angular_frequency": omega},
                        "uncertainty": {"described_dissipation": share}})
    config = as_described(config)
    config = dataclasses.replace(config, uncertainty=dataclasses.replace(config.uncertainty,
                                                                         described_dissipation=share))
    scenario = Scenario.from_config(config)
    log = simulate_scenarios([scenario], "ctc", "true")[0]
    M, b, kp, kd, lam = 0.2, 0.5, 225.0, 30.0, 15.0
    c = compensation([b], [0.0], [kp], [kd], scenario.envelope, lam, 1e-4)
    assert c.gain[0] == lam and c.share[0] == 1.0  # nothing limits the compensation on this joint
    expected = abs(b - share * b) * amplitude * omega / abs(M * (kp - omega ** 2) + lam * b
                                                             + 1j * omega * (M * kd + share * b))
    last = log.time > log.time[-1] - 2 * np.pi / omega
    measured = 0.5 * np.ptp(log.tracking_error[last, 0])
    assert measured == pytest.approx(expected, rel=0.02)


def test_the_compensation_keeps_within_what_the_sample_period_allows():
    """λ (b + F/ε) ≤ STIFFNESS_FRACTION M K_v / T per joint, damping taking at most half; λ ≤ the gain asked; θ
    holds a joint lacking the dissipation within its room and its velocity limit (dissipation.py)."""
    from framework.controllers.dissipation import HOLD_ROOM, STIFFNESS_FRACTION, VELOCITY_ROOM

    rng = np.random.default_rng(3)
    for _ in range(200):
        nv = 3
        b, F = rng.uniform(0, 10, nv) * (rng.random(nv) < 0.8), rng.uniform(0, 10, nv) * (rng.random(nv) < 0.8)
        M = 10 ** rng.uniform(-6, 0, nv)
        envelope = JointEnvelope(M, rng.uniform(0.05, 2, nv), rng.uniform(0.1, 5, nv), rng.uniform(0.1, 3, nv),
                                 rng.uniform(1, 4, nv))
        period = rng.choice([1e-4, 1e-3, 2e-3])
        c = compensation(b, F, 225.0, 30.0, envelope, 15.0, period)
        budget = STIFFNESS_FRACTION * M * 30.0 / period
        assert np.all(c.gain <= 15.0) and np.all(c.gain * b <= 0.5 * budget * (1 + 1e-12))
        assert np.all(c.gain * (b + F / c.smoothing) <= budget * (1 + 1e-9))
        holding = M * 225.0 + c.gain * (b + F / c.smoothing)
        assert np.all(c.share * (b * envelope.peak_velocity + F) <= holding * HOLD_ROOM * envelope.room * (1 + 1e-9))
        rate = (b + F / c.smoothing) * envelope.peak_acceleration
        assert np.all(c.share * rate <= holding * VELOCITY_ROOM * envelope.velocity_limit * (1 + 1e-9))
        assert np.all((0 < c.share) & (c.share <= 1))


# -- stiff descriptions ---------------------------------------------------------------------------------------

STIFF_DAMPING, TORQUE, INERTIA = 4.0e3, 0.5, 0.2  # b h / M = 2 at h = 1e-4: RK4 at its edge


def test_a_stiff_joint_is_integrated_implicitly_and_matches_its_discrete_closed_form(tmp_path):
    """b / M = 2·10⁴ 1/s at plant_step = 10⁻⁴ s: the framework's plant takes semi-implicit steps (a note says so),
    which from rest under a constant torque give v_k = τ/b (1 − (1 + h b/M)^−k) exactly (h = plant_step);
    and the velocity settles at τ / b, where RK4 at that step would oscillate or diverge."""
    path = tmp_path / "spinner.urdf"
    path.write_text(SPINNER)
    model = RobotModel.from_urdf(path)
    term = ViscousCoulombFriction([STIFF_DAMPING], [0.0], 0.01)
    plant = RigidBodyPlant([model], [Uncertainty([term], 1)], control_period=1e-3, plant_step=1e-4)
    assert plant.implicit and "implicitly" in plant.notes[0]
    plant.reset(np.zeros((1, 1)), np.zeros((1, 1)))
    h = 1e-4
    velocities = []
    for _ in range(20):
        plant.step(np.array([[TORQUE]]))
        velocities.append(plant.velocities()[0, 0])
    k = 10 * np.arange(1, 21)
    exact = TORQUE / STIFF_DAMPING * (1 - (1 + h * STIFF_DAMPING / INERTIA) ** -k.astype(float))
    np.testing.assert_allclose(velocities, exact, rtol=1e-12)
    assert velocities[-1] == pytest.approx(TORQUE / STIFF_DAMPING, rel=1e-9)


def test_a_mildly_damped_joint_keeps_rk4(tmp_path):
    """Below the stiffness limit the plant is RK4, as before (no note)."""
    path = tmp_path / "spinner.urdf"
    path.write_text(SPINNER)
    model = RobotModel.from_urdf(path)
    plant = RigidBodyPlant([model], [Uncertainty([ViscousCoulombFriction([0.4], [0.0], 0.01)], 1)],
                           control_period=1e-3, plant_step=1e-4)
    assert not plant.implicit and not plant.notes


STIFF_HAND = LIGHT_WRIST.replace('<dynamics damping="2" friction="1"/>', '<dynamics damping="10" friction="12"/>')
STIFF_HAND = STIFF_HAND.replace('effort="40"', 'effort="5"')  # the shoulder saturates on a start off the reference
STIFF_HAND = STIFF_HAND.replace('ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"',
                                'ixx="6e-6" ixy="0" ixz="0" iyy="6e-6" iyz="0" izz="6e-6"')


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_a_fingertip_whose_description_is_stiff_runs_on_both_plants(tmp_path, engine):
    """b / M ≈ 2·10⁶ 1/s and friction 12 N·m on a 6·10⁻⁶ kg·m² link (as a published hand's URDF states):
    each plant integrates it implicitly, says so, and neither controller diverges or leaves the limits."""
    path = tmp_path / "hand.urdf"
    path.write_text(STIFF_HAND)
    config = from_dict({"robot": {"urdf": str(path)}, "simulation": {"duration": 1.0}, "plant": {"engine": engine}})
    scenario = Scenario.from_config(config)
    logs = simulate_scenarios([scenario], "ctc", "tosm") + simulate_scenarios([scenario], "proposed", "tosm")
    for log in logs:
        assert log.diverged is None and not log.meta["limits"]["left"]
        assert any("implicit" in note for note in log.meta["notes"])


def test_mujoco_takes_a_stiff_description_as_its_own_damping_and_friction_loss(tmp_path):
    """A 10⁻⁴ kg·m² spinner with damping 1 and friction 0.3 (b / M = 10⁴ 1/s, F / (ε M) = 3·10⁵ 1/s): MuJoCo's
    plant of it takes them as dof_damping and frictionloss with its implicitfast integrator, and under a constant
    torque the spinner settles at (τ − F) / b, within 2 % (MuJoCo's friction loss is a soft constraint)."""
    path = tmp_path / "spinner.urdf"
    path.write_text(SPINNER.replace('ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"',
                                    'ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"'))
    model = RobotModel.from_urdf(path)
    from framework.config import PlantSection

    class Block:  # what from_blocks reads of a scenario's blocks
        plant_model = model
        uncertainty = Uncertainty([ViscousCoulombFriction([1.0], [0.3], 0.01)], 1)

    plant = MujocoPlant.from_blocks([Block()], PlantSection(engine="mujoco"), control_period=1e-3, plant_step=1e-4)
    assert plant.mj_model.dof_damping[0] == 1.0 and plant.mj_model.dof_frictionloss[0] == 0.3
    assert any("implicitfast" in note for note in plant.notes)
    plant.reset(np.zeros((1, 1)), np.zeros((1, 1)))
    for _ in range(50):
        plant.step(np.array([[TORQUE]]))
    assert plant.velocities()[0, 0] == pytest.approx(TORQUE - 0.3, rel=0.02)


# -- what a run says ------------------------------------------------------------------------------------------

def test_track_flags_joints_that_do_not_follow_and_reports_saturation(tmp_path, capsys):
    """Through the command: the stiff fingertip at 500 Hz does not follow (flagged in the table and in
    metrics.json), and a start 0.5 rad off the reference saturates the shoulder (its share of ticks in the
    default table); the header says what the plant has that the model does not."""
    from framework.cli import main

    path = tmp_path / "hand.urdf"
    path.write_text(STIFF_HAND)
    config = tmp_path / "hand.toml"
    config.write_text(f'[robot]\nurdf = "{path}"\n[simulation]\nduration = 2.0\n'
                      '[initial_state]\nposition_error = [0.5, 0.0]\n')
    out = tmp_path / "out"
    code = main(["track", "--config", str(config), "--rate", "500", "--controller", "ctc", "--out", str(out),
                 "--no-series"])
    captured = capsys.readouterr()
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["does_not_follow"] == {"ctc_tosm": ["wrist"]}
    assert metrics["tracking"]["ctc_tosm"]["follows"] == [True, False]
    assert "follows the reference" in captured.out and "NO" in captured.out
    assert "'wrist'" in captured.err and "does not follow" in captured.err
    assert metrics["saturation"]["ctc_tosm"]["ticks"][0] > 0
    assert "saturated [% ticks]" in captured.out
    assert "the plant has a payload" in captured.err and "--as-described" in captured.err


def test_as_described_runs_the_description_as_it_is(light_wrist):
    config = as_described(from_dict({"robot": {"urdf": str(light_wrist)}}))
    scenario = Scenario.from_config(config)
    assert scenario.payload == 0 and scenario.mass_mismatch == 0
    assert scenario.uncertainty.labels == ()
    assert scenario.uncertainty_summary() == "the plant is the description as it is"
    viscous = next(t for t in scenario.uncertainty.terms if isinstance(t, ViscousCoulombFriction))
    assert np.array_equal(viscous.viscous, [0.5, 2.0]) and np.array_equal(viscous.coulomb, [0.2, 1.0])


def test_the_perturbation_scales_the_described_dissipation_both_ways(light_wrist):
    """``perturbation.dissipation = 1``: the description's damping and friction × U(0, 2) per joint, drawn after
    the other draws (which stay those of a perturbation without it)."""
    base = {"robot": {"urdf": str(light_wrist)}, "uncertainty": {"viscous_friction": 0.0, "coulomb_friction": 0.0}}
    factors = []
    for seed in range(40):
        with_draw = Scenario.from_config(from_dict({**base, "perturbation": {"seed": seed, "dissipation": 1.0,
                                                                            "armature": 1.0}}))
        without = Scenario.from_config(from_dict({**base, "perturbation": {"seed": seed, "armature": 1.0}}))
        assert np.array_equal(with_draw.perturbation.armature, without.perturbation.armature)
        viscous = next(t for t in with_draw.uncertainty.terms if isinstance(t, ViscousCoulombFriction))
        factors.append(viscous.viscous / np.array([0.5, 2.0]))
        np.testing.assert_allclose(viscous.coulomb / np.array([0.2, 1.0]), factors[-1], rtol=1e-12)
    factors = np.array(factors)
    assert factors.min() >= 0 and factors.max() <= 2 and (factors < 1).mean() > 0.3 and (factors > 1).mean() > 0.3
