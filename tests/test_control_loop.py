"""ControlLoop: the controller side on any plant, against the simulator and a plant written here."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from framework import ControlLoop, InputError
from framework.config import load_config
from framework.controllers import ReferencePoint
from framework.plants import RigidBodyPlant
from framework.scenario import Scenario
from framework.sensor import Sampler
from framework.simulation import run_scenario

from .conftest import PAPER_CONFIG, ROOT


def _config(path, duration, **sections):
    config = load_config(path)
    sections = {**sections, "simulation": {**sections.get("simulation", {}), "duration": duration}}
    return dataclasses.replace(config, **{k: dataclasses.replace(getattr(config, k), **v) for k, v in sections.items()})


def _loop_on_the_framework_plant(scenario, controller, observer):
    """Scenario.run's blocks, but stepped as a user's driver would: a ControlLoop of its own, the framework's
    plant backend with its own state, and a sampler, wired by the loop written here."""
    run = scenario.build(controller, observer)
    sim = scenario.config.simulation
    loop = ControlLoop(scenario.nominal_model, run.observer, run.controller, control_period=sim.control_period,
                       trajectory=scenario.trajectory, torque_limit=run.torque_limit)
    plant = RigidBodyPlant([run.plant_model], [run.uncertainty], control_period=sim.control_period,
                           plant_step=sim.plant_step)
    sampler = Sampler([run.sensor], run.plant_model, sim.control_period)
    plant.reset(run.initial_position[None], run.initial_velocity[None])
    ticks = int(round(sim.duration / sim.control_period)) + 1
    positions, estimates, torques = [], [], []
    measured = sampler.read(plant.positions())[0].copy()
    loop.reset(measured, run.observer_velocity)
    for _ in range(ticks):
        positions.append(plant.positions()[0].copy())
        tau = loop.step(measured)
        estimates.append(loop.estimate.velocity)  # the estimate τ_k was formed with: the log's row k
        torques.append(tau)
        plant.step(tau[None])
        measured = sampler.read(plant.positions())[0].copy()
    return np.array(positions), np.array(estimates), np.array(torques)


@pytest.mark.parametrize("path,controller,observer,sections", [
    (PAPER_CONFIG, "proposed", "tosm", {}),
    (ROOT / "robots" / "ur5.toml", "proposed", "sosm",
     {"sensor": {"counts_per_revolution": 2 ** 16, "noise": 2.4e-5}}),
    (ROOT / "robots" / "ur5.toml", "ctc", "fd", {"controller": {"torque_limits": True}}),
])
def test_control_loop_on_the_framework_plant_gives_the_simulators_numbers_bit_for_bit(path, controller, observer,
                                                                                       sections):
    scenario = Scenario.from_config(_config(path, 0.1, **sections))
    log = run_scenario(scenario, controller, observer)
    positions, estimates, torques = _loop_on_the_framework_plant(scenario, controller, observer)
    assert np.array_equal(positions, log.position)
    assert np.array_equal(torques, log.torque)
    assert np.array_equal(estimates, log.velocity_estimate)


class EulerArm:
    """A plant written here: the URDF's rigid body, semi-implicit Euler at 20 kHz, nothing else."""

    def __init__(self, model, step):
        self.model, self.step_size = model, step

    def run(self, q, v, tau, duration):
        for _ in range(int(round(duration / self.step_size))):
            v = v + self.step_size * self.model.forward_dynamics(q, v, tau)
            q = q + self.step_size * v
        return q, v


def test_control_loop_tracks_on_a_plant_of_the_test_and_reports_its_estimate():
    loop = ControlLoop.from_config(ROOT / "robots" / "ur5.toml", controller="proposed", observer="tosm")
    config = load_config(ROOT / "robots" / "ur5.toml")
    assert loop.joint_names[0] == "shoulder_pan_joint"
    assert loop.control_period == config.simulation.control_period
    plant = EulerArm(loop.model, 5e-5)
    reference = loop.trajectory.sample(np.array([0.0]))
    q, v = loop.model.configuration(reference.position[0]), reference.velocity[0].copy()
    loop.reset(q, v)
    errors = []
    ticks = int(round(0.2 / loop.control_period))
    for k in range(ticks):
        tau = loop.step(q)
        q, v = plant.run(q, v, tau, loop.control_period)
        desired = loop.trajectory.sample(np.array([(k + 1) * loop.control_period])).position[0]
        errors.append(desired - q)
    errors = np.array(errors)
    assert np.max(np.abs(errors[ticks // 2:])) < 1e-3  # [rad] the exact model: CTC's error is the integrator's
    assert np.max(np.abs(loop.estimate.velocity - v)) < 1e-2


def test_an_explicit_reference_is_followed():
    loop = ControlLoop.from_config(PAPER_CONFIG, controller="ctc", observer="tosm")
    loop.reset([0.1, 0.2])
    tau = loop.step([0.1, 0.2], reference=ReferencePoint(np.array([0.1, 0.2]), np.zeros(2), np.zeros(2)))
    np.testing.assert_allclose(tau, loop.model.gravity(np.array([0.1, 0.2])), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad,message", [
    ([0.1], r"expected 2 values \(joint1, joint2\)"),
    ([0.1, np.nan], "joint 'joint2' is nan: expected a finite number"),
])
def test_bad_measurements_are_refused_by_joint(bad, message):
    loop = ControlLoop.from_config(PAPER_CONFIG, controller="proposed", observer="tosm")
    loop.reset([0.1, 0.2])
    loop.step([0.1, 0.2])
    with pytest.raises(InputError, match=message):
        loop.step(bad)


def test_torque_is_saturated_at_the_limits_and_counted():
    loop = ControlLoop.from_config(ROOT / "robots" / "ur5.toml", controller="ctc", observer="tosm")
    limit = loop.model.effort_limits
    loop = ControlLoop(loop.model, loop.observer, loop.controller, control_period=1e-3,
                       trajectory=loop.trajectory, torque_limit=0.01 * limit)
    loop.reset(loop.model.neutral())
    tau = loop.step(loop.model.neutral())
    assert np.all(np.abs(tau) <= 0.01 * limit + 1e-15) and loop.saturated_ticks.sum() > 0


def test_the_true_velocity_observer_has_no_control_loop():
    with pytest.raises(InputError, match="positions only"):
        ControlLoop.from_config(PAPER_CONFIG, observer="true")


def test_tracking_through_the_loop_matches_the_simulation_of_the_exact_model():
    """The exact model on both sides: the loop's tracking error equals the simulator's (bit for bit)."""
    config = _config(PAPER_CONFIG, 0.2, uncertainty={"position_friction": 0.0, "velocity_sine_amplitude": 0.0,
                                                     "mass_mismatch": 0.0})
    scenario = Scenario.from_config(config)
    log = run_scenario(scenario, "ctc", "tosm")
    positions, _, _ = _loop_on_the_framework_plant(scenario, "ctc", "tosm")
    assert np.array_equal(positions, log.position)
