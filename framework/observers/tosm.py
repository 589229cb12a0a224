"""Third-order sliding-mode (TOSM) observer, eq. (5) of the paper.

The printed eq. (5) is garbled; it is read as Levant's non-recursive
second-order differentiator with the nominal model as a feed-forward, per
joint, with e1 = y ⊖ x̂1 the output error (docs/paper.md):

    x̂1' = x̂2 + k1 |e1|^(2/3) sign(e1)
    x̂2' = f(y, x̂2, τ) + k2 |e1|^(1/3) sign(e1) + ẑ
    ẑ'  = k3 sign(e1)

f(y, x̂2, τ) = M⁻¹(y)(τ − H(y, x̂2)) is the nominal forward dynamics. Once
e1 and its derivative vanish, ẑ equals the lumped uncertainty φ of eq. (3)
in acceleration units (eq. 8). Discretisation: see ``sliding_mode.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from numpy.typing import ArrayLike

from ..config import MAX_SUBSTEPS, PerJoint, choice, positive
from ..kernels.observers import TOSM
from ..model import RobotModel
from ..registry import OBSERVERS
from .adaptation import balanced_gains
from .sliding_mode import DISCRETISATIONS, SlidingModeObserver, per_dof, stated_or_derived


@dataclass(frozen=True)
class TosmSection:
    """TOSM observer gains (docs/paper.md: the reading of eq. 5); unset: derived from the bound L."""

    k1: PerJoint | None = field(default=None, metadata=positive())  # on |e1|^(2/3) [rad^(1/3)/s]; unset: 2 L^(1/3)
    k2: PerJoint | None = field(default=None, metadata=positive())  # on |e1|^(1/3) [rad^(2/3)/s²]; unset: 2.12 L^⅔
    k3: PerJoint | None = field(default=None, metadata=positive())  # on sign(e1) [rad/s³]; unset: 1.1 L
    discretisation: str = field(default="taylor", metadata=choice(*DISCRETISATIONS))  # observers/sliding_mode.py
    substeps: int = field(default=1, metadata=positive(at_most=MAX_SUBSTEPS))  # internal steps per sample


@OBSERVERS.register("tosm", "the paper's third-order sliding-mode observer", section=TosmSection, default=True)
class TosmObserver(SlidingModeObserver):
    """Third-order sliding-mode velocity and uncertainty observer.

    Args:
        model: The controller's (nominal) model, used for f(y, x̂2, τ).
        k1: Gain on |e1|^(2/3) per joint [rad^(1/3)/s].
        k2: Gain on |e1|^(1/3) per joint [rad^(2/3)/s²].
        k3: Gain on sign(e1) per joint [rad/s³].
        discretisation: ``taylor`` (default), ``euler`` or ``semi-implicit``.
        substeps: Internal steps per sample interval.
    """

    estimates_uncertainty = True
    kind = TOSM

    def __init__(self, model: RobotModel, k1: ArrayLike, k2: ArrayLike,
                 k3: ArrayLike, discretisation: str = "taylor", substeps: int = 1):
        self.k1, self.k2, self.k3 = (per_dof(k, model.nv) for k in (k1, k2, k3))
        super().__init__(model, discretisation, substeps)

    @classmethod
    def from_config(cls, scenario: Any) -> TosmObserver:
        """The observer of ``[observers.tosm]`` on the scenario's nominal model: the gains it states, Levant's
        balanced set for the bound L (``scenario.uncertainty_bound``) where it leaves them out, then adapted
        on line beside a model-free twin whose bound is the motion's (adaptation.py)."""
        section = scenario.config.observers.tosm
        given = (section.k1, section.k2, section.k3)
        k1, k2, k3 = stated_or_derived(scenario, given, balanced_gains, "tosm")
        observer = cls(scenario.nominal_model, k1, k2, k3, discretisation=section.discretisation,
                       substeps=section.substeps)
        return observer.adapt_if_derived(scenario, None in given, scenario.uncertainty_bound,
                                         scenario.motion_bound)
