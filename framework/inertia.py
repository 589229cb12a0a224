"""A rigid body's inertia as a robot description states it: is it one a body can have, and its repair.

The principal moments a ≤ b ≤ c of any rigid body satisfy c ≤ a + b (the
triangle inequality: a + b − c = 2 ∫ ζ² dm ≥ 0, ζ the coordinate along the axis
of c). A description breaking it states a body that cannot exist. Pinocchio's
RNEA and ABA need only a positive-definite mass matrix, so the framework's
plant runs it as stated (with a note); MuJoCo refuses such a body when it
compiles a file, unless asked to balance it (its ``balanceinertia``: the three
moments set to their mean; framework/urdf_checks.py's ``balanced_urdf`` does
the same to a URDF).
"""

from __future__ import annotations

import numpy as np


def breaks_triangle_inequality(moments: np.ndarray) -> bool:
    """Whether principal moments (ascending) break c ≤ a + b, beyond the rounding of a file's digits."""
    a, b, c = moments
    return bool(c > a + b + 1e-6 * (float(np.max(np.abs(moments))) + 1e-12))

