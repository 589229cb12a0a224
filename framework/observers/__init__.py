"""Joint velocity observers: TOSM (the paper's), SOSM, Levant's differentiator, finite difference, true velocity."""

from .adaptation import GainAdaptation
from .finite_difference import FiniteDifferenceObserver
from .levant import LevantDifferentiator
from .observer import Estimate, Observer
from .sliding_mode import DISCRETISATIONS, SlidingModeObserver
from .sosm import SosmObserver
from .tosm import TosmObserver
from .true_velocity import TrueVelocity

__all__ = [
    "DISCRETISATIONS",
    "Estimate",
    "FiniteDifferenceObserver",
    "GainAdaptation",
    "LevantDifferentiator",
    "Observer",
    "SlidingModeObserver",
    "SosmObserver",
    "TosmObserver",
    "TrueVelocity",
]
