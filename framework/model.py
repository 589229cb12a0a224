"""RobotModel: the one place where Pinocchio's model and data live.

Controllers, observers and the plant receive a :class:`RobotModel` and call
its methods with NumPy arrays; none of them touches ``pin.Data``. Every
method returns a fresh array, so a caller may keep the result.

Configurations ``q`` have ``nq`` entries and velocities ``v`` have ``nv``;
they differ for continuous joints (``q`` holds ``(cos θ, sin θ)``), so
positions are always moved with :meth:`integrate` and compared with
:meth:`difference`, never with ``+`` and ``-``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import ModelError

#: The most degrees of freedom of a robot (no manipulator or humanoid has more than about 70). Pinocchio's data
#: holds four nv × nv × nv tensors: 67 MB per model at 128 joints, 4 GiB at 500, and a run holds several.
MAX_DOF = 128


@dataclass(frozen=True)
class ModelSource:
    """Where a model came from (its file, the joints locked, the repairs made), so that the viewer can load its
    visuals and a MuJoCo plant can be built on the same file.

    Attributes:
        urdf: The URDF file, or None.
        package_dirs: Where ``package://`` paths resolve (the viewer only).
        name: The robot's name.
        locked_joints: Joints held fixed and removed from the model.
        locked_positions: Where each of ``locked_joints`` is held [rad or m].
        mjcf: The MJCF file, or None.
        balance_inertia: Whether links breaking the triangle inequality were balanced.
        notes: What loading it did that no error says (a mimic joint locked, an inertia balanced or kept).
    """

    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    name: str = ""
    locked_joints: tuple[str, ...] = ()
    locked_positions: tuple[float, ...] = ()
    mjcf: Path | None = None
    balance_inertia: bool = False
    notes: tuple[str, ...] = ()

    @property
    def file(self) -> Path | None:
        """The description's file (URDF or MJCF)."""
        return self.urdf if self.urdf is not None else self.mjcf

    @property
    def locks(self) -> dict[str, float]:
        """Each locked joint's position."""
        positions = self.locked_positions or (0.0,) * len(self.locked_joints)
        return dict(zip(self.locked_joints, positions, strict=True))


def locks_of(entries: tuple[str, ...] | dict[str, float]) -> dict[str, float]:
    """``("JOINT", "JOINT=VALUE", ...)`` (or a dict) → {joint: position}; a ModelError for a bad entry."""
    from .config import pairs
    from .exceptions import ConfigError

    if isinstance(entries, dict):
        return {str(k): float(v) for k, v in entries.items()}
    try:
        return pairs(tuple(entries), "robot.locked_joints", float)
    except ConfigError as err:
        raise ModelError(str(err)) from None


def lock_joints(model: pin.Model, locks: dict[str, float], where: object, *others: pin.GeometryModel
                ) -> tuple[pin.Model, list[pin.GeometryModel]]:
    """``model`` (and its geometry models) with the ``locks`` joints held at their positions and removed.

    Raises ModelError naming the joint that is not in the model, a position outside its limits, or a lock
    that leaves nothing that moves.
    """
    unknown = [name for name in locks if not model.existJointName(name)]
    if unknown:
        raise ModelError(f"{where}: locked joint(s) {unknown} not in the model; joints are {list(model.names)[1:]}")
    ids = [model.getJointId(name) for name in locks]
    if sum(model.joints[i].nv for i in ids) >= model.nv:
        raise ModelError(f"{where}: locking {list(locks)} leaves no joint that moves")
    reference = pin.neutral(model)
    for name, value in locks.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nv != 1:
            raise ModelError(f"{where}: joint '{name}' has {joint.nv} degrees of freedom; only one-DOF joints lock")
        if joint.nq == 2:  # a continuous joint: (cos θ, sin θ)
            reference[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
            continue
        lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
        if not lo - 1e-9 <= value <= hi + 1e-9:
            raise ModelError(f"{where}: joint '{name}' locked at {value:g}, outside its limits [{lo:g}, {hi:g}]")
        reference[joint.idx_q] = value
    if not others:
        return pin.buildReducedModel(model, ids, reference), []
    reduced, geometries = pin.buildReducedModel(model, list(others), ids, reference)
    return reduced, list(geometries)


class RobotModel:
    """Rigid-body dynamics of a fixed-base robot, over Pinocchio.

    Args:
        model: A Pinocchio model.
        source: Where it came from (URDF path, package directories, name).
    """

    def __init__(self, model: pin.Model, source: ModelSource | None = None):
        self.model = model
        self.source = source or ModelSource(name=model.name)
        joints = [j for j in range(1, model.njoints) if model.joints[j].nv > 0]
        self.joint_names: tuple[str, ...] = tuple(model.names[j] for j in joints)
        # Name of the joint owning each velocity coordinate (for error messages).
        self.dof_names: tuple[str, ...] = tuple(
            model.names[j] for j in joints for _ in range(model.joints[j].nv)
        )
        # 'prismatic' or 'revolute' (continuous counts as revolute) per velocity coordinate.
        self.dof_kinds: tuple[str, ...] = tuple(
            "prismatic" if "Prismatic" in model.joints[j].shortname() else "revolute"
            for j in joints for _ in range(model.joints[j].nv)
        )
        # Name of the joint owning each configuration coordinate.
        self.configuration_names: tuple[str, ...] = tuple(
            model.names[j] for j in joints for _ in range(model.joints[j].nq)
        )

    # -- construction -----------------------------------------------------
    @classmethod
    def from_urdf(
        cls, path: str | Path, package_dirs: tuple[str | Path, ...] = (),
        locked_joints: tuple[str, ...] | dict[str, float] = (), balance_inertia: bool = False,
    ) -> RobotModel:
        """Build the model of a URDF file (meshes are not needed for dynamics).

        Args:
            path: The URDF file.
            package_dirs: Where ``package://`` mesh paths resolve (viewer only).
            locked_joints: Joints held fixed and removed from the model (for example a gripper's
                fingers): ``"JOINT"`` (held at 0) or ``"JOINT=VALUE"`` entries, or a dict.
            balance_inertia: Set the principal moments of a link that breaks the triangle inequality to
                their mean (as MuJoCo's ``balanceinertia``); otherwise such a link is kept as stated, with
                a note.

        A mimic joint (``<mimic>``) and the joint it follows are locked, with a note: the followed joint
        where ``locked_joints`` holds it (else at 0, or its limit nearest to 0), the mimic joint where its
        rule puts it (``multiplier × that + offset``) unless ``locked_joints`` holds it too. A mimic pair
        is one actuator moving two joints; the framework's controllers drive independent joints.
        """
        from .urdf_checks import check_urdf

        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        locks = locks_of(locked_joints)
        document = check_urdf(path, tuple(locks))
        notes = []
        for name, (leader, multiplier, offset) in document.mimic.items():
            held = []
            if leader not in locks:  # the group's driving joint: at 0, or the limit nearest to it
                lower, upper = document.ranges.get(leader, (-np.inf, np.inf))
                locks[leader] = float(np.clip(0.0, lower, upper))
                held.append(f"'{leader}' at {locks[leader]:g}")
            if name not in locks:
                locks[name] = multiplier * locks[leader] + offset
                held.append(f"'{name}' at {locks[name]:g}")
            if held:
                notes.append(f"{path.name}: joint '{name}' mimics '{leader}': locked {' and '.join(held)} (a mimic "
                             "pair is one actuator moving two joints, which the framework's controllers do not "
                             "drive; --lock JOINT=VALUE holds them elsewhere)")
        try:
            if balance_inertia and document.triangle:
                from .urdf_checks import balanced_urdf

                model = pin.buildModelFromXML(balanced_urdf(path, tuple(document.triangle)))
            else:
                model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as err:
            raise ModelError(f"{path}: Pinocchio cannot read this URDF: {err}") from None
        notes += _inertia_notes(path.name, document.triangle, balance_inertia, "link")
        return cls._finish(model, path, locks, notes, ModelSource(
            path, tuple(Path(p) for p in package_dirs), model.name, tuple(locks), tuple(locks.values()),
            balance_inertia=balance_inertia, notes=tuple(notes)))

    @classmethod
    def from_mjcf(cls, path: str | Path, locked_joints: tuple[str, ...] | dict[str, float] = (),
                  balance_inertia: bool = False) -> RobotModel:
        """Build the model of an MJCF file (MuJoCo's XML) through Pinocchio, with the damping, friction loss
        and armature its joints state, and effort limits from its actuators (framework/mjcf.py).

        Args:
            path: The MJCF file.
            locked_joints: As for :meth:`from_urdf`.
            balance_inertia: As for :meth:`from_urdf`; without it, a body whose stated inertia breaks the
                triangle inequality is refused, naming the option (MuJoCo, which reads the file first,
                refuses to compile it).

        Coupled joints (a joint equality constraint, a fixed tendon) are locked with a note, at 0 or the
        limit nearest to it, as :meth:`from_urdf` locks mimic joints.
        """
        from .mjcf import check_mjcf, effort_limits, set_inertias_from

        path = Path(path)
        locks = locks_of(locked_joints)
        checked = check_mjcf(path, tuple(locks), balance_inertia)  # MuJoCo's checks, in the file's names
        notes = []
        for label in dict.fromkeys(checked.coupled.values()):
            joints = [j for j, by in checked.coupled.items() if by == label]
            for joint in joints:
                locks[joint] = float(np.clip(0.0, *checked.joint_range(joint)))
            held = " and ".join(f"'{j}' at {locks[j]:g}" for j in joints)
            notes.append(f"{path.name}: {label} couples joints: locked {held} (coupled joints are one actuator "
                         "moving several, which the framework's controllers do not drive; --lock JOINT=VALUE holds "
                         "them elsewhere)")
        try:
            model = pin.buildModelFromMJCF(str(path))
        except (RuntimeError, ValueError) as err:
            raise ModelError(f"{path}: Pinocchio cannot read this MJCF: {err}") from None
        set_inertias_from(checked.model, model, path)
        model.effortLimit[:] = effort_limits(checked.model, model)
        model.gravity.linear = np.array(checked.model.opt.gravity, dtype=float)  # the file's <option gravity>
        notes += _inertia_notes(path.name, checked.balanced, True, "body")
        return cls._finish(model, path, locks, notes, ModelSource(
            None, (), model.name or path.stem, tuple(locks), tuple(locks.values()), mjcf=path,
            balance_inertia=balance_inertia, notes=tuple(notes)))

    @classmethod
    def _finish(cls, model: pin.Model, path: Path, locks: dict[str, float], notes: list[str],
                source: ModelSource) -> RobotModel:
        if locks:
            try:
                model, _ = lock_joints(model, locks, path)
            except ModelError as err:  # say which locks the loader added, if any
                raise ModelError("; ".join([str(err)] + [n for n in notes if "locked" in n])) from None
        if model.nv > MAX_DOF:
            raise ModelError(f"{path}: {model.nv} degrees of freedom; at most {MAX_DOF} are supported (each model "
                             "holds Pinocchio's nv³ derivative tensors: 4 GiB at 500; lock joints with --lock or "
                             "robot.locked_joints)")
        robot = cls(model, source)
        robot.check_mass_matrix(np.random.default_rng(0))
        return robot

    def check_mass_matrix(self, rng: np.random.Generator, samples: int = 5) -> None:
        """Raise ModelError naming the joint if M(q) is singular at some sampled configuration.

        A singular M means a moving joint carries no mass or inertia about its
        axis (for example a link with zero mass and zero inertia at the tip).
        """
        configurations = [self.neutral()] + [self.random_configuration(rng) for _ in range(samples)]
        for q in configurations:
            mass = self.mass_matrix(q)
            eig, vectors = np.linalg.eigh(mass)
            if eig[0] <= 1e-10 * max(1.0, eig[-1]):
                dof = int(np.argmax(np.abs(vectors[:, 0])))
                raise ModelError(
                    f"the mass matrix is singular (smallest eigenvalue {eig[0]:.3g}): joint "
                    f"'{self.dof_names[dof]}' moves links with no mass or inertia about its axis"
                )

    # -- sizes and limits -------------------------------------------------
    @property
    def _data(self) -> pin.Data:
        """The data of this model's own computations (its mass matrix, gravity ...), made at the first one: the
        loop's Pinocchio calls keep data of their own (framework/dynamics.py)."""
        data = self.__dict__.get("_computations")
        if data is None:
            data = self.__dict__["_computations"] = self.model.createData()
        return data

    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of degrees of freedom (size of velocities and torques)."""
        return self.model.nv

    @property
    def gravity_vector(self) -> np.ndarray:
        """Linear gravity acceleration in the world frame [m/s²]."""
        return self.model.gravity.linear.copy()

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper configuration limits (size nq) from the URDF."""
        return self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint velocity limits (size nv) from the URDF [rad/s or m/s]."""
        return self.model.velocityLimit.copy()

    @property
    def effort_limits(self) -> np.ndarray:
        """Joint effort limits (size nv) from the URDF [N·m or N]."""
        return self.model.effortLimit.copy()

    # -- configuration space ----------------------------------------------
    def neutral(self) -> np.ndarray:
        """The neutral configuration (all joint angles zero)."""
        return pin.neutral(self.model)

    def integrate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Configuration reached from ``q`` moving with velocity ``v`` for one unit of time."""
        return pin.integrate(self.model, q, v)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Tangent vector ``q1 ⊖ q0`` (size nv): the velocity taking q0 to q1 in unit time."""
        return pin.difference(self.model, q0, q1)

    def configuration(self, joint_coordinates: np.ndarray) -> np.ndarray:
        """Configuration of given joint coordinates (angles [rad], displacements [m]).

        For revolute and prismatic joints this is the identity; a continuous
        joint's angle θ becomes ``(cos θ, sin θ)``.
        """
        return pin.integrate(self.model, pin.neutral(self.model), joint_coordinates)

    def configurations(self, joint_coordinates: np.ndarray) -> np.ndarray:
        """:meth:`configuration` of each row of ``joint_coordinates`` (shape (T, nv)); returns (T, nq).

        Where nq = nv every joint's configuration space is a vector space with a zero neutral, and
        ``integrate(neutral, θ)`` is ``neutral + θ``: one array operation, the same numbers.
        """
        rows = np.asarray(joint_coordinates, dtype=float).reshape(-1, self.nv)
        if self.nq == self.nv:
            return pin.neutral(self.model) + rows
        return np.array([self.configuration(theta) for theta in rows]).reshape(-1, self.nq)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the limits (±π where unbounded)."""
        lower, upper = self.position_limits
        theta = np.empty(self.nv)
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.nv == 0:
                continue
            iq, iv = joint.idx_q, joint.idx_v
            lo, hi = lower[iq], upper[iq]
            if joint.nq != joint.nv or not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 1e3:
                lo, hi = -np.pi, np.pi
            theta[iv] = rng.uniform(lo, hi)
        return self.configuration(theta)

    # -- dynamics ---------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) by CRBA, symmetrised [kg·m²]."""
        upper = np.triu(pin.crba(self.model, self._data, q))
        return upper + np.triu(upper, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, v), with Ṁ − 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self._data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity torque G(q) [N·m]."""
        return pin.computeGeneralizedGravity(self.model, self._data, q).copy()

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """H(q, v) = C(q, v) v + G(q) [N·m]."""
        return pin.nonLinearEffects(self.model, self._data, q, v).copy()

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Torque M(q) a + H(q, v) by RNEA [N·m]."""
        return pin.rnea(self.model, self._data, q, v, a).copy()

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Acceleration M(q)⁻¹ (tau − H(q, v)) by ABA [rad/s²].

        Computed in Pinocchio's WORLD convention, the one ``abaInParallel``
        uses, so a batched run (framework/batch.py) gives the same numbers as
        a single one: the two conventions differ by rounding only, but the
        observers' sign switching turns rounding into a different trajectory.
        """
        return pin.aba(self.model, self._data, q, v, tau, pin.Convention.WORLD).copy()

    def inverse_dynamics_rows(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """:meth:`inverse_dynamics` of each row of q (T, nq), v, a (T, nv), in one call (``rneaInParallel``: the
        same numbers as the single calls) (T, nv)."""
        out = np.empty(v.shape)
        pin.rneaInParallel(1, pin.ModelPool(self.model, 1), np.ascontiguousarray(q).T, np.ascontiguousarray(v).T,
                           np.ascontiguousarray(a).T, out.T)
        return out

    def forward_dynamics_rows(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """:meth:`forward_dynamics` of each row, in one call (``abaInParallel``, WORLD: the same numbers) (T, nv)."""
        out = np.empty(v.shape)
        pin.abaInParallel(1, pin.ModelPool(self.model, 1), np.ascontiguousarray(q).T, np.ascontiguousarray(v).T,
                          np.ascontiguousarray(tau).T, out.T)
        return out

    def mass_matrix_inverse(self, q: np.ndarray) -> np.ndarray:
        """M(q)⁻¹ by Pinocchio's dedicated algorithm, symmetrised."""
        upper = np.triu(pin.computeMinverse(self.model, self._data, q))
        return upper + np.triu(upper, 1).T

    # -- kinematics (for viewers and plots) --------------------------------
    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position [m] of a named frame at configuration q."""
        if not self.model.existFrame(frame):
            names = [f.name for f in self.model.frames]
            raise ModelError(f'"{frame}" is not a frame of the model; frames are {names}')
        fid = self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self._data, q)
        return self._data.oMf[fid].translation.copy()

    def with_scaled_inertias(self, factors: np.ndarray) -> RobotModel:
        """A copy whose body b has mass and rotational inertia multiplied by factors[b − 1].

        The centres of mass stay where they are. Used to build a controller's
        model that is wrong in a known, seeded way.
        """
        model = self.model.copy()
        for body, factor in enumerate(factors, start=1):
            inertia = model.inertias[body]
            model.inertias[body] = pin.Inertia(inertia.mass * factor, inertia.lever.copy(),
                                               inertia.inertia * factor)
        return RobotModel(model, self.source)

    @property
    def _last_body(self) -> int:
        return max(j for j in range(1, self.model.njoints) if self.model.joints[j].nv > 0)

    @property
    def last_body_com(self) -> np.ndarray:
        """Centre of mass of the last moving body, in its joint's frame [m]."""
        return self.model.inertias[self._last_body].lever.copy()

    def with_payload(self, mass: float, offset: np.ndarray) -> RobotModel:
        """A copy with a point mass [kg] fixed to the last moving joint's body at ``offset`` [m]."""
        model = self.model.copy()
        last = self._last_body
        model.inertias[last] = model.inertias[last] + pin.Inertia(
            float(mass), np.asarray(offset, dtype=float), np.zeros((3, 3)))
        return RobotModel(model, self.source)

    @property
    def is_serial_chain(self) -> bool:
        """Whether every moving joint's parent is the one before it (no branches, as in an arm)."""
        pm = self.model
        return all(pm.parents[j] == j - 1 for j in range(2, pm.njoints))

    @property
    def total_mass(self) -> float:
        """Mass of all moving bodies [kg]."""
        return float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))

    def copy(self) -> RobotModel:
        """An independent copy (its own Pinocchio model and data)."""
        return RobotModel(self.model.copy(), self.source)


def _inertia_notes(file: str, violations: dict[str, np.ndarray], balance: bool, what: str) -> list[str]:
    """One note per body breaking the triangle inequality: kept as stated, or balanced."""
    notes = []
    for name, (a, b, c) in violations.items():
        broken = f"{what} '{name}' breaks the triangle inequality of principal moments ({a:.6g} + {b:.6g} < {c:.6g})"
        if balance:
            notes.append(f"{file}: {broken}: balanced to {(a + b + c) / 3:.6g} each (--balance-inertia)")
        else:
            notes.append(f"{file}: {broken}: no rigid body has such moments; the framework's plant simulates it "
                         "as stated (its mass matrix stays positive definite); --balance-inertia (robot."
                         "balance_inertia = true) sets them to their mean, as MuJoCo's balanceinertia")
    return notes

