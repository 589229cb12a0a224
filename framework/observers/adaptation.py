"""On-line adaptation of the sliding-mode observers to the plant they meet.

A sliding-mode observer's gains come from a bound L on the rate of what its
model misses (φ̇ for TOSM and SOSM, q⃛ for Levant's differentiator). A bound
derived from the controller's model and the framework's own uncertainty is
a guess about a plant nobody has measured; a real arm's rotor inertia,
damping and dry friction can need ten to a thousand times more, or less.
So the gains follow L = ρ L₀, per joint:

    ρ ← ρ (1 + h r_up)    while |e1| > a + c L h³   (the output error exceeds what sliding leaves)
    ρ ← ρ (1 − h r_down)  otherwise,                 L within [L_min, L_max]

with a the sensor's accuracy (resolution + 6σ) and c L h³ the discrete
accuracy (c L h² for the SOSM). Within one excursion of |e1| above that
level, ρ grows thirtyfold at most, or up to 1 (L = L₀) if that is more: a
reading that freezes (a stuck encoder) looks like a plant the observer
cannot follow, and without the cap L would climb to L_max and take seconds
to come down; below L₀ the cap would leave the observer too slow to find
the plant again when the reading resumes. At equilibrium the output error exceeds
a + c L h³ on a fraction r_down / (r_up + r_down) of the steps (0.1 %), so L
settles at the least that keeps the observer sliding, and the noise it
passes on grows only as L^(1/3).

Where the model is far off (a light wrist whose rotor inertia is twenty
times its link's: the model predicts twenty times the acceleration a torque
change gives), the TOSM observer's φ̇ is dominated by the model's error and
needs an L far above what a model-free differentiator needs, whose bound is
on q⃛ alone. The TOSM observer then runs beside its model-free twin
(Levant's differentiator, adapted the same way) and, per joint, the one
whose L is the smaller by a factor two gives the estimate (x̂1, x̂2 and ẑ,
the twin's being its q̈ estimate minus the model's prediction). A controller
that feeds ẑ back (CTC + ẑ) would close a loop through that ẑ, so with it
the TOSM observer runs alone.
Kernels: ``adapted_gains``, ``twin_step`` in framework/kernels/observers.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def balanced_gains(bound: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levant's balanced non-recursive gains for a bound L [rad/s³]: 2 L^(1/3), 2.12 L^(2/3), 1.1 L."""
    bound = np.asarray(bound, dtype=float)
    return 2.0 * bound ** (1 / 3), 2.12 * bound ** (2 / 3), 1.1 * bound


@dataclass(frozen=True)
class GainAdaptation:
    """On-line adaptation of a sliding-mode observer to the plant it meets (kernels ``adapted_gains`` and
    ``twin_step``; docs/sensing.md explains the mechanism and the measurements that chose its numbers).

    The gains follow a bound L = ρ L₀ (L₀: the bound they were derived from): ρ grows at ``rate_up`` while
    the output error exceeds what sliding leaves (``accuracy`` plus the discrete accuracy) and decays at
    ``rate_down`` otherwise, L staying within [``bound_min``, ``bound_max``]. With ``twin_bound`` set, the
    TOSM observer runs beside a model-free twin (Levant's differentiator, its own L₀ ``twin_bound``, adapted
    the same way), and per joint the one that needs the smaller L gives the estimate.

    Attributes:
        bound: L₀ per joint [rad/s³].
        accuracy: How far a sample can be from the true position, per joint [rad or m] (the sensor's).
        twin_bound: The twin's L₀ per joint [rad/s³] (a bound on |q⃛|), or None: no twin.
        rate_up: Growth rate of ρ [1/s].
        rate_down: Decay rate of ρ [1/s].
        bound_min, bound_max: The range of L [rad/s³].
        initial_fraction: ρ at the start.
        episode_growth: The factor ρ can grow by while |e1| stays above what sliding leaves (at least to 1).
    """

    bound: ArrayLike
    accuracy: ArrayLike
    twin_bound: ArrayLike | None = None
    rate_up: float = 1000.0
    rate_down: float = 1.0
    bound_min: float = 1.0
    bound_max: float = 1e7
    initial_fraction: float = 0.01
    episode_growth: float = 30.0
