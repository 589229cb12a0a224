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
from typing import Any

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
        root: The body or link the robot starts from, as given (``--root``), or None.
        drop: The bodies or links left out of the robot, as given (``--drop``).
        springs: The joint springs the file states, which Pinocchio's model has no field for: (joint,
            stiffness [N·m/rad or N/m], the spring's reference position [rad or m]).
        base_held: The links or bodies of a free base (a URDF's floating joint, an MJCF's free joint) that the
            model holds fixed to the world.
    """

    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    name: str = ""
    locked_joints: tuple[str, ...] = ()
    locked_positions: tuple[float, ...] = ()
    mjcf: Path | None = None
    balance_inertia: bool = False
    notes: tuple[str, ...] = ()
    root: str | None = None
    drop: tuple[str, ...] = ()
    springs: tuple[tuple[str, float, float], ...] = ()
    base_held: tuple[str, ...] = ()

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

    Raises ModelError naming the joint that is not in the model (``universe``, Pinocchio's name for the world,
    never is one), a position outside its limits, or a lock that leaves nothing that moves.
    """
    joints = list(model.names)[1:]
    unknown = [name for name in locks if name not in joints]
    if unknown:
        raise ModelError(f"{where}: locked joint(s) {unknown} not in the model; joints are {joints}")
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
    # Pinocchio's reduction looks frames up by name: a link named as a joint (a URDF may) would match twice.
    model, renamed = _unique_frame_names(model)
    if not others:
        reduced, geometries = pin.buildReducedModel(model, ids, reference), []
    else:
        reduced, geometries = pin.buildReducedModel(model, list(others), ids, reference)
    for i, frame in enumerate(reduced.frames):
        if frame.name in renamed:
            frame.name = renamed[frame.name]
            reduced.frames[i] = frame
    return reduced, list(geometries)


def _unique_frame_names(model: pin.Model) -> tuple[pin.Model, dict[str, str]]:
    """A copy of the model whose frames other than joints' have names no other frame has, and each new name's
    original."""
    names = [frame.name for frame in model.frames]
    clashing = [i for i, frame in enumerate(model.frames)
                if frame.type != pin.FrameType.JOINT and names.count(frame.name) > 1]
    if not clashing:
        return model, {}
    model = model.copy()
    taken, renamed = set(names), {}
    for i in clashing:
        frame = model.frames[i]
        k, unique = i, f"{frame.name}#{i}"
        while unique in taken:
            k += 1
            unique = f"{frame.name}#{k}"
        taken.add(unique)
        renamed[unique] = frame.name
        frame.name = unique
        model.frames[i] = frame
    return model, renamed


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
        # The first configuration column of each velocity coordinate's joint.
        self._dof_columns = np.array([model.joints[j].idx_q for j in joints for _ in range(model.joints[j].nv)],
                                     dtype=int)
        # Name of the joint owning each configuration coordinate.
        self.configuration_names: tuple[str, ...] = tuple(
            model.names[j] for j in joints for _ in range(model.joints[j].nq)
        )

    # -- construction -----------------------------------------------------
    @classmethod
    def from_urdf(
        cls, path: str | Path, package_dirs: tuple[str | Path, ...] = (),
        locked_joints: tuple[str, ...] | dict[str, float] = (), balance_inertia: bool = False,
        root: str | None = None, drop: tuple[str, ...] = (),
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
            root: The link the robot starts from, fixed to the world (default: the file's root link).
            drop: Links left out of the robot, with the links below them (framework/urdf_robot.py).

        A mimic joint (``<mimic>``) and the joint it follows are locked, with a note: the followed joint
        where ``locked_joints`` holds it (else at 0, or its limit nearest to 0), the mimic joint where its
        rule puts it (``multiplier × that + offset``) unless ``locked_joints`` holds it too. A mimic pair
        is one actuator moving two joints; the framework's controllers drive independent joints.
        """
        from .urdf_checks import balanced_urdf, check_urdf, robot_element

        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        locks = locks_of(locked_joints)
        document = check_urdf(path, tuple(locks), root, tuple(drop))
        notes = list(document.notes)
        moving = {name for name, kind in document.kinds.items() if kind != "fixed"}
        for name, (leader, multiplier, offset) in document.mimic.items():
            held = []
            if leader in moving and leader not in locks:  # the group's driving joint: at 0, or the limit nearest it
                lower, upper = document.ranges.get(leader, (-np.inf, np.inf))
                locks[leader] = float(np.clip(0.0, lower, upper))
                held.append(f"'{leader}' at {locks[leader]:g}")
            if name not in locks:
                locks[name] = multiplier * locks.get(leader, 0.0) + offset
                held.append(f"'{name}' at {locks[name]:g}")
            if held:
                notes.append(f"{path.name}: joint '{name}' mimics '{leader}': locked {' and '.join(held)} (a mimic "
                             "pair is one actuator moving two joints, which the framework's controllers do not "
                             "drive; --lock JOINT=VALUE holds them elsewhere)")
        try:
            if balance_inertia and document.triangle:
                model = pin.buildModelFromXML(balanced_urdf(robot_element(path, root, tuple(drop), tuple(locks)),
                                                            tuple(document.triangle)))
            elif document.text is not None:
                model = pin.buildModelFromXML(document.text)
            else:
                model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as err:
            raise ModelError(f"{path}: Pinocchio cannot read this URDF: {err}") from None
        notes += _inertia_notes(path.name, document.triangle, balance_inertia, "link")
        source = ModelSource(path, tuple(Path(p) for p in package_dirs), model.name, tuple(locks),
                             tuple(locks.values()), balance_inertia=balance_inertia, notes=tuple(notes), root=root,
                             drop=tuple(drop), base_held=document.base_held)
        return cls._finish(model, path, locks, notes, source, massless=tuple(document.massless))

    @classmethod
    def from_mjcf(cls, path: str | Path, locked_joints: tuple[str, ...] | dict[str, float] = (),
                  balance_inertia: bool = False, root: str | None = None, drop: tuple[str, ...] = ()) -> RobotModel:
        """Build the model of an MJCF file (MuJoCo's XML) from MuJoCo's compilation of it (framework/mjcf.py,
        framework/mjcf_robot.py): its robot's joints, their ranges, damping, friction loss, armature and springs,
        every body's inertia as MuJoCo computed it, the file's gravity, effort limits from its actuators.

        Args:
            path: The MJCF file.
            locked_joints: As for :meth:`from_urdf` (a ball joint locks at its reference orientation).
            balance_inertia: As for :meth:`from_urdf`; without it, a body whose stated inertia breaks the
                triangle inequality is refused, naming the option (MuJoCo, which reads the file first,
                refuses to compile it).
            root: The body the robot starts from (default: the tree of the file's actuated joints).
            drop: Bodies left out of the robot, with the bodies below them.

        Coupled joints (a joint or tendon equality constraint, a fixed tendon) are locked with a note, at 0 or
        the limit nearest to it, as :meth:`from_urdf` locks mimic joints. The model is then checked against
        MuJoCo's own dynamics of the file (:meth:`check_against_mujoco`).
        """
        from .mjcf import check_locks, check_mjcf, effort_limits, mujoco_module
        from .mjcf_robot import build_model

        path = Path(path)
        locks = locks_of(locked_joints)
        checked = check_mjcf(path, tuple(locks), balance_inertia, root, tuple(drop))
        notes = list(checked.notes)
        for label in dict.fromkeys(checked.coupled.values()):
            joints = [j for j, by in checked.coupled.items() if by == label]
            for joint in joints:
                locks[joint] = float(np.clip(0.0, *checked.joint_range(joint)))
            held = " and ".join(f"'{j}' at {locks[j]:g}" for j in joints)
            notes.append(f"{path.name}: {label} couples joints: locked {held} (coupled joints are one actuator "
                         "moving several, which the framework's controllers do not drive; --lock JOINT=VALUE holds "
                         "them elsewhere)")
        try:
            check_locks(checked, locks, path)
        except ModelError as err:  # say which locks the loader added, if any
            raise ModelError("; ".join([str(err)] + [n for n in notes if "locked" in n])) from None
        mujoco = mujoco_module()
        built = build_model(mujoco, checked.model, checked.robot, locks, path, checked.name)
        model = built.model
        for joint, (lower, upper) in checked.tendon_ranges.items():  # a tendon that limits one joint alone
            if model.existJointName(joint):
                iq = model.joints[model.getJointId(joint)].idx_q
                model.lowerPositionLimit[iq] = max(model.lowerPositionLimit[iq], lower)
                model.upperPositionLimit[iq] = min(model.upperPositionLimit[iq], upper)
        model.effortLimit[:] = effort_limits(checked.model, model)
        notes += _inertia_notes(path.name, checked.balanced, True, "body")
        source = ModelSource(None, (), model.name, tuple(locks), tuple(locks.values()), mjcf=path,
                             balance_inertia=balance_inertia, notes=tuple(notes), root=root, drop=tuple(drop),
                             springs=tuple((j, k, r) for j, (k, r) in built.springs.items()),
                             base_held=checked.robot.base_held)
        robot = cls._finish(model, path, {}, notes, source)
        robot.check_against_mujoco(checked.model, np.random.default_rng(0), path)
        return robot

    @classmethod
    def _finish(cls, model: pin.Model, path: Path, locks: dict[str, float], notes: list[str],
                source: ModelSource, massless: tuple[str, ...] = ()) -> RobotModel:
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
        robot.check_mass_matrix(np.random.default_rng(0), where=path, massless=massless)
        return robot

    def check_mass_matrix(self, rng: np.random.Generator, samples: int = 5, where: object = None,
                          massless: tuple[str, ...] = ()) -> None:
        """Raise ModelError naming the joints if M(q) is singular at some sampled configuration, with the
        ``--lock`` that makes it regular (``where``: the file, for the message; ``massless``: its moving links
        that state no inertial).

        A singular M means a moving joint carries no mass or inertia about its axis (for example a gripper's
        finger links stated without mass). Locking a joint removes its row and column from M: the joints
        named are those whose removal, one by one at the configuration found, leaves M regular.
        """
        configurations = [self.neutral()] + [self.random_configuration(rng) for _ in range(samples)]
        for q in configurations:
            mass = self.mass_matrix(q)
            eig, vectors = np.linalg.eigh(mass)
            if eig[0] > 1e-10 * max(1.0, eig[-1]):
                continue
            free = list(range(self.nv))
            culprits = []
            while free:
                sub = mass[np.ix_(free, free)]
                eig, vectors = np.linalg.eigh(sub)
                if eig[0] > 1e-10 * max(1.0, eig[-1]):
                    break
                dof = free[int(np.argmax(np.abs(vectors[:, 0])))]
                culprits.append(self.dof_names[dof])
                free.remove(dof)
            smallest = float(np.linalg.eigvalsh(mass)[0])
            joints = list(dict.fromkeys(culprits))
            named = ", ".join(f"'{j}'" for j in joints)
            links = (f" (moving links with no <inertial>: {list(massless)[:8]})" if massless else "")
            prefix = f"{where}: " if where is not None else ""
            way_out = (f"; --lock {','.join(joints)} (robot.locked_joints) holds "
                       f"{'it' if len(joints) == 1 else 'them'} fixed" if len(joints) < self.nv else "")
            raise ModelError(f"{prefix}the mass matrix is singular (smallest eigenvalue {smallest:.3g}): joint"
                             f"{'s' if len(joints) > 1 else ''} {named} move{'' if len(joints) > 1 else 's'} links "
                             f"with no mass or inertia about {'their axes' if len(joints) > 1 else 'its axis'}"
                             f"{links}{way_out}")

    def check_against_mujoco(self, m: Any, rng: np.random.Generator, where: object, samples: int = 4,
                             tolerance: float = 1e-8, absolute: float = 0.0) -> None:
        """Raise ModelError naming what differs if M(q), the bias forces C(q, q̇) q̇ + G(q) or the gravity
        torques of this model differ from MuJoCo's model ``m`` of the same robot, at the neutral and ``samples``
        seeded random states, by more than ``tolerance`` relative to the largest entry (+ 1 for the forces), plus
        ``absolute`` (what ``m`` may add on purpose: a floor on its inertias).

        ``m``'s joints are matched by name; its locked joints are set to where this model holds them, every
        other joint of ``m`` (the scene's) left at its initial position and at rest.
        """
        from .mjcf import mujoco_module

        mujoco = mujoco_module()
        qpos, dofs = [], []
        for name in self.dof_names:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            qpos.append(m.jnt_qposadr[j])
            dofs.append(m.jnt_dofadr[j])
        data = mujoco.MjData(m)
        base = m.qpos0.copy()
        for name, value in self.source.locks.items():
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j >= 0 and int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                base[m.jnt_qposadr[j]] = value
        mass = np.zeros((m.nv, m.nv))
        states = [(self.neutral(), np.zeros(self.nv))]
        states += [(self.random_configuration(rng), rng.normal(size=self.nv)) for _ in range(samples)]
        for q, v in states:
            data.qpos[:], data.qvel[:] = base, 0.0
            data.qpos[qpos] = self.difference(self.neutral(), q)
            data.qvel[dofs] = v
            mujoco.mj_forward(m, data)
            mujoco.mj_fullM(m, data, mass)
            theirs_mass, theirs_bias = mass[np.ix_(dofs, dofs)], data.qfrc_bias[dofs].copy()
            data.qvel[:] = 0.0
            mujoco.mj_forward(m, data)
            theirs_gravity = data.qfrc_bias[dofs].copy()
            for what, ours, theirs, scale in (
                    ("M(q)", self.mass_matrix(q), theirs_mass, np.max(np.abs(theirs_mass))),
                    ("the gravity torques G(q)", self.gravity(q), theirs_gravity, 1 + np.max(np.abs(theirs_gravity))),
                    ("the bias forces C(q, q̇) q̇ + G(q)", self.nonlinear_effects(q, v), theirs_bias,
                     1 + np.max(np.abs(theirs_bias)))):
                error = np.abs(np.asarray(ours) - theirs)
                if np.max(error) > tolerance * scale + absolute:
                    i = np.unravel_index(int(np.argmax(error)), error.shape)
                    joint = self.dof_names[i[0]]
                    raise ModelError(f"{where}: the controller's model and MuJoCo's compilation of the file differ in "
                                     f"{what} at joint '{joint}' by {np.max(error):.3g} (more than {tolerance:g} of "
                                     f"{scale:.3g}) at a seeded state: a form of the file this reader does not "
                                     "model; please report it with the file")

    # -- the description's own joint springs ---------------------------------------
    @property
    def spring_stiffness(self) -> np.ndarray:
        """Each joint's spring stiffness k (size nv) [N·m/rad or N/m]: 0 where the file states none."""
        stiffness = dict((joint, k) for joint, k, _ in self.source.springs)
        return np.array([stiffness.get(name, 0.0) for name in self.dof_names])

    @property
    def spring_reference(self) -> np.ndarray:
        """Each joint's spring reference position (size nv) [rad or m]: where its spring exerts no torque."""
        reference = dict((joint, r) for joint, _, r in self.source.springs)
        return np.array([reference.get(name, 0.0) for name in self.dof_names])

    def spring_torques(self, q: np.ndarray) -> np.ndarray:
        """The springs' torques k (q − q_spring) at each row of q (T, nq): the torque that holds a joint against
        its spring (springs are on vector-space joints: an MJCF's hinges and slides), (T, nv)."""
        rows = np.atleast_2d(q)
        if not self.source.springs:
            return np.zeros((rows.shape[0], self.nv))
        return self.spring_stiffness * (rows[:, self._dof_columns] - self.spring_reference)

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

