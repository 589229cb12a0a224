"""MuJoCo as an independent plant: physics the framework did not write, stepped by MuJoCo's integrator.

Two ways to get a MuJoCo model:

* :meth:`MujocoPlant.from_robot`: the controller's own URDF or MJCF. Its
  visual and collision geometry is dropped, or for an MJCF its contacts
  disabled (the framework's plant has none), locked joints are welded where
  they are held, its damping and friction (``<dynamics>``; an MJCF's
  ``damping`` and ``frictionloss``) act through the framework's friction term
  (as in the framework's plant, not twice), and every moving body's
  mass, centre of mass and inertia are set from the Pinocchio model given
  (the true model, so a payload is included). MuJoCo refuses a moving body
  whose rotational inertia about its centre of mass is zero, as the paper
  arm's point masses have: each principal moment is raised to at least
  ``INERTIA_FLOOR`` [kg·m²], which changes a 1 kg, 1 m link's inertia about
  its joint by one part in 10¹⁰.
* :meth:`MujocoPlant.from_file`: a model of the user's own (MJCF or URDF),
  with its own inertias, joint damping, armature and friction loss, its own
  time step and integrator unless given.

Either way, joints are matched to the controller's by name (a joint map
renames the controller's to the plant's), the controller's torques are
applied as generalized forces on the matched joints (``qfrc_applied``) and
the model's own actuators are disabled. Extra forces the framework's
uncertainty terms describe can be added as generalized forces too.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..config import INTEGRATORS, PlantSection, pairs
from ..exceptions import DIVERGENCE_BOUND, InputError, ModelError, SimulationDiverged
from ..kernels.uncertainty import disturbance
from ..layout import KF, PF, SF, State
from ..model import RobotModel
from ..mujoco_import import MESSAGES, mujoco_module
from ..registry import PLANTS
from ..uncertainty import Uncertainty
from .backend import PlantBackend
from .rigid_body import MAX_SUBSTEPS, STIFF_LIMIT, stiffnesses

#: The least principal moment of inertia of a moving body given to MuJoCo [kg·m²] (module docstring).
INERTIA_FLOOR = 1e-10

#: MuJoCo's warnings that mean it could not integrate the state (it then resets the state to the model's
#: initial one and goes on): each ends the run as a divergence. The others become notes.
UNSTABLE = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS")


def _mujoco() -> Any:
    return mujoco_module("the MuJoCo plant")


def one_line(message: object) -> str:
    """MuJoCo's message in one line (framework/mjcf_checks.py)."""
    from ..mjcf_checks import one_line as joined

    return joined(message)


@PLANTS.register("mujoco", "MuJoCo's integrator on the robot's URDF, or on a model of its own (--plant-model)")
class MujocoPlant(PlantBackend):
    """N MuJoCo models (one ``MjData`` each) driven by the controller's torques.

    Args:
        mj_models: One MuJoCo model per scenario, of one joint structure (their actuators are disabled here).
        model: The controller's model: its joints, in its order, are the plant's interface.
        control_period: The length of one :meth:`step` [s].
        joint_map: Controller joint name → plant joint name, for joints named differently.
        timestep: MuJoCo's step [s] (default: the model's); must divide ``control_period``.
        integrator: One of INTEGRATORS (default: the model's).
        uncertainties: Per scenario, extra generalized forces opposing the actuators (the framework's terms),
            or None.
        source: The file the models came from, for messages.
        implicit_dissipation: Give MuJoCo the terms' viscous damping (``dof_damping``) and Coulomb friction
            (``dof_frictionloss``, its dry friction, with a time constant of two steps) instead of applying them
            as forces, for its implicit integrator to take (``from_blocks`` decides, where they are stiff for
            the step).
        scene_note: Say which of the model's joints are the scene's (the robot's own file says it where its
            model is loaded).
    """


    def __init__(self, mj_models: Sequence[Any], model: RobotModel, *, control_period: float,
                 joint_map: Mapping[str, str] | None = None, timestep: float | None = None,
                 integrator: str | None = None, uncertainties: Sequence[Uncertainty] | None = None,
                 source: str = "the MuJoCo model", implicit_dissipation: bool = False, scene_note: bool = True):
        mujoco = _mujoco()
        self.mujoco, self.mj_models, self.model = mujoco, list(mj_models), model
        self.size = len(self.mj_models)
        self.mj_model = self.mj_models[0]
        self.joint_names = model.dof_names
        self.control_period = float(control_period)
        self.source = source
        self.notes: list[str] = []
        self._match_joints(dict(joint_map or {}), scene_note)
        for m in self.mj_models:
            if timestep is not None:
                m.opt.timestep = float(timestep)
            if integrator is not None:
                if integrator not in INTEGRATORS:
                    raise InputError(f'MuJoCo integrator "{integrator}" is not one of {list(INTEGRATORS)}')
                m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
            m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
        step = float(self.mj_model.opt.timestep)
        if not (np.isfinite(step) and 0 < step <= 1.0):
            raise InputError(f"{source}: its time step {step:g} s is not a positive number of at most 1 s (set "
                             "--plant-timestep, or [plant] timestep)")
        ratio = self.control_period / step
        self.substeps = round(ratio)
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-9 * ratio:
            raise InputError(f"{source}: its time step {self.mj_model.opt.timestep} s does not divide the control "
                             f"period {self.control_period} s (set --plant-timestep, or [plant] timestep)")
        if self.substeps > MAX_SUBSTEPS:
            raise InputError(f"{source}: its time step {self.mj_model.opt.timestep:g} s makes {self.substeps} MuJoCo "
                             f"steps per control period (at most {MAX_SUBSTEPS}; set --plant-timestep, or [plant] "
                             "timestep)")
        if self.mj_model.nu:
            self.notes.append(f"{source}: its actuators ({self.mj_model.nu}) are not used: the controller's torques "
                              f"act on the joints {list(self.joint_names)[:12]} as generalized forces, whether or not "
                              "an actuator of the file drives them")
        self.datas = [mujoco.MjData(m) for m in self.mj_models]
        terms = [u for u in (uncertainties or ()) if u is not None and u.terms]
        self._terms: State | None = None
        if terms:
            self._terms = State(self.size, model.nq, model.nv)
            self._terms.params.J[KF.IQ] = np.arange(model.nv)  # the quadratic friction's angle column
            for n, uncertainty in enumerate(uncertainties or ()):
                uncertainty.write(self._terms.params, n)
            if implicit_dissipation:
                T = self._terms.params.T
                for n, m in enumerate(self.mj_models):
                    m.dof_damping[self._dof] += T[PF.VISCOUS, n]
                    m.dof_frictionloss[self._dof] += T[PF.COULOMB, n]
                    # MuJoCo's friction loss is a soft constraint; at its default time constant (20 ms) a light
                    # joint slides at twice its speed under it. Two steps, the stiffest MuJoCo takes, make it dry.
                    m.dof_solref[self._dof] = (2.0 * m.opt.timestep, 1.0)
                T[PF.VISCOUS], T[PF.COULOMB] = 0.0, 0.0
        self._positions = np.zeros((self.size, model.nq))
        self._velocities = np.zeros((self.size, model.nv))
        self._live = np.ones(self.size, dtype=bool)
        self._unstable = [int(getattr(mujoco.mjtWarning, name)) for name in UNSTABLE]
        # Each scenario's counters of those warnings, held (live views of its data): read after every MuJoCo
        # step, where indexing data.warning anew would cost half a UR5 step.
        self._counters = [tuple(data.warning[w] for w in self._unstable) for data in self.datas]
        self._failures: list[SimulationDiverged | None] = [None] * self.size

    # -- construction ------------------------------------------------------------------

    @classmethod
    def from_blocks(cls, blocks: Sequence[Any], section: PlantSection, *, control_period: float,
                    plant_step: float, threads: int = 1, state: Any = None) -> MujocoPlant:
        """The plants of each scenario's blocks (framework/blocks.py): the config's ``[plant] model`` as it
        is (an absolute path, framework/scenario.py), or the robot's own URDF with each scenario's true model,
        and their uncertainty terms."""
        layout = blocks[0].plant_model  # the joints the controller's torques act on (every model's, by name)
        options: dict[str, Any] = dict(control_period=control_period, joint_map=pairs(
            section.joint_map, "plant.joint_map"), uncertainties=[b.uncertainty for b in blocks])
        if section.model is not None:
            return cls.from_file(section.model, layout, size=len(blocks), timestep=section.timestep,
                                 integrator=section.integrator, **options)
        timestep = section.timestep or plant_step
        integrator, implicit = section.integrator or "RK4", False
        if section.integrator is None and options["uncertainties"]:
            terms = State(len(blocks), layout.nq, layout.nv)
            for n, block in enumerate(blocks):
                block.uncertainty.write(terms.params, n)
            stiffness = stiffnesses([b.plant_model for b in blocks], terms, timestep)
            worst, joint = max(stiffness)
            if worst > STIFF_LIMIT:
                integrator, implicit = "implicitfast", True
                options["notes"] = [
                    f"the MuJoCo plant takes the joints' damping and friction as its own (dof_damping, and "
                    f"frictionloss: dry friction) with its implicitfast integrator: at its step of {timestep:g} s "
                    f"their decay rate on joint '{layout.dof_names[joint]}' is {worst / timestep:.3g} 1/s, beyond "
                    "what RK4 takes (h λ ≲ 2.8)"]
        notes = options.pop("notes", [])
        plant = cls.from_robot([b.plant_model for b in blocks], layout, timestep=timestep, integrator=integrator,
                               implicit_dissipation=implicit, **options)
        plant.notes += notes
        return plant

    @classmethod
    def from_robot(cls, true_models: Sequence[RobotModel], controller_model: RobotModel, **options: Any
                   ) -> MujocoPlant:
        """The plants of the controller's own URDF or MJCF, each with its true model's inertias (module
        docstring)."""
        mujoco = _mujoco()
        first = true_models[0]
        source = first.source
        robot_bodies: set[str] | None = None
        if source.mjcf is not None:
            from ..mjcf import compile_spec, plant_spec

            # every inertia is set from Pinocchio below (balanced or not, MuJoCo need not refuse it)
            spec = plant_spec(Path(source.mjcf), source.locks, True, source.root, source.drop, own=True)
            spec.compiler.fusestatic = True
            make, where = (lambda: compile_spec(spec, Path(source.mjcf))), str(source.mjcf)
            robot_bodies = {frame.name for frame in first.model.frames if frame.type == pin.FrameType.BODY}
        elif source.urdf is not None:
            xml = dynamics_only_urdf(Path(source.urdf), source.locks, source.root, source.drop)
            make, where = (lambda: mujoco.MjModel.from_xml_string(xml)), str(source.urdf)
        else:
            raise InputError("the MuJoCo plant of a robot needs its URDF or MJCF file")
        mj_models = []
        for n, true_model in enumerate(true_models):
            try:
                mj_model = make()
            except ValueError as err:
                raise InputError(f"{where}: MuJoCo cannot load it ({one_line(err)})") from None
            if robot_bodies is not None:
                _dynamics_only(mujoco, mj_model, robot_bodies)
            set_inertias(mj_model, true_model)
            pin_model = true_model.model
            for j in range(mj_model.njnt):  # the plant's rotor inertia (armature), as the framework's plant has it
                name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j)
                if pin_model.existJointName(name):
                    joint = pin_model.joints[pin_model.getJointId(name)]
                    mj_model.dof_armature[mj_model.jnt_dofadr[j]] = pin_model.armature[joint.idx_v]
            mujoco.mj_setConst(mj_model, mujoco.MjData(mj_model))  # MuJoCo derives the armature's share here
            if n == 0:  # the others are made by the same code from their own models
                try:
                    true_model.check_against_mujoco(mj_model, np.random.default_rng(0), f"{where} (MuJoCo plant)",
                                                    absolute=10 * INERTIA_FLOOR * mj_model.nbody)
                except ModelError as err:
                    raise InputError(str(err)) from None
            mj_models.append(mj_model)
        return cls(mj_models, controller_model, source=where, scene_note=False, **options)

    @classmethod
    def from_file(cls, path: str | Path, controller_model: RobotModel, size: int = 1, **options: Any) -> MujocoPlant:
        """The plants of a MuJoCo model of the user's (MJCF, or a URDF MuJoCo reads), as it is: the joints
        the controller's model locks are welded where it holds them (framework/mjcf.py), and with the
        robot's ``balance_inertia`` MuJoCo balances the inertias it would refuse."""
        from ..mjcf import compile_spec, plant_spec

        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: plant model file not found")
        source = controller_model.source
        spec = plant_spec(path, source.locks, source.balance_inertia)
        mj_models = [compile_spec(spec, path) for _ in range(size)]
        return cls(mj_models, controller_model, source=str(path), **options)

    def _match_joints(self, joint_map: dict[str, str], scene_note: bool) -> None:
        """The plant's joints of the controller's, by name (after the joint map). Joints the controller does not
        drive are the scene's where none of the controller's joints moves them or is moved by them (MuJoCo's DOF
        tree: an object on a free joint, a target on slides): MuJoCo simulates them, with a note. Any other joint
        is a mismatch."""
        mujoco, m = self.mujoco, self.mj_model
        plant_joints = {}
        for j in range(m.njnt):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"<joint {j}>"
            plant_joints[name] = j
        unknown = sorted(set(joint_map) - set(self.model.dof_names))
        if unknown:
            raise InputError(f"joint map: {unknown} are not joints of the controller's model "
                             f"{list(self.model.dof_names)}")
        wanted = [joint_map.get(name, name) for name in self.model.dof_names]
        missing = [name for name in wanted if name not in plant_joints]
        matched = {plant_joints[name] for name in wanted if name in plant_joints}
        coupled = _coupled_joints(m, matched)
        extra = sorted(name for name, j in plant_joints.items() if j not in matched and j in coupled)
        free, ball = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
        for name in extra:
            if int(m.jnt_type[plant_joints[name]]) == free:
                raise InputError(f"{self.source}: joint '{name}' is a free joint that carries the controller's joints: "
                                 "the plant must be fixed at its base, as the controller's model is (the robot's own "
                                 "plant, without --plant-model, holds such a base where the file places it)")
        if missing or extra:
            raise InputError(f"{self.source}: its joints {sorted(plant_joints)} do not match the controller's "
                             f"{list(wanted)} (after the joint map): missing {missing}, extra {extra}; "
                             "rename with --joint-map CONTROLLER=PLANT,...")
        for name in wanted:
            kind = int(m.jnt_type[plant_joints[name]])
            if kind in (free, ball):
                what = "free" if kind == free else "ball"
                raise InputError(f"{self.source}: joint '{name}' is a {what} joint: the controller drives hinge and "
                                 "slide joints")
        scene = sorted(name for name, j in plant_joints.items() if j not in matched)
        if scene and scene_note:
            self.notes.append(f"{self.source}: joints {scene[:8]}{' ...' if len(scene) > 8 else ''} are the scene's "
                              "(no joint of the controller's moves them): MuJoCo simulates them, the controller "
                              "drives none of them")
        ids = [plant_joints[name] for name in wanted]
        self._qpos = np.array([m.jnt_qposadr[j] for j in ids])
        self._dof = np.array([m.jnt_dofadr[j] for j in ids])

    # -- the backend interface ------------------------------------------------------------

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        mujoco, neutral = self.mujoco, self.model.neutral()
        self._live[:] = True
        self._failures = [None] * self.size
        MESSAGES.clear()
        for n, (m, data) in enumerate(zip(self.mj_models, self.datas, strict=True)):
            mujoco.mj_resetData(m, data)
            data.qpos[self._qpos] = self.model.difference(neutral, np.asarray(positions[n], dtype=float))
            data.qvel[self._dof] = velocities[n]
            mujoco.mj_forward(m, data)
        self._read_state()

    def step(self, torques: np.ndarray) -> int:
        mujoco = self.mujoco
        failed = 0
        for n, (m, data) in enumerate(zip(self.mj_models, self.datas, strict=True)):
            if not self._live[n]:
                continue
            applied = data.qfrc_applied
            bad_acceleration, bad_velocity, bad_position = self._counters[n]
            for _ in range(self.substeps):
                if self._terms is None:
                    applied[self._dof] = torques[n]
                else:  # τ − d(t, q, q̇), d held over the MuJoCo step
                    applied[self._dof] = self._minus_terms(n, data, torques[n])
                before = data.time
                mujoco.mj_step(m, data)
                if bad_acceleration.number or bad_velocity.number or bad_position.number:
                    self._failures[n] = self._failure(m, data, before)
                    failed += 1
                    break
        if MESSAGES:
            self._note_warnings()
        self._read_state()
        bounded = np.all(np.abs(self._positions) < DIVERGENCE_BOUND, axis=1) & np.all(
            np.abs(self._velocities) < DIVERGENCE_BOUND, axis=1)
        unbounded = self._live & ~bounded
        if failed:  # a scenario MuJoCo reset counts once, as failed
            unbounded &= np.array([f is None for f in self._failures])
        return failed + int(np.count_nonzero(unbounded))

    def _failure(self, m: Any, data: Any, time: float) -> SimulationDiverged:
        """What MuJoCo's instability warning says: the joint of the DOF (or coordinate) it names, and the time
        of the step it could not integrate."""
        mujoco = self.mujoco
        kind = next(w for w in self._unstable if data.warning[w].number)
        index = int(data.warning[kind].lastinfo)
        quantity = {"mjWARN_BADQACC": "acceleration", "mjWARN_BADQVEL": "velocity",
                    "mjWARN_BADQPOS": "position"}[mujoco.mjtWarning(kind).name]
        if quantity == "position":
            joint = int(np.searchsorted(m.jnt_qposadr, index, side="right") - 1)
        else:
            joint = int(m.dof_jntid[index]) if 0 <= index < m.nv else -1
        plant_name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, joint) if joint >= 0 else None
        dofs = list(self._dof)
        name = (self.joint_names[dofs.index(index)] if quantity != "position" and index in dofs
                else plant_name or f"<MuJoCo DOF {index}>")
        said = next((message for message in MESSAGES if "unstable" in message.lower()), None)
        MESSAGES.clear()
        return SimulationDiverged(time, name, quantity, float("nan"), detail=(
            f"MuJoCo could not integrate the {quantity} ({mujoco.mjtWarning(kind).name}"
            + (f': "{said}"' if said else "") + "; it reset the state, the run stops here)"))

    def _note_warnings(self) -> None:
        """MuJoCo's other warnings (a full contact or constraint buffer, a bad inertia) become notes."""
        for message in MESSAGES:
            if "unstable" not in message.lower():
                note = f"{self.source}: MuJoCo warned: {message}"
                if note not in self.notes:
                    self.notes.append(note)
        MESSAGES.clear()

    def failure(self, n: int) -> SimulationDiverged | None:
        return self._failures[n]

    def _read_state(self) -> None:
        for n, data in enumerate(self.datas):
            if self._live[n]:
                self._positions[n] = self.model.configuration(data.qpos[self._qpos])
                self._velocities[n] = data.qvel[self._dof]

    def _minus_terms(self, n: int, data: Any, torque: np.ndarray) -> np.ndarray:
        state = self._terms
        assert state is not None
        state.C[SF.QS, n] = self.model.configuration(data.qpos[self._qpos])
        state.T[SF.VS, n], state.T[SF.TAU, n] = data.qvel[self._dof], torque
        disturbance(*state.arrays, n, data.time)
        return state.T[SF.TE, n]

    def positions(self) -> np.ndarray:
        return self._positions

    def velocities(self) -> np.ndarray:
        return self._velocities

    def stop(self, n: int) -> None:
        self._live[n] = False

    @property
    def time(self) -> float:
        return float(self.datas[0].time)


def dynamics_only_urdf(path: str | Path, locks: Mapping[str, float], root_link: str | None = None,
                       drop: tuple[str, ...] = ()) -> str:
    """The URDF's text for MuJoCo: the robot's links (``root_link`` and ``drop`` as for the model,
    framework/urdf_robot.py), no visual or collision geometry, the ``locks`` joints fixed where they are held,
    and a placeholder inertial on every link (each moving body's real one is set from Pinocchio after
    loading)."""
    import copy

    from ..urdf_checks import robot_element

    try:
        root = copy.deepcopy(robot_element(Path(path), root_link, tuple(drop), tuple(locks)))
    except ModelError as err:
        raise InputError(str(err)) from None
    for link in root.iter("link"):
        for child in list(link):
            if child.tag in ("visual", "collision", "inertial"):
                link.remove(child)
        inertial = ElementTree.SubElement(link, "inertial")
        ElementTree.SubElement(inertial, "mass", value="1")
        ElementTree.SubElement(inertial, "inertia", ixx="1", iyy="1", izz="1", ixy="0", ixz="0", iyz="0")
    for joint in root.iter("joint"):
        name = joint.get("name", "")
        if name in locks:
            _hold_urdf_joint(joint, locks[name])
            joint.set("type", "fixed")
        for child in list(joint):
            if child.tag in ("mimic", "dynamics"):  # <dynamics> reaches the plant as the framework's friction terms
                joint.remove(child)
    mujoco_options = ElementTree.SubElement(root, "mujoco")
    ElementTree.SubElement(mujoco_options, "compiler", fusestatic="true", discardvisual="true")
    text = ElementTree.tostring(root, encoding="unicode")
    return re.sub(r"<\?xml[^>]*\?>", "", text)


def _hold_urdf_joint(joint: Any, value: float) -> None:
    """Fold a joint's position into its <origin>: a revolute joint turned by ``value`` about its axis, a
    prismatic one moved by ``value`` along it (the joint then becomes fixed)."""
    if value == 0.0:
        return
    import pinocchio as pin

    origin = joint.find("origin")
    if origin is None:
        origin = ElementTree.SubElement(joint, "origin")
    xyz = np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])
    rotation = pin.rpy.rpyToMatrix(*[float(x) for x in origin.get("rpy", "0 0 0").split()])
    element = joint.find("axis")
    axis = np.array([float(x) for x in (element.get("xyz", "1 0 0") if element is not None else "1 0 0").split()])
    axis = axis / np.linalg.norm(axis)
    if joint.get("type") == "prismatic":
        xyz = xyz + rotation @ (axis * value)
    else:
        rotation = rotation @ pin.exp3(axis * value)
    origin.set("xyz", " ".join(repr(float(x)) for x in xyz))
    origin.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(rotation)))


def _dynamics_only(mujoco: Any, m: Any, robot_bodies: set[str]) -> None:
    """An MJCF robot's MuJoCo model as the URDF's is made: no contacts, no medium, the robot's joint damping,
    friction loss and springs left to the framework's terms (as on its own plant, not twice), and no mass on a
    robot body welded to a moving one (Pinocchio's joint inertia, set next, already holds it)."""
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    m.opt.density, m.opt.viscosity = 0.0, 0.0
    m.opt.wind[:] = 0.0
    for j in range(m.njnt):
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[j]))
        if body not in robot_bodies:
            continue  # the scene's
        m.jnt_stiffness[j] = 0.0
        for dof in range(m.jnt_dofadr[j], m.jnt_dofadr[j] + _dofs(mujoco, m, j)):
            m.dof_damping[dof] = 0.0
            m.dof_frictionloss[dof] = 0.0
    for b in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
        if m.body_jntnum[b] == 0 and m.body_weldid[b] != 0 and name in robot_bodies:
            m.body_mass[b] = 0.0
            m.body_inertia[b] = 0.0


def _dofs(mujoco: Any, m: Any, j: int) -> int:
    kind = int(m.jnt_type[j])
    return 6 if kind == int(mujoco.mjtJoint.mjJNT_FREE) else 3 if kind == int(mujoco.mjtJoint.mjJNT_BALL) else 1


def _coupled_joints(m: Any, joints: set[int]) -> set[int]:
    """The joints whose DOFs are in a DOF chain (MuJoCo's ``dof_parentid``) with a DOF of ``joints``: above or
    below one of them in the kinematic tree."""
    chains = []
    for d in range(m.nv):
        chain, x = set(), d
        while x >= 0:
            chain.add(x)
            x = int(m.dof_parentid[x])
        chains.append(chain)
    ours = {d for d in range(m.nv) if int(m.dof_jntid[d]) in joints}
    coupled = set()
    for d in range(m.nv):
        if chains[d] & ours or any(d in chains[o] for o in ours):
            coupled.add(int(m.dof_jntid[d]))
    return coupled


def set_inertias(mj_model: Any, model: RobotModel) -> None:
    """Each moving body's mass, centre of mass and inertia from the Pinocchio model's joint of the same name as
    the body's last joint (the one whose frame the body follows; the body MuJoCo fused from the links rigidly
    attached to that joint's child), in the body's frame: a URDF's joint frame is its child link's; an MJCF joint
    placed off its body's origin (``pos``) has its frame there, and Pinocchio's frame of the body says where the
    body is."""
    import pinocchio as pin

    mujoco = _mujoco()
    pin_model = model.model
    for body in range(1, mj_model.nbody):
        if mj_model.body_jntnum[body] == 0:
            continue
        last = int(mj_model.body_jntadr[body] + mj_model.body_jntnum[body] - 1)
        name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, last)
        if not pin_model.existJointName(name):
            continue
        joint = pin_model.getJointId(name)
        inertia = pin_model.inertias[joint]
        body_name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body_name and pin_model.existFrame(body_name, pin.FrameType.BODY):
            frame = pin_model.frames[pin_model.getFrameId(body_name, pin.FrameType.BODY)]
            if frame.parentJoint == joint and not frame.placement.isIdentity():
                inertia = frame.placement.actInv(inertia)
        moments, axes = np.linalg.eigh(np.asarray(inertia.inertia))
        if np.linalg.det(axes) < 0:
            axes[:, 0] = -axes[:, 0]
        mj_model.body_sameframe[body] = 0  # the inertia's frame is set here: MuJoCo's shortcuts for one that
        mj_model.body_simple[body] = 0  # coincides with the body's no longer hold
        mj_model.body_mass[body] = inertia.mass
        mj_model.body_ipos[body] = inertia.lever
        mj_model.body_inertia[body] = np.maximum(moments, INERTIA_FLOOR)
        quaternion = np.empty(4)
        mujoco.mju_mat2Quat(quaternion, np.ascontiguousarray(axes).ravel())
        mj_model.body_iquat[body] = quaternion
    mujoco.mj_setConst(mj_model, mujoco.MjData(mj_model))
