"""Joint velocity observers: TOSM (the paper's), SOSM, Levant's differentiator, finite difference, true velocity.

Each observer registers itself (framework/registry.py) in its own module, and this package imports every
module it holds: ``OBSERVERS`` (the registry) then names them all for configs, studies and the command line,
a new file included. Each class builds itself from a scenario (``from_config``).
"""

import importlib
import pkgutil

from ..registry import OBSERVERS
from .adaptation import GainAdaptation
from .finite_difference import FiniteDifferenceObserver
from .levant import LevantDifferentiator
from .observer import Estimate, Observer
from .sliding_mode import DISCRETISATIONS, SlidingModeObserver
from .sosm import SosmObserver
from .tosm import TosmObserver
from .true_velocity import TrueVelocity

for _module in pkgutil.iter_modules(__path__):  # every observer's file, so that each registers itself
    importlib.import_module(f"{__name__}.{_module.name}")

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
