"""The Kalman-filter velocity observer: its gain against the Riccati recursion, its kernel against its equations,
and its estimate against the finite difference's on a quantised arm."""

from __future__ import annotations

import numpy as np
import pytest

from framework.config import ConfigError, from_dict
from framework.kernels import observers
from framework.layout import KF, PF, SF
from framework.metrics import finite_difference_metrics, velocity_metrics
from framework.observers.kalman import KalmanObserver, steady_state_gain
from framework.scenario import Scenario
from framework.simulation import run_scenario
from framework.studies.track import config_for, with_overrides

from .utils import state_for


def _recursion(period, density, variance, steps):
    """The Riccati recursion itself, predict then update, from P = Q, for ``steps`` samples."""
    T = period
    F = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    Q = density * np.array([[T ** 5 / 20, T ** 4 / 8, T ** 3 / 6], [T ** 4 / 8, T ** 3 / 3, T ** 2 / 2],
                            [T ** 3 / 6, T ** 2 / 2, T]])
    P = Q.copy()
    for _ in range(steps):
        predicted = F @ P @ F.T + Q
        gain = predicted[:, 0] / (predicted[0, 0] + variance)
        P = predicted - np.outer(gain, predicted[0])
    return gain


@pytest.mark.parametrize("period,jerk,noise", [(1e-4, 100.0, 1e-9), (1e-3, 300.0, 2.8e-5), (2e-3, 30.0, 1e-4)])
def test_the_steady_state_gain_is_the_limit_of_the_riccati_recursion(period, jerk, noise):
    """The doubling algorithm's gain against 20 000 steps of the recursion, to 1e-10."""
    ours = steady_state_gain(period, jerk * jerk * period, noise * noise)
    np.testing.assert_allclose(ours, _recursion(period, jerk * jerk * period, noise * noise, 20_000), rtol=1e-10)


def test_the_kernel_predicts_and_corrects_as_the_filter_writes_it(paper_model):
    """One sample: x̂ ← F x̂ + K (y − H F x̂) per joint, to rounding."""
    rng = np.random.default_rng(4)
    state = state_for(paper_model)
    params = state.params
    x1, x2, x3, y = rng.normal(size=(4, 2))
    gains = rng.uniform(0.1, 1.0, (3, 2)) * [[1.0], [100.0], [1e4]]
    dt = 1e-3
    C, T = state.C, state.T
    C[SF.X1, 0], T[SF.X2, 0], T[SF.X3, 0], C[SF.SAMPLE, 0] = x1, x2, x3, y
    params.P[PF.CONTROL_PERIOD, 0] = dt
    params.T[PF.KALMAN_GAIN0, 0], params.T[PF.KALMAN_GAIN1, 0], params.T[PF.KALMAN_GAIN2, 0] = gains
    params.I[KF.OBSERVER, 0] = observers.KALMAN
    observers.sampled_step(*state.arrays)
    predicted = np.array([x1 + dt * x2 + dt * dt / 2 * x3, x2 + dt * x3, x3])
    innovation = y - predicted[0]
    expected = predicted + gains * innovation
    np.testing.assert_allclose([C[SF.X1, 0], T[SF.X2, 0], T[SF.X3, 0]], expected, rtol=1e-13, atol=1e-15)


def test_a_constant_acceleration_is_tracked_without_error_once_the_filter_has_settled(paper_model):
    """The model is exact on a parabola: sampled without noise, the velocity estimate converges to q̇ = a t
    (within 1e-9 rad/s after 2 s at 1 kHz)."""
    state = state_for(paper_model)
    params = state.params
    dt, a = 1e-3, np.array([0.4, -1.1])
    params.I[KF.OBSERVER, 0] = observers.KALMAN
    params.P[PF.CONTROL_PERIOD, 0] = dt
    gains = KalmanObserver(paper_model, 50.0, 1e-6).gains(dt)
    params.T[PF.KALMAN_GAIN0, 0], params.T[PF.KALMAN_GAIN1, 0], params.T[PF.KALMAN_GAIN2, 0] = gains
    steps = 2000
    for k in range(1, steps + 1):
        state.C[SF.SAMPLE, 0] = 0.5 * a * (k * dt) ** 2
        observers.sampled_step(*state.arrays)
    np.testing.assert_allclose(state.T[SF.X2, 0], a * steps * dt, rtol=0, atol=1e-9)
    np.testing.assert_allclose(state.T[SF.X3, 0], a, rtol=0, atol=1e-6)


def test_the_config_table_sets_the_noise_model():
    config = from_dict({"observers": {"kalman": {"jerk": 40.0, "noise": [1e-4, 2e-4]}}})
    assert config.observers.kalman.jerk == 40.0 and config.observers.kalman.noise == (1e-4, 2e-4)
    with pytest.raises(ConfigError, match="observers.kalman.gain"):
        from_dict({"observers": {"kalman": {"gain": 1.0}}})
    with pytest.raises(ConfigError, match="observers.kalman.jerk"):
        from_dict({"observers": {"kalman": {"jerk": -1.0}}})


def test_on_a_quantised_arm_the_filter_beats_the_finite_difference():
    """ur5 at 1 kHz through a 2¹⁶-count encoder, CTC, 2 s: the filter's velocity RMS error is below the
    finite difference's on every joint (the same samples)."""
    config = with_overrides(config_for(robot="ur5"), duration=2.0, rate_hz=1000.0, counts_per_revolution=2 ** 16)
    scenario = Scenario.from_config(config)
    log = run_scenario(scenario, "ctc", "kalman")
    assert log.diverged is None
    ours = np.array(velocity_metrics(log, 1.0)["rms"])
    cutoff = scenario.config.observers.finite_difference.cutoff_frequency
    fd = np.array(finite_difference_metrics(log, scenario.nominal_model, cutoff, 1.0)["rms"])
    assert np.all(ours < fd), (ours, fd)
