"""What ``--viz``, ``--zmq-url``, ``--realtime-factor`` and ``--html`` ask for, around one run.

A viewer session starts (or connects to) the viewer and loads the scene *before*
anything is simulated, so a viewer that cannot start fails the command
with a :class:`ViewerError` (exit code 2) and no run is lost. Its
:attr:`monitor` goes to the one run that is shown; :meth:`close` shows the
last tick, writes the replay and stops a server started here.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from ..exceptions import InputError
from ..model import RobotModel
from .connection import MeshcatConnection
from .geometry import load_viewer_models
from .live import DISPLAY_RATE, LiveView
from .replay import Recording, write_replay
from .scene import RobotScene


class ViewerSession:
    """A live view and/or a replay of one run.

    Args:
        robot: The robot simulated (its URDF gives the visuals).
        live: Show the run in meshcat while it is simulated.
        zmq_url: An existing meshcat server (None: start one).
        realtime_factor: Simulated seconds per wall-clock second (0: as fast as possible).
        html: Write a standalone HTML replay here when the session closes.
        display_rate: Frames per wall-clock second [Hz].
        title: Title of the replay page.
        out: Where the URL and the summary are printed.

    Raises:
        ViewerError: The viewer cannot start or cannot load the robot.
    """

    def __init__(self, robot: RobotModel, *, live: bool = True, zmq_url: str | None = None,
                 realtime_factor: float = 1.0, html: str | Path | None = None,
                 display_rate: float = DISPLAY_RATE, title: str = "replay", out: TextIO | None = None):
        if not live and html is None:
            raise InputError("a viewer session needs a live view or an HTML replay (or both)")
        if not (realtime_factor >= 0 and realtime_factor != float("inf")):
            raise InputError(f"the realtime factor must be 0 (as fast as possible) or positive, got {realtime_factor}")
        self.out = out or sys.stdout
        self.html = Path(html) if html is not None else None
        self.title = title
        if self.html is not None:  # a bad path fails now, not after the run
            try:
                self.html.parent.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise InputError(f"cannot create the folder of the replay {self.html}: {err}") from None
            if self.html.is_dir():
                raise InputError(f"the replay {self.html} is a folder; give a file name such as replay.html")
        self.models = load_viewer_models(robot)
        self.connection: MeshcatConnection | None = None
        scene = None
        if live:
            self.connection = MeshcatConnection(zmq_url)
            try:
                scene = RobotScene(self.models, self.connection.visualizer)
            except BaseException:
                self.connection.close()
                raise
            print(f"meshcat: open {self.connection.web_url} to watch the run", file=self.out, flush=True)
        self.monitor = LiveView(scene, realtime_factor=realtime_factor, display_rate=display_rate,
                                recording=Recording() if self.html is not None else None)

    def close(self) -> None:
        """Show the last tick, write the replay, stop a server started here."""
        try:
            self.monitor.finish()
            if self.monitor.scene is not None:
                print(self.monitor.summary(), file=self.out)
            if self.html is not None and self.monitor.recording:
                write_replay(self.html, self.models, self.monitor.recording, self.title)
                print(f"wrote the replay {self.html} ({len(self.monitor.recording)} frames)", file=self.out)
        finally:
            if self.connection is not None:
                self.connection.close()
                self.connection = None

    def __enter__(self) -> ViewerSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
