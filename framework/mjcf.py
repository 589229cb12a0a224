"""An MJCF file (MuJoCo's XML) as the robot description: its numbers checked, compiled by MuJoCo, its robot chosen.

The file's numbers are checked as written first (framework/mjcf_checks.py),
then MuJoCo compiles it (its own checks, each message reduced to one line);
every unnamed body and joint is given a name (:func:`name_elements`: a body
``body_N`` after its place in the file, a joint ``BODY_joint``, ``BODY_joint2``,
...), the same for the controller's model and the plant. The robot's bodies,
the scene and the base are chosen on the compiled model and Pinocchio's model
is built from it (framework/mjcf_robot.py). The effort limits are what the
file's actuators can deliver (:func:`effort_limits`); an MJCF states no
velocity limits. The default plant is MuJoCo on the same file
(framework/plants/mujoco.py, with :func:`plant_spec`).

What the robot's part of the file states and no plant here simulates is
refused by name (:func:`check_mjcf`), with the option that gets past it where
one does: a ball joint (``--lock`` holds it), a constraint between bodies
(one to a body of the scene: ``--drop`` that body), an active spatial tendon,
a nonlinear or yielding spring or damper; a body whose stated inertia breaks
the triangle inequality unless balanced (``--balance-inertia``). Joints
coupled to each other (a joint equality constraint, a tendon equality, a fixed
tendon with a spring, damping, friction, a limit or an actuator: a gripper's
fingers, as published models write them) are locked, with a note, as a URDF's
mimic joints are (framework/model.py). A body's ``gravcomp`` (the file's own
gravity compensation, which the controllers under test replace) and the
medium's ``density``, ``viscosity`` and ``wind`` are left out of both plants
with a note. Contacts are left to a plant that runs the file as written
(``--plant-model``); the robot's own MuJoCo plant has none, as the
framework's has none.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import mujoco_import
from .exceptions import ModelError
from .inertia import breaks_triangle_inequality
from .mjcf_robot import Selection, namer, select_robot


def mujoco_module() -> Any:
    """The mujoco package, or an InputError saying how to install it (framework/mujoco_import.py)."""
    return mujoco_import.mujoco_module("an MJCF robot")


def load_spec(path: Path, roots: tuple[str, ...] = ("mujoco",)) -> Any:
    """The file's MjSpec (an MJCF; with ``roots`` ("mujoco", "robot"), a URDF MuJoCo reads too), its numbers
    checked and its unnamed bodies and joints named, or a ModelError naming the file and what is wrong."""
    from .description_xml import read_xml
    from .mjcf_checks import check_mjcf_numbers, one_line

    mujoco = mujoco_module()
    what = "an MJCF" if roots == ("mujoco",) else "an MJCF or URDF"
    if not path.is_file():
        raise ModelError(f"MJCF file not found: {path}" if roots == ("mujoco",)
                         else f"{path}: plant model file not found")
    root = read_xml(path, what).root
    if root.tag not in roots:
        expected = " or ".join(f"<{r}>" for r in roots)
        fragment = (" (a fragment that a model <include>s: give the file that includes it)"
                    if root.tag == "mujocoinclude" else "")
        raise ModelError(f"{path}: not {what} file: the root element is <{root.tag}>, expected {expected}{fragment}")
    if root.tag == "mujoco":
        check_mjcf_numbers(path)
    else:
        from .urdf_checks import check_urdf_numbers

        check_urdf_numbers(path, root)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        raise ModelError(f"{path}: MuJoCo cannot read it ({one_line(err)})") from None
    name_elements(spec)
    return spec


def name_elements(spec: Any) -> None:
    """Give every unnamed body and joint of the spec a name no element of its kind has: a body ``body_N`` (N its
    place among the file's bodies), a joint ``BODY_joint`` (``BODY_joint2``, ... for several in one body)."""
    taken = {body.name for body in spec.bodies if body.name}
    for i, body in enumerate(spec.bodies):
        if i and not body.name:
            body.name = _free_name(f"body_{i}", taken)
    taken = {joint.name for joint in spec.joints if joint.name}
    counts: dict[str, int] = {}
    for joint in spec.joints:
        if joint.name:
            continue
        body = joint.parent.name or "world"
        counts[body] = counts.get(body, 0) + 1
        joint.name = _free_name(f"{body}_joint" + (str(counts[body]) if counts[body] > 1 else ""), taken)


def _free_name(wanted: str, taken: set[str]) -> str:
    name, k = wanted, 1
    while name in taken:
        k += 1
        name = f"{wanted}_{k}"
    taken.add(name)
    return name


def compile_spec(spec: Any, path: Path) -> Any:
    """The compiled MjModel; a ModelError naming the file and MuJoCo's message in one line, and for an inertia
    MuJoCo refuses, the option."""
    from .mjcf_checks import one_line

    try:
        return spec.compile()
    except ValueError as err:
        hint = ""
        if "balanceinertia" in str(err).lower() or "a + b" in str(err).lower():
            hint = ("; a body whose inertia breaks the triangle inequality is repaired by --balance-inertia "
                    "(robot.balance_inertia = true), as MuJoCo's balanceinertia does")
        raise ModelError(f"{path}: MuJoCo cannot compile it ({one_line(err)}){hint}") from None


@dataclass(frozen=True)
class CheckedMjcf:
    """What :func:`check_mjcf` found in a file that the model's loader acts on.

    Attributes:
        model: MuJoCo's compiled model of the file (its inertias balanced where asked).
        robot: Which bodies are the robot (framework/mjcf_robot.py).
        coupled: Each joint an equality constraint or a fixed tendon couples (and no lock holds): what couples it.
        balanced: Each body whose stated inertia MuJoCo balanced: its principal moments as stated.
        notes: What the file states that the run leaves out or changes, one sentence each.
        name: The file's model name.
        tendon_ranges: Each joint a limited fixed tendon of that joint alone bounds: the range it allows.
    """

    model: Any
    robot: Selection
    coupled: dict[str, str]
    balanced: dict[str, np.ndarray]
    notes: tuple[str, ...] = ()
    name: str = ""
    tendon_ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

    def joint_range(self, joint: str) -> tuple[float, float]:
        """A joint's range (narrowed by the tendons that limit it alone), (-inf, inf) where nothing limits it."""
        m, mujoco = self.model, mujoco_module()
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
        lower, upper = -np.inf, np.inf
        if j >= 0 and m.jnt_limited[j]:
            lower, upper = float(m.jnt_range[j, 0]), float(m.jnt_range[j, 1])
        tendon_lower, tendon_upper = self.tendon_ranges.get(joint, (-np.inf, np.inf))
        return max(lower, tendon_lower), min(upper, tendon_upper)

    def robot_joints(self) -> dict[str, str]:
        """The robot's hinge, slide and ball joints, in the file's order: their kinds ("hinge", "slide", "ball")."""
        m, mujoco = self.model, mujoco_module()
        name = namer(mujoco, m)
        kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
                 int(mujoco.mjtJoint.mjJNT_BALL): "ball"}
        return {name("JOINT", j): kinds[int(m.jnt_type[j])] for j in range(m.njnt)
                if int(m.jnt_bodyid[j]) in self.robot.bodies and int(m.jnt_type[j]) in kinds}


def check_mjcf(path: Path, locked: tuple[str, ...] = (), balance_inertia: bool = False, root: str | None = None,
               drop: tuple[str, ...] = ()) -> CheckedMjcf:
    """Raise ModelError naming the element if the robot's part of the MJCF states what no plant here simulates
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
    if m.njnt == 0:
        raise ModelError(f"{path}: the model has no joint")
    robot = select_robot(mujoco, m, path, root, drop)
    name = namer(mujoco, m)
    notes = list(robot.notes)
    ball = int(mujoco.mjtJoint.mjJNT_BALL)
    in_robot = [j for j in range(m.njnt) if int(m.jnt_bodyid[j]) in robot.bodies]
    for j in in_robot:
        joint = name("JOINT", j)
        if int(m.jnt_type[j]) == ball and joint not in locked:
            raise ModelError(f"{path}: joint '{joint}' is a ball joint: the framework's controllers drive hinge and "
                             f"slide joints; --lock {joint} holds it at its reference orientation")
        for quantity, value in (("stiffnesspoly", m.jnt_stiffnesspoly[j]), ("springyield", m.jnt_springyield[j]),
                                ("dampingpoly", m.dof_dampingpoly[m.jnt_dofadr[j]])):
            if np.any(np.asarray(value) != 0) and joint not in locked:
                raise ModelError(f"{path}: joint '{joint}' has a nonlinear or yielding spring or damper ({quantity} = "
                                 f"{np.asarray(value).tolist()}): the framework's plant has linear springs and "
                                 f"damping only; --lock {joint} holds it")
    compensated = [name("BODY", b) for b in sorted(robot.bodies) if m.body_gravcomp[b] != 0.0]
    if compensated:
        notes.append(f"{path.name}: bodies {compensated[:8]} have gravcomp (the file's own gravity compensation): "
                     "left out of both plants, full gravity acts on them (the controllers compensate gravity "
                     "themselves)")
    medium = [f"{key} {getattr(m.opt, key)}" for key in ("density", "viscosity")
              if float(np.max(np.abs(getattr(m.opt, key)))) != 0.0]
    if np.any(np.asarray(m.opt.wind) != 0):
        medium.append(f"wind {np.asarray(m.opt.wind).tolist()}")
    if medium:
        notes.append(f"{path.name}: the medium's {', '.join(medium)} (fluid forces) left out of both plants: the "
                     "framework's plant has no fluid forces")
    tendon_ranges: dict[str, tuple[float, float]] = {}
    coupled = _couplings(mujoco, m, path, robot, set(locked), tendon_ranges)
    if tendon_ranges:
        shown = ", ".join(f"'{j}' to [{lo:.4g}, {hi:.4g}]" for j, (lo, hi) in list(tendon_ranges.items())[:6])
        notes.append(f"{path.name}: fixed tendons of one joint each limit joints {shown}"
                     + (f" and {len(tendon_ranges) - 6} more" if len(tendon_ranges) > 6 else "")
                     + ": their ranges are narrowed to the tendons' (a limit, which MuJoCo's plant enforces and the "
                     "framework's does not; the reference stays within it)")
    if m.nu:
        driven = _actuated_names(mujoco, m)
        passive = [name("JOINT", j) for j in in_robot if int(m.jnt_type[j]) != ball
                   and int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE) and name("JOINT", j) not in driven
                   and name("JOINT", j) not in coupled and name("JOINT", j) not in locked]
        if passive:
            notes.append(f"{path.name}: joints {passive[:8]} have no actuator in the file: the controller drives them "
                         "as it drives the others (--lock JOINT holds one fixed)")
    return CheckedMjcf(m, robot, coupled, stated, tuple(notes), spec.modelname or path.stem, tendon_ranges)


def _actuated_names(mujoco: Any, m: Any) -> set[str]:
    from .mjcf_robot import actuated_joints

    name = namer(mujoco, m)
    return {name("JOINT", j) for j in actuated_joints(mujoco, m)}


def _couplings(mujoco: Any, m: Any, path: Path, robot: Selection, locked: set[str],
               tendon_ranges: dict[str, tuple[float, float]]) -> dict[str, str]:
    """Each robot joint that a joint or tendon equality, or a fixed tendon, couples to others: what couples it; a
    ModelError for a constraint or a spatial tendon that acts on the robot's bodies. A limited fixed tendon of one
    joint alone is that joint's limit: the range it allows goes into ``tendon_ranges``."""
    name = namer(mujoco, m)
    flags = int(m.opt.disableflags)
    equalities_off = bool(flags & (int(mujoco.mjtDisableBit.mjDSBL_EQUALITY)
                                   | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)))
    robot_joints = {name("JOINT", j) for j in range(m.njnt) if int(m.jnt_bodyid[j]) in robot.bodies}
    coupled: dict[str, str] = {}
    eq = mujoco.mjtEq
    for e in range(m.neq):
        if equalities_off or not m.eq_active0[e]:
            continue  # an inactive constraint acts on nothing
        label = (f"equality constraint '{name('EQUALITY', e)}'" if name("EQUALITY", e)
                 else f"equality constraint {e + 1}")
        kind = int(m.eq_type[e])
        if kind == int(eq.mjEQ_JOINT):
            joints = {name("JOINT", int(m.eq_obj1id[e]))}
            if m.eq_obj2id[e] >= 0:
                joints.add(name("JOINT", int(m.eq_obj2id[e])))
        elif kind == int(eq.mjEQ_TENDON):
            joints = set()
            for t in (int(m.eq_obj1id[e]), int(m.eq_obj2id[e])):
                if t < 0:
                    continue
                tendon_joints = _tendon_joints(mujoco, m, t, name)
                if tendon_joints is None:
                    if _tendon_bodies(mujoco, m, t) & robot.bodies:
                        raise ModelError(f"{path}: {label} holds the spatial tendon '{name('TENDON', t)}' on the "
                                         "robot's bodies: the framework's plant has no tendons")
                    continue
                joints |= tendon_joints
        else:
            bodies = _equality_bodies(mujoco, m, e)
            if bodies & robot.dropped:
                continue  # it goes with the body --drop leaves out
            on_robot = bodies & robot.bodies
            if not on_robot:
                continue  # the scene's own constraint: it stays in the MuJoCo plant
            others = sorted(name("BODY", b) for b in bodies - robot.bodies if b > 0)
            if others:
                raise ModelError(f"{path}: {label} ties the robot's body '{name('BODY', min(on_robot))}' to "
                                 f"'{others[0]}' of the scene: the framework's plant has no constraints; --drop "
                                 f"{others[0]} leaves that body, and the constraint, out")
            raise ModelError(f"{path}: {label} ties bodies of the robot to each other or to the world (a closed "
                             "kinematic loop): the framework's plant has no constraints (only joint couplings are "
                             "locked)")
        coupled.update({j: coupled.get(j, label) for j in sorted((joints & robot_joints) - locked)})
    actuated_tendons = {int(m.actuator_trnid[a, 0]) for a in range(m.nu)
                        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON}
    for t in range(m.ntendon):
        label = f"tendon '{name('TENDON', t)}'" if name("TENDON", t) else f"tendon {t + 1}"
        active = bool(m.tendon_stiffness[t] != 0 or m.tendon_damping[t] != 0 or m.tendon_frictionloss[t] != 0
                      or m.tendon_limited[t] or m.tendon_armature[t] != 0)
        wrapped = _tendon_joints(mujoco, m, t, name)
        if wrapped is None:
            if active and _tendon_bodies(mujoco, m, t) & robot.bodies:
                raise ModelError(f"{path}: {label} is spatial (it wraps sites or geoms) and acts on the robot's "
                                 "bodies (a spring, damping, friction or a limit): the framework's plant has no "
                                 "tendons")
            continue
        joints = (wrapped & robot_joints) - locked
        if not (active or t in actuated_tendons) or not joints:
            continue
        passive_only = not (m.tendon_stiffness[t] != 0 or m.tendon_damping[t] != 0 or m.tendon_frictionloss[t] != 0
                            or m.tendon_armature[t] != 0)
        if len(joints) == 1 and m.tendon_limited[t] and passive_only:
            joint = next(iter(joints))
            w = int(m.tendon_adr[t])
            coef = float(m.wrap_prm[w])
            if coef != 0.0:  # the tendon's length is coef × q: its range bounds q
                lo, hi = sorted(float(x) / coef for x in m.tendon_range[t])
                old_lo, old_hi = tendon_ranges.get(joint, (-np.inf, np.inf))
                tendon_ranges[joint] = (max(lo, old_lo), min(hi, old_hi))
            continue
        if len(joints) == 1 and active:
            joint = next(iter(joints))
            raise ModelError(f"{path}: {label} acts on joint '{joint}' alone (a spring, damping, friction or a "
                             f"limit of the tendon): the framework's plant has no tendons; --lock {joint} holds it")
        if len(joints) > 1:
            coupled.update({j: coupled.get(j, label) for j in sorted(joints)})
    return coupled


def _equality_bodies(mujoco: Any, m: Any, e: int) -> set[int]:
    """The bodies an equality constraint between bodies or sites acts on."""
    bodies = set()
    for obj in (int(m.eq_obj1id[e]), int(m.eq_obj2id[e])):
        if obj < 0:
            continue
        if int(m.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_SITE):
            bodies.add(int(m.site_bodyid[obj]))
        elif int(m.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_BODY):
            bodies.add(obj)
        else:  # a flex or another object: take it as acting on the robot
            bodies.update(range(1, m.nbody))
    return bodies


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


def check_locks(checked: CheckedMjcf, locks: dict[str, float], path: Path) -> None:
    """A ModelError naming a locked joint the robot does not have (``universe`` never is one), a ball joint
    held elsewhere than at its reference, a position outside the joint's range, or a lock that leaves nothing
    that moves."""
    joints = checked.robot_joints()
    unknown = [name for name in locks if name not in joints]
    if unknown:
        raise ModelError(f"{path}: locked joint(s) {unknown} not in the model; joints are {list(joints)[:60]}")
    for name, value in locks.items():
        if joints[name] == "ball":
            if value != 0.0:
                raise ModelError(f"{path}: joint '{name}' is a ball joint: it locks at its reference orientation only "
                                 f"(--lock {name}), not at {value:g}")
            continue
        lo, hi = checked.joint_range(name)
        if not lo - 1e-9 <= value <= hi + 1e-9:
            raise ModelError(f"{path}: joint '{name}' locked at {value:g}, outside its limits [{lo:g}, {hi:g}]")
    if all(name in locks or kind == "ball" for name, kind in joints.items()):
        raise ModelError(f"{path}: locking {list(locks)} leaves no joint that moves")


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


def plant_spec(path: Path, locks: dict[str, float], balance_inertia: bool, root: str | None = None,
               drop: tuple[str, ...] = (), own: bool = False) -> Any:
    """The file's MjSpec for a MuJoCo plant: each of ``locks`` (joints of the file) welded where it is held, and
    the actuators, sensors, equality constraints, tendons and keyframes that name them removed (a keyframe lists
    every joint; a run starts from its own initial state).

    ``own``: the robot's own plant of its MJCF (``root`` and ``drop`` as for the robot, framework/mjcf_robot.py):
    the robot's held joints (a free base, the joints above ``root``) welded where the file places their bodies,
    the dropped bodies removed, the scene's bodies held where the file places them (gravcomp 1: its contacts are
    off, as the framework's plant has none) and the robot's own gravcomp left out."""
    mujoco = mujoco_module()
    spec = load_spec(path, ("mujoco", "robot"))
    spec.compiler.balanceinertia = bool(balance_inertia)
    present = {j.name for j in spec.joints}
    locks = {k: v for k, v in locks.items() if k in present}
    if not locks and not own:
        for key in list(spec.keys):
            spec.delete(key)
        return spec
    probe = spec.copy()
    probe.compiler.balanceinertia = True
    probe.compiler.fusestatic = False
    m = compile_spec(probe, path)
    name = namer(mujoco, m)
    held: dict[str, str] = {}
    dropped_bodies: list[str] = []
    if own:
        robot = select_robot(mujoco, m, path, root, drop)
        held = robot.held
        dropped_bodies = list(drop)
        for b in range(1, m.nbody):
            body = spec.body(name("BODY", b))
            if body is not None:
                body.gravcomp = 1.0 if b in robot.scene else 0.0
        gone_bodies = {name("BODY", b) for b in robot.dropped}
    else:
        gone_bodies = set()
    gone_joints = set(locks) | set(held) | {name("JOINT", j) for j in range(m.njnt)
                                             if name("BODY", int(m.jnt_bodyid[j])) in gone_bodies}
    gone_sites = {name("SITE", s) for s in range(m.nsite) if name("BODY", int(m.site_bodyid[s])) in gone_bodies}
    gone_geoms = {name("GEOM", g) for g in range(m.ngeom) if name("BODY", int(m.geom_bodyid[g])) in gone_bodies}
    removed_tendons = set()
    for t in range(m.ntendon):
        joints = _tendon_joints(mujoco, m, t, name)
        if joints is not None and joints and joints <= gone_joints:
            removed_tendons.add(name("TENDON", t))
        elif joints is None and any(_wrap_name(mujoco, m, w, name) in gone_sites | gone_geoms
                                    for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t])):
            removed_tendons.add(name("TENDON", t))
    gone = gone_joints | removed_tendons | gone_bodies | gone_sites | gone_geoms  # what other elements may name
    for actuator in list(spec.actuators):
        if {actuator.target, getattr(actuator, "refsite", ""), getattr(actuator, "slidersite", "")} & gone:
            if actuator.name:
                gone.add(actuator.name)  # a sensor of it goes too
            spec.delete(actuator)
    for sensor in list(spec.sensors):
        if {getattr(sensor, "objname", None), getattr(sensor, "refname", None)} & gone:
            spec.delete(sensor)
    for equality in list(spec.equalities):
        if {equality.name1, equality.name2} & gone:
            spec.delete(equality)
    for tendon in list(spec.tendons):
        if tendon.name in removed_tendons:
            spec.delete(tendon)
    for exclude in list(spec.excludes):
        if {exclude.bodyname1, exclude.bodyname2} & gone_bodies:
            spec.delete(exclude)
    for pair in list(spec.pairs):
        if {getattr(pair, "geomname1", None), getattr(pair, "geomname2", None)} & gone_geoms:
            spec.delete(pair)
    for key in list(spec.keys):  # a keyframe lists every joint's position: the plant starts from the run's state
        spec.delete(key)
    order = sorted(locks, key=lambda joint: -mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint))
    for joint_name in order:  # a body's later joints first: each hold conjugates the joints before it
        joint = spec.joint(joint_name)
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint_name)
        at_ref = locks[joint_name] == float(m.qpos0[m.jnt_qposadr[j]])
        if int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_BALL) and not at_ref:
            _hold(mujoco, spec, m, joint, joint_name, locks[joint_name], path)
        spec.delete(joint)
    for joint_name in held:  # welded where the file places their bodies (their initial positions)
        joint = spec.joint(joint_name)
        if joint is not None:
            spec.delete(joint)
    for body_name in dropped_bodies:
        body = spec.body(body_name)
        if body is not None:
            spec.delete(body)
    return spec


def _wrap_name(mujoco: Any, m: Any, w: int, name: Any) -> str:
    kind = int(m.wrap_type[w])
    if kind == int(mujoco.mjtWrap.mjWRAP_SITE) or kind == int(mujoco.mjtWrap.mjWRAP_PULLEY):
        return name("SITE", int(m.wrap_objid[w])) if m.wrap_objid[w] >= 0 else ""
    if kind in (int(mujoco.mjtWrap.mjWRAP_SPHERE), int(mujoco.mjtWrap.mjWRAP_CYLINDER)):
        return name("GEOM", int(m.wrap_objid[w]))
    return ""


def _hold(mujoco: Any, spec: Any, m: Any, joint: Any, joint_name: str, value: float, path: Path) -> None:
    """Weld the joint where ``value`` puts it (the joint is removed after): the joint's motion F by ``value`` − ref
    (a turn about its axis through its anchor, or a shift along it, in the body's frame) moved into the body's
    pose as the file writes it (relative to its parent or its <frame>), X → X F; the body's joints before it, which
    act before F, are conjugated by F⁻¹ (their axes and anchors), so that X J F = X F (F⁻¹ J F) leaves every
    configuration of them where it was."""
    body = joint.parent
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint_name)
    if joint.frame is not None:
        raise ModelError(f"{path}: joint '{joint_name}' is placed by a <frame> inside its body: it locks at its ref "
                         f"({float(m.qpos0[m.jnt_qposadr[j]]):g}) only")
    moved_by = value - float(m.qpos0[m.jnt_qposadr[j]])
    axis = np.array(joint.axis, dtype=float)
    axis /= np.linalg.norm(axis)
    anchor = np.array(joint.pos, dtype=float)
    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, axis, moved_by)
        turned = np.zeros(3)
        mujoco.mju_rotVecQuat(turned, anchor, turn)
        offset = anchor - turned  # F: x ↦ R x + offset
    else:  # a slide joint
        turn, offset = np.array([1.0, 0.0, 0.0, 0.0]), axis * moved_by
    if body.alt.type == mujoco.mjtOrientation.mjORIENTATION_QUAT:
        quat = np.array(body.quat, dtype=float)
    else:
        quat = np.array(mujoco.MjSpec.resolve_orientation(spec.compiler.degree, spec.compiler.eulerseq, body.alt))
    quat = quat / np.linalg.norm(quat)
    moved, new_quat = np.zeros(3), np.zeros(4)
    mujoco.mju_rotVecQuat(moved, offset, quat)
    mujoco.mju_mulQuat(new_quat, quat, turn)
    body.pos = np.array(body.pos, dtype=float) + moved
    body.quat = new_quat
    body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    inverse = np.array([turn[0], -turn[1], -turn[2], -turn[3]])
    for earlier in range(m.body_jntadr[m.jnt_bodyid[j]], j):  # F⁻¹: x ↦ Rᵀ (x − offset)
        other = spec.joint(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, earlier))
        if other is None:
            continue
        new_axis, new_anchor = np.zeros(3), np.zeros(3)
        mujoco.mju_rotVecQuat(new_axis, np.array(other.axis, dtype=float), inverse)
        mujoco.mju_rotVecQuat(new_anchor, np.array(other.pos, dtype=float) - offset, inverse)
        other.axis, other.pos = new_axis, new_anchor


def _tendon_joints(mujoco: Any, m: Any, t: int, name: Any) -> set[str] | None:
    """The joints of a fixed tendon, or None for a spatial tendon (sites, geoms)."""
    joints = set()
    for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
        if m.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:
            return None
        joints.add(name("JOINT", int(m.wrap_objid[w])))
    return joints


def _tendon_bodies(mujoco: Any, m: Any, t: int) -> set[int]:
    """The bodies a spatial tendon's sites and geoms are on."""
    bodies = set()
    for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
        kind, obj = int(m.wrap_type[w]), int(m.wrap_objid[w])
        if obj < 0:
            continue
        if kind in (int(mujoco.mjtWrap.mjWRAP_SITE), int(mujoco.mjtWrap.mjWRAP_PULLEY)):
            bodies.add(int(m.site_bodyid[obj]))
        elif kind in (int(mujoco.mjtWrap.mjWRAP_SPHERE), int(mujoco.mjtWrap.mjWRAP_CYLINDER)):
            bodies.add(int(m.geom_bodyid[obj]))
    return bodies
