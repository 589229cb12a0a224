"""Armature, damping and dry friction in both plants, against closed forms on a single joint."""

from __future__ import annotations

import numpy as np
import pytest

from framework.config import from_dict
from framework.model import RobotModel
from framework.plants import MujocoPlant, RigidBodyPlant
from framework.scenario import Scenario
from framework.uncertainty import DryFriction, Uncertainty, ViscousCoulombFriction

from .utils import SPINNER

INERTIA, ARMATURE, DAMPING, TORQUE = 0.2, 0.3, 0.4, 0.5


@pytest.fixture()
def spinner(tmp_path):
    path = tmp_path / "spinner.urdf"
    path.write_text(SPINNER)
    model = RobotModel.from_urdf(path)
    model.model.armature[:] = ARMATURE
    return model


def _velocities(plant, steps: int) -> np.ndarray:
    plant.reset(np.zeros((1, 1)), np.zeros((1, 1)))
    velocities = []
    for _ in range(steps):
        plant.step(np.array([[TORQUE]]))
        velocities.append(plant.velocities()[0, 0])
    return np.array(velocities)


def _plant(model, term) -> RigidBodyPlant:
    return RigidBodyPlant([model], [Uncertainty([term], 1)], control_period=1e-3, plant_step=1e-4)


def test_armature_and_damping_under_a_constant_torque_follow_the_closed_form(spinner):
    """(I + I_a) q̈ + b q̇ = τ from rest: q̇(t) = τ / b (1 − exp(−b t / (I + I_a)))."""
    times = 1e-3 * np.arange(1, 2001)
    exact = TORQUE / DAMPING * (1 - np.exp(-DAMPING * times / (INERTIA + ARMATURE)))
    ours = _plant(spinner, ViscousCoulombFriction([DAMPING], [0.0], 0.01))
    np.testing.assert_allclose(_velocities(ours, 2000), exact, rtol=0, atol=1e-10)  # RK4 at 0.1 ms
    mujoco = MujocoPlant.from_robot([spinner], spinner, control_period=1e-3, timestep=1e-4,
                                    uncertainties=[Uncertainty([ViscousCoulombFriction([DAMPING], [0.0], 0.01)], 1)])
    # MuJoCo holds the framework's terms over each of its steps: an error of b h / (2 (I + I_a)) = 4e-5, relative.
    np.testing.assert_allclose(_velocities(mujoco, 2000), exact, rtol=1e-4, atol=1e-12)


@pytest.mark.parametrize("torque_over_breakaway", [0.5, 0.99])
def test_dry_friction_holds_the_joint_still_below_its_breakaway_torque(spinner, torque_over_breakaway):
    friction = TORQUE / torque_over_breakaway
    plant = _plant(spinner, DryFriction([friction], 1e-3))
    plant.reset(np.zeros((1, 1)), np.zeros((1, 1)))
    for _ in range(1000):
        plant.step(np.array([[TORQUE]]))
    assert abs(plant.velocities()[0, 0]) < 1e-12 and abs(plant.positions()[0, 0]) < 1e-12


def test_above_breakaway_the_joint_slides_with_the_coulomb_force(spinner):
    """τ = 2 F: q̈ = (τ − F) / (I + I_a) once sliding."""
    friction = TORQUE / 2
    velocities = _velocities(_plant(spinner, DryFriction([friction], 1e-3)), 1000)
    acceleration = (TORQUE - friction) / (INERTIA + ARMATURE)
    np.testing.assert_allclose(velocities[-1], acceleration * 1.0, rtol=1e-3)


def test_the_config_keys_reach_the_plant_only(tmp_path):
    (tmp_path / "spinner.urdf").write_text(SPINNER)
    config = from_dict({"robot": {"urdf": str(tmp_path / "spinner.urdf")},
                        "uncertainty": {"armature": 0.3, "damping": 0.4, "dry_friction": 0.2,
                                        "mass_mismatch": 0.0, "payload_mass": 0.0}})
    scenario = Scenario.from_config(config)
    assert scenario.true_model.model.armature[0] == 0.3 and scenario.nominal_model.model.armature[0] == 0.0
    kinds = {type(term).__name__ for term in scenario.uncertainty.terms}
    assert {"ViscousCoulombFriction", "DryFriction"} <= kinds
    viscous = next(t for t in scenario.uncertainty.terms if isinstance(t, ViscousCoulombFriction))
    assert viscous.viscous[0] >= 0.4
    with pytest.raises(Exception, match="uncertainty.armature"):
        Scenario.from_config(from_dict({"robot": {"urdf": str(tmp_path / "spinner.urdf")},
                                        "uncertainty": {"armature": -1.0}}))


@pytest.mark.slow
def test_check_defaults_realistic_runs_the_arms_against_armature_damping_and_dry_friction(tmp_path):
    """The table's rows and JSON; the targets it measures are in docs/robots.md (not all met)."""
    import json

    from framework.studies.check_defaults import REALISTIC, check_defaults, realistic
    from framework.studies.track import config_for

    config = realistic(config_for(robot="ur5"))
    assert config.simulation.control_period == 1e-3 and config.sensor.counts_per_revolution == REALISTIC["counts"]
    assert config.uncertainty.armature == 0.1 and config.uncertainty.dry_friction == 1.0
    rows = check_defaults(["ur5"], tmp_path, duration=0.5, workers=1, show_progress=False, mismatch="realistic")
    stored = json.loads((tmp_path / "check_defaults_realistic.json").read_text())
    assert stored["mismatch"] == "realistic" and stored["rows"] == json.loads(json.dumps(rows))
    row = rows[0]
    assert len(row["ratio"]) == 6 and set(row["worst_velocity_rms"]) == {"ctc", "proposed"}
    assert all(np.isfinite(row["ctc_rms"])) and not row["diverged"]
    for c in ("ctc", "proposed"):  # the finite-difference baseline beside the TOSM estimate, per joint
        assert len(row["fd_velocity_rms"][c]) == 6
        assert row["fd_median_velocity_rms"][c] == pytest.approx(np.median(row["fd_velocity_rms"][c]), rel=1e-12)
        assert row["median_velocity_rms"][c] == pytest.approx(np.median(row["velocity_rms"][c]), rel=1e-12)
