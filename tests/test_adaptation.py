"""The proposed controller's structured adaptation: its kernel against Pinocchio's regressor, its projection against
the closed form, its hold on saturated ticks, and runs where the description lacks a payload."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from framework.config import load_config, with_child
from framework.controllers.adaptation import chain_geometry, kernel_disagreement, payload_obstacle
from framework.identification.regressor import parameters_of_pseudo_inertia, pseudo_inertia
from framework.kernels import adaptation as kernels
from framework.model import RobotModel
from framework.robots import load_example_robot
from framework.scenario import Scenario
from framework.simulation import run_scenario

from .conftest import PAPER_CONFIG


def odd_chain() -> RobotModel:
    """A serial chain of every joint type the kernel takes, on random placements and inertias (seeded)."""
    rng = np.random.default_rng(11)
    model = pin.Model()
    def unit() -> np.ndarray:
        axis = rng.normal(size=3)
        return axis / np.linalg.norm(axis)

    joints = [pin.JointModelRX(), pin.JointModelRevoluteUnaligned(unit()), pin.JointModelRUBZ(),
              pin.JointModelPrismaticUnaligned(unit()), pin.JointModelPY(), pin.JointModelRUBY(), pin.JointModelRZ()]
    parent = 0
    for i, joint in enumerate(joints):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        parent = model.addJoint(parent, joint, placement, f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
        model.lowerPositionLimit[model.joints[parent].idx_q:model.joints[parent].idx_q + model.joints[parent].nq] = -2
        model.upperPositionLimit[model.joints[parent].idx_q:model.joints[parent].idx_q + model.joints[parent].nq] = 2
    return RobotModel(model)


@pytest.mark.parametrize("name", ["odd", "ur5"])
def test_the_kernels_payload_torque_and_gradient_are_pinocchios_regressor(name):
    """Y_p Δπ and Y_pᵀ s from the kernel's chain (revolute, unaligned, continuous and prismatic joints) equal
    ``computeJointTorqueRegressor``'s to 1e-10 of the torque's scale, at seeded random states."""
    model = odd_chain() if name == "odd" else load_example_robot("ur5", (), False)
    assert payload_obstacle(model) is None
    assert kernel_disagreement(model, *chain_geometry(model), samples=8, seed=5) < 1e-10


def test_a_branched_tree_adapts_no_payload_and_says_why():
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(root, pin.Inertia.Random(), pin.SE3.Identity())
    for side in ("left", "right"):
        j = model.addJoint(root, pin.JointModelRY(), pin.SE3.Identity(), side)
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    assert "branched tree" in payload_obstacle(RobotModel(model))


def test_the_projection_is_the_nearest_positive_semidefinite_pseudo_inertia_with_its_mass_in_range():
    """The kernel's projection against NumPy's: eigenvalues clipped at zero (the Frobenius-nearest positive
    semidefinite matrix), then scaled into the mass range; to 1e-9. A consistent π in range is left as it is."""
    rng = np.random.default_rng(3)
    low, high = 0.5, 3.0
    for _ in range(50):
        A = rng.normal(size=(4, 4))
        J = A @ A.T - rng.uniform(0, 2) * np.eye(4)  # often indefinite
        pi = parameters_of_pseudo_inertia(J)
        expected_J = pseudo_inertia(pi)
        values, vectors = np.linalg.eigh(expected_J)
        expected_J = (vectors * np.maximum(values, 0.0)) @ vectors.T
        mass = expected_J[3, 3]
        if mass <= 0:
            continue
        expected_J *= min(max(mass, low), high) / mass
        projected = pi.copy()
        kernels.project(projected, low, high, np.empty((4, 4)), np.empty((4, 4)))
        assert np.max(np.abs(pseudo_inertia(projected) - expected_J)) < 1e-9 * max(1.0, np.abs(expected_J).max())
    A = rng.normal(size=(4, 4))
    consistent = parameters_of_pseudo_inertia(A @ A.T + 0.1 * np.eye(4))  # positive definite: a body
    consistent *= 1.0 / consistent[0]  # scaled, still one: 1 kg, in range
    kept = consistent.copy()
    assert not kernels.project(kept, low, high, np.empty((4, 4)), np.empty((4, 4)))
    assert np.array_equal(kept, consistent)


def ur5_with_payload(mass: float, adapt: bool, torque_limits: bool = False):
    """ur5 at 1 kHz whose plant carries an unknown point mass at the flange and nothing else: the model is exact
    otherwise, the observer ideal (the plant's velocity), no torque limits; the proposed controller with or
    without the adaptation (its ONN as by default)."""
    config = load_config(PAPER_CONFIG.parent / "ur5.toml")
    config = dataclasses.replace(
        config, simulation=dataclasses.replace(config.simulation, duration=4.0, control_period=1e-3, plant_step=1e-3),
        uncertainty=dataclasses.replace(config.uncertainty, viscous_friction=0.0, coulomb_friction=0.0,
                                        load_disturbance=0.0, payload_mass=mass, mass_mismatch=0.0),
        controller=with_child(dataclasses.replace(config.controller, torque_limits=torque_limits), "proposed",
                              dataclasses.replace(config.controller.proposed, payload=adapt, drives=adapt)))
    return Scenario.from_config(config)


def test_an_unknown_payload_is_learned_and_tracked_better_than_without_the_adaptation():
    """An unknown 2 kg at ur5's flange: with the adaptation the payload body's mass estimate moves from the
    description's towards the plant's (its error at most 0.7 × its start after 4 s), and the tracking RMS over
    t ≥ 2 s is below the same controller's without the adaptation on every joint."""
    with_adaptation = ur5_with_payload(2.0, True)
    without = ur5_with_payload(2.0, False)
    log = run_scenario(with_adaptation, "proposed", "true")
    plain = run_scenario(without, "proposed", "true")
    estimates = log.meta["estimates"]
    times = log.parameter_estimate_time  # the estimates' series: every 1/200 of the run, and its last tick
    assert len(times) == len(log.parameter_estimate) == 201 and np.all(np.diff(times) > 0)
    assert times[-1] == log.time[-1] and log.parameter_estimate[-1, 0] == estimates["estimated_mass"]
    start = abs(estimates["plant_mass"] - estimates["model_mass"])
    assert abs(estimates["plant_mass"] - estimates["estimated_mass"]) <= 0.7 * start
    late = log.time >= 2.0
    rms = np.sqrt(np.mean(log.tracking_error[late] ** 2, axis=0))
    rms_plain = np.sqrt(np.mean(plain.tracking_error[late] ** 2, axis=0))
    assert np.all(rms < rms_plain), (rms, rms_plain)


def test_a_saturated_tick_leaves_the_estimate_as_it_was():
    """The torque kernel updates the estimate only on ticks it did not saturate."""
    from framework.kernels.controllers import torque
    from framework.layout import KF, PF, SF

    scenario = ur5_with_payload(2.0, True)
    blocks = scenario.build("proposed", "true")
    model = scenario.nominal_model
    from framework.layout import State

    state = State(1, model.nq, model.nv)
    blocks.controller.write(state.params, 0, 1e-3)
    S, G, P, K = state.arrays
    S[SF.SLIDE, 0, :model.nv] = 1.0
    S[SF.REFERENCE_VELOCITY, 0, :model.nv] = 0.5
    S[SF.ACMD, 0, :model.nv] = 2.0
    S[SF.GRADIENT0:SF.GRADIENT0 + 10, 0, 0] = 1.0
    state.params.T[PF.LIMIT, 0] = 1e-6
    before = S.copy()
    torque(S, G, P, K, np.ones(model.nv))
    assert np.array_equal(S[SF.PAYLOAD0:SF.DRIVE2 + 1], before[SF.PAYLOAD0:SF.DRIVE2 + 1])
    state.params.T[PF.LIMIT, 0] = 1e9
    torque(S, G, P, K, np.ones(model.nv))
    assert not np.array_equal(S[SF.PAYLOAD0:SF.DRIVE2 + 1], before[SF.PAYLOAD0:SF.DRIVE2 + 1])
    assert state.params.I[KF.ADAPT_PAYLOAD, 0] == 1


def test_the_papers_config_keeps_the_papers_law():
    scenario = Scenario.from_config(load_config(PAPER_CONFIG))
    assert scenario.build("proposed", "tosm").controller.adaptation is None


def test_a_frozen_reading_costs_the_adapted_controller_less_than_the_adaptation_gains():
    """A 50 ms freeze of ur5's encoder at t = 2 s (the default proposed controller, TOSM, 5 s): the run does not
    diverge, its estimate stays physically consistent, and its worst joint's tracking RMS over 1–5 s stays below
    that of the same controller without the adaptation on the fault-free run (measured 0.0083 rad against
    0.0116; the freeze drives the estimate along directions the reference hardly excites, and they take seconds
    to come back: docs/errors.md)."""
    from framework.identification.regressor import pseudo_inertia
    from framework.studies.track import config_for, with_overrides

    config = with_overrides(config_for(robot="ur5"), 5.0)
    frozen = dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, stuck_start=2.0,
                                                                    stuck_duration=0.05))
    plain = dataclasses.replace(config, controller=with_child(config.controller, "proposed", dataclasses.replace(
        config.controller.proposed, payload=False, drives=False)))
    log = run_scenario(Scenario.from_config(frozen), "proposed", "tosm")
    without = run_scenario(Scenario.from_config(plain), "proposed", "tosm")
    assert not log.diverged
    assert np.linalg.eigvalsh(pseudo_inertia(log.parameter_estimate[-1][:10])).min() >= -1e-12
    worst = np.sqrt(np.mean(log.tracking_error[log.time >= 1.0] ** 2, axis=0)).max()
    worst_without = np.sqrt(np.mean(without.tracking_error[without.time >= 1.0] ** 2, axis=0)).max()
    assert worst < worst_without, (worst, worst_without)
