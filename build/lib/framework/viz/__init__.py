"""Live meshcat view of a run, standalone HTML replays, and a model viewer.

Importing this package imports meshcat; the rest of the framework never
does. The pieces, one per module:

* ``connection``: a meshcat server started here or an existing one, with timeouts;
* ``geometry``: the URDF's visuals on the dynamics' joints (missing meshes warned about);
* ``scene``: robot, translucent ghost at the desired configuration, end-effector paths;
* ``live``: the per-tick monitor (display rate, pacing, a lost viewer reported once);
* ``offline`` and ``replay``: the scene as one HTML file with an animation;
* ``session``: what ``--viz``/``--html`` ask for around one run;
* ``view``: a model at its neutral configuration (``python -m framework view``).
"""

import warnings

with warnings.catch_warnings():  # meshcat's server module imports a pyzmq module deprecated since pyzmq 17
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat  # noqa: F401

from .connection import MeshcatConnection, ViewerLost
from .geometry import ViewerModels, load_viewer_models
from .live import DISPLAY_RATE, LiveView
from .replay import Recording, replay_html, write_replay
from .scene import RobotScene
from .session import ViewerSession
from .view import show_model

__all__ = ["DISPLAY_RATE", "LiveView", "MeshcatConnection", "Recording", "RobotScene", "ViewerLost",
           "ViewerModels", "ViewerSession", "load_viewer_models", "replay_html", "show_model",
           "write_replay"]
