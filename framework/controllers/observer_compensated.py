"""Baseline: CTC plus the observer's own uncertainty estimate ẑ.

The TOSM observer's ẑ converges to φ, the part of the acceleration the
nominal model misses (q̈ = f(q, q̇, τ) + φ, eq. 3). CTC makes f = a_ref, so
commanding a_ref − ẑ instead leaves q̈ ≈ a_ref:

    τ = RNEA(q, q̇̂, a_ref − ẑ) = CTC − M(q) ẑ

This measures what the ONN adds over what the observer already knows.
"""

from __future__ import annotations

from typing import Any

from ..layout import KF, Rows
from ..registry import CONTROLLERS
from .computed_torque import ComputedTorqueController
from .controller import Controller


@CONTROLLERS.register("ctc-z", "CTC minus M ẑ, ẑ the TOSM observer's uncertainty estimate: a baseline for what the ONN "
                      "adds")
class ObserverCompensatedController(Controller):
    """Computed torque control with the observer's uncertainty estimate subtracted.

    Args:
        computed_torque: The CTC part (nominal model and gains).
    """

    def __init__(self, computed_torque: ComputedTorqueController):
        self.computed_torque = computed_torque

    @classmethod
    def from_config(cls, scenario: Any) -> ObserverCompensatedController:
        """CTC of ``[controller]`` with the observer's ẑ subtracted."""
        return cls(ComputedTorqueController.from_config(scenario))

    def write(self, params: Rows, n: int, control_period: float) -> None:
        self.computed_torque.write(params, n, control_period)
        params.I[KF.SUBTRACT_Z, n] = 1
