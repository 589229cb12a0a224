"""The TOSM observer as an exact differentiator: convergence orders in the sample step.

With the exact nominal model and a bounded, smooth disturbance, Levant's
second-order differentiator sampled at step h has accuracies |x̂2 − x2| ~ h²
and |ẑ − φ| ~ h. Dividing h by 10 should divide the velocity error by about
100 and the ẑ error by about 10: we measure the orders and accept them
within ±0.5 of 2 and 1, for the default ``taylor`` discretisation
(``framework/observers/sliding_mode.py`` explains why plain Euler is not).

The observer runs in the framework's loop on its kernel, fed by an open-loop
torque from a controller written here in Python (the loop's generic slot).
"""

from __future__ import annotations

import numpy as np
import pytest

from framework.controllers import Controller
from framework.observers import TosmObserver
from framework.observers.adaptation import balanced_gains
from framework.trajectories import Sinusoid
from framework.uncertainty import Uncertainty, VelocitySineDisturbance

from .utils import run_one

DISTURBANCE = VelocitySineDisturbance([0.5, 1.0], [2.0, 2.0])


class OpenLoop(Controller):
    """Gravity compensation of the measured position plus a slow excitation."""

    def __init__(self, model):
        self.model = model
        self.time = 0.0

    def reset(self):
        self.time = 0.0

    def step(self, measured_position, estimate, reference, dt):
        t, self.time = self.time, self.time + dt
        return self.model.gravity(measured_position) + np.array([2.0 * np.sin(1.3 * t), 1.0 * np.cos(0.7 * t)])


def _max_errors(model, dt: float, discretisation: str = "taylor", duration: float = 4.0) -> tuple[float, float]:
    observer = TosmObserver(model, *balanced_gains(200.0), discretisation=discretisation)
    still = Sinusoid([0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [-0.5, 0.8])  # unused by the open-loop controller
    log = run_one(model, observer, OpenLoop(model), still, duration=duration, control_period=dt, plant_step=dt,
                  initial_position=np.array([-0.5, 0.8]), initial_velocity=np.zeros(2),
                  observer_velocity=np.zeros(2), uncertainty=Uncertainty([DISTURBANCE], 2))
    assert log.diverged is None and "OpenLoop in Python" in log.meta["blocks"]
    late = np.nonzero(log.time > duration / 2)[0]  # after convergence
    # Row k + 1 holds the estimate at t_k+1, under the torque τ_k held since t_k: φ = −M⁻¹ d there.
    phi = np.array([model.forward_dynamics(q, v, tau - DISTURBANCE.amplitude * np.sin(DISTURBANCE.frequency * v))
                    - model.forward_dynamics(q, v, tau) for q, v, tau in
                    zip(log.position[late], log.velocity[late], log.torque[late - 1])])
    velocity_error = np.max(np.abs(log.velocity_estimate[late] - log.velocity[late]))
    uncertainty_error = np.max(np.abs(log.uncertainty_estimate[late] - phi))
    return float(velocity_error), float(uncertainty_error)


def test_velocity_error_order_two_and_uncertainty_error_order_one(paper_model):
    coarse = _max_errors(paper_model, 1e-3)
    fine = _max_errors(paper_model, 1e-4)
    velocity_order = np.log10(coarse[0] / fine[0])
    uncertainty_order = np.log10(coarse[1] / fine[1])
    assert 1.5 <= velocity_order <= 2.5, (coarse, fine, velocity_order)
    assert 0.5 <= uncertainty_order <= 1.5, (coarse, fine, uncertainty_order)


@pytest.mark.slow
def test_explicit_euler_velocity_lags_at_first_order(paper_model):
    """Why ``taylor`` is the default: plain Euler's velocity error is worse and of lower order."""
    coarse = _max_errors(paper_model, 1e-3, "euler")
    fine = _max_errors(paper_model, 1e-4, "euler")
    taylor_fine = _max_errors(paper_model, 1e-4, "taylor")
    assert np.log10(coarse[0] / fine[0]) < 1.75
    assert fine[0] > 3 * taylor_fine[0]
