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
  O(dt) (tests/test_tosm_orders.py measures both orders);
* ``semi-implicit``: the Taylor step with the output-error injection taken
  at the *end* of the step (in the spirit of Acary and Brogliato's implicit
  discretisation of sliding modes): the new error e⁺ solves
  e⁺ + dt k1 |e⁺|^α sign(e⁺) = e1 − dt x̂2 − dt²/2 (f + ẑ), which has one
  root and no overshoot however large dt k1 is; u2 and u3 then use e⁺.

``substeps`` > 1 splits each sample interval into that many internal steps
with the sample and the torque held (one ABA call per internal step).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence

import numpy as np

from .. import libm
from ..exceptions import ConfigError
from ..model import RobotModel
from .observer import Estimate, Observer

DISCRETISATIONS = ("taylor", "euler", "semi-implicit")


def per_dof(value: float | Sequence[float], nv: int) -> np.ndarray:
    """A scalar or per-joint gain as an array of ``nv`` entries."""
    return np.broadcast_to(np.asarray(value, dtype=float), (nv,)).copy()


class SlidingModeObserver(Observer):
    """Model-based sliding-mode observer; subclasses give the injection terms.

    Subclasses set ``k1`` (the gain of the position injection k1 |e1|^α sign e1)
    and ``position_exponent`` α, and give all injection terms.

    Args:
        model: The controller's (nominal) model, used for f(y, x̂2, τ).
        discretisation: ``taylor``, ``euler`` or ``semi-implicit`` (module docstring).
        substeps: Internal steps per sample interval (≥ 1).
    """

    k1: np.ndarray
    position_exponent: float

    def __init__(self, model: RobotModel, discretisation: str = "taylor", substeps: int = 1):
        if discretisation not in DISCRETISATIONS:
            raise ConfigError(f'discretisation "{discretisation}" is not one of {list(DISCRETISATIONS)}')
        if substeps < 1:
            raise ConfigError(f"observer substeps must be at least 1, got {substeps}")
        self.model = model
        self.discretisation = discretisation
        self.substeps = int(substeps)
        self.reset(model.neutral(), np.zeros(model.nv))

    @abstractmethod
    def injections(self, e1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Injection terms (u1, u2, u3) for the output error e1; u3 None if no ẑ."""

    def implicit_error(self, predicted: np.ndarray, h: float) -> np.ndarray:
        """The e solving e + h k1 |e|^α sign(e) = predicted, per joint (α = 2/3 or 1/2)."""
        c = h * self.k1
        target = np.abs(predicted)
        if self.position_exponent == 0.5:  # e = z², z² + c z = |r|
            z = 0.5 * (np.sqrt(c * c + 4.0 * target) - c)
            return np.sign(predicted) * z * z
        # α = 2/3: e = z³, z³ + c z² = |r|; convex in z ≥ 0, so Newton from above converges monotonically.
        z = libm.cbrt(target)
        for _ in range(30):
            g = z * z * (z + c) - target
            step = g / np.maximum(z * (3.0 * z + 2.0 * c), 1e-300)
            z = np.maximum(z - step, 0.0)
            if np.all(np.abs(step) <= 1e-14 * np.maximum(z, 1e-300)):
                break
        return np.sign(predicted) * z * z * z

    def reset(self, position: np.ndarray, velocity: np.ndarray) -> Estimate:
        self.position = np.array(position, dtype=float)  # x̂1
        self.velocity = np.array(velocity, dtype=float)  # x̂2
        self.uncertainty = np.zeros(self.model.nv)  # ẑ
        self.last_measurement = self.position.copy()
        return Estimate(self.position, self.velocity, self.uncertainty)

    def update(self, measured_position: np.ndarray, torque: np.ndarray, dt: float) -> Estimate:
        h = dt / self.substeps
        for _ in range(self.substeps):
            self._step(self.last_measurement, torque, h)
        self.last_measurement = np.array(measured_position, dtype=float)
        return Estimate(self.position, self.velocity, self.uncertainty)

    def _step(self, y: np.ndarray, torque: np.ndarray, h: float) -> None:
        """One internal step of length h [s] with the sample y and the torque held."""
        e1 = self.model.difference(self.position, y)
        nominal = self.model.forward_dynamics(y, self.velocity, torque) + self.uncertainty
        if self.discretisation == "semi-implicit":
            e_next = self.implicit_error(e1 - h * self.velocity - (0.5 * h * h) * nominal, h)
            _, u2, u3 = self.injections(e_next)
            velocity_rate = nominal + u2
            velocity_step = h * velocity_rate + ((0.5 * h * h) * u3 if u3 is not None else 0.0)
            self.position = self.model.integrate(self.position, e1 - e_next)
        else:
            u1, u2, u3 = self.injections(e1)
            position_rate = self.velocity + u1
            velocity_rate = nominal + u2
            if self.discretisation == "taylor":
                position_step = h * position_rate + (0.5 * h * h) * velocity_rate
                velocity_step = h * velocity_rate + ((0.5 * h * h) * u3 if u3 is not None else 0.0)
            else:
                position_step = h * position_rate
                velocity_step = h * velocity_rate
            self.position = self.model.integrate(self.position, position_step)
        self.velocity = self.velocity + velocity_step
        if u3 is not None:
            self.uncertainty = self.uncertainty + h * u3
