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
        self.file = file
        self.key = key


class ModelError(InputError):
    """A robot description cannot be used: missing file, bad URDF, bad inertia, unsupported joint."""


class BatchError(InputError):
    """Scenarios that cannot run in one batch (they differ in structure), or a joint or block with no kernel."""


#: A state component beyond this magnitude counts as diverged [rad, rad/s or m, m/s].
DIVERGENCE_BOUND = 1e6


class SimulationDiverged(FrameworkError):
    """The simulated state became non-finite or left its admissible bounds."""

    exit_code = 3

    def __init__(self, time: float, joint: str, quantity: str, value: float):
        super().__init__(
            f"simulation diverged at t = {time:.6g} s on joint '{joint}': "
            f"{quantity} = {value:.6g}"
        )
        self.time = time
        self.joint = joint
        self.quantity = quantity
        self.value = value

    def __reduce__(self) -> tuple:
        # A run in a worker process returns its log, divergence included, through pickle.
        return type(self), (self.time, self.joint, self.quantity, self.value)


class ViewerError(FrameworkError):
    """The meshcat viewer cannot start: no server at the address, the server died, bad URL or model."""

    exit_code = 2
