"""Joint velocity observers: TOSM (the paper's), SOSM, finite difference, true velocity."""

from .finite_difference import FiniteDifferenceObserver
from .observer import Estimate, Observer
from .sliding_mode import DISCRETISATIONS, SlidingModeObserver
from .sosm import SosmObserver
from .tosm import TosmObserver
from .true_velocity import TrueVelocity

__all__ = [
    "DISCRETISATIONS",
    "SlidingModeObserver",
    "Estimate",
    "FiniteDifferenceObserver",
    "Observer",
    "SosmObserver",
    "TosmObserver",
    "TrueVelocity",
]
