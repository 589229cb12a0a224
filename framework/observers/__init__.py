"""Joint velocity observers: TOSM (the paper's), SOSM, Levant's differentiator, finite difference, true velocity.

``OBSERVERS`` names them for configs, studies and the command line; each class builds itself from a
scenario (``from_config``).
"""

from .adaptation import GainAdaptation
from .finite_difference import FiniteDifferenceObserver
from .levant import LevantDifferentiator
from .observer import Estimate, Observer
from .sliding_mode import DISCRETISATIONS, SlidingModeObserver
from .sosm import SosmObserver
from .tosm import TosmObserver
from .true_velocity import TrueVelocity

#: The observers by the names the command line, configs and studies use.
OBSERVERS: dict[str, type[Observer]] = {
    "tosm": TosmObserver,
    "sosm": SosmObserver,
    "levant": LevantDifferentiator,
    "fd": FiniteDifferenceObserver,
    "true": TrueVelocity,
}

__all__ = [
    "DISCRETISATIONS",
    "OBSERVERS",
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
