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

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError, ViewerError
from ..model import RobotModel, lock_joints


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


def _resolved_urdf(urdf: Path, package_dirs: tuple[Path, ...]) -> tuple[str, list[str]]:
    """The URDF text with every mesh path absolute, and the meshes that were not found (removed)."""
    try:
        root = ElementTree.parse(urdf).getroot()
    except (OSError, ElementTree.ParseError) as err:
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
    text, missing = _resolved_urdf(urdf, tuple(source.package_dirs))
    try:
        model = pin.buildModelFromUrdf(str(urdf))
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
    """The viewer's models of an MJCF robot: Pinocchio's reading of its geoms (MuJoCo compiled the file,
    so its mesh files are there)."""
    try:
        model = pin.buildModelFromMJCF(str(mjcf))
        visual = pin.buildGeomFromMJCF(model, str(mjcf), pin.GeometryType.VISUAL)
        collision = pin.buildGeomFromMJCF(model, str(mjcf), pin.GeometryType.COLLISION)
        if robot.source.locked_joints:
            model, (visual, collision) = lock_joints(model, robot.source.locks, mjcf, visual, collision)
    except (RuntimeError, ValueError, ModelError) as err:
        raise ViewerError(f"{mjcf}: Pinocchio cannot build the geometry for the viewer: {err}") from None
    names = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0)
    if model.nq != robot.nq or names != robot.joint_names:
        raise ViewerError(f"{mjcf}: the viewer's joints {list(names)} differ from the model's "
                          f"{list(robot.joint_names)}")
    ghost = collision if collision.ngeoms > 0 else visual
    return ViewerModels(model, visual, ghost, model.nframes - 1, ())
