"""The proposed controller's structured adaptation: the payload and the drives learned on Pinocchio's regressor.

What a description leaves out and has a structure is adapted as parameters; the ONN learns what is left. With
e = q_d ⊖ y, ė = q̇_d − q̇̂ (q̇̂ the observer's: positions only are measured), the ONN's s = ė + Γ_s e and the
commanded acceleration q̈_cmd = q̈_d + K_v ė + K_e e (+ f_ONN for the acceleration output):

    τ   = RNEA(y, q̇̂, q̈_cmd) + c + Y(y, q̇̂, q̈_cmd, q̇_r) Δθ̂ (+ f_ONN for the torque output)
    Δθ̂̇ = Γ Yᵀ s,   then Δθ̂ projected onto physically consistent values within bounds

* θ: the last moving body's ten inertial parameters π (the link and whatever it carries: the payload), whose
  columns of Y are RNEA's regressor at RNEA's own arguments, and per joint the armature a (column q̈_cmd), the
  viscous damping b (q̇_r) and the Coulomb friction F (tanh(q̇_r / ε)) at the reference velocity q̇_r and with
  the ε of the described dissipation's compensation (dissipation.py: a term of positions only, so that a drive
  term estimated too large is a spring, never negative damping). Δθ̂ = θ̂ − θ_description starts at zero: the
  controller starts as the description states the robot.
* Why it converges: with the rest of the model exact, the plant and the law give
  M(q) (ë + K_v ė + K_e e) = Y θ̃ (θ̃ = θ − θ̂), and for the critically damped gains (K_v = 2 √K_e, Γ_s = √K_e,
  the n-DOF defaults) ë + K_v ė + K_e e = ṡ + k s with k = K_v / 2; V = ½ sᵀ M s + ½ θ̃ᵀ Γ⁻¹ θ̃ then has
  V̇ = −k sᵀ M s + ½ sᵀ Ṁ s: s decreases while the arm's inertia changes slowly against k (the Slotine–Li law,
  framework/controllers/slotine_li.py, cancels that term exactly, at three regressor calls a tick).
* The kernel (framework/kernels/adaptation.py) takes Y's payload columns as the force that Δπ's body needs for
  RNEA's forward pass's velocity and acceleration, carried back along the chain; it needs a serial chain of
  one-degree-of-freedom revolute or prismatic joints, and each built adaptation checks its kernel against
  Pinocchio's ``computeJointTorqueRegressor`` at random states. Where the robot is no such chain (a branched
  tree, a spherical or mimic joint on the way), only the drive terms are adapted, and the run says so.
* Γ is diagonal, normalised on the reference: D is the mean of Yᵀ (k M_j)⁻¹ Y over rows of the reference and of
  the reference at rest (the start of a run from rest; M_j the joint's least effective inertia along it), and
  Γ_ii = 1 / (T_a λ_max(D̃) D_ii), D̃ = S D S, S = diag(D)^(−1/2): no combination of the parameters settles in the
  quasi-static loop faster than T_a (``adaptation_time``); a parameter whose column vanishes along the reference
  (D_ii ≤ 10⁻¹² max D) is not adapted. A full Γ (Slotine–Li's) would settle the weakly correlated ones faster;
  a diagonal one takes no matrix in the kernels' per-joint state.
* Projection, each tick: the payload's pseudo-inertia is made positive semidefinite (its nearest such matrix)
  and its mass kept within [``min_mass``, ``max_mass``] (unset: a tenth of the description's; the description's
  plus the robot's mass), as Slotine–Li's; each drive term stays within [0, its bound], the bound the least of
  the term that alone reaches the joint's effort limit at the reference's peak acceleration or velocity and of
  what the sampled loop holds. Inertia the model adds to a joint raises its velocity loop's gain on a plant
  that lacks it, (M_j + added) / M_j · K_v T: the armature and the payload's ΔM_jj(q) = J_jᵀ I(Δπ) J_j
  together add at most (``LOOP_GAIN`` / (K_v T) − 1) M_j (none where K_v T alone reaches ``LOOP_GAIN``), the
  payload's Δπ scaled towards the description where they would add more (a body between two consistent
  ones is consistent); the damping's and the friction's stiffness λ (b + F / ε) stay at most half of
  dissipation.py's stiffness budget ``STIFFNESS_FRACTION`` M_j K_v / T each. A plant with more than the model
  then only lowers the loop's gain; one with less raises it at most to ``LOOP_GAIN``.
* On a tick whose torque is saturated the estimate is held: the plant did not get the torque whose error would
  be measured.

The observer's model is not changed by the estimate (it sees τ − c, as without the adaptation). The estimate's
series, every 1/200 of the run and at its last tick, is in its log (``parameter_estimate`` at
``parameter_estimate_time``, with ``parameter_names``: framework/simulation.py keeps the kernel's state rows),
and metrics.json has the payload body's mass: the description's, the estimate at the end, the plant's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..config import positive
from ..joints import write_joints
from ..layout import KF, PF, SF, Rows, State
from ..model import RobotModel
from .controller import ParameterEstimates
from .dissipation import STIFFNESS_FRACTION

#: The state's adaptation fields, Δπ then Δa, Δb, ΔF (framework/kernels/adaptation.py): what a run's estimate is.
ESTIMATED = slice(SF.PAYLOAD0, SF.DRIVE2 + 1)
#: Columns whose mean square along the reference is at most this share of the largest are not adapted.
UNEXCITED = 1e-12
#: Reference rows the gain is normalised on.
GAIN_SAMPLES = 200
#: The sampled velocity loop's gain the adaptation may raise a joint to, should the plant lack what it adds:
#: (M_j + added) / M_j · K_v T at most this (module docstring).
LOOP_GAIN = 0.3
#: The kernel's payload torque agrees with Pinocchio's regressor to this share of the torque's scale, or the
#: payload is not adapted.
KERNEL_AGREEMENT = 1e-8


@dataclass(frozen=True)
class AdaptationSection:
    """The proposed controller's structured adaptation (framework/controllers/adaptation.py)."""

    payload: bool = True  # adapt the last moving body's ten inertial parameters (the paper: false)
    drives: bool = True  # adapt each joint's armature, viscous damping and Coulomb friction (the paper: false)
    adaptation_time: float = field(default=0.02, metadata=positive())  # T_a of Γ's normalisation [s]
    min_mass: float | None = field(default=None, metadata=positive())  # the payload body's least mass [kg];
    # unset: a tenth of the description's
    max_mass: float | None = field(default=None, metadata=positive())  # its largest [kg]; unset: the
    # description's plus the whole robot's mass


#: The joint types whose motion the kernel writes: one revolute or prismatic degree of freedom.
CHAIN_JOINTS = frozenset(f"JointModel{kind}" for kind in (
    "RX", "RY", "RZ", "RevoluteUnaligned", "RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned",
    "PX", "PY", "PZ", "PrismaticUnaligned"))


def payload_obstacle(model: RobotModel) -> str | None:
    """Why the kernel cannot take this robot's payload columns (None: it can): not a serial chain, or a joint on
    it that is not one revolute or prismatic degree of freedom."""
    pm = model.model
    if not model.is_serial_chain:
        return "the robot is a branched tree (no one last link carries the payload)"
    for j in range(1, pm.njoints):
        kind = pm.joints[j].shortname()
        if kind not in CHAIN_JOINTS:
            return (f"joint '{pm.names[j]}' is a {kind} (the kernel takes one-degree-of-freedom revolute or "
                    f"prismatic joints)")
    return None


@dataclass(frozen=True)
class StructuredAdaptation:
    """The adaptation's parameters for one scenario (module docstring); ``write`` puts them in the kernels'
    parameters, ``estimates`` reads θ̂ back from a run's state.

    Attributes:
        names: θ's names (framework/identification/regressor.py's layout: ``payload.*``, then the drive terms).
        prior: θ of the description (p).
        payload: Whether the payload is adapted.
        payload_gain: Γ's payload diagonal [kg² ... per N·m·s] (10).
        mass_range: The payload body's mass bounds [kg].
        drives: Whether the drive terms are adapted.
        drive_gain: Γ's drive diagonal (3, nv): armature, damping, friction.
        drive_high: The upper bound of each drive term (3, nv); the lower is 0.
        room: The inertia the adaptation may add to each joint, armature and payload together (nv).
        placements: Each joint's placement in its parent's frame (nv, 12: rotation by rows, translation).
        axes: Each joint's axis in its own frame (nv, 3).
        prismatic: Whether each joint is prismatic (nv).
        gravity: The model's gravity [m/s²] (3).
        payload_joint: The joint that moves the payload body.
        plant_mass: The plant's payload-body mass [kg], reported beside the estimate (never used).
        note: Why the payload is not adapted where it was asked for (None: it is, or it was not asked for).
    """

    names: tuple[str, ...]
    prior: np.ndarray
    payload: bool
    payload_gain: np.ndarray
    mass_range: tuple[float, float]
    drives: bool
    drive_gain: np.ndarray
    drive_high: np.ndarray
    room: np.ndarray
    placements: np.ndarray
    axes: np.ndarray
    prismatic: np.ndarray
    gravity: np.ndarray
    payload_joint: str = ""
    plant_mass: float | None = None
    note: str | None = None

    @classmethod
    def from_config(cls, scenario: Any) -> StructuredAdaptation | None:
        """The adaptation ``[controller.proposed]`` asks for on the scenario's nominal model (None: neither the
        payload nor the drives)."""
        from ..identification.regressor import Regressor

        config = scenario.config
        section: AdaptationSection = config.controller.proposed
        if not (section.payload or section.drives):
            return None
        model = scenario.nominal_model
        nv = model.nv
        obstacle = payload_obstacle(model) if section.payload else None
        placements, axes, prismatic = chain_geometry(model)
        if section.payload and obstacle is None:
            disagreement = kernel_disagreement(model, placements, axes, prismatic)
            if disagreement > KERNEL_AGREEMENT:
                obstacle = (f"its kernel's payload torque differs from Pinocchio's regressor by {disagreement:.2g} "
                            f"of the torque's scale on this chain")
        payload = section.payload and obstacle is None
        regressor = Regressor(model, friction_smoothing=1.0, payload=payload)  # its drive columns are not used
        envelope, compensation = scenario.envelope, scenario.compensation
        k_v = scenario.per_joint(config.controller.kd, "controller.kd")
        period = config.simulation.control_period
        pm = model.model
        described = float(pm.inertias[regressor.body].mass) if payload else 0.0
        low = max(0.1 * described, 1e-9) if section.min_mass is None else section.min_mass
        high = described + model.total_mass if section.max_mass is None else section.max_mass
        if payload and not 0 < low <= high:
            from ..exceptions import ConfigError

            raise ConfigError(f"min_mass {low:g} kg must be > 0 and at most max_mass {high:g} kg", file=config.path,
                              key="controller.proposed.min_mass")
        limits = model.effort_limits
        limits = np.where((limits > 0) & np.isfinite(limits), limits, np.inf)
        lam, smoothing = compensation.gain, compensation.smoothing
        budget = STIFFNESS_FRACTION * envelope.inertia * k_v / period
        room = added_inertia_room(envelope.inertia, k_v, period)
        with np.errstate(divide="ignore", invalid="ignore"):
            drive_high = np.array([
                np.minimum(np.where(envelope.peak_acceleration > 0, limits / envelope.peak_acceleration, np.inf),
                           room),
                np.minimum(np.where(envelope.peak_velocity > 0, limits / envelope.peak_velocity, np.inf),
                           0.5 * budget / lam),
                np.minimum(limits, 0.5 * budget * smoothing / lam)])
        prior = regressor.parameters(damping=compensation.damping, friction=compensation.friction)
        drives_prior = prior[regressor.layout.drives].reshape(3, nv)
        drive_high = np.maximum(drive_high, drives_prior)  # a description stating more than the bound keeps it
        gain = normalised_gain(regressor, scenario, smoothing, k_v, section.adaptation_time)
        plant = float(scenario.true_model.model.inertias[regressor.body].mass) if payload else None
        p = regressor.layout.payload
        return cls(regressor.layout.names, prior, payload,
                   gain[p] if payload else np.zeros(10), (max(low, 1e-12), max(high, 1e-12)),
                   section.drives, gain[regressor.layout.drives].reshape(3, nv), drive_high, room,
                   placements, axes, prismatic, np.asarray(pm.gravity.linear, dtype=float).copy(),
                   pm.names[regressor.body], plant,
                   None if obstacle is None else
                   f"{config.name}: the proposed controller adapts the drive terms only: {obstacle}")

    @property
    def payload_slice(self) -> slice:
        """Where the payload's parameters sit in θ."""
        return slice(0, 10) if self.payload else slice(0, 0)

    def write(self, params: Rows, n: int, control_period: float) -> None:
        """The adaptation's parameters into scenario row n (the gains times the control period)."""
        T, P_ = params.T, params.P
        nv = len(self.prismatic)
        write_chain(params, n, self.placements, self.axes, self.prismatic, self.gravity)
        params.I[KF.ADAPT_PAYLOAD, n], params.I[KF.ADAPT_DRIVES, n] = self.payload, self.drives
        if self.payload:
            for k in range(10):
                P_[PF.PRIOR0 + k, n] = self.prior[k]
                P_[PF.PAYLOAD_GAIN0 + k, n] = control_period * self.payload_gain[k]
            P_[PF.MASS_LOW, n], P_[PF.MASS_HIGH, n] = self.mass_range
        drives = self.prior[self.payload_slice.stop:].reshape(3, nv)
        T[PF.ROOM, n] = self.room
        for c in range(3):
            T[PF.DRIVE_GAIN0 + c, n] = control_period * self.drive_gain[c] if self.drives else 0.0
            T[PF.DRIVE_LOW0 + c, n] = -drives[c]
            T[PF.DRIVE_HIGH0 + c, n] = self.drive_high[c] - drives[c]

    def series(self, rows: list[np.ndarray], n: int) -> np.ndarray:
        """θ̂ of scenario n from snapshots of the state's adaptation fields (each (13, N, nq): PAYLOAD0 … DRIVE2),
        one row per snapshot (len(rows), p)."""
        nv = len(self.prismatic)
        theta = np.tile(self.prior, (len(rows), 1))
        for i, S in enumerate(rows):
            if self.payload:
                theta[i, :10] += S[:10, n, 0]
            theta[i, self.payload_slice.stop:] += S[10:13, n, :nv].reshape(3 * nv)
        return theta

    def estimates(self, state: State, n: int) -> ParameterEstimates:
        """θ̂ of scenario n at the end of its run (one row), its names, and the payload body's mass: the
        description's, the estimate, the plant's."""
        theta = self.series([state.S[ESTIMATED]], n)
        summary: dict[str, Any] = {}
        if self.payload:
            summary = {"payload_joint": self.payload_joint, "model_mass": float(self.prior[0]),
                       "estimated_mass": float(theta[0, 0]), "plant_mass": self.plant_mass}
        return ParameterEstimates(self.names, theta, summary)


def write_chain(params: Rows, n: int, placements: np.ndarray, axes: np.ndarray, prismatic: np.ndarray,
                gravity: np.ndarray) -> None:
    """The chain's geometry (``chain_geometry``) and the gravity into scenario row n of the kernels' parameters."""
    T, P_ = params.T, params.P
    for m in range(12):
        T[PF.PLACE0 + m, n] = placements[:, m]
    for m in range(3):
        T[PF.AXIS0 + m, n] = axes[:, m]
        P_[PF.GRAVITY0 + m, n] = gravity[m]
    params.J[KF.PRISMATIC, n, :len(prismatic)] = prismatic


def added_inertia_room(inertia: np.ndarray, k_v: np.ndarray, period: float) -> np.ndarray:
    """The inertia the adaptation may add to each joint (armature and payload together) [kg·m² or kg]: as much as
    keeps the sampled velocity loop's gain (M_j + added) / M_j · K_v T within ``LOOP_GAIN`` should the plant lack
    it, (``LOOP_GAIN`` / (K_v T) − 1) M_j, none where K_v T alone reaches it."""
    return np.maximum(LOOP_GAIN / (np.asarray(k_v, dtype=float) * period) - 1.0, 0.0) * inertia


def chain_geometry(model: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each degree of freedom's joint placement in its parent's frame (nv, 12), axis in its own frame (nv, 3) and
    whether it is prismatic (nv): the motion subspace S_j = (u, 0) or (0, u) of its local Jacobian (zeros where a
    joint is not one degree of freedom; the kernel then adapts no payload)."""
    pm = model.model
    nv = model.nv
    placements, axes = np.zeros((nv, 12)), np.zeros((nv, 3))
    placements[:, [0, 4, 8]] = 1.0
    prismatic = np.zeros(nv, dtype=np.int64)
    data = pm.createData()
    q = pin.neutral(pm)
    pin.computeJointJacobians(pm, data, q)
    for j in range(1, pm.njoints):
        joint = pm.joints[j]
        if joint.nv != 1:
            continue
        i = joint.idx_v
        M = pm.jointPlacements[j]
        placements[i, :9], placements[i, 9:] = M.rotation.reshape(9), M.translation
        S = pin.getJointJacobian(pm, data, j, pin.ReferenceFrame.LOCAL)[:, i]
        linear, angular = S[:3], S[3:]
        if np.linalg.norm(linear) > np.linalg.norm(angular):
            axes[i], prismatic[i] = linear, 1
        else:
            axes[i] = angular
    return placements, axes, prismatic


def kernel_disagreement(model: RobotModel, placements: np.ndarray, axes: np.ndarray, prismatic: np.ndarray,
                        samples: int = 3, seed: int = 0) -> float:
    """The largest difference between the kernel's payload torque (framework/kernels/adaptation.py) and
    Pinocchio's ``computeJointTorqueRegressor`` times the same parameters, at random states, relative to the
    regressor's torque scale; and the same for the payload's gradient against Y_pᵀ s."""
    from ..identification.regressor import Regressor
    from ..kernels.adaptation import adapted_torque

    regressor = Regressor(model, payload=True)
    nq, nv = model.nq, model.nv
    state = State(1, nq, nv)
    layout = model.model
    write_chain(state.params, 0, placements, axes, prismatic, layout.gravity.linear)
    write_joints(state.params, 0, model)
    state.params.I[KF.ADAPT_PAYLOAD, 0] = 1
    rng = np.random.default_rng(seed)
    worst = 0.0
    S, G, P, K = state.arrays
    for _ in range(samples):
        q = model.configuration(rng.uniform(-np.pi, np.pi, nv))
        v, a, s = rng.normal(size=nv), rng.normal(size=nv), rng.normal(size=nv)
        pi = rng.normal(size=10)
        S[SF.Y, 0, :nq], S[SF.X2, 0, :nv], S[SF.SLIDE, 0, :nv] = q, v, s
        S[SF.PAYLOAD0:SF.PAYLOAD0 + 10, 0, 0] = pi
        acceleration = a.copy()
        adapted_torque(S, P, K, 0, acceleration)
        Y = regressor.payload_columns(q, v, a)
        expected = Y @ pi
        scale = max(float(np.abs(Y).max()), 1e-300)
        data = layout.createData()
        pin.computeJointJacobians(layout, data, q)
        jacobian = pin.getJointJacobian(layout, data, regressor.body, pin.ReferenceFrame.LOCAL)
        worst = max(worst,
                    float(np.abs(S[SF.ADAPTED, 0, :nv] - expected).max()) / (scale * max(1.0, np.abs(pi).max())),
                    float(np.abs(S[SF.GRADIENT0:SF.GRADIENT0 + 10, 0, 0] - Y.T @ s).max()) /
                    (scale * max(1.0, np.abs(s).max())),
                    float(np.abs(S[SF.JAC0:SF.JAC0 + 6, 0, :nv] - jacobian).max()) / max(1.0, np.abs(jacobian).max()))
    return worst


def normalised_gain(regressor: Any, scenario: Any, smoothing: np.ndarray, k_v: np.ndarray,
                    adaptation_time: float) -> np.ndarray:
    """Γ's diagonal (p) on the reference (module docstring): D = the mean of Yᵀ (k M_j)⁻¹ Y over rows on the
    reference (q_d, q̇_d, q̈_d) and at rest on it (q_d, 0, q̈_d + K_v q̇_d), k = K_v / 2, q̇_r = θ q̇_d."""
    config = scenario.config
    model, share = scenario.nominal_model, scenario.compensation.share
    times = np.linspace(0.0, config.simulation.duration, GAIN_SAMPLES)
    sample = scenario.trajectory.sample(times)
    q, v, a = model.configurations(sample.position), sample.velocity, sample.acceleration
    weight = 1.0 / (0.5 * k_v * scenario.envelope.inertia)
    p = regressor.layout.size
    D = np.zeros((p, p))
    rest = np.zeros(model.nv)
    for k in range(len(q)):
        reference = share * v[k]
        for velocity, acceleration in ((v[k], a[k]), (rest, a[k] + k_v * v[k])):
            drive = np.hstack([np.diag(acceleration), np.diag(reference), np.diag(np.tanh(reference / smoothing))])
            Y = np.hstack([regressor.payload_columns(q[k], velocity, acceleration), drive]) \
                if regressor.identified else drive
            D += Y.T @ (weight[:, None] * Y)
    D /= 2 * len(q)
    d = np.diag(D).copy()
    excited = d > UNEXCITED * max(float(d.max(initial=0.0)), 0.0)
    gain = np.zeros(p)
    nv = model.nv
    start = regressor.layout.drives.start
    groups = ([np.arange(start)] if start else []) + [start + np.array([j, nv + j, 2 * nv + j]) for j in range(nv)]
    for group in groups:
        group = group[excited[group]]
        if len(group) == 0:
            continue
        scale = 1.0 / np.sqrt(d[group])
        normalised = scale[:, None] * D[np.ix_(group, group)] * scale[None, :]
        largest = float(np.linalg.eigvalsh(0.5 * (normalised + normalised.T)).max())
        gain[group] = 1.0 / (adaptation_time * largest * d[group])
    return gain
