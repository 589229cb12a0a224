"""What the TOSM, SOSM and Levant observers share: a sliding-mode differentiator.

All have the form, per joint, with e1 = y ⊖ x̂1 the output error,

    x̂1' = x̂2 + u1(e1)
    x̂2' = f(y, x̂2, τ) + ẑ + u2(e1)
    ẑ'  = u3(e1)            (not for the SOSM)

where f is the nominal forward dynamics (ABA; zero for the model-free
Levant differentiator, whose ẑ is then the acceleration estimate) and u1,
u2, u3 the injection terms each observer defines. Three discretisations
between samples k → k+1, with the sample y_k and the torque τ_k held:

* ``euler``: x̂ ← x̂ + h · x̂'. Its position update misses the h²/2 · x̂2'
  term, so x̂2 absorbs it and lags by about h/2 · q̈: a velocity error
  O(h) even when everything else is exact;
* ``taylor`` (default): each state also takes the second-order term of
  the chain of integrators, x̂1 ← x̂1 ⊕ (h x̂1' + h²/2 x̂2'),
  x̂2 ← x̂2 + h x̂2' + h²/2 ẑ'. With an exact model this recovers the
  exact differentiator's accuracies, velocity error O(h²) and ẑ error
  O(h) (tests/test_tosm_orders.py measures both orders);
* ``semi-implicit``: the Taylor step with the output-error injection taken
  at the *end* of the step (in the spirit of Acary and Brogliato's implicit
  discretisation of sliding modes): the new error e⁺ solves
  e⁺ + h k1 |e⁺|^α sign(e⁺) = e1 − h x̂2 − h²/2 (f + ẑ), which has one
  root and no overshoot however large h k1 is; u2 and u3 then use e⁺.

``substeps`` > 1 splits each sample interval into that many internal steps
of h = dt / substeps with the sample and the torque held (one ABA call per
internal step). Kernel: ``sliding_mode_step`` in framework/kernels/observers.py.

With an ``adaptation`` (framework/observers/adaptation.py) the gains follow
a bound L adapted on line, and the TOSM observer can run beside a
model-free twin that takes over the joints where the model is too far off.
"""

from __future__ import annotations

from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ConfigError
from ..kernels.observers import DISCRETISATION_NAMES, TOSM
from ..layout import KF, PF, Rows
from ..model import RobotModel
from .adaptation import GainAdaptation, balanced_gains
from .observer import Observer


def per_dof(value: ArrayLike, nv: int) -> np.ndarray:
    """A scalar or per-joint gain as an array of ``nv`` entries."""
    return np.broadcast_to(np.asarray(value, dtype=float), (nv,)).copy()


def stated_or_derived(scenario: Any, given: tuple, rule: Any, observer: str) -> list[np.ndarray]:
    """Each gain as the config states it, or from ``rule(L)`` (L: ``scenario.uncertainty_bound``) where it is
    left out, per joint."""
    derived = rule(scenario.uncertainty_bound) if None in given else given
    return [scenario.per_joint(g if g is not None else d, f"observers.{observer}.k{i + 1}")
            for i, (g, d) in enumerate(zip(given, derived, strict=True))]


#: The discretisations, by the names configs use (the kernel's, in the order of its constants).
DISCRETISATIONS = DISCRETISATION_NAMES


class SlidingModeObserver(Observer):
    """Sliding-mode observer; subclasses give the kind and the gains k1, k2 (and k3).

    Args:
        model: The model for f(y, x̂2, τ) (the controller's nominal model), or for ⊕/⊖ only (Levant).
        discretisation: ``taylor``, ``euler`` or ``semi-implicit`` (module docstring).
        substeps: Internal steps per sample interval (≥ 1).
    """

    #: The kind in framework/layout.py (TOSM, SOSM, LEVANT): which equations its kernel steps.
    kind: int
    uses_model = True
    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray

    #: Gain adaptation (None: fixed gains).
    adaptation: GainAdaptation | None = None

    def __init__(self, model: RobotModel, discretisation: str = "taylor", substeps: int = 1):
        if discretisation not in DISCRETISATIONS:
            raise ConfigError(f'discretisation "{discretisation}" is not one of {list(DISCRETISATIONS)}')
        if substeps < 1:
            raise ConfigError(f"observer substeps must be at least 1, got {substeps}")
        for name in ("k1", "k2", "k3"):
            gain = getattr(self, name, None)
            if gain is not None and not np.all(np.isfinite(gain) & (gain >= 0)):
                raise ConfigError(f"observer gain {name} must be finite and ≥ 0, got {gain.tolist()}")
        self.model = model
        self.discretisation = discretisation
        self.internal_steps = int(substeps)

    @property
    def substeps(self) -> int:
        """Internal steps per sample interval (the config's ``substeps``)."""
        return self.internal_steps

    def adapt_if_derived(self, scenario: Any, derived: bool, bound: ArrayLike, twin_bound: ArrayLike | None = None
                         ) -> Self:
        """Give the observer its on-line gain adaptation (adaptation.py) if its gains were derived from a bound
        the config does not state and ``observers.adaptive_gains`` is on; returns the observer."""
        section = scenario.config.observers
        if section.adaptive_gains and derived and section.uncertainty_bound is None:
            twin = twin_bound if section.model_free_twin else None
            self.adaptation = GainAdaptation(bound, scenario.sensor().accuracy, twin)
        return self

    def write(self, params: Rows, n: int, control_period: float) -> None:
        I, P, T = params.I, params.P, params.T
        I[KF.OBSERVER, n], I[KF.INTERNAL_STEPS, n] = self.kind, self.internal_steps
        I[KF.USES_MODEL, n] = self.uses_model
        I[KF.DISCRETISATION, n] = DISCRETISATION_NAMES.index(self.discretisation)
        P[PF.OBSERVER_STEP, n] = control_period / self.internal_steps
        T[PF.K1, n], T[PF.K2, n] = self.k1, self.k2
        T[PF.K3, n] = getattr(self, "k3", 0.0)
        adaptation = self.adaptation
        I[KF.ADAPTIVE, n] = adaptation is not None
        if adaptation is None:
            return
        nv = self.model.nv
        T[PF.ACCURACY, n] = adaptation.accuracy
        P[PF.ADAPT_UP, n], P[PF.ADAPT_DOWN, n] = adaptation.rate_up, adaptation.rate_down
        P[PF.ADAPT_EPISODE, n] = adaptation.episode_growth
        # ρ's bounds and start (ρ itself is the kernel's), the observer's and, with a twin, the twin's
        rows = [((PF.SCALE_MIN, PF.SCALE_MAX, PF.SCALE_START),
                 np.broadcast_to(np.asarray(adaptation.bound, dtype=float), (nv,)))]
        twin_bound = adaptation.twin_bound if self.kind == TOSM else None  # the twin is the TOSM observer's
        I[KF.TWIN, n] = twin_bound is not None
        if twin_bound is not None:
            twin_bound = np.broadcast_to(np.asarray(twin_bound, dtype=float), (nv,))
            T[PF.KF1, n], T[PF.KF2, n], T[PF.KF3, n] = balanced_gains(twin_bound)
            rows.append(((PF.SCALE_MIN_F, PF.SCALE_MAX_F, PF.SCALE_START_F), twin_bound))
        for (lowest, highest, start), size in rows:
            low, high = adaptation.bound_min / size, adaptation.bound_max / size
            T[lowest, n], T[highest, n] = low, high
            T[start, n] = np.clip(adaptation.initial_fraction, low, high)
