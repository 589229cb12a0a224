"""One meshcat scene: the robot, a translucent ghost at the desired configuration, two paths.

Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer` loads and
places the geometry (one instance for the robot, one for the ghost, both
on the viewer's model). The end-effector paths (desired: blue, like the
ghost; actual: orange) are meshcat lines drawn in chunks, so that a new
point resends one short chunk and not the whole path.

Scene paths, under meshcat's root: ``robot/visuals/...``, ``ghost/visuals/...``,
``paths/desired/NNNNN`` and ``paths/actual/NNNNN``.
"""

from __future__ import annotations

import sys
import warnings
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from .geometry import ViewerModels

ROBOT, GHOST, PATHS = "robot", "ghost", "paths"
GHOST_COLOR = (0.25, 0.55, 1.0, 0.35)  # RGBA
DESIRED_COLOR = 0x2f6fd6  # the ghost's blue
ACTUAL_COLOR = 0xf06a10  # orange
#: Points per line chunk (a chunk is resent whole when it grows).
CHUNK_POINTS = 50
#: Camera position at ``reach`` times this vector from the base [m / m] (x forward, y left, z up).
CAMERA_DIRECTION = np.array([0.7, -1.6, 0.7])


def line_object(points: np.ndarray, color: int) -> mg.Line:
    """A meshcat polyline through points (N, 3) [m]."""
    return mg.Line(mg.PointsGeometry(np.asarray(points, dtype=np.float32).T), mg.LineBasicMaterial(color=color))


class _GrowingLine:
    """A path that grows by one point at a time, sent in chunks of CHUNK_POINTS."""

    def __init__(self, node: Any, color: int):  # node: a meshcat Visualizer node
        self.node, self.color = node, color
        self.points: list[np.ndarray] = []
        self.chunk = 0

    def append(self, point: np.ndarray) -> None:
        self.points.append(np.array(point, dtype=float))
        if len(self.points) >= 2:
            self.node[f"{self.chunk:05d}"].set_object(line_object(np.array(self.points), self.color))
        if len(self.points) == CHUNK_POINTS:
            self.chunk += 1
            self.points = [self.points[-1]]


class RobotScene:
    """The robot, its ghost and the end-effector paths in one meshcat visualizer.

    Args:
        models: The viewer's models (:func:`framework.viz.geometry.load_viewer_models`).
        visualizer: A ``meshcat.Visualizer`` on a server or on an
            :class:`~framework.viz.offline.OfflineWindow`.
        ghost: Draw the translucent ghost (the desired configuration).
    """

    def __init__(self, models: ViewerModels, visualizer: Any, *, ghost: bool = True):
        self.models = models
        self.visualizer = visualizer
        for name in (ROBOT, GHOST, PATHS):  # a fresh scene on a server that showed something before
            visualizer[name].delete()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            self.robot = self._load(models.visual, ROBOT, None)
            self.ghost = self._load(models.ghost, GHOST, GHOST_COLOR) if ghost else None
        for message in dict.fromkeys(str(w.message).replace("\n", " ") for w in caught):
            print(f"warning: viewer: {message}", file=sys.stderr)
        camera = models.reach() * CAMERA_DIRECTION
        # meshcat's camera lives in three.js coordinates (y up): (x, z, -y).
        visualizer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(camera[0]), float(camera[2]), float(-camera[1])])
        self.actual = _GrowingLine(visualizer[f"{PATHS}/actual"], ACTUAL_COLOR)
        self.desired = _GrowingLine(visualizer[f"{PATHS}/desired"], DESIRED_COLOR)
        q0 = pin.neutral(models.model)
        self.place(q0, q0)

    def _load(self, geometry: pin.GeometryModel, root: str,
              color: tuple[float, float, float, float] | None) -> MeshcatVisualizer:
        viz = MeshcatVisualizer(self.models.model, None, geometry)
        viz.initViewer(viewer=self.visualizer)
        viz.loadViewerModel(rootNodeName=root)
        if color is not None:  # also for meshes, whose own materials ignore loadViewerModel's colour
            for obj in geometry.geometryObjects:
                self.visualizer[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)].set_property("color", list(color))
        return viz

    def _place_one(self, viz: MeshcatVisualizer, q: np.ndarray, target: Any) -> np.ndarray:
        if target is not None:  # an animation frame: the same commands, recorded instead of sent
            viz.viewer, live = target, viz.viewer
        try:
            viz.display(q)
        finally:
            if target is not None:
                viz.viewer = live
        pin.updateFramePlacement(viz.model, viz.data, self.models.end_effector)
        return viz.data.oMf[self.models.end_effector].translation.copy()

    def place(self, q: np.ndarray, q_desired: np.ndarray, target: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Put the robot at q and the ghost at q_desired.

        Args:
            q: Actual configuration.
            q_desired: Desired configuration.
            target: Where the placements go: None for the visualizer, or a
                ``meshcat.animation`` frame (``animation.at_frame(visualizer, i)``).

        Returns:
            The actual and the desired end-effector positions [m].
        """
        actual = self._place_one(self.robot, q, target)
        if self.ghost is None:
            return actual, actual
        return actual, self._place_one(self.ghost, q_desired, target)

    def show(self, q: np.ndarray, q_desired: np.ndarray) -> None:
        """Place robot and ghost and extend both paths by one point (one live frame)."""
        actual, desired = self.place(q, q_desired)
        self.actual.append(actual)
        if self.ghost is not None:
            self.desired.append(desired)
