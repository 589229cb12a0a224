"""Plants drawn around a description: physically consistent, seeded, and the same dynamics on both plants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from framework.config import PerturbationSection, from_dict
from framework.perturbation import TOOL_REMOVAL_FLOOR
from framework.scenario import Scenario

RANGES = dict(mass=0.3, com=0.3, inertia=0.5, tool_mass=0.1, armature=1.0, damping=0.2, friction=0.1)


def _scenario(robot: str, seed: int, **ranges):
    locked = {"locked_joints": ["panda_finger_joint1", "panda_finger_joint2"]} if robot == "panda" else {}
    return Scenario.from_config(from_dict({"robot": {"example_robot_data": robot, **locked},
                                           "uncertainty": {"payload_mass": 0.0},
                                           "perturbation": {"seed": seed, **(ranges or RANGES)}}))


def _pseudo_inertia(inertia: pin.Inertia) -> np.ndarray:
    """J = [[½ tr(Ī) 1 − Ī, m c], [m cᵀ, m]], Ī the rotational inertia about the body frame's origin."""
    m, c = inertia.mass, inertia.lever
    about_origin = inertia.inertia + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    top = 0.5 * np.trace(about_origin) * np.eye(3) - about_origin
    return np.block([[top, m * c[:, None]], [m * c[None, :], np.array([[m]])]])


@pytest.mark.parametrize("robot", ["panda", "ur5", "kinova"])
def test_every_drawn_body_is_physical(robot):
    """Positive mass, and a positive-definite pseudo-inertia (the triangle inequality, strictly) on every moving
    body of 10 draws; the joint terms are ≥ 0 and scaled to the joint."""
    for seed in range(10):
        scenario = _scenario(robot, seed)
        model = scenario.true_model.model
        for body in range(1, model.njoints):
            inertia = model.inertias[body]
            if inertia.mass == 0:
                continue
            assert inertia.mass > 0
            assert np.linalg.eigvalsh(_pseudo_inertia(inertia))[0] > 0, (robot, seed, body)
        drawn = scenario.perturbation
        assert np.all(drawn.armature >= 0) and np.all(drawn.damping >= 0) and np.all(drawn.friction >= 0)
        assert np.all(drawn.friction <= RANGES["friction"] * scenario.true_model.effort_limits + 1e-12)


def test_draws_are_seeded_and_each_range_moves_only_its_own_values():
    first, again, other = _scenario("ur5", 4), _scenario("ur5", 4), _scenario("ur5", 5)
    assert np.array_equal(first.perturbation.mass_factors, again.perturbation.mass_factors)
    assert first.true_model.model == again.true_model.model
    assert not np.array_equal(first.perturbation.mass_factors, other.perturbation.mass_factors)
    rougher = _scenario("ur5", 4, **{**RANGES, "friction": 0.3})
    assert np.array_equal(rougher.perturbation.mass_factors, first.perturbation.mass_factors)
    assert np.array_equal(rougher.perturbation.armature, first.perturbation.armature)
    np.testing.assert_allclose(rougher.perturbation.friction, 3 * first.perturbation.friction, rtol=1e-12)
    assert _scenario("ur5", 4, mass=0.0).perturbation.mass_factors.tolist() == [1.0] * 6


def test_a_removed_tool_takes_mass_from_the_last_link_never_all_of_it():
    base = Scenario.from_config(from_dict({"robot": {"example_robot_data": "ur5"}, "uncertainty": {
        "payload_mass": 0.0}}))
    last = base.true_model._last_body
    for seed in range(20):
        drawn = _scenario("ur5", seed, tool_mass=2.0)
        mass = drawn.true_model.model.inertias[last].mass
        before = base.true_model.model.inertias[last].mass
        if drawn.perturbation.tool_mass < 0:
            assert TOOL_REMOVAL_FLOOR * before - 1e-12 <= mass < before
            assert mass == pytest.approx(before + drawn.perturbation.tool_mass)
        else:
            assert mass == pytest.approx(before + drawn.perturbation.tool_mass)


def test_the_armature_and_joint_terms_reach_the_plant_and_not_the_controller():
    scenario = _scenario("panda", 2)
    drawn = scenario.perturbation
    np.testing.assert_array_equal(scenario.true_model.model.armature, drawn.armature)
    assert np.all(scenario.nominal_model.model.armature == 0)
    terms = {type(t).__name__: t for t in scenario.uncertainty.terms}
    np.testing.assert_allclose(terms["DryFriction"].limit, drawn.friction, rtol=0, atol=0)
    unperturbed = Scenario.from_config(dataclasses.replace(scenario.config, perturbation=PerturbationSection()))
    viscous = {type(t).__name__: t for t in unperturbed.uncertainty.terms}["ViscousCoulombFriction"].viscous
    np.testing.assert_allclose(terms["ViscousCoulombFriction"].viscous, viscous + drawn.damping, rtol=1e-12)


@pytest.mark.parametrize("robot", ["panda", "kinova"])
def test_the_same_draw_gives_the_same_rigid_body_on_pinocchio_and_on_mujoco(robot):
    """MuJoCo's plant of the robot's URDF with the drawn model's inertias and armature: its joint-space inertia
    and bias forces equal Pinocchio's (CRBA, armature included, and RNEA at zero acceleration), at 20 seeded
    states."""
    mujoco = pytest.importorskip("mujoco")
    from framework.plants.mujoco import MujocoPlant

    scenario = _scenario(robot, 7)
    model = scenario.true_model
    plant = MujocoPlant.from_robot([model], model, control_period=1e-3, timestep=1e-4)
    m, data = plant.mj_models[0], plant.datas[0]
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = model.random_configuration(rng)
        v = rng.uniform(-1, 1, model.nv)
        data.qpos[plant._qpos] = model.difference(model.neutral(), q)
        data.qvel[plant._dof] = v
        mujoco.mj_forward(m, data)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, data, full)
        dofs = plant._dof
        ours = model.mass_matrix(q)  # CRBA includes the armature
        np.testing.assert_allclose(full[np.ix_(dofs, dofs)], ours, rtol=1e-6, atol=1e-9 * np.max(np.abs(ours)))
        np.testing.assert_allclose(data.qfrc_bias[dofs], model.nonlinear_effects(q, v), rtol=1e-6,
                                   atol=1e-8 * (1 + np.max(np.abs(model.nonlinear_effects(q, v)))))
