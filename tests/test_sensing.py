"""Realistic sensing: the encoder model in a run, observer discretisations, the ẑ baseline."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from framework.config import load_config
from framework.controllers import ComputedTorqueController, Controller, ObserverCompensatedController
from framework.observers import Estimate, FiniteDifferenceObserver, Observer, TosmObserver
from framework.observers.adaptation import balanced_gains
from framework.sensor import PositionSensor
from framework.simulation import run_scenario
from framework.trajectories import Sinusoid
from framework.uncertainty import LoadDisturbance, Uncertainty

from .conftest import PAPER_CONFIG
from .utils import run_one


class ConstantTorque(Controller):
    """A controller written in Python (the loop's generic slot): the arm swings under gravity."""

    def step(self, measured_position, estimate, reference, dt):
        return np.array([1.0, 0.5])


def _observer_run(model, discretisation: str, h: float, duration: float = 0.1) -> np.ndarray:
    """x̂2 at the times 0, 0.01, …, duration of an observer started 0.5 rad/s off."""
    observer = TosmObserver(model, *balanced_gains(50.0), discretisation=discretisation)
    still = Sinusoid([0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [-0.5, 0.8])
    log = run_one(model, observer, ConstantTorque(), still, duration=duration, control_period=h, plant_step=h,
                  initial_position=np.array([-0.5, 0.8]), initial_velocity=np.zeros(2),
                  observer_velocity=np.array([0.5, -0.5]))
    return log.velocity_estimate[::int(round(0.01 / h))]


@pytest.mark.parametrize("discretisation", ["euler", "taylor", "semi-implicit"])
def test_each_discretisation_converges_to_the_continuous_observer(paper_model, discretisation):
    # Reference: the Taylor scheme at 2 µs stands in for the continuous-time observer.
    reference = _observer_run(paper_model, "taylor", 2e-6)
    coarse = np.max(np.abs(_observer_run(paper_model, discretisation, 1e-3) - reference))
    fine = np.max(np.abs(_observer_run(paper_model, discretisation, 1e-4) - reference))
    assert fine < coarse / 3, (coarse, fine)  # measured ratios are given in the README


def test_zhat_baseline_removes_a_constant_disturbance(paper_model):
    # A constant load torque d: CTC settles at e ≈ M⁻¹ d / K_e; CTC − M ẑ should cancel it.
    constant = LoadDisturbance([3.0, 1.0], 0.0, [np.pi / 2, np.pi / 2])  # A sin(π/2) = A
    reference = Sinusoid([0.3, 0.3], [1.0, 1.5], [0, 0], [-0.5, 0.5], ramp_time=0.5)

    def final_error(make_controller):
        observer = TosmObserver(paper_model, *balanced_gains(50.0))
        start = reference.sample(np.array([0.0])).position[0]
        log = run_one(paper_model, observer, make_controller(), reference, duration=4.0, control_period=1e-3,
                      plant_step=1e-4, initial_position=start, initial_velocity=np.zeros(2),
                      observer_velocity=np.zeros(2), uncertainty=Uncertainty([constant], 2))
        return np.sqrt(np.mean(log.tracking_error[log.time >= 2.0] ** 2, axis=0))

    ctc = final_error(lambda: ComputedTorqueController(paper_model, 100, 20))
    compensated = final_error(lambda: ObserverCompensatedController(ComputedTorqueController(paper_model, 100, 20)))
    assert np.all(compensated < 0.05 * ctc), (compensated, ctc)


def test_sensor_config_reaches_the_run():
    config = load_config(PAPER_CONFIG)
    config = dataclasses.replace(
        config,
        simulation=dataclasses.replace(config.simulation, duration=0.2, control_period=1e-3),
        sensor=dataclasses.replace(config.sensor, counts_per_revolution=2**12, delay=2),
    )
    from framework.scenario import Scenario

    log = run_scenario(Scenario.from_config(config), "ctc", "fd")
    step = 2 * np.pi / 2**12
    counts = log.measured_position / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.array_equal(log.measured_position[2], log.measured_position[0])  # 2-sample delay fills first


def test_sensing_options_on_the_command_line(tmp_path):
    import json

    from framework.cli import main

    out = tmp_path / "run"
    assert main(["track", "--config", str(PAPER_CONFIG), "--duration", "0.2", "--controller", "ctc",
                 "--rate", "1000", "--counts-per-rev", "4096", "--noise", "1e-4", "--delay", "1",
                 "--out", str(out)]) == 0
    settings = json.loads((out / "metrics.json").read_text())["settings"]
    assert settings["simulation"]["control_period"] == 1e-3 and settings["simulation"]["plant_step"] == 1e-4
    assert settings["sensor"]["counts_per_revolution"] == 4096 and settings["sensor"]["noise"] == 1e-4
    assert settings["sensor"]["delay"] == 1
    series = np.load(out / "ctc_tosm.npz")
    assert len(series["time"]) == 201  # 0.2 s at 1 kHz
    assert main(["track", "--config", str(PAPER_CONFIG), "--rate", "-5", "--out", str(out)]) == 2


class PythonFiniteDifference(Observer):
    """The finite-difference observer written in Python, as a user would write an observer."""

    def __init__(self, model, cutoff):
        self.model, self.alpha_time = model, 1.0 / (2.0 * np.pi * cutoff)

    def reset(self, position, velocity):
        self.position, self.velocity = position.copy(), velocity.copy()
        return Estimate(self.position, self.velocity, np.zeros_like(velocity))

    def update(self, measured_position, torque, dt):
        raw = self.model.difference(self.position, measured_position) / dt
        self.velocity = self.velocity + dt / (self.alpha_time + dt) * (raw - self.velocity)
        self.position = measured_position.copy()
        return Estimate(self.position, self.velocity, np.zeros_like(self.velocity))


def test_a_python_observer_runs_in_the_loop_and_matches_the_kernel_it_restates(paper_model):
    """The generic slot: a user's observer in Python, beside the kernels, gives the kernel's numbers (the
    same equations in another operation order: within 1e-9)."""
    reference = Sinusoid([0.3, 0.3], [1.0, 1.5], [0, 0], [-0.5, 0.5], ramp_time=0.5)
    start = reference.sample(np.array([0.0])).position[0]
    logs = []
    for observer in (FiniteDifferenceObserver(paper_model, 200.0), PythonFiniteDifference(paper_model, 200.0)):
        logs.append(run_one(paper_model, observer, ComputedTorqueController(paper_model, 100, 20), reference,
                            duration=0.5, control_period=1e-3, plant_step=1e-4, initial_position=start,
                            initial_velocity=np.zeros(2), observer_velocity=np.zeros(2),
                            sensor=PositionSensor(paper_model, resolution=np.full(2, 2 * np.pi / 2 ** 16))))
    assert logs[0].meta["blocks"] == "kernels"
    assert logs[1].meta["blocks"] == "kernels, with PythonFiniteDifference in Python"
    np.testing.assert_allclose(logs[1].velocity_estimate, logs[0].velocity_estimate, rtol=0, atol=1e-9)
    np.testing.assert_allclose(logs[1].position, logs[0].position, rtol=0, atol=1e-9)
