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

from numpy.typing import ArrayLike

from ..layout import SOSM
from ..model import RobotModel
from .sliding_mode import SlidingModeObserver, per_dof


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
