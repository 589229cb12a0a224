"""Baseline: CTC plus the observer's own uncertainty estimate ẑ.

The TOSM observer's ẑ converges to φ, the part of the acceleration the
nominal model misses (q̈ = f(q, q̇, τ) + φ, eq. 3). CTC makes f = a_ref, so
commanding a_ref − ẑ instead leaves q̈ ≈ a_ref:

    τ = RNEA(q, q̇̂, a_ref − ẑ) = CTC − M(q) ẑ

This measures what the ONN adds over what the observer already knows.
"""

from __future__ import annotations

from .computed_torque import ComputedTorqueController
from .controller import Controller


class ObserverCompensatedController(Controller):
    """Computed torque control with the observer's uncertainty estimate subtracted.

    Args:
        computed_torque: The CTC part (nominal model and gains).
    """

    def __init__(self, computed_torque: ComputedTorqueController):
        self.computed_torque = computed_torque

    def step(self, measured_position, estimate, reference, dt):
        ctc = self.computed_torque
        error, error_rate = ctc.errors(measured_position, estimate, reference)
        a_ref = ctc.reference_acceleration(error, error_rate, reference)
        return ctc.model.inverse_dynamics(measured_position, estimate.velocity, a_ref - estimate.uncertainty)
