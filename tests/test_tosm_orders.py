"""The TOSM observer as an exact differentiator: convergence orders in the sample step.

With the exact nominal model and a bounded, smooth disturbance, Levant's
second-order differentiator sampled at step τ has accuracies |x̂2 − x2| ~ τ²
and |ẑ − φ| ~ τ. Dividing τ by 10 should divide the velocity error by about
100 and the ẑ error by about 10: we measure the orders and accept them
within ±0.5 of 2 and 1, for the default ``taylor`` discretisation
(``framework/observers/sliding_mode.py`` explains why plain Euler is not).
"""

from __future__ import annotations

import numpy as np

from framework.observers import TosmObserver
from framework.plant import Plant
from framework.scenario import tosm_gains_from_bound
from framework.uncertainty import Uncertainty, VelocitySineDisturbance


def _max_errors(model, dt: float, discretisation: str = "taylor", duration: float = 4.0) -> tuple[float, float]:
    plant = Plant(model, Uncertainty([VelocitySineDisturbance([0.5, 1.0], [2.0, 2.0])], 2))
    observer = TosmObserver(model, *tosm_gains_from_bound(200.0), discretisation=discretisation)
    q0 = np.array([-0.5, 0.8])
    plant.reset(q0, np.zeros(2))
    observer.reset(q0, np.zeros(2))
    velocity_error, uncertainty_error = 0.0, 0.0
    for k in range(int(round(duration / dt))):
        t = k * dt
        # Open-loop torque: gravity compensation plus a slow excitation.
        tau = model.gravity(plant.position) + np.array([2.0 * np.sin(1.3 * t), 1.0 * np.cos(0.7 * t)])
        plant.step(tau, dt)
        estimate = observer.update(plant.position, tau, dt)
        if plant.time > duration / 2:  # after convergence
            q, v = plant.position, plant.velocity
            phi = plant.acceleration(plant.time, q, v, tau) - model.forward_dynamics(q, v, tau)
            velocity_error = max(velocity_error, np.max(np.abs(estimate.velocity - v)))
            uncertainty_error = max(uncertainty_error, np.max(np.abs(estimate.uncertainty - phi)))
    return velocity_error, uncertainty_error


def test_velocity_error_order_two_and_uncertainty_error_order_one(paper_model):
    # Measured: velocity 5.96e-4 → 6.06e-6 rad/s (order 1.99), ẑ 0.418 → 0.0419 rad/s² (order 1.00).
    coarse = _max_errors(paper_model, 1e-3)
    fine = _max_errors(paper_model, 1e-4)
    velocity_order = np.log10(coarse[0] / fine[0])
    uncertainty_order = np.log10(coarse[1] / fine[1])
    assert 1.5 <= velocity_order <= 2.5, (coarse, fine, velocity_order)
    assert 0.5 <= uncertainty_order <= 1.5, (coarse, fine, uncertainty_order)


def test_explicit_euler_velocity_lags_at_first_order(paper_model):
    """Why ``taylor`` is the default: plain Euler's velocity error is worse and of lower order."""
    coarse = _max_errors(paper_model, 1e-3, "euler")
    fine = _max_errors(paper_model, 1e-4, "euler")
    taylor_fine = _max_errors(paper_model, 1e-4, "taylor")
    assert np.log10(coarse[0] / fine[0]) < 1.75  # measured 1.49
    assert fine[0] > 3 * taylor_fine[0]  # measured 3.3e-5 against 6.1e-6 rad/s
