"""With the exact model, no uncertainty and the true velocity, CTC tracks to integration error.

The only error left is the zero-order hold of the torque over a control
period h (the plant itself is integrated by RK4): the error is O(h). We
state the bound at h = 1 ms over 5 s, and check the error falls by at least
a factor 5 when h is divided by 10 (first order would give 10).
"""

from __future__ import annotations

import numpy as np

from framework.controllers import ComputedTorqueController
from framework.observers import TrueVelocity
from framework.trajectories import Sinusoid

from .utils import run_one

PAPER_REFERENCE = Sinusoid([1, 1], [2 / np.pi, 1 / np.pi], [0, np.pi / 2], [-1, 0])


def _max_error(model, period: float) -> float:
    start = PAPER_REFERENCE.sample(np.array([0.0]))
    log = run_one(model, TrueVelocity(model), ComputedTorqueController(model, 20, 100), PAPER_REFERENCE,
                  duration=5.0, control_period=period, plant_step=period,
                  initial_position=start.position[0], initial_velocity=start.velocity[0],
                  observer_velocity=start.velocity[0])
    assert log.diverged is None
    return float(np.max(np.abs(log.tracking_error)))


def test_ctc_with_exact_model_tracks_to_hold_error(paper_model):
    coarse = _max_error(paper_model, 1e-3)
    fine = _max_error(paper_model, 1e-4)
    assert coarse < 1e-4, coarse  # bound at h = 1 ms [rad] (measured 5.3e-5)
    assert fine < coarse / 5, (coarse, fine)
