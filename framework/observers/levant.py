"""Levant's robust exact differentiator of order 2: a model-free velocity observer.

On the measured position alone (no model, so no dependence on the
controller's model being right), per joint, with e1 = y ⊖ x̂1:

    x̂1' = x̂2 + k1 |e1|^(2/3) sign(e1)
    x̂2' = x̂3 + k2 |e1|^(1/3) sign(e1)
    x̂3' = k3 sign(e1)

It is exact, after a finite time, for any q whose third derivative is
bounded by L: |q⃛| ≤ L. The gains are Levant's balanced set for that bound,
k1 = 2 L^(1/3), k2 = 2.12 L^(2/3), k3 = 1.1 L, with L derived from the
reference motion (``defaults.motion_bound``). x̂3 estimates q̈; it is not an
estimate of the model's uncertainty, so ``Estimate.uncertainty`` stays zero.
Discretised like the TOSM observer (``sliding_mode.py``), with f = 0.
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from ..kernels.observers import LEVANT
from ..model import RobotModel
from ..registry import OBSERVERS
from .adaptation import balanced_gains
from .sliding_mode import SlidingModeObserver, per_dof


@OBSERVERS.register("levant", "Levant's model-free robust exact differentiator of order 2")
class LevantDifferentiator(SlidingModeObserver):
    """Model-free second-order sliding-mode differentiator.

    Args:
        model: The robot model, for ⊕ and ⊖ on the configuration manifold only.
        k1: Gain on |e1|^(2/3) per joint [rad^(1/3)/s].
        k2: Gain on |e1|^(1/3) per joint [rad^(2/3)/s²].
        k3: Gain on sign(e1) per joint [rad/s³].
        discretisation: ``taylor`` (default), ``euler`` or ``semi-implicit``.
        substeps: Internal steps per sample interval.
    """

    kind = LEVANT
    uses_model = False

    def __init__(self, model: RobotModel, k1: ArrayLike, k2: ArrayLike,
                 k3: ArrayLike, discretisation: str = "taylor", substeps: int = 1):
        self.k1, self.k2, self.k3 = (per_dof(k, model.nv) for k in (k1, k2, k3))
        super().__init__(model, discretisation, substeps)

    @classmethod
    def from_config(cls, scenario: Any) -> LevantDifferentiator:
        """The differentiator for the motion's bound on |q⃛| (``scenario.motion_bound``), with the TOSM
        observer's discretisation, adapted on line (its gains are always derived)."""
        section = scenario.config.observers.tosm
        observer = cls(scenario.nominal_model, *balanced_gains(scenario.motion_bound),
                       discretisation=section.discretisation)
        return observer.adapt_if_derived(scenario, True, scenario.motion_bound)
