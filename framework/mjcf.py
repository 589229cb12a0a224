"""An MJCF file (MuJoCo's XML) as the robot description: checked by MuJoCo's compiler, read by Pinocchio.

The controller's model is Pinocchio's reading of the file's kinematics
(``buildModelFromMJCF``: the joints, their ranges, ``damping``,
``frictionloss`` and ``armature``), with every body's mass, centre of mass
and inertia as MuJoCo compiled them (:func:`set_inertias_from`: Pinocchio's
own reading of geoms gives no mass to a geom that takes no part in contacts).
The effort limits are what the file's actuators can deliver
(:func:`effort_limits`); an MJCF states no velocity limits. The default plant
is MuJoCo on the same file (framework/plants/mujoco.py, with
:func:`plant_spec`).

What the file states and no plant here simulates is refused by name
(:func:`check_mjcf`): free and ball joints, equality constraints between
bodies, spatial tendons, gravity compensation (``gravcomp``), and on a joint
that is not locked a spring (``stiffness``) or a non-zero ``ref``; a body
whose stated inertia breaks the triangle inequality unless balanced. Joints
coupled to each other (a joint equality constraint, a fixed tendon: a
gripper's fingers, as published models write them) are locked, with a note,
as a URDF's mimic joints are (framework/model.py). Contacts are left to a
plant that runs the file as written (``--plant-model``); the robot's own
MuJoCo plant has none, as the framework's has none.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import mujoco_import
from .exceptions import ModelError
from .inertia import breaks_triangle_inequality


def mujoco_module() -> Any:
    """The mujoco package, or an InputError saying how to install it (framework/mujoco_import.py)."""
    return mujoco_import.mujoco_module("an MJCF robot")


def load_spec(path: Path, roots: tuple[str, ...] = ("mujoco",)) -> Any:
    """The file's MjSpec (an MJCF; with ``roots`` ("mujoco", "robot"), a URDF MuJoCo reads too), or a
    ModelError naming the file and what MuJoCo says."""
    import xml.etree.ElementTree as ElementTree

    mujoco = mujoco_module()
    what = "an MJCF" if roots == ("mujoco",) else "an MJCF or URDF"
    if not path.is_file():
        raise ModelError(f"MJCF file not found: {path}" if roots == ("mujoco",)
                         else f"{path}: plant model file not found")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as err:
        raise ModelError(f"{path}: not {what} file (not valid XML: {err})") from None
    if root.tag not in roots:
        expected = " or ".join(f"<{r}>" for r in roots)
        raise ModelError(f"{path}: not {what} file: the root element is <{root.tag}>, expected {expected}")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        raise ModelError(f"{path}: MuJoCo cannot read it ({err})") from None


def compile_spec(spec: Any, path: Path) -> Any:
    """The compiled MjModel; a ModelError naming the file, and for an inertia MuJoCo refuses, the option."""
    try:
        return spec.compile()
    except ValueError as err:
        hint = ""
        if "inertia" in str(err).lower():
            hint = ("; a body whose inertia breaks the triangle inequality is repaired by --balance-inertia "
                    "(robot.balance_inertia = true), as MuJoCo's balanceinertia does")
        raise ModelError(f"{path}: MuJoCo cannot compile it ({str(err).strip()}){hint}") from None


@dataclass(frozen=True)
class CheckedMjcf:
    """What :func:`check_mjcf` found in a file that the model's loader acts on.

    Attributes:
        model: MuJoCo's compiled model of the file (its inertias balanced where asked).
        coupled: Each joint an equality constraint or a fixed tendon couples (and no lock holds): what couples it.
        balanced: Each body whose stated inertia MuJoCo balanced: its principal moments as stated.
    """

    model: Any
    coupled: dict[str, str]
    balanced: dict[str, np.ndarray]

    def joint_range(self, joint: str) -> tuple[float, float]:
        """A joint's range, (-inf, inf) where it is not limited."""
        m, mujoco = self.model, mujoco_module()
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if j < 0 or not m.jnt_limited[j]:
            return -np.inf, np.inf
        return float(m.jnt_range[j, 0]), float(m.jnt_range[j, 1])


def check_mjcf(path: Path, locked: tuple[str, ...] = (), balance_inertia: bool = False) -> CheckedMjcf:
    """Raise ModelError naming the element if the MJCF states what the framework's plant cannot simulate
    (module docstring), or a body's stated inertia that MuJoCo would refuse (unless ``balance_inertia``:
    MuJoCo then balances it); return what the loader acts on (:class:`CheckedMjcf`)."""
    mujoco = mujoco_module()
    spec = load_spec(path)
    stated = stated_violations(spec)
    spec.compiler.balanceinertia = bool(balance_inertia)
    if stated and not balance_inertia:
        bodies = ", ".join(f"'{b}' ({a:.6g} + {c:.6g} < {d:.6g})" for b, (a, c, d) in stated.items())
        raise ModelError(f"{path}: the inertia of body {bodies} breaks the triangle inequality of principal "
                         "moments: MuJoCo refuses such a body; --balance-inertia (robot.balance_inertia = true) sets "
                         "its moments to their mean, as MuJoCo's balanceinertia does")
    m = compile_spec(spec, path)
    name = _namer(mujoco, m)
    if m.njnt == 0:
        raise ModelError(f"{path}: the model has no joint")
    moving: list[int] = []
    for j in range(m.njnt):
        kind = mujoco.mjtJoint(int(m.jnt_type[j]))
        if kind in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            what = "free" if kind == mujoco.mjtJoint.mjJNT_FREE else "ball"
            raise ModelError(f"{path}: joint '{name('JOINT', j)}' is a {what} joint: the robot must be a fixed-base "
                             "arm of hinge and slide joints")
        if name("JOINT", j) in locked:
            continue
        moving.append(j)
        adr = m.jnt_qposadr[j]
        if m.qpos0[adr] != 0.0:
            raise ModelError(f"{path}: joint '{name('JOINT', j)}' has ref = {m.qpos0[adr]:g}: joints whose reference "
                             "position is not 0 are not supported (the body's frame as written is q = 0)")
        if m.jnt_stiffness[j] != 0.0:
            raise ModelError(f"{path}: joint '{name('JOINT', j)}' has a spring (stiffness = {m.jnt_stiffness[j]:g}): "
                             "the framework's plant has no joint springs; lock the joint or remove the spring")
    for b in range(1, m.nbody):
        if m.body_gravcomp[b] != 0.0:
            raise ModelError(f"{path}: body '{name('BODY', b)}' has gravcomp = {m.body_gravcomp[b]:g}: the framework's "
                             "plant has no gravity compensation (the controller compensates gravity)")
    coupled: dict[str, str] = {}
    for e in range(m.neq):
        label = (f"equality constraint '{name('EQUALITY', e)}'" if name("EQUALITY", e)
                 else f"equality constraint {e + 1}")
        joints = _equality_joints(mujoco, m, e, name)
        if joints is None:
            raise ModelError(f"{path}: {label} couples bodies: the framework's plant has no constraints "
                             "(only joint couplings are locked)")
        coupled.update(dict.fromkeys(sorted(joints - set(locked)), label))
    for t in range(m.ntendon):
        label = f"tendon '{name('TENDON', t)}'" if name("TENDON", t) else f"tendon {t + 1}"
        joints = _tendon_joints(mujoco, m, t, name)
        if joints is None:
            raise ModelError(f"{path}: {label} is spatial (it wraps sites or geoms): the framework's plant has no "
                             "tendons")
        if len(joints) > 1:
            coupled.update({j: coupled.get(j, label) for j in sorted(joints - set(locked))})
    return CheckedMjcf(m, coupled, stated)


def stated_violations(spec: Any) -> dict[str, np.ndarray]:
    """The bodies whose explicit <inertial> breaks the triangle inequality, with their principal moments
    (MuJoCo computes the others from geoms, which no body breaks)."""
    found = {}
    for body in spec.bodies:
        if not body.explicitinertial:
            continue
        full = np.asarray(body.fullinertia, dtype=float)
        if np.isnan(full[0]):
            moments = np.sort(np.asarray(body.inertia, dtype=float))
        else:
            xx, yy, zz, xy, xz, yz = full
            moments = np.linalg.eigvalsh(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
        if breaks_triangle_inequality(moments):
            found[body.name] = moments
    return found


def set_inertias_from(m: Any, model: Any, path: Path) -> None:
    """Every joint's inertia in Pinocchio's model of an MJCF as MuJoCo compiled it: the sum of the bodies
    Pinocchio attaches to the joint, in its frame. MuJoCo's rules (masses and inertias from geoms, their
    classes, densities and groups, balanceinertia) are then the model's: Pinocchio's own reading of geoms
    leaves out some of them (a geom that takes no part in contacts, for one)."""
    import pinocchio as pin

    mujoco = mujoco_module()
    name = _namer(mujoco, m)
    for j in range(model.njoints):
        model.inertias[j] = pin.Inertia.Zero()
    for b in range(1, m.nbody):
        body = name("BODY", b)
        if not model.existFrame(body, pin.FrameType.BODY):
            raise ModelError(f"{path}: body '{body}' is not in Pinocchio's reading of the file")
        frame = model.frames[model.getFrameId(body, pin.FrameType.BODY)]
        flat = np.zeros(9)
        mujoco.mju_quat2Mat(flat, m.body_iquat[b])
        rotation = flat.reshape(3, 3)
        inertia = pin.Inertia(float(m.body_mass[b]), np.array(m.body_ipos[b], dtype=float),
                              rotation @ np.diag(m.body_inertia[b]) @ rotation.T)
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(inertia)


def effort_limits(m: Any, model: Any) -> np.ndarray:
    """Each Pinocchio velocity coordinate's effort limit from the compiled MJCF: the joint's
    ``actuatorfrcrange`` where it states one, else the sum over the actuators driving the joint of
    gear × (the force range, or the control range × the gain of a motor); inf where nothing bounds it."""
    mujoco = mujoco_module()
    limits = np.full(model.nv, np.inf)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv == 0:
            continue
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, model.names[j])
        if jid < 0:
            continue
        bounds = []
        if m.jnt_actfrclimited[jid]:
            bounds.append(float(np.max(np.abs(m.jnt_actfrcrange[jid]))))
        total, bounded, driven = 0.0, True, False
        for a in range(m.nu):
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or m.actuator_trnid[a, 0] != jid:
                continue
            driven = True
            gear = abs(float(m.actuator_gear[a, 0]))
            if m.actuator_forcelimited[a]:
                total += gear * float(np.max(np.abs(m.actuator_forcerange[a])))
            elif (m.actuator_ctrllimited[a] and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                  and m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED):
                total += gear * abs(float(m.actuator_gainprm[a, 0])) * float(np.max(np.abs(m.actuator_ctrlrange[a])))
            else:
                bounded = False
        if driven and bounded:
            bounds.append(total)
        if bounds:
            limits[joint.idx_v] = min(bounds)
    return limits


def plant_spec(path: Path, locks: dict[str, float], balance_inertia: bool) -> Any:
    """The file's MjSpec for a MuJoCo plant: each of ``locks`` (joints of the file) welded where it is held,
    and the actuators, sensors, equality constraints, tendons and keyframes that name them removed (a
    keyframe lists every joint; a run starts from its own initial state)."""
    mujoco = mujoco_module()
    spec = load_spec(path, ("mujoco", "robot"))
    spec.compiler.balanceinertia = bool(balance_inertia)
    present = {j.name for j in spec.joints}
    locks = {k: v for k, v in locks.items() if k in present}
    if not locks:
        return spec
    probe = spec.copy()
    probe.compiler.balanceinertia = True
    probe.compiler.fusestatic = False
    m = compile_spec(probe, path)
    name = _namer(mujoco, m)
    tendons = {name("TENDON", t): _tendon_joints(mujoco, m, t, name) for t in range(m.ntendon)}
    removed_tendons = {tendon for tendon, joints in tendons.items() if joints and joints <= set(locks)}
    gone = set(locks) | removed_tendons  # what an actuator or a sensor may name
    for actuator in list(spec.actuators):
        if actuator.target in gone:
            spec.delete(actuator)
    for sensor in list(spec.sensors):
        if getattr(sensor, "objname", None) in gone:
            spec.delete(sensor)
    for equality in list(spec.equalities):
        if equality.name1 in locks or equality.name2 in locks:
            spec.delete(equality)
    for tendon in list(spec.tendons):
        if tendon.name in removed_tendons:
            spec.delete(tendon)
    for key in list(spec.keys):  # a keyframe lists every joint's position: the plant starts from the run's state
        spec.delete(key)
    for joint_name, value in locks.items():
        joint = spec.joint(joint_name)
        if value != 0.0:
            _hold(mujoco, m, joint, joint_name, value, path)
        spec.delete(joint)
    return spec


def _hold(mujoco: Any, m: Any, joint: Any, joint_name: str, value: float, path: Path) -> None:
    """Move the joint's body to where the joint at ``value`` puts it (the joint is removed after)."""
    body = joint.parent
    if body.frame is not None:
        raise ModelError(f"{path}: joint '{joint_name}' is in a body placed by a <frame>: it locks at 0 only")
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint_name)
    b = int(m.jnt_bodyid[j])
    pos, quat = m.body_pos[b].copy(), m.body_quat[b].copy()
    axis, anchor = m.jnt_axis[j].copy(), m.jnt_pos[j].copy()
    moved = np.zeros(3)
    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, axis, value)
        turned = np.zeros(3)
        mujoco.mju_rotVecQuat(turned, anchor, turn)
        offset = anchor - turned
        new_quat = np.zeros(4)
        mujoco.mju_mulQuat(new_quat, quat, turn)
    else:  # a slide joint
        offset, new_quat = axis * value, quat
    mujoco.mju_rotVecQuat(moved, offset, quat)
    body.pos = pos + moved
    body.quat = new_quat
    body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT


def _namer(mujoco: Any, m: Any) -> Any:
    def name(kind: str, i: int) -> str:
        return mujoco.mj_id2name(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind}"), i) or ""
    return name


def _equality_joints(mujoco: Any, m: Any, e: int, name: Any) -> set[str] | None:
    """The joints an equality constraint couples, or None if it couples bodies or other objects."""
    if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
        return None
    joints = {name("JOINT", int(m.eq_obj1id[e]))}
    if m.eq_obj2id[e] >= 0:
        joints.add(name("JOINT", int(m.eq_obj2id[e])))
    return joints


def _tendon_joints(mujoco: Any, m: Any, t: int, name: Any) -> set[str] | None:
    """The joints of a fixed tendon, or None for a spatial tendon (sites, geoms)."""
    joints = set()
    for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
        if m.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:
            return None
        joints.add(name("JOINT", int(m.wrap_objid[w])))
    return joints
