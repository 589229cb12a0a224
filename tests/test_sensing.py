"""Realistic sensing (issue 7): encoder model, observer discretisations, the ẑ baseline."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from framework.config import load_config
from framework.controllers import ComputedTorqueController, ObserverCompensatedController
from framework.observers import TosmObserver
from framework.plant import Plant
from framework.scenario import tosm_gains_from_bound
from framework.sensor import PositionSensor
from framework.simulation import simulate
from framework.trajectories import Sinusoid
from framework.uncertainty import LoadDisturbance, Uncertainty

from .conftest import PAPER_CONFIG


def test_quantisation_gives_only_multiples_of_the_step(paper_model):
    step = 2 * np.pi / 2**16
    sensor = PositionSensor(paper_model, resolution=np.full(2, step))
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(-3, 3, 2)
        counts = sensor.sample(0.0, q) / step
        np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
        assert np.all(np.abs(sensor.sample(0.0, q) - q) <= step / 2 + 1e-15)


def test_noise_is_reproducible_by_seed(paper_model):
    def readings(seed):
        sensor = PositionSensor(paper_model, noise=np.full(2, 1e-3), seed=seed)
        return np.array([sensor.sample(k * 1e-3, np.zeros(2)) for k in range(100)])

    a, b, c = readings(1), readings(1), readings(2)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    assert 0.7e-3 < np.std(a) < 1.3e-3  # stated σ = 1e-3 rad, 200 draws


def test_delay_returns_the_sample_from_d_ticks_before(paper_model):
    sensor = PositionSensor(paper_model, delay=3)
    out = [sensor.sample(k, np.array([float(k), 0.0]))[0] for k in range(10)]
    assert out == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def _observer_run(model, discretisation: str, h: float, duration: float = 0.1) -> np.ndarray:
    """x̂2 at the times 0, 0.01, …, duration of an observer started 0.5 rad/s off."""
    plant = Plant(model, Uncertainty([], model.nv))
    plant.reset(np.array([-0.5, 0.8]), np.zeros(2))
    observer = TosmObserver(model, *tosm_gains_from_bound(50.0), discretisation=discretisation)
    observer.reset(plant.position, np.array([0.5, -0.5]))
    samples, every = [], int(round(0.01 / h))
    for k in range(int(round(duration / h))):
        if k % every == 0:
            samples.append(observer.velocity.copy())
        tau = np.array([1.0, 0.5])  # constant torque: the arm swings under gravity
        plant.step(tau, h)
        observer.update(plant.position, tau, h)
    return np.array(samples)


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
        plant = Plant(paper_model, Uncertainty([constant], 2))
        observer = TosmObserver(paper_model, *tosm_gains_from_bound(50.0))
        start = reference.sample(np.array([0.0])).position[0]
        log = simulate(plant, observer, make_controller(), reference, duration=4.0, control_period=1e-3,
                       plant_step=1e-4, initial_position=start, initial_velocity=np.zeros(2),
                       observer_velocity=np.zeros(2))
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

    log = Scenario.from_config(config).run("ctc", "fd")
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
