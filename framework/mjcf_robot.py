"""The robot in an MJCF as MuJoCo compiled it: which bodies it is, and Pinocchio's model of them.

The file is read through MuJoCo's compiled ``mjModel``, never its XML text,
so the model is what MuJoCo simulates whatever the file's way of writing it
(``<include>``, ``<frame>``, unnamed elements, orientations as quaternions,
axis-angles, Euler angles in the compiler's sequence and unit, ``xyaxes`` or
``zaxis``, ``autolimits``, ``inertiafromgeom``, ``<option gravity>`` and the
disable flags).

Which bodies are the robot (:func:`select_robot`): with ``root`` (``--root
BODY``), BODY and the bodies below it, fixed where the file places it at its
initial configuration (the joints above it held there). Otherwise the
kinematic tree of the joints the file's actuators drive: from the first body
fixed to the world above each such joint, every body that moves with it (a
passive joint or a body it carries included). A file without actuators: every hinge or slide joint not
under a free joint (else every one). The other bodies are the scene (objects
on free joints, mocap bodies, targets on slide joints): left out of the
controller's model with a note, kept in the MuJoCo plant. A free joint at the
robot's root (a floating base) is held where the file places the body, with a
note. ``drop`` (``--drop BODY,...``) leaves each BODY and what is below it
out of the robot and out of the robot's own plants.

Pinocchio's model (:func:`build_model`): one joint per hinge or slide, placed
so that Pinocchio's coordinate is MuJoCo's ``qpos`` (a joint with ``ref`` ≠ 0
is placed turned by −ref: MuJoCo's body frame as written is the joint at
``ref``); several joints in one body are chained; every body's mass, centre
of mass and inertia from ``body_mass``, ``body_ipos``, ``body_iquat`` and
``body_inertia``; damping, friction loss and armature from the DOFs; springs
(``stiffness`` about ``springref``) returned beside the model, which has no
field for them; locked joints held where they are locked (for a ball joint, at
its reference orientation).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ModelError


@dataclass(frozen=True)
class Selection:
    """The robot's part of a compiled MJCF.

    Attributes:
        bodies: The robot's bodies (MuJoCo ids).
        held: Joints the robot holds where the file places them (a free base, the joints above ``root``), by
            name: why, in words.
        dropped: The bodies ``drop`` leaves out (ids), their subtrees included.
        scene: The other bodies (ids): the scene, left out of the controller's model.
        notes: What the choice did, one sentence each.
        base_held: The bodies of a free base held where the file places them, by name.
    """

    bodies: frozenset[int]
    held: dict[str, str]
    dropped: frozenset[int]
    scene: frozenset[int]
    notes: tuple[str, ...] = ()
    base_held: tuple[str, ...] = ()


@dataclass
class BuiltModel:
    """Pinocchio's model of the robot and what it has no field for.

    Attributes:
        model: The model (locked joints held).
        springs: Each joint with a spring: (stiffness [N·m/rad or N/m], its reference [rad or m]).
    """

    model: Any
    springs: dict[str, tuple[float, float]] = field(default_factory=dict)


def namer(mujoco: Any, m: Any) -> Any:
    """name(kind, id): a compiled element's name ("" for none)."""
    def name(kind: str, i: int) -> str:
        return mujoco.mj_id2name(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind}"), i) or ""
    return name


def _subtree(children: dict[int, list[int]], body: int) -> list[int]:
    found, frontier = [body], [body]
    while frontier:
        frontier = [c for b in frontier for c in children.get(b, ())]
        found += frontier
    return found


def actuated_joints(mujoco: Any, m: Any) -> set[int]:
    """The joints the file's actuators drive: through a joint, a fixed tendon's joints, or a site's body
    (every joint from that body down to the world)."""
    joints: set[int] = set()
    trn = mujoco.mjtTrn
    for a in range(m.nu):
        kind, target = int(m.actuator_trntype[a]), int(m.actuator_trnid[a, 0])
        if kind in (int(trn.mjTRN_JOINT), int(trn.mjTRN_JOINTINPARENT)):
            joints.add(target)
        elif kind == int(trn.mjTRN_TENDON):
            for w in range(m.tendon_adr[target], m.tendon_adr[target] + m.tendon_num[target]):
                if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT:
                    joints.add(int(m.wrap_objid[w]))
                elif m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE:
                    joints.update(_chain_joints(m, int(m.site_bodyid[int(m.wrap_objid[w])])))
        elif kind in (int(trn.mjTRN_SITE), int(trn.mjTRN_SLIDERCRANK)):
            joints.update(_chain_joints(m, int(m.site_bodyid[target])))
    return joints


def _chain_joints(m: Any, body: int) -> list[int]:
    found: list[int] = []
    while body > 0:
        found += range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body])
        body = int(m.body_parentid[body])
    return found


def select_robot(mujoco: Any, m: Any, path: Path, root: str | None = None, drop: Iterable[str] = ()) -> Selection:
    """The robot's bodies of the compiled model ``m`` of ``path`` (module docstring); a ModelError naming an
    unknown body or a choice that leaves no moving joint."""
    name = namer(mujoco, m)
    free, hinge, slide = (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_HINGE),
                          int(mujoco.mjtJoint.mjJNT_SLIDE))
    children: dict[int, list[int]] = {}
    for b in range(1, m.nbody):
        children.setdefault(int(m.body_parentid[b]), []).append(b)
    bodies = [name("BODY", b) for b in range(m.nbody)]

    def body_id(body: str, option: str) -> int:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if b <= 0:
            raise ModelError(f"{path}: {option} {body}: not a body of the file; its bodies are {bodies[1:41]}")
        return int(b)

    def joints_of(b: int) -> range:
        return range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])

    drop = tuple(drop)
    dropped: set[int] = set()
    for body in drop:
        dropped.update(_subtree(children, body_id(body, "--drop")))
    held: dict[str, str] = {}
    notes: list[str] = []
    if root is not None:
        top = body_id(root, "--root")
        if top in dropped:
            raise ModelError(f"{path}: --drop leaves out body '{root}', the robot's root (--root)")
        robot = set(_subtree(children, top)) - dropped
        above, b = [], int(m.body_parentid[top])
        while b > 0:
            above += [name("JOINT", j) for j in joints_of(b)]
            b = int(m.body_parentid[b])
        for joint in above:
            held[joint] = f"above the robot's root '{root}'"
        notes.append(f"{path.name}: the robot is body '{root}' and the bodies below it (--root), fixed where the file "
                     "places it" + (f", the joints above it {above} held at their initial positions" if above else ""))
    else:
        movable = [j for j in range(m.njnt) if int(m.jnt_type[j]) != free and int(m.jnt_bodyid[j]) not in dropped]
        actuated = actuated_joints(mujoco, m) & set(movable)
        if actuated:
            drivers = actuated
        else:
            tree_free = {int(m.body_rootid[int(m.jnt_bodyid[j])]) for j in range(m.njnt) if int(m.jnt_type[j]) == free}
            drivers = {j for j in movable if int(m.body_rootid[int(m.jnt_bodyid[j])]) not in tree_free} or set(movable)
        robot = set()
        for j in drivers:  # the whole tree that moves with the joint, from the first body fixed to the world on
            b = int(m.jnt_bodyid[j])
            while m.body_parentid[b] > 0 and _chain_joints(m, int(m.body_parentid[b])):
                b = int(m.body_parentid[b])
            robot.update(_subtree(children, b))
        robot -= dropped
        for body in drop:  # a dropped body that carries the robot would take it with it
            carried = [bodies[b] for b in robot if _is_below(m, b, body_id(body, "--drop"))]
            if carried:
                raise ModelError(f"{path}: --drop {body}: it carries the robot's body '{carried[0]}'")
        if not actuated and len({int(m.body_rootid[b]) for b in robot}) > 1:
            trees = sorted({bodies[int(m.body_rootid[b])] for b in robot})
            notes.append(f"{path.name}: no actuator says which bodies are the robot: it is the trees of bodies "
                         f"{trees} (--root BODY or --drop BODY choose otherwise)")
    moving = [j for b in robot for j in joints_of(b) if int(m.jnt_type[j]) in (hinge, slide)]
    if not moving:
        raise ModelError(f"{path}: the robot has no hinge or slide joint" + (
            f" (--root {root} has none below it)" if root else ""))
    base_held = []
    for b in sorted(robot):
        for j in joints_of(b):
            if int(m.jnt_type[j]) == free:
                held[name("JOINT", j) or f"<free joint of '{bodies[b]}'>"] = "a free base"
                base_held.append(bodies[b])
                notes.append(f"{path.name}: joint '{name('JOINT', j)}' of body '{bodies[b]}' is a free joint (a "
                             "floating base): the robot runs with that body fixed where the file places it (the "
                             "framework's controllers drive fixed-base robots; --root BODY fixes another body)")
    scene = frozenset(b for b in range(1, m.nbody) if b not in robot and b not in dropped)
    described = []
    for b in sorted(scene):
        joints = [j for j in joints_of(b)]
        if m.body_mocapid[b] >= 0:
            described.append(f"'{bodies[b] or b}' (mocap)")
        elif joints:
            kinds = sorted({mujoco.mjtJoint(int(m.jnt_type[j])).name[6:].lower() for j in joints})
            described.append(f"'{bodies[b] or b}' ({', '.join(kinds)} joint{'s' if len(joints) > 1 else ''})")
    if described:
        shown = ", ".join(described[:8]) + (f" and {len(described) - 8} more" if len(described) > 8 else "")
        notes.append(f"{path.name}: bodies {shown} are not part of the robot's kinematic tree: left out of the "
                     "controller's model, kept in the MuJoCo plant as the scene (--root BODY or --drop BODY "
                     "choose otherwise)")
    if drop:
        below = len(dropped) - len(drop)
        notes.append(f"{path.name}: bodies {list(drop)}" + (f" and the {below} bodies below them" if below else "")
                     + " left out of the robot and its plants (--drop)")
    return Selection(frozenset(robot), held, frozenset(dropped), scene, tuple(notes), tuple(base_held))


def _is_below(m: Any, body: int, ancestor: int) -> bool:
    while body > 0:
        body = int(m.body_parentid[body])
        if body == ancestor:
            return True
    return False


def _se3(position: Any, quaternion: Any) -> Any:
    import pinocchio as pin

    w, x, y, z = (float(c) for c in quaternion)
    rotation = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    return pin.SE3(rotation, np.asarray(position, dtype=float).copy())


def _turn(axis: np.ndarray, angle: float) -> Any:
    import pinocchio as pin

    return pin.SE3(pin.exp3(np.asarray(axis, dtype=float) * angle), np.zeros(3))


def _shift(vector: np.ndarray) -> Any:
    import pinocchio as pin

    return pin.SE3(np.eye(3), np.asarray(vector, dtype=float).copy())


def _joint_model(kind: str, axis: np.ndarray) -> Any:
    import pinocchio as pin

    for i, letter in enumerate("XYZ"):
        unit = np.zeros(3)
        unit[i] = 1.0
        if np.array_equal(axis, unit):
            return getattr(pin, f"JointModel{kind[0]}{letter}")()
    return getattr(pin, f"JointModel{'Revolute' if kind == 'R' else 'Prismatic'}Unaligned")(axis)


def build_model(mujoco: Any, m: Any, selection: Selection, locks: dict[str, float], path: Path,
                model_name: str = "") -> BuiltModel:
    """Pinocchio's model of the selected bodies of ``m`` (module docstring), ``locks`` held (checked by the
    caller: joints of the robot, within their ranges)."""
    import pinocchio as pin

    name = namer(mujoco, m)
    data = mujoco.MjData(m)
    data.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, data)
    flags = int(m.opt.disableflags)
    disabled = mujoco.mjtDisableBit
    no_springs = bool(flags & int(disabled.mjDSBL_SPRING))
    no_dampers = bool(flags & int(disabled.mjDSBL_DAMPER))
    no_friction = bool(flags & (int(disabled.mjDSBL_FRICTIONLOSS) | int(disabled.mjDSBL_CONSTRAINT)))
    hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
    model = pin.Model()
    model.name = model_name or path.stem
    built = BuiltModel(model)
    frames: dict[int, tuple[int, Any, int]] = {}  # body → (Pinocchio joint, the body's frame in it, its frame id)
    dofs: list[tuple[int, int]] = []  # (Pinocchio joint, MuJoCo DOF)
    bases = set()  # the bodies fixed to the world that carry the robot: frames only (the viewer draws them)
    for b in selection.bodies:
        b = int(m.body_parentid[b])
        while b > 0 and b not in selection.bodies:
            bases.add(b)
            b = int(m.body_parentid[b])
    for b in sorted(bases):
        model.addBodyFrame(name("BODY", b), 0, _se3(data.xpos[b], data.xquat[b]), 0)
    for b in sorted(selection.bodies):
        parent = int(m.body_parentid[b])
        if parent in frames:
            joint, placement, previous = frames[parent]
            placement = placement * _se3(m.body_pos[b], m.body_quat[b])
        else:  # a top body of the robot: where MuJoCo's kinematics put it at the initial configuration
            joint, previous = 0, 0
            placement = _se3(data.xpos[b], data.xquat[b])
        for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
            kind, joint_name = int(m.jnt_type[j]), name("JOINT", j)
            if kind not in (hinge, slide):
                continue  # a free base or a locked ball joint: held where the file places the body
            axis, anchor = np.array(m.jnt_axis[j], dtype=float), np.array(m.jnt_pos[j], dtype=float)
            reference = float(m.qpos0[m.jnt_qposadr[j]])
            if joint_name in locks:
                moved = locks[joint_name] - reference
                placement = placement * (_shift(anchor) * _turn(axis, moved) * _shift(-anchor) if kind == hinge
                                         else _shift(axis * moved))
                continue
            if kind == hinge:
                at_zero, after, model_kind = _shift(anchor) * _turn(axis, -reference), _shift(-anchor), "R"
            else:
                at_zero, after, model_kind = _shift(-axis * reference), pin.SE3.Identity(), "P"
            lower, upper = (m.jnt_range[j] if m.jnt_limited[j] else (-np.inf, np.inf))
            joint = model.addJoint(joint, _joint_model(model_kind, axis), placement * at_zero, joint_name,
                                   np.array([np.inf]), np.array([np.inf]), np.array([float(lower)]),
                                   np.array([float(upper)]))
            previous = model.addJointFrame(joint, previous)
            placement = after
            dofs.append((joint, int(m.jnt_dofadr[j])))
            stiffness = float(m.jnt_stiffness[j])
            if stiffness != 0.0 and not no_springs:
                built.springs[joint_name] = (stiffness, float(m.qpos_spring[m.jnt_qposadr[j]]))
        if joint != 0:
            flat = np.zeros(9)
            mujoco.mju_quat2Mat(flat, m.body_iquat[b])
            rotation = flat.reshape(3, 3)
            inertia = pin.Inertia(float(m.body_mass[b]), np.array(m.body_ipos[b], dtype=float),
                                  rotation @ np.diag(m.body_inertia[b]) @ rotation.T)
            model.appendBodyToJoint(joint, inertia, placement)
        frame = model.addBodyFrame(name("BODY", b), joint, placement, previous)
        frames[b] = (joint, placement, frame)
    for joint, dof in dofs:
        iv = model.joints[joint].idx_v
        model.armature[iv] = m.dof_armature[dof]
        model.damping[iv] = 0.0 if no_dampers else m.dof_damping[dof]
        model.friction[iv] = 0.0 if no_friction else m.dof_frictionloss[dof]
    gravity = np.array(m.opt.gravity, dtype=float)
    model.gravity.linear = np.zeros(3) if flags & int(disabled.mjDSBL_GRAVITY) else gravity
    return built


def joint_coordinates(mujoco: Any, m: Any, joints: Iterable[str]) -> tuple[np.ndarray, np.ndarray]:
    """The qpos and DOF addresses of the named joints in ``m``."""
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint) for joint in joints]
    return np.array([m.jnt_qposadr[j] for j in ids], dtype=int), np.array([m.jnt_dofadr[j] for j in ids], dtype=int)
