"""A model at its neutral configuration in meshcat: to look at a URDF before simulating it."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from types import FrameType
from typing import NoReturn, TextIO

import meshcat

from ..model import RobotModel
from .connection import MeshcatConnection
from .geometry import load_viewer_models
from .offline import OfflineWindow
from .replay import write_page
from .scene import RobotScene


def _serve_until_interrupted() -> None:
    """Sleep until Ctrl-C or SIGTERM (both end the command normally, stopping the server)."""
    def stop(signum: int, frame: FrameType | None) -> NoReturn:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread: Ctrl-C only
        previous = None
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def show_model(robot: RobotModel, *, zmq_url: str | None = None, wait: bool = True,
               html: str | Path | None = None, out: TextIO | None = None) -> None:
    """Show ``robot`` at its neutral configuration and print the URL.

    Args:
        robot: The model (its URDF gives the visuals).
        zmq_url: An existing meshcat server (None: start one).
        wait: Keep a server started here serving until Ctrl-C (an existing
            server keeps the scene by itself, so there is nothing to wait for).
        html: Also write the scene as a standalone HTML file.
        out: Where the URL is printed.

    Raises:
        ViewerError: The viewer cannot start or cannot load the robot.
    """
    out = out or sys.stdout
    models = load_viewer_models(robot)
    if html is not None:
        window = OfflineWindow()
        RobotScene(models, meshcat.Visualizer(window=window), ghost=False)
        write_page(html, window.get_scene(title=robot.source.name or "model"))
        print(f"wrote {html}", file=out)
    connection = MeshcatConnection(zmq_url)
    try:
        RobotScene(models, connection.visualizer, ghost=False)
        print(f"meshcat: open {connection.web_url} to see {robot.source.name or 'the model'} "
              f"({robot.nv} joints, end-effector frame {models.end_effector_name})", file=out, flush=True)
        if wait and connection.started_here:
            print("serving; Ctrl-C to stop", file=out, flush=True)
            _serve_until_interrupted()
    finally:
        connection.close()
