"""Forces the simulated robot feels and the controller's model does not know.

Each term maps (t, q, q̇) to a generalised force [N·m or N] that acts
*against* the actuators, as F_f and τ_c in eq. (1) of the paper:
M(q) q̈ + H(q, q̇) + F_f + τ_c = τ. Only the plant adds them; controllers
and observers never see them. At most one term of each kind; the plant sums
them in the order quadratic friction, velocity sine, viscous/Coulomb
friction, load, dry friction. Kernel: framework/kernels/uncertainty.py.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .exceptions import ConfigError, InputError
from .layout import KF, PF, Rows, State


class UncertaintyTerm:
    """One generalised force unknown to the controller; ``write`` puts its parameters in a state row."""

    def write(self, params: Rows, n: int) -> None:
        """Write this term's parameters into scenario row n (and raise its flag)."""
        raise InputError(f"uncertainty term {type(self).__name__} has no kernel: give it one in "
                         f"framework/kernels/uncertainty.py (docs/architecture.md says how)")


class PositionQuadraticFriction(UncertaintyTerm):
    """The paper's friction F_f = c ⊙ q² (section VI: c = [1.2, 3.2]), on joints whose configuration is
    their angle (revolute or prismatic).

    Args:
        coefficients: c per joint [N·m/rad²].
    """

    def __init__(self, coefficients: ArrayLike):
        self.coefficients = np.asarray(coefficients, dtype=float)

    def write(self, params: Rows, n: int) -> None:
        params.T[PF.QUADRATIC, n], params.I[KF.HAS_QUADRATIC, n] = self.coefficients, 1


class VelocitySineDisturbance(UncertaintyTerm):
    """The paper's load disturbance τ_c = A ⊙ sin(ω ⊙ q̇) (A = [0.25, 3], ω = 2 s/rad).

    Args:
        amplitude: A per joint [N·m].
        frequency: ω per joint [s/rad]: the sine's argument is ω q̇.
    """

    def __init__(self, amplitude: ArrayLike, frequency: ArrayLike):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.frequency = np.asarray(frequency, dtype=float)

    def write(self, params: Rows, n: int) -> None:
        params.T[PF.SINE_AMPLITUDE, n], params.T[PF.SINE_FREQUENCY, n] = self.amplitude, self.frequency
        params.I[KF.HAS_SINE, n] = 1


class ViscousCoulombFriction(UncertaintyTerm):
    """Joint friction b ⊙ q̇ + F_c ⊙ tanh(q̇ / ε).

    The Coulomb part is smoothed over ε so that the plant's ODE stays
    Lipschitz and RK4 keeps its order; ε ≪ the reference velocities.

    Args:
        viscous: b per joint [N·m·s/rad].
        coulomb: F_c per joint [N·m].
        smoothing: ε [rad/s].
    """

    def __init__(self, viscous: ArrayLike, coulomb: ArrayLike, smoothing: float):
        self.viscous = np.asarray(viscous, dtype=float)
        self.coulomb = np.asarray(coulomb, dtype=float)
        self.smoothing = float(smoothing)

    def write(self, params: Rows, n: int) -> None:
        params.T[PF.VISCOUS, n], params.T[PF.COULOMB, n] = self.viscous, self.coulomb
        params.P[PF.SMOOTHING, n], params.I[KF.HAS_FRICTION, n] = self.smoothing, 1


class LoadDisturbance(UncertaintyTerm):
    """A load torque varying in time, A ⊙ sin(ω t + φ), per joint.

    Args:
        amplitude: A per joint [N·m].
        angular_frequency: ω [rad/s].
        phase: φ per joint [rad].
    """

    def __init__(self, amplitude: ArrayLike, angular_frequency: float, phase: ArrayLike):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.angular_frequency = float(angular_frequency)
        self.phase = np.asarray(phase, dtype=float)

    def write(self, params: Rows, n: int) -> None:
        params.T[PF.LOAD_AMPLITUDE, n], params.T[PF.LOAD_PHASE, n] = self.amplitude, self.phase
        params.P[PF.LOAD_FREQUENCY, n], params.I[KF.HAS_LOAD, n] = self.angular_frequency, 1


class DryFriction(UncertaintyTerm):
    """Coulomb friction with stiction (the Karnopp model), a non-smooth term.

    Sliding (|q̇| > the stiction band): F sign(q̇). In the band, the friction
    takes as much of the joint's net torque (the actuator's minus the other
    terms) as it can, up to F, so a joint pushed below its breakaway torque F
    stays still. The band's generalized forces are the joint's own: gravity
    and the other joints' coupling still act on it.

    Args:
        limit: F per joint [N·m or N].
        band: The stiction band [rad/s or m/s].
    """

    def __init__(self, limit: ArrayLike, band: float):
        self.limit = np.asarray(limit, dtype=float)
        self.band = float(band)

    def write(self, params: Rows, n: int) -> None:
        params.T[PF.DRY, n], params.P[PF.STICTION_BAND, n], params.I[KF.HAS_DRY, n] = self.limit, self.band, 1


class Uncertainty:
    """The sum of the terms the plant adds; empty means the exact model.

    Args:
        terms: The terms to add, at most one of each kind.
        nv: Number of degrees of freedom.
        labels: What of them the description does not state, in words (a run's header).
    """

    def __init__(self, terms: Sequence[UncertaintyTerm], nv: int, labels: Sequence[str] = ()):
        kinds = [type(term) for term in terms]
        repeated = sorted({k.__name__ for k in kinds if kinds.count(k) > 1})
        if repeated:
            raise InputError(f"uncertainty terms {repeated} are given more than once; add their coefficients")
        self.terms = tuple(terms)
        self.nv = nv
        self.labels = tuple(labels)

    @classmethod
    def from_config(cls, scenario: Any) -> Uncertainty:
        """The terms of ``[uncertainty]`` on the scenario's true model; those left unset get the robot-scaled
        defaults (``scenario.torque_scale``, ``scenario.peak_velocity``: framework/defaults.py), and the joint
        damping and friction the URDF states act in the plant besides (the controller knows them too:
        ComputedTorqueController adds them to RNEA)."""
        from . import defaults

        section, model, path = scenario.config.uncertainty, scenario.true_model, scenario.config.path
        per_joint = scenario.per_joint
        terms: list[UncertaintyTerm] = []
        labels: list[str] = []  # the terms the description does not state, in words

        def given_or(value: Any, key: str, default: Callable[[], np.ndarray]) -> np.ndarray:
            return per_joint(value, key) if value is not None else default()

        scale, load_scale = section.friction_scale, section.load_scale
        friction = scale * per_joint(section.position_friction, "uncertainty.position_friction")
        if np.any(friction != 0):
            if model.nq != model.nv:
                raise ConfigError("position_friction needs every joint's configuration to be its angle "
                                  "(no continuous joints)", file=path, key="uncertainty.position_friction")
            terms.append(PositionQuadraticFriction(friction))
            labels.append("position-dependent friction")
        amplitude = load_scale * per_joint(section.velocity_sine_amplitude, "uncertainty.velocity_sine_amplitude")
        if np.any(amplitude != 0):
            frequency = per_joint(section.velocity_sine_frequency, "uncertainty.velocity_sine_frequency")
            terms.append(VelocitySineDisturbance(amplitude, frequency))
            labels.append("a velocity sine disturbance")
        viscous = scale * given_or(section.viscous_friction, "uncertainty.viscous_friction", lambda: (
            defaults.FRICTION_FRACTION * scenario.torque_scale / scenario.peak_velocity))
        coulomb = scale * given_or(section.coulomb_friction, "uncertainty.coulomb_friction",
                                   lambda: defaults.FRICTION_FRACTION * scenario.torque_scale)
        extra_damping = per_joint(section.damping, "uncertainty.damping")
        drawn = scenario.perturbation  # framework/perturbation.py: the damping and friction drawn for this plant
        synthetic = bool(np.any(viscous != 0) or np.any(coulomb != 0) or np.any(extra_damping != 0)
                         or (drawn is not None and np.any(drawn.damping != 0)))
        # The description's own damping and friction (URDF <dynamics>, MJCF damping and frictionloss) are the
        # plant's: a term here on the framework's plant and on MuJoCo's plant of the description (which drops
        # them); a plant model of its own states its own (counted once, there).
        described = scenario.plant.model is None
        share = per_joint(section.described_dissipation, "uncertainty.described_dissipation")
        if drawn is not None:
            share = share * drawn.dissipation
        if described:
            viscous = viscous + share * np.asarray(model.model.damping, dtype=float)
        viscous = viscous + extra_damping
        if drawn is not None:
            viscous = viscous + drawn.damping
        if described:
            coulomb = coulomb + share * np.asarray(model.model.friction, dtype=float)
        if np.any(viscous != 0) or np.any(coulomb != 0):
            terms.append(ViscousCoulombFriction(viscous, coulomb, section.coulomb_smoothing))
            if synthetic:
                labels.append("viscous and Coulomb friction")
        load = load_scale * given_or(section.load_disturbance, "uncertainty.load_disturbance",
                                             lambda: defaults.LOAD_FRACTION * scenario.torque_scale)
        if np.any(load != 0):
            phase = np.linspace(0, np.pi, model.nv, endpoint=False)
            terms.append(LoadDisturbance(load, section.load_disturbance_frequency, phase))
            labels.append("a load disturbance")
        dry = per_joint(section.dry_friction, "uncertainty.dry_friction") + (0.0 if drawn is None else drawn.friction)
        if np.any(dry != 0):
            terms.append(DryFriction(dry, section.stiction_band))
            labels.append("dry friction (stiction)")
        return cls(terms, model.nv, tuple(labels))

    def write(self, params: Rows, n: int) -> None:
        """Every term's parameters into scenario row n."""
        for term in self.terms:
            term.write(params, n)

    def torque(self, times: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d at each sample of a motion, (samples, nv) [N·m or N], for rows of ``times``, q (samples, nq)
        and v (samples, nv): the plant's own kernel, one state row per sample."""
        from .kernels.uncertainty import disturbance_rows
        from .layout import SF

        times, q, v = np.atleast_1d(times), np.atleast_2d(q), np.atleast_2d(v)
        state = State(len(times), q.shape[1], self.nv)
        params = state.params
        self.write(params, 0)
        params.S[:, 1:], params.G[:, 1:] = params.S[:, :1], params.G[:, :1]  # every row the same terms
        params.J[KF.IQ] = np.arange(self.nv)  # IQ: the quadratic friction's angle column (vector-space joints)
        state.C[SF.QS], state.T[SF.VS] = q, v
        disturbance_rows(*state.arrays, np.ascontiguousarray(times, dtype=float))
        return state.T[SF.TE].copy()
