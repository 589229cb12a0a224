"""A run as a standalone HTML replay: a meshcat animation in one file, for a browser offline.

The run is sampled at :data:`REPLAY_RATE` frames per simulated second; the
animation plays at simulated time (meshcat's Animations panel has play,
pause, a time slider and a speed). The end-effector paths grow in chunks
of :data:`CHUNK_FRAMES`-ish frames, each chunk made visible at its start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import meshcat
import numpy as np
from meshcat.animation import Animation

from ..exceptions import InputError
from .geometry import ViewerModels
from .offline import OfflineWindow
from .scene import ACTUAL_COLOR, DESIRED_COLOR, PATHS, RobotScene, line_object

#: Frames per second of simulated time in a replay [Hz].
REPLAY_RATE = 30.0
#: At most this many line chunks per path (a longer run gets longer chunks).
MAX_CHUNKS = 100


@dataclass
class Recording:
    """Configurations sampled along a run: times [s], actual and desired q."""

    time: list[float] = field(default_factory=list)
    position: list[np.ndarray] = field(default_factory=list)
    desired: list[np.ndarray] = field(default_factory=list)

    def add(self, t: float, q: np.ndarray, q_desired: np.ndarray) -> None:
        """Keep a copy of one sample."""
        self.time.append(float(t))
        self.position.append(np.array(q, dtype=float))
        self.desired.append(np.array(q_desired, dtype=float))

    def __len__(self) -> int:
        return len(self.time)


class _FrameTarget:
    """An animation frame that also keeps mesh scales (meshcat's frames keep position and rotation only)."""

    def __init__(self, frame: Any, path: str = ""):  # frame: a meshcat.animation frame
        self.frame, self.path = frame, path

    def __getitem__(self, path: str) -> _FrameTarget:
        return _FrameTarget(self.frame, f"{self.path}/{path}" if self.path else path)

    def set_transform(self, matrix: np.ndarray) -> None:
        scale = np.linalg.norm(matrix[:3, :3], axis=0)
        node = self.frame[self.path]
        if np.allclose(scale, 1.0):
            node.set_transform(matrix)
            return
        unscaled = matrix.copy()
        unscaled[:3, :3] /= scale
        node.set_transform(unscaled)
        node.set_property("scale", "vector3", [float(x) for x in scale])


def _add_paths(visualizer: Any, animation: Animation, name: str, points: np.ndarray, frames: np.ndarray,
               color: int) -> None:
    """A path as chunks, each hidden until the animation reaches its first point."""
    per_chunk = max(1, math.ceil((len(points) - 1) / MAX_CHUNKS))
    for chunk, start in enumerate(range(0, len(points) - 1, per_chunk)):
        node = f"{PATHS}/{name}/{chunk:05d}"
        visualizer[node].set_object(line_object(points[start:start + per_chunk + 1], color))
        track = animation.at_frame(visualizer, 0)[node]
        if start > 0:
            track.set_property("visible", "boolean", False)
            animation.at_frame(visualizer, float(frames[start]))[node].set_property("visible", "boolean", True)
        else:
            track.set_property("visible", "boolean", True)


def replay_html(models: ViewerModels, recording: Recording, title: str = "replay") -> str:
    """The HTML page of a recorded run (robot, ghost, growing paths, animation)."""
    if len(recording) == 0:
        raise InputError("nothing was recorded for the replay (the run had no tick)")
    window = OfflineWindow()
    visualizer = meshcat.Visualizer(window=window)
    scene = RobotScene(models, visualizer)
    animation = Animation(default_framerate=REPLAY_RATE)
    t0 = recording.time[0]
    frames = (np.array(recording.time) - t0) * REPLAY_RATE  # fractional frames are fine for three.js
    actual, desired = [], []
    for frame, q, qd in zip(frames, recording.position, recording.desired):
        with animation.at_frame(visualizer, float(frame)) as target:
            a, d = scene.place(q, qd, _FrameTarget(target))
        actual.append(a)
        desired.append(d)
    scene.place(recording.position[0], recording.desired[0])  # the still picture before playing
    if len(recording) > 1:
        _add_paths(visualizer, animation, "desired", np.array(desired), frames, DESIRED_COLOR)
        _add_paths(visualizer, animation, "actual", np.array(actual), frames, ACTUAL_COLOR)
    visualizer.set_animation(animation, play=True, repetitions=1)
    return window.get_scene(title=title)


def write_page(path: str | Path, text: str) -> Path:
    """Write a page to ``path``, creating its folder."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InputError(f"cannot write {path}: {err}") from None
    return path


def write_replay(path: str | Path, models: ViewerModels, recording: Recording, title: str = "replay") -> Path:
    """Write the replay page of a recorded run to ``path``."""
    return write_page(path, replay_html(models, recording, title))
