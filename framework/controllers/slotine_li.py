"""The adaptive controller of Slotine and Li (1987): the payload and the drives estimated on line from the regressor.

With e = q_d ⊖ q (the framework's sign), q̇̂ the observer's velocity (positions only are measured):

    q̇_r = q̇_d + Λ e,   q̈_r = q̈_d + Λ (q̇_d − q̇̂),   s = q̇_r − q̇̂ = ė + Λ e
    τ   = τ_known(q, q̇̂, q̇_r, q̈_r) + Y(q, q̇̂, q̇_r, q̈_r) θ̂ + K_D s
    θ̂̇  = + Γ Yᵀ s,  then projected onto physically consistent values within bounds

(Slotine and Li's s is q̇ − q̇_r, the opposite sign, hence their θ̂̇ = −Γ Yᵀ s.) θ are the parameters the
identification layer handles (framework/identification/regressor.py): the last moving body's ten inertial
parameters (the link and its payload: m, m c, the rotational inertia about the joint frame; none on a branched
tree), then each joint's armature a, viscous damping b and Coulomb friction F; every other body is the
description's (τ_known). Y θ is

    M(q) q̈_r + C(q, q̇̂) q̇_r + g(q) + diag(q̈_r) a + diag(q̇_r) b + diag(tanh(q̇_r / ε)) F

with C the Christoffel-symbol Coriolis matrix (the one for which Ṁ − 2C is skew, which the stability proof
needs). The regressor is exact, built from Pinocchio's ``computeJointTorqueRegressor`` Y_R(q, v, a) of RNEA
(M a + C(q, v) v + g) by polarisation: C(q, v) w is bilinear and, with Christoffel symbols, symmetric in v and
w, so C(q, v) w = [c(v + w) − c(v − w)] / 4 with c(v) = C(q, v) v, and

    Y = Y_R(q, 0, q̈_r) + [Y_R(q, q̇̂ + q̇_r, 0) − Y_R(q, q̇̂ − q̇_r, 0)] / 4

(gravity cancels in the difference): three regressor calls a tick. With q̇_r = q̇̂ it is RNEA's regressor;
tests/test_slotine_li.py checks Y θ against RNEA, and C(q, v) w against Pinocchio's ``computeCoriolisMatrix``.
The drive terms are taken at the described dissipation's compensation's reference velocity
q̇_c = θ q̇_d + λ e (framework/controllers/dissipation.py: its λ, θ and ε per joint), which depends on positions
only, for that file's reason, on a joint whose description states damping or friction (q̇_r itself, θ = 1 and
λ = Λ, elsewhere): where the described values do not fit the sampled loop at Λ, that file lowers λ (and θ) rather
than the damping and friction, so the estimate starts from the description's values, as CTC's compensation takes
them.

Without the parameter error the loop is M ṡ + (C + K_D) s = 0 and V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃ decreases
(V̇ = −sᵀ K_D s with the law above), so s → 0 and e → 0; θ̂ → θ only along a persistently exciting motion. The
drive terms, taken at q̇_r or q̇_c rather than at the plant's velocity, differ from the plant's dissipation by
b (q̇_c − q̇) + F (tanh(q̇_c / ε) − sign q̇): a torque of the error, which dissipation.py's analysis bounds; the
proof above covers the rest.

The adaptation is an explicit Euler step each control period, then a projection, cheap enough for every step:
the payload's pseudo-inertia (regressor.pseudo_inertia) has its negative eigenvalues set to zero (the nearest
positive semidefinite matrix in the Frobenius norm) and is then scaled so that the mass lies within
[``min_mass``, ``max_mass``] (a scaled positive semidefinite matrix stays one); each drive term is clipped to
[0, its bound]: the least of the term that alone would reach the joint's effort limit at the reference's peak
acceleration or velocity (none where the joint has no limit) and what the sampled loop holds, as
framework/controllers/dissipation.py bounds the described dissipation's compensation: a Λ T ≤ ½ M_j (the
armature's share of the velocity feedback M̂ Λ ė, held over the period T), and b λ and F λ / ε each at most half
of that file's stiffness budget ``STIFFNESS_FRACTION`` M_j K_v / T, or the description's damping and friction
where they are more (that file's λ, ε and θ make those fit the budget together).
Then the inertia the estimate adds to each joint's diagonal of M(q) at the measured q, its armature's and its
payload's change over the description's (``added_inertia_rows``, exact: tests/test_slotine_li.py checks it against
CRBA), is kept within the room that holds the sampled velocity loop's gain T (M̂_j Λ + K_D) / M_j at most
``LOOP_GAIN`` = 1 should the plant lack it (``inertia_room``): each joint over it has its excess taken off along
its own parameters (a projection onto its half-space), and whatever is left scales the change back towards the
description's. Without it a quantised encoder's noise drives the unexcited inertias of a light wrist's payload
(kinova's, 10⁻⁴ kg·m²) to 1 kg·m² within a second, and the wrists run away.

Gains: Λ = √K_e (the natural frequency of ``[controller] kp``, 15 rad/s by default) and K_D = M_j K_v (K_v:
``[controller] kd``, M_j the joint's least effective inertia along the reference): with the model exact the
error's poles are −Λ and about −K_D / M; ``slope`` and ``kd`` set them. Γ is normalised on the reference:
Γ = S (D̃ + μ 1)⁻¹ S / T_a, D the mean over the reference of Yᵀ K_D⁻¹ Y (Y on the reference, and at rest on it,
as when the arm starts from rest: a slow reference alone would excite the drive columns so little that the
start's transient, Λ q̇_d in q̈_r, would move their estimates by orders of magnitude), S = diag(D)^(−1/2),
D̃ = S D S (unit-free)
and μ = ``RIDGE`` = 1: Γ D's eigenvalues are λ / (λ + μ) / T_a < 1 / T_a (λ those of D̃), so that no
combination of the parameters settles faster than T_a (``adaptation_time``, 0.25 s), a well-excited one in about
2 T_a. A parameter whose column vanishes along the
reference (D_ii ≤ 10⁻¹² max D) is not adapted (a planar arm moves none of the out-of-plane inertias).

On a tick whose torque exceeds the loop's torque limit (which then saturates it) the estimate is held: the plant
did not get the torque the regressor's error would be measured against.

It runs in Python on the loop's controller slot (one scenario at a time, framework/control_loop.py), as the
kernels call no regressor; its estimates are logged every tick (``SimulationLog.parameter_estimate``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..config import PerJoint, positive
from ..exceptions import ConfigError
from ..layout import State
from ..model import RobotModel
from ..observers.observer import Estimate
from ..registry import CONTROLLERS
from .controller import Controller, ParameterEstimates, ReferencePoint
from .dissipation import STIFFNESS_FRACTION

#: Columns whose mean square along the reference is at most this share of the largest are not adapted.
UNEXCITED = 1e-12
#: μ: the adaptation gain's ridge, a share of each parameter's own excitation (normalised_gain).
RIDGE = 1.0
#: The sampled velocity loop's gain T (M̂_j Λ + K_D) / M_j the estimate's added inertia may raise it to, should the
#: plant lack the addition: 1 is where that loop, with one control period of lag (the sample-and-hold's and the
#: observer's), reaches its stability limit (z² − z + g = 0 has its roots on the unit circle at g = 1). A net
#: against a runaway, not a tuning: the law's estimates move freely below it.
LOOP_GAIN = 1.0
#: Reference samples the adaptation gain is normalised on.
GAIN_SAMPLES = 200


@dataclass(frozen=True)
class SlotineLiSection:
    """Slotine-Li's gains and adaptation; unset: derived (framework/controllers/slotine_li.py)."""

    slope: PerJoint | None = field(default=None, metadata=positive())  # Λ [1/s]; unset: √K_e of [controller] kp
    kd: PerJoint | None = field(default=None, metadata=positive())  # K_D [N·m·s/rad]; unset: M_j K_v
    adaptation_time: float = field(default=0.25, metadata=positive())  # T_a of Γ's normalisation [s]
    min_mass: float | None = field(default=None, metadata=positive())  # the payload body's least mass [kg];
    # unset: a tenth of the description's
    max_mass: float | None = field(default=None, metadata=positive())  # its largest [kg]; unset: the
    # description's plus the whole robot's mass


@CONTROLLERS.register("slotine-li", "Slotine-Li adaptive control: the payload and the drive terms estimated on line",
                      section=SlotineLiSection, key="slotine_li")
class SlotineLiController(Controller):
    """Slotine-Li adaptive control on the controller's model (module docstring).

    Args:
        model: The controller's model: every body but the last as known, the last body's and the drive terms'
            values the estimate's start.
        slope: Λ per joint [1/s].
        kd: K_D per joint [N·m·s/rad or N·s/m].
        adaptation_gain: Γ, symmetric positive semidefinite (p × p, ``layout``'s order), or its diagonal
            [θ² / (N·m·rad)].
        friction_smoothing: ε of the Coulomb columns' tanh(q̇_r / ε) per joint [rad/s or m/s].
        mass_range: The payload body's mass bounds (lower > 0, upper) [kg].
        drive_bounds: The upper bound of each armature, damping and friction (3 nv; inf: none).
        plant_payload_mass: The plant's last-body mass [kg], reported beside the estimate (never used).
        torque_limit: The loop's torque limit per joint [N·m or N] (None: none): a tick whose torque exceeds it
            leaves the estimate as it is (the plant did not get that torque, so its error says nothing of θ).
        inertia_room: The inertia the estimate may add to each joint, armature and payload together, over the
            description's [kg·m² or kg] (None: no bound; module docstring).
        drive_gain: λ of the drive terms' velocity q̇_c = θ q̇_d + λ e per joint [1/s] (None: Λ).
        drive_share: θ of that velocity per joint (None: 1).
    """

    def __init__(self, model: RobotModel, slope: ArrayLike, kd: ArrayLike, adaptation_gain: ArrayLike,
                 friction_smoothing: ArrayLike, mass_range: tuple[float, float], drive_bounds: ArrayLike,
                 plant_payload_mass: float | None = None, torque_limit: ArrayLike | None = None,
                 inertia_room: ArrayLike | None = None, drive_gain: ArrayLike | None = None,
                 drive_share: ArrayLike | None = None):
        from ..identification.regressor import Regressor

        nv = model.nv
        self.model = model
        self.regressor = Regressor(model, links=False)
        self.layout = self.regressor.layout
        p = self.layout.size
        self.slope = np.broadcast_to(np.asarray(slope, dtype=float), (nv,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (nv,)).copy()
        gain = np.asarray(adaptation_gain, dtype=float)
        self.gain = np.diag(np.broadcast_to(gain, (p,))) if gain.ndim < 2 else gain.reshape(p, p).copy()
        self.smoothing = np.broadcast_to(np.asarray(friction_smoothing, dtype=float), (nv,)).copy()
        self.drive_gain = self.slope.copy() if drive_gain is None else np.broadcast_to(
            np.asarray(drive_gain, dtype=float), (nv,)).copy()
        self.drive_share = np.ones(nv) if drive_share is None else np.broadcast_to(
            np.asarray(drive_share, dtype=float), (nv,)).copy()
        self.drive_bounds = np.broadcast_to(np.asarray(drive_bounds, dtype=float), (3 * nv,)).copy()
        self.mass_range = (float(mass_range[0]), float(mass_range[1]))
        for name, values in (("slope", self.slope), ("kd", self.kd), ("friction smoothing", self.smoothing),
                             ("drive gain", self.drive_gain)):
            if not np.all(np.isfinite(values) & (values > 0)):
                raise ConfigError(f"Slotine-Li's {name} must be finite and > 0 per joint, got {values.tolist()}")
        if not (np.all(np.isfinite(self.gain)) and np.allclose(self.gain, self.gain.T)
                and np.linalg.eigvalsh(self.gain).min() >= -1e-12 * max(1.0, float(np.abs(self.gain).max()))):
            raise ConfigError("Slotine-Li's adaptation gain must be a finite symmetric positive semidefinite matrix")
        low, high = self.mass_range
        if not (np.isfinite(low) and low > 0 and high >= low):
            raise ConfigError(f"Slotine-Li's payload mass range must be 0 < min_mass ≤ max_mass [kg], got "
                              f"[{low}, {high}]", key="controller.slotine_li")
        if np.any(np.isnan(self.drive_bounds) | (self.drive_bounds < 0)):
            raise ConfigError(f"Slotine-Li's drive bounds must be ≥ 0, got {self.drive_bounds.tolist()}")
        self.inertia_room = np.full(nv, np.inf) if inertia_room is None else np.broadcast_to(
            np.asarray(inertia_room, dtype=float), (nv,)).copy()
        if np.any(np.isnan(self.inertia_room) | (self.inertia_room < 0)):
            raise ConfigError(f"Slotine-Li's inertia room must be ≥ 0 per joint, got {self.inertia_room.tolist()}")
        self._bounded = bool(np.any(np.isfinite(self.inertia_room)))  # within_room has a room to hold
        self.plant_payload_mass = plant_payload_mass
        self.torque_limit = None if torque_limit is None else np.broadcast_to(
            np.asarray(torque_limit, dtype=float), (nv,)).copy()
        pm = model.model
        self._model, self._data = pm.copy(), pm.createData()
        # τ_known = Y_R θ_known: every body's parameters but those adapted (theirs zero), armature apart
        self._known = np.concatenate([pm.inertias[j].toDynamicParameters() if j not in self.regressor.identified
                                      else np.zeros(10) for j in range(1, pm.njoints)])
        self._columns = self.regressor._columns
        self.initial = self.project(self.regressor.parameters())
        # within_room's fixed parts: Γ's diagonal (its projection's metric) and where the inertial parameters sit
        self._gain_diagonal = np.diag(self.gain).copy()
        self._inertial = np.r_[np.arange(self.layout.payload.start, self.layout.payload.stop),
                               np.arange(self.layout.drives.start, self.layout.drives.start + nv)]
        self.theta = self.initial.copy()
        self._history: list[np.ndarray] = []

    @classmethod
    def from_config(cls, scenario: Any) -> SlotineLiController:
        """``[controller.slotine_li]`` on the scenario's nominal model, Γ normalised along its reference."""
        from ..identification.regressor import Regressor

        config = scenario.config
        section, model = config.controller.slotine_li, scenario.nominal_model
        envelope = scenario.envelope
        k_e = scenario.per_joint(config.controller.kp, "controller.kp")
        k_v = scenario.per_joint(config.controller.kd, "controller.kd")
        slope = np.sqrt(k_e) if section.slope is None else scenario.per_joint(section.slope,
                                                                                "controller.slotine_li.slope")
        kd = envelope.inertia * k_v if section.kd is None else scenario.per_joint(section.kd,
                                                                                   "controller.slotine_li.kd")
        regressor = Regressor(model, links=False)
        described = (float(model.model.inertias[regressor.body].mass) if regressor.payload else 0.0)
        low = 0.1 * described if section.min_mass is None else section.min_mass
        high = described + float(sum(i.mass for i in model.model.inertias)) if section.max_mass is None \
            else section.max_mass
        if regressor.payload and not 0 < low <= high:
            raise ConfigError(f"min_mass {low:g} kg must be > 0 and at most max_mass {high:g} kg", file=config.path,
                              key="controller.slotine_li.min_mass")
        limits = model.effort_limits
        limits = np.where((limits > 0) & np.isfinite(limits), limits, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            bounds = np.concatenate([np.where(envelope.peak_acceleration > 0, limits / envelope.peak_acceleration,
                                              np.inf),
                                     np.where(envelope.peak_velocity > 0, limits / envelope.peak_velocity, np.inf),
                                     limits])
        # what a sampled loop holds (dissipation.py's budget): the armature's velocity feedback a Λ ė at most half
        # the joint's least inertia per period, the damping's and the friction's stiffness Λ (b + F / ε) at most
        # half the budget each
        period = config.simulation.control_period
        budget = STIFFNESS_FRACTION * envelope.inertia * k_v / period
        smoothing = scenario.compensation.smoothing
        # the drive terms' velocity: the compensation's where the description states damping or friction, q̇_r
        # (λ = Λ, θ = 1) elsewhere (module docstring)
        compensation = scenario.compensation
        described = (compensation.damping != 0) | (compensation.friction != 0)
        lam = np.where(described, compensation.gain, slope)
        share = np.where(described, compensation.share, 1.0)
        bounds = np.minimum(bounds, np.concatenate([0.5 * envelope.inertia / (slope * period), 0.5 * budget / lam,
                                                    0.5 * budget * smoothing / lam]))
        # a description's damping and friction stay whole: the compensation's λ, ε and θ make them fit the loop
        nv = model.nv
        bounds[nv:] = np.maximum(bounds[nv:], np.concatenate([compensation.damping, compensation.friction]))
        room = inertia_room(envelope.inertia, kd, slope, period)
        times = np.linspace(0.0, config.simulation.duration, GAIN_SAMPLES)
        sample = scenario.trajectory.sample(times)
        reference = (model.configurations(sample.position), sample.velocity, sample.acceleration)
        gain = normalised_gain(model, reference, kd, section.adaptation_time, smoothing, slope, share)
        plant = scenario.true_model.model.inertias[regressor.body].mass if regressor.payload else None
        return cls(model, slope, kd, gain, smoothing, (max(low, 1e-12), max(high, 1e-12)), bounds,
                   None if plant is None else float(plant), scenario.torque_limit(), room, lam, share)

    # -- the law ----------------------------------------------------------------------------
    def regressor_matrix(self, q: np.ndarray, v: np.ndarray, v_r: np.ndarray, a_r: np.ndarray,
                         v_c: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Y(q, v, q̇_r, q̈_r) (nv, p) and τ_known (nv,) of the module docstring [N·m or N per unit of θ], the
        drive terms at q̇_c (None: q̇_r)."""
        m, d, zero = self._model, self._data, np.zeros(self.model.nv)
        full = pin.computeJointTorqueRegressor(m, d, q, zero, a_r).copy()
        full += 0.25 * (pin.computeJointTorqueRegressor(m, d, q, v + v_r, zero)
                        - pin.computeJointTorqueRegressor(m, d, q, v - v_r, zero))
        v_c = v_r if v_c is None else v_c
        drives = np.hstack([np.diag(a_r), np.diag(v_c), np.diag(np.tanh(v_c / self.smoothing))])
        Y = np.hstack([full[:, self._columns], drives])
        return Y, full @ self._known

    def project(self, theta: np.ndarray) -> np.ndarray:
        """θ made physically consistent and within the bounds (module docstring)."""
        from ..identification.regressor import parameters_of_pseudo_inertia, pseudo_inertia

        theta = np.array(theta, dtype=float)
        layout = self.layout
        if layout.has_payload:
            J = pseudo_inertia(theta[layout.payload])
            values, vectors = np.linalg.eigh(0.5 * (J + J.T))
            J = (vectors * np.maximum(values, 0.0)) @ vectors.T
            mass = J[3, 3]
            low, high = self.mass_range
            if mass <= 0.0:  # nothing of the body left: a point mass at its joint's frame origin
                J = np.zeros((4, 4))
                J[3, 3] = mass = low
            J *= min(max(mass, low), high) / mass
            theta[layout.payload] = parameters_of_pseudo_inertia(J)
        theta[layout.drives] = np.clip(theta[layout.drives], 0.0, self.drive_bounds)
        return theta

    def reset(self) -> None:
        self.theta = self.initial.copy()
        self._history = []

    def step(self, measured_position: np.ndarray, estimate: Estimate, reference: ReferencePoint,
             dt: float) -> np.ndarray:
        q, v = measured_position, estimate.velocity
        e = self.model.difference(q, reference.position)
        v_r = reference.velocity + self.slope * e
        a_r = reference.acceleration + self.slope * (reference.velocity - v)
        s = v_r - v
        v_c = self.drive_share * reference.velocity + self.drive_gain * e
        Y, known = self.regressor_matrix(q, v, v_r, a_r, v_c)
        tau = known + Y @ self.theta + self.kd * s
        self._history.append(self.theta)
        if self.torque_limit is None or np.all(np.abs(tau) <= self.torque_limit):
            self.theta = self.within_room(self.project(self.theta + dt * (self.gain @ (Y.T @ s))), q)
        return tau

    def added_inertia_rows(self, q: np.ndarray) -> np.ndarray:
        """A (nv, p): A (θ − θ_description) is the inertia θ adds to each joint's diagonal of M(q) [kg·m² or kg]:
        its armature's change plus S_jᵀ I(Δπ) S_j, S_j the payload body's Jacobian column in its joint's frame and
        I(Δπ) the spatial inertia of the change of its ten parameters, m |u|² − 2 h·(w × u) + wᵀ I_o w for
        S_j = (u, w) (linear in them)."""
        layout, nv = self.layout, self.model.nv
        A = np.zeros((nv, layout.size))
        A[np.arange(nv), layout.drives.start + np.arange(nv)] = 1.0
        if layout.has_payload:
            J = pin.computeJointJacobian(self._model, self._data, q, self.regressor.body)
            u, w = J[:3].T, J[3:].T
            x, y, z = w[:, 0], w[:, 1], w[:, 2]
            A[:, layout.payload] = np.column_stack([np.sum(u * u, axis=1), -2.0 * np.cross(w, u),
                                                    x * x, 2 * x * y, y * y, 2 * x * z, 2 * y * z, z * z])
        return A

    def within_room(self, theta: np.ndarray, q: np.ndarray) -> np.ndarray:
        """θ with each joint's added inertia (``added_inertia_rows``) within its room at q: each joint over it has
        its excess taken off along diag(Γ) a_j (the projection onto its half-space in the metric of diag(Γ)⁻¹:
        only the parameters that add to that joint change, each by its own gain's share) and θ projected again,
        twice over; whatever is left over then scales the change of the payload's parameters and of the armatures
        by the largest factor in [0, 1] that holds every joint (a convex combination with the description's
        values, so the body stays physically consistent and within its bounds)."""
        room = self.inertia_room
        if not self._bounded:
            return theta
        A = self.added_inertia_rows(q)
        for _ in range(2):
            delta = theta - self.initial
            added = A @ delta
            over = np.flatnonzero(added > room)
            if len(over) == 0:
                return theta
            for j in over:
                direction = self._gain_diagonal * A[j]
                size = float(A[j] @ direction)
                if size > 0.0:
                    excess = float(A[j] @ delta) - room[j]
                    if excess > 0.0:
                        delta = delta - (excess / size) * direction
            theta = self.project(self.initial + delta)
        added = A @ (theta - self.initial)
        over = added > room
        if not np.any(over):
            return theta
        factor = float(np.min(room[over] / added[over]))
        inertial = self._inertial
        theta = theta.copy()
        theta[inertial] = self.initial[inertial] + factor * (theta[inertial] - self.initial[inertial])
        return theta

    def estimates(self, state: State | None = None, n: int = 0) -> ParameterEstimates:
        """θ̂ at each tick (the value its torque used), the parameters' names, and the payload's mass: the
        description's, the last estimate, and the plant's."""
        values = np.array(self._history) if self._history else np.zeros((0, self.layout.size))
        summary: dict[str, Any] = {}
        if self.layout.has_payload:
            mass = self.layout.payload.start
            summary = {"payload_joint": self.layout.body_joints[-1], "model_mass": float(self.initial[mass]),
                       "estimated_mass": float(values[-1, mass]) if len(values) else float(self.initial[mass]),
                       "plant_mass": self.plant_payload_mass}
        return ParameterEstimates(self.layout.names, values, summary)


def inertia_room(inertia: np.ndarray, kd: np.ndarray, slope: np.ndarray, period: float) -> np.ndarray:
    """The inertia the estimate may add to each joint [kg·m² or kg]: as much as keeps the sampled velocity loop's
    gain T (M̂_j Λ + K_D) / M_j within ``LOOP_GAIN`` should the plant lack it (M̂_j = M_j + the addition, M_j the
    joint's least effective inertia): ((``LOOP_GAIN`` / T − K_D / M_j) / Λ − 1) M_j, none where T (Λ M_j + K_D)
    alone reaches it."""
    inertia, kd, slope = (np.asarray(x, dtype=float) for x in (inertia, kd, slope))
    return np.maximum((LOOP_GAIN / period - kd / inertia) / slope - 1.0, 0.0) * inertia


def normalised_gain(model: RobotModel, reference: tuple[np.ndarray, np.ndarray, np.ndarray], kd: np.ndarray,
                    adaptation_time: float, friction_smoothing: ArrayLike, slope: ArrayLike,
                    share: ArrayLike = 1.0) -> np.ndarray:
    """Γ = S (D̃ + μ 1)⁻¹ S / T_a: D = the mean of Yᵀ K_D⁻¹ Y over the reference's rows, each taken on the
    reference (q_d, q̇_d, q̇_d, q̈_d) and at rest on it (q_d, 0, q̇_d, q̈_d + Λ q̇_d, what the regressor sees
    when the arm starts from rest; the drive terms at θ q̇_d); S = diag(D)^(-1/2), D̃ = S D S, μ = ``RIDGE``;
    zero rows and columns for the parameters whose columns vanish there (module docstring)."""
    if not (np.isfinite(adaptation_time) and adaptation_time > 0):
        raise ConfigError(f"the adaptation time must be finite and > 0 [s], got {adaptation_time}",
                          key="controller.slotine_li.adaptation_time")
    controller = SlotineLiController(model, 1.0, kd, 0.0, friction_smoothing, (1.0, 1.0), np.inf)
    q, v, a = reference
    p = controller.layout.size
    D = np.zeros((p, p))
    weight = 1.0 / np.asarray(kd, dtype=float)
    slope, rest = np.asarray(slope, dtype=float), np.zeros(model.nv)
    for k in range(len(q)):
        v_c = np.asarray(share, dtype=float) * v[k]  # the drive terms' velocity with e = 0
        for Y, _ in (controller.regressor_matrix(q[k], v[k], v[k], a[k], v_c),
                     controller.regressor_matrix(q[k], rest, v[k], a[k] + slope * v[k], v_c)):
            D += Y.T @ (weight[:, None] * Y)
    D /= max(2 * len(q), 1)
    d = np.diag(D).copy()
    excited = d > UNEXCITED * max(float(d.max(initial=0.0)), 0.0)
    gain = np.zeros((p, p))
    if excited.any():
        scale = 1.0 / np.sqrt(d[excited])
        normalised = scale[:, None] * D[np.ix_(excited, excited)] * scale[None, :]
        inverse = np.linalg.inv(normalised + RIDGE * np.eye(len(scale)))
        gain[np.ix_(excited, excited)] = scale[:, None] * inverse * scale[None, :] / adaptation_time
    return 0.5 * (gain + gain.T)
