"""What the TOSM and SOSM observers share: a model-based sliding-mode differentiator.

Both have the form, per joint, with e1 = y ⊖ x̂1 the output error,

    x̂1' = x̂2 + u1(e1)
    x̂2' = f(y, x̂2, τ) + ẑ + u2(e1)
    ẑ'  = u3(e1)            (TOSM only; the SOSM has no ẑ)

where f is the nominal forward dynamics (ABA) and u1, u2, u3 the injection
terms each observer defines. Two discretisations between samples k → k+1,
with the sample y_k and the torque τ_k held:

* ``euler``: x̂ ← x̂ + dt · x̂'. Its position update misses the dt²/2 · x̂2'
  term, so x̂2 absorbs it and lags by about dt/2 · q̈: a velocity error
  O(dt) even when everything else is exact;
* ``taylor`` (default): each state also takes the second-order term of
  the chain of integrators, x̂1 ← x̂1 + dt x̂1' + dt²/2 x̂2',
  x̂2 ← x̂2 + dt x̂2' + dt²/2 ẑ'. With an exact model this recovers the
  exact differentiator's accuracies, velocity error O(dt²) and ẑ error
  O(dt) (tests/test_tosm_orders.py measures both orders).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence

import numpy as np

from ..exceptions import ConfigError
from ..model import RobotModel
from .observer import Estimate, Observer

DISCRETISATIONS = ("taylor", "euler")


def per_dof(value: float | Sequence[float], nv: int) -> np.ndarray:
    """A scalar or per-joint gain as an array of ``nv`` entries."""
    return np.broadcast_to(np.asarray(value, dtype=float), (nv,)).copy()


class SlidingModeObserver(Observer):
    """Model-based sliding-mode observer; subclasses give the injection terms.

    Args:
        model: The controller's (nominal) model, used for f(y, x̂2, τ).
        discretisation: ``taylor`` or ``euler`` (see the module docstring).
    """

    def __init__(self, model: RobotModel, discretisation: str = "taylor"):
        if discretisation not in DISCRETISATIONS:
            raise ConfigError(f'discretisation "{discretisation}" is not one of {list(DISCRETISATIONS)}')
        self.model = model
        self.discretisation = discretisation
        self.reset(model.neutral(), np.zeros(model.nv))

    @abstractmethod
    def injections(self, e1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Injection terms (u1, u2, u3) for the output error e1; u3 None if no ẑ."""

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        self.position = np.array(position, dtype=float)  # x̂1
        self.velocity = np.array(velocity, dtype=float)  # x̂2
        self.uncertainty = np.zeros(self.model.nv)  # ẑ
        self.last_measurement = self.position.copy()
        return Estimate(self.position, self.velocity, self.uncertainty)

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        y = self.last_measurement
        u1, u2, u3 = self.injections(self.model.difference(self.position, y))
        position_rate = self.velocity + u1
        velocity_rate = self.model.forward_dynamics(y, self.velocity, torque) + self.uncertainty + u2
        if self.discretisation == "taylor":
            position_step = dt * position_rate + (0.5 * dt * dt) * velocity_rate
            velocity_step = dt * velocity_rate + (0.5 * dt * dt) * u3 if u3 is not None else dt * velocity_rate
        else:
            position_step = dt * position_rate
            velocity_step = dt * velocity_rate
        self.position = self.model.integrate(self.position, position_step)
        self.velocity = self.velocity + velocity_step
        if u3 is not None:
            self.uncertainty = self.uncertainty + dt * u3
        self.last_measurement = np.array(measured_position, dtype=float)
        return Estimate(self.position, self.velocity, self.uncertainty)
