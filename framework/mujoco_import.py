"""The mujoco package, imported in one place: what to install when it is missing, and its warnings.

MuJoCo's own warning handler writes each warning to a ``MUJOCO_LOG.TXT`` in the
working directory and to the terminal. The first import here hands them to
:data:`MESSAGES` instead, where the MuJoCo plant reads them (an instability
ends the run, framework/plants/mujoco.py; the others become notes), whether
MuJoCo was first needed for a plant or to read an MJCF robot (framework/mjcf.py).
"""

from __future__ import annotations

from typing import Any

from .exceptions import InputError

#: MuJoCo's warning messages since the plant last read them (at most ``MAX_MESSAGES``).
MESSAGES: list[str] = []
MAX_MESSAGES = 100


def _collect(message: str) -> None:
    if len(MESSAGES) < MAX_MESSAGES:
        MESSAGES.append(str(message).strip())


def mujoco_module(needed_by: str) -> Any:
    """The mujoco package (its warnings collected in :data:`MESSAGES`), or an InputError saying that
    ``needed_by`` needs it and how to install it."""
    try:
        import mujoco
    except ImportError:
        raise InputError(f"{needed_by} needs the mujoco package: pip install 'onn-tosm-framework[mujoco]' "
                         "(or pip install mujoco)") from None
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_collect)
    return mujoco
