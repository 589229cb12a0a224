"""What the viewer draws: the URDF's shapes and meshes, on the same joints as the dynamics.

The dynamics never load meshes (``RobotModel.from_urdf``); the viewer reads
the URDF again, resolves every mesh file itself (``package://`` through the
model's package directories, the URDF's folders and ``ROS_PACKAGE_PATH``)
and drops, with one warning, the visuals whose file is missing, so a
missing mesh costs a part of the picture and never the run. Locked joints
are removed from the viewer's model as from the dynamics' one.
"""

from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError, ViewerError
from ..model import RobotModel, lock_joints
from ..urdf_checks import robot_element


@dataclass
class ViewerModels:
    """The kinematic model and the geometry the viewer places with it.

    Attributes:
        model: Same joints, in the same order, as the robot's dynamics model.
        visual: The URDF's ``<visual>`` geometry (the robot).
        ghost: The ``<collision>`` geometry when the URDF has some (a coarser,
            lighter silhouette for the translucent desired-configuration
            ghost), else the visuals again.
        end_effector: Id of the frame whose path is drawn: the model's last
            frame (for a serial arm, the tip link or its tool frame).
        missing_meshes: Mesh files not found (their visuals are left out).
    """

    model: pin.Model
    visual: pin.GeometryModel
    ghost: pin.GeometryModel
    end_effector: int
    missing_meshes: tuple[str, ...] = ()

    @property
    def end_effector_name(self) -> str:
        """Name of the end-effector frame."""
        return self.model.frames[self.end_effector].name

    def reach(self) -> float:
        """Largest distance of a frame from the base at the neutral configuration [m], at least 0.3 m."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        return max([0.3] + [float(np.linalg.norm(f.translation)) for f in data.oMf])


def _search_dirs(urdf: Path, package_dirs: tuple[Path, ...]) -> list[Path]:
    dirs = [Path(d) for d in package_dirs]
    dirs += list(urdf.resolve().parents)
    dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return dirs


def resolve_mesh(filename: str, urdf: Path, package_dirs: tuple[Path, ...]) -> Path | None:
    """The file a URDF mesh reference names, or None if it does not exist."""
    if filename.startswith("package://"):
        package, _, relative = filename[len("package://"):].partition("/")
        for base in _search_dirs(urdf, package_dirs):
            for candidate in (base / package / relative, base / relative if base.name == package else None):
                if candidate is not None and candidate.is_file():
                    return candidate.resolve()
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    path = Path(filename)
    if not path.is_absolute():
        path = urdf.parent / path
    return path.resolve() if path.is_file() else None


def _resolved_urdf(urdf: Path, package_dirs: tuple[Path, ...], source: object = None) -> tuple[str, list[str]]:
    """The robot's URDF text (``source``: the ModelSource whose root, dropped links and locks choose its links)
    with every mesh path absolute, and the meshes that were not found (removed)."""
    import copy

    try:
        root = copy.deepcopy(robot_element(urdf, getattr(source, "root", None), tuple(getattr(source, "drop", ())),
                                           tuple(getattr(source, "locked_joints", ()))))
    except ModelError as err:
        raise ViewerError(f"{urdf}: cannot read the URDF for its visuals: {err}") from None
    missing = []
    for link in root.iter("link"):
        for element in list(link.findall("visual")) + list(link.findall("collision")):
            mesh = element.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, urdf, package_dirs)
            if found is None:
                link.remove(element)
                if element.tag == "visual" and filename not in missing:
                    missing.append(filename)
            else:
                mesh.set("filename", str(found))
    return ElementTree.tostring(root, encoding="unicode"), missing


def load_viewer_models(robot: RobotModel) -> ViewerModels:
    """The viewer's models of a robot, from the URDF it was loaded from.

    Prints one warning (to stderr) if mesh files are missing.

    Raises:
        ViewerError: The robot has no URDF, or the URDF's geometry cannot be
            built, or its joints differ from the dynamics model's.
    """
    source = robot.source
    if source.mjcf is not None:
        return _mjcf_viewer_models(robot, Path(source.mjcf))
    if source.urdf is None:
        raise ViewerError(f'robot "{source.name}" was not loaded from a URDF or MJCF; the viewer needs its visuals')
    urdf = Path(source.urdf)
    text, missing = _resolved_urdf(urdf, tuple(source.package_dirs), source)
    try:
        model = pin.buildModelFromXML(text)
        visual = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
        collision = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.COLLISION)
    except (RuntimeError, ValueError) as err:
        raise ViewerError(f"{urdf}: Pinocchio cannot build the geometry for the viewer: {err}") from None
    if source.locked_joints:
        try:
            model, (visual, collision) = lock_joints(model, source.locks, urdf, visual, collision)
        except ModelError as err:
            raise ViewerError(str(err)) from None
    names = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0)
    if model.nq != robot.nq or names != robot.joint_names:
        raise ViewerError(f"{urdf}: the viewer's joints {list(names)} differ from the model's "
                          f"{list(robot.joint_names)}")
    if missing:
        shown = ", ".join(missing[:3]) + (f" and {len(missing) - 3} more" if len(missing) > 3 else "")
        print(f"warning: viewer: {len(missing)} mesh file(s) of {urdf.name} not found, drawn without them "
              f"(the dynamics do not need them): {shown}; searched {[str(d) for d in source.package_dirs]}, "
              "the URDF's folders and ROS_PACKAGE_PATH", file=sys.stderr)
    ghost = collision if collision.ngeoms > 0 else visual
    return ViewerModels(model, visual, ghost, model.nframes - 1, tuple(missing))


def _mjcf_viewer_models(robot: RobotModel, mjcf: Path) -> ViewerModels:
    """The viewer's models of an MJCF robot: the dynamics' own model, with each geom of the robot's bodies as
    MuJoCo compiled it (its shape, size, pose, colour; a mesh's vertices and faces), on its body's frame."""
    from ..mjcf import check_mjcf

    source = robot.source
    try:
        checked = check_mjcf(mjcf, tuple(source.locks), source.balance_inertia, source.root, source.drop)
        visual = mjcf_geometry(checked.model, robot.model)
    except (RuntimeError, ValueError, ModelError) as err:
        raise ViewerError(f"{mjcf}: the geometry for the viewer cannot be built: {err}") from None
    model = robot.model.copy()
    return ViewerModels(model, visual, visual, model.nframes - 1, ())


def mjcf_geometry(m: Any, model: pin.Model) -> pin.GeometryModel:
    """A GeometryModel of the compiled MuJoCo model ``m``'s geoms on the bodies ``model`` has a frame of (the
    robot's and the bodies fixed to the world that carry it), placed on those frames (planes and height fields,
    which have no extent, are left out)."""
    import coal
    import mujoco

    geometry = pin.GeometryModel()
    kinds = mujoco.mjtGeom
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if not name or not model.existFrame(name, pin.FrameType.BODY):
            continue
        kind, size = int(m.geom_type[g]), np.array(m.geom_size[g], dtype=float)
        if kind == int(kinds.mjGEOM_BOX):
            shape = coal.Box(*(2 * size))
        elif kind == int(kinds.mjGEOM_SPHERE):
            shape = coal.Sphere(size[0])
        elif kind == int(kinds.mjGEOM_CAPSULE):
            shape = coal.Capsule(size[0], 2 * size[1])
        elif kind == int(kinds.mjGEOM_CYLINDER):
            shape = coal.Cylinder(size[0], 2 * size[1])
        elif kind == int(kinds.mjGEOM_ELLIPSOID):
            shape = coal.Ellipsoid(*size)
        elif kind == int(kinds.mjGEOM_MESH):
            mesh = int(m.geom_dataid[g])
            start, count = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
            first, faces = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
            shape = coal.BVHModelOBBRSS()
            shape.beginModel(faces, count)
            shape.addVertices(np.array(m.mesh_vert[start:start + count], dtype=float))
            shape.addTriangles(np.array(m.mesh_face[first:first + faces], dtype=np.int64))
            shape.endModel()
        else:
            continue
        frame_id = model.getFrameId(name, pin.FrameType.BODY)
        frame = model.frames[frame_id]
        flat = np.zeros(9)
        mujoco.mju_quat2Mat(flat, m.geom_quat[g])
        local = pin.SE3(flat.reshape(3, 3), np.array(m.geom_pos[g], dtype=float))
        label = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"{name}_geom{g}"
        obj = pin.GeometryObject(label, frame.parentJoint, frame_id, frame.placement * local, shape)
        obj.meshColor = np.array(m.geom_rgba[g], dtype=float)
        geometry.addGeometryObject(obj)
    return geometry
