"""Second-order sliding-mode (SOSM) observer, for comparison.

The super-twisting observer of Davila, Fridman and Levant (2005), per joint,
with e1 = y ⊖ x̂1:

    x̂1' = x̂2 + k1 |e1|^(1/2) sign(e1)
    x̂2' = f(y, x̂2, τ) + k2 sign(e1)

Discretised like the TOSM observer (``sliding_mode.py``). Its equivalent
injection k2 sign(e1) is discontinuous, so it provides no usable
uncertainty estimate: ``Estimate.uncertainty`` stays zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..config import MAX_SUBSTEPS, PerJoint, choice, positive
from ..kernels.observers import SOSM
from ..model import RobotModel
from ..registry import OBSERVERS
from .sliding_mode import DISCRETISATIONS, SlidingModeObserver, per_dof, stated_or_derived


@dataclass(frozen=True)
class SosmSection:
    """SOSM (super-twisting) observer gains (docs/paper.md); unset: derived from the bound L."""

    k1: PerJoint | None = field(default=None, metadata=positive())  # on |e1|^(1/2) [rad^(1/2)/s]; unset: 1.5 √L
    k2: PerJoint | None = field(default=None, metadata=positive())  # on sign(e1) [rad/s²]; unset: 1.1 L
    discretisation: str = field(default="taylor", metadata=choice(*DISCRETISATIONS))  # observers/sliding_mode.py
    substeps: int = field(default=1, metadata=positive(at_most=MAX_SUBSTEPS))  # internal steps per sample


def super_twisting_gains(bound: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Davila-Fridman-Levant super-twisting gains for a bound L: k1 = 1.5 √L, k2 = 1.1 L (docs/paper.md)."""
    bound = np.asarray(bound, dtype=float)
    return 1.5 * np.sqrt(bound), 1.1 * bound


@OBSERVERS.register("sosm", "the super-twisting observer", section=SosmSection)
class SosmObserver(SlidingModeObserver):
    """Super-twisting velocity observer.

    Args:
        model: The controller's (nominal) model, used for f(y, x̂2, τ).
        k1: Gain on |e1|^(1/2) per joint [rad^(1/2)/s].
        k2: Gain on sign(e1) per joint [rad/s²].
        discretisation: ``taylor`` (default), ``euler`` or ``semi-implicit``.
        substeps: Internal steps per sample interval.
    """

    kind = SOSM

    def __init__(self, model: RobotModel, k1: ArrayLike, k2: ArrayLike,
                 discretisation: str = "taylor", substeps: int = 1):
        self.k1, self.k2 = (per_dof(k, model.nv) for k in (k1, k2))
        super().__init__(model, discretisation, substeps)

    @classmethod
    def from_config(cls, scenario: Any) -> SosmObserver:
        """The observer of ``[observers.sosm]`` on the scenario's nominal model: the gains it states, or the
        super-twisting set for the bound L where it leaves them out (then adapted on line)."""
        section = scenario.config.observers.sosm
        given = (section.k1, section.k2)
        k1, k2 = stated_or_derived(scenario, given, super_twisting_gains, "sosm")
        observer = cls(scenario.nominal_model, k1, k2, discretisation=section.discretisation,
                       substeps=section.substeps)
        return observer.adapt_if_derived(scenario, None in given, scenario.uncertainty_bound)
