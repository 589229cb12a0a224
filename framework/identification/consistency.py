"""Physical consistency: the nearest parameters (in the fit's own metric) that a real payload and real drives have.

A least-squares estimate can be a body no matter makes (a negative mass, moments breaking the triangle
inequality) or a drive that feeds energy in (negative damping). :func:`project` returns

    θ* = argmin ½ (θ − θ̂)ᵀ H (θ − θ̂)   subject to  J(π) ⪰ 0,  a ≥ 0,  b ≥ 0,  F ≥ 0

(J: the pseudo-inertia of the payload and of each link identified, framework/identification/regressor.py; H:
the fit's information matrix, so that θ* is the constrained least-squares estimate itself, not a guess near
it). The problem is convex; it is solved by a log-barrier interior-point method with Newton steps (numpy
only): −log det J and −Σ log x keep every iterate strictly inside, and the barrier weight shrinks until its
bound on the gap to the optimum, (4 × bodies + 3 nv) / t, is below ``tolerance``.
"""

from __future__ import annotations

import numpy as np

from .regressor import ParameterLayout, parameters_of_pseudo_inertia, pseudo_inertia

#: The derivatives ∂J/∂π_k of the pseudo-inertia (J is linear in π).
_BASIS = np.array([pseudo_inertia(np.eye(10)[k]) for k in range(10)])


def is_consistent(theta: np.ndarray, layout: ParameterLayout, tolerance: float = 0.0) -> bool:
    """Whether each body of θ has a positive semidefinite pseudo-inertia and a positive mass, and every drive term is
    ≥ 0 (each up to ``tolerance`` times its group's scale)."""
    theta = np.asarray(theta, dtype=float)
    drives = theta[layout.drives]
    scale = max(float(np.max(np.abs(drives), initial=0.0)), 1e-300)
    if np.any(drives < -tolerance * scale):
        return False
    for body in layout.bodies:
        J = pseudo_inertia(theta[body])
        eig = np.linalg.eigvalsh(J)
        if not (J[3, 3] > 0 and eig[0] >= -tolerance * max(eig[-1], 1e-300)):
            return False
    return True


def _interior(theta: np.ndarray, layout: ParameterLayout) -> np.ndarray:
    """A strictly feasible point near θ: the drive terms lifted above 0, the pseudo-inertia's eigenvalues above a
    small share of its largest."""
    x = np.array(theta, dtype=float)
    drives = x[layout.drives]
    floor = 1e-6 * max(float(np.max(np.abs(drives), initial=0.0)), 1e-12)
    x[layout.drives] = np.maximum(drives, 0.0) + floor
    for body in layout.bodies:
        J = pseudo_inertia(x[body])
        eig, vectors = np.linalg.eigh(J)
        top = max(float(np.max(np.abs(eig))), 1e-12)
        eig = np.maximum(eig, 1e-3 * top)
        x[body] = parameters_of_pseudo_inertia(vectors @ np.diag(eig) @ vectors.T)
    return x


def _barrier(x: np.ndarray, layout: ParameterLayout) -> tuple[float, np.ndarray, np.ndarray] | None:
    """−log det J − Σ log x_drive, its gradient and Hessian at x; None outside the interior."""
    n = len(x)
    drives = x[layout.drives]
    if np.any(drives <= 0):
        return None
    value = -float(np.sum(np.log(drives)))
    gradient, hessian = np.zeros(n), np.zeros((n, n))
    i = np.arange(layout.drives.start, layout.drives.stop)
    gradient[i] = -1.0 / drives
    hessian[i, i] = 1.0 / drives**2
    for body in layout.bodies:
        J = pseudo_inertia(x[body])
        try:
            factor = np.linalg.cholesky(J)
        except np.linalg.LinAlgError:
            return None
        value -= 2.0 * float(np.sum(np.log(np.diag(factor))))
        inverse = np.linalg.inv(J)
        A = inverse @ _BASIS  # (10, 4, 4): J⁻¹ ∂J/∂π_k
        gradient[body] = -np.trace(A, axis1=1, axis2=2)
        hessian[body, body] = np.einsum("kij,lji->kl", A, A)
    return value, gradient, hessian


def _longest_step(x: np.ndarray, step: np.ndarray, layout: ParameterLayout) -> float:
    """The largest α with x + α step strictly interior (∞ if none binds): for J + α ΔJ with J = L Lᵀ, the
    reciprocal of the largest eigenvalue of −L⁻¹ ΔJ L⁻ᵀ; for a drive term, x_i / −step_i where it decreases."""
    longest = np.inf
    drives, moves = x[layout.drives], step[layout.drives]
    falling = moves < 0
    if np.any(falling):
        longest = float(np.min(drives[falling] / -moves[falling]))
    for body in layout.bodies:
        factor = np.linalg.cholesky(pseudo_inertia(x[body]))
        inverse = np.linalg.inv(factor)
        change = inverse @ pseudo_inertia(step[body]) @ inverse.T
        top = float(np.max(np.linalg.eigvalsh(-0.5 * (change + change.T))))
        if top > 0:
            longest = min(longest, 1.0 / top)
    return longest


def project(theta: np.ndarray, metric: np.ndarray, layout: ParameterLayout, tolerance: float = 1e-12,
            max_newton: int = 100) -> np.ndarray:
    """θ* (module docstring) for the estimate ``theta`` and the positive definite ``metric`` H.

    ``tolerance`` bounds ½ (θ* − θ̂)ᵀ H (θ* − θ̂) / h above its least value over the consistent set, h the mean
    of H's diagonal; a θ̂ that is consistent comes back within it (its own objective is 0).
    """
    target = np.asarray(theta, dtype=float)
    H = 0.5 * (np.asarray(metric, dtype=float) + np.asarray(metric, dtype=float).T)
    H = H / (float(np.trace(H)) / len(H))  # in units of its mean diagonal: the tolerance is relative
    x = _interior(target, layout)
    constraints = 4 * len(layout.bodies) + (layout.drives.stop - layout.drives.start)

    def objective(y: np.ndarray) -> float:
        r = y - target
        return 0.5 * float(r @ H @ r)

    t = constraints / max(objective(x), tolerance)
    while True:
        for _ in range(max_newton):
            found = _barrier(x, layout)
            assert found is not None  # every iterate is interior (the line search keeps it so)
            value, gradient, hessian = found
            g = t * (H @ (x - target)) + gradient
            system = t * H + hessian
            try:
                step = -np.linalg.solve(system, g)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(system, g, rcond=None)[0]
            decrement = float(-g @ step)
            if decrement < 1e-10 * max(1.0, abs(t * objective(x) + value)):
                break
            current = t * objective(x) + value
            length = min(1.0, 0.99 * _longest_step(x, step, layout))
            while length > 1e-20:
                y = x + length * step
                trial = _barrier(y, layout)
                if trial is not None and t * objective(y) + trial[0] <= current - 0.25 * length * decrement:
                    break
                length *= 0.5
            else:
                break
            x = y
            if decrement < 1e-12:
                break
        if constraints / t < tolerance:
            return x
        t *= 20.0
