"""All errors the framework raises on purpose, under one base class.

The command line catches :class:`FrameworkError`, prints its message and
exits with the code the subclass carries (2 for bad input, 3 for a run that
diverged), so a user never sees a traceback for a mistake of theirs.
"""

from __future__ import annotations


class FrameworkError(Exception):
    """Base class of every error raised on purpose by the framework."""

    exit_code = 1


class InputError(FrameworkError):
    """Bad input from the user: a file, a config key, a value, a name."""

    exit_code = 2


class ConfigError(InputError):
    """A robot config (TOML) has an unknown key, a wrong type or a bad value."""

    def __init__(self, message: str, *, file: object = None, key: str | None = None):
        where = []
        if file is not None:
            where.append(str(file))
        if key is not None:
            where.append(f"key '{key}'")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)
        self.message = message
        self.file = file
        self.key = key

    def __reduce__(self) -> tuple:
        # Raised in a worker process, it comes back through pickle with its file and key.
        return _config_error, (self.message, self.file, self.key)

    def in_file(self, file: object) -> ConfigError:
        """This error, naming ``file`` if it names none yet (a check that knows the key, not the file)."""
        return self if self.file is not None or file is None else ConfigError(self.message, file=file, key=self.key)


def _config_error(message: str, file: object, key: str | None) -> ConfigError:
    return ConfigError(message, file=file, key=key)


class ModelError(InputError):
    """A robot description cannot be used: missing file, bad URDF, bad inertia, unsupported joint."""


class BatchError(InputError):
    """Scenarios that cannot run in one batch (they differ in structure), or a joint or block with no kernel."""


class StillJoints(InputError):
    """A motion to identify from in which some joints never move: nothing in it sets their drive terms."""

    def __init__(self, message: str, joints: tuple[str, ...]):
        super().__init__(message)
        self.joints = joints


#: A state component beyond this magnitude counts as diverged [rad, rad/s or m, m/s].
DIVERGENCE_BOUND = 1e6


class SimulationDiverged(FrameworkError):
    """The simulated state became non-finite or left its admissible bounds."""

    exit_code = 3

    def __init__(self, time: float, joint: str, quantity: str, value: float, detail: str | None = None):
        super().__init__(
            f"simulation diverged at t = {time:.6g} s on joint '{joint}': "
            + (detail if detail is not None else f"{quantity} = {value:.6g}")
        )
        self.time = time
        self.joint = joint
        self.quantity = quantity
        self.value = value
        self.detail = detail

    def __reduce__(self) -> tuple:
        # A run in a worker process returns its log, divergence included, through pickle.
        return type(self), (self.time, self.joint, self.quantity, self.value, self.detail)


class ViewerError(FrameworkError):
    """The meshcat viewer cannot start: no server at the address, the server died, bad URL or model."""

    exit_code = 2
