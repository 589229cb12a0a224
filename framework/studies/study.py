"""A parameter study as data: what varies, how, and which controllers and observers run on it.

A study file is TOML with one ``[sweep]`` table::

    [sweep]
    base = "paper_2dof.toml"         # the robot config it varies (relative to this file)
    controllers = ["ctc", "proposed"]
    observers = ["tosm"]
    n = 32                           # draws (scenarios per grid point); 1 without draws
    seed = 0                         # seeds the draws

    [sweep.grid]                     # every combination of these values
    "onn.sliding_gain" = [20, 50, 100, 200]

    [sweep.draw]                     # n seeded draws, the same at every grid point
    "uncertainty.payload_mass" = {uniform = [0, 2]}
    "onn.learning_rate" = {log_uniform = [0.5, 8]}

Keys are any numeric config key, as ``section.key`` (``observers.tosm.k1``
for a nested one); a value sets every joint of a per-joint key. Scenario i is
grid point ``i // n`` with draw ``i % n``; each row of the result carries
its parameters and its metrics. Draws come from ``numpy.random.default_rng(seed)``,
key by key in the file's order, n values each: the same study gives the same
scenarios on every backend.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, load_config
from ..exceptions import ConfigError
from ..scenario import CONTROLLERS, OBSERVERS

DISTRIBUTIONS = ("uniform", "log_uniform")
SWEEP_KEYS = ("base", "controllers", "observers", "n", "seed", "grid", "draw", "batch_size")


@dataclass(frozen=True)
class Study:
    """A parsed study (module docstring)."""

    base: Config
    controllers: tuple[str, ...] = ("ctc", "proposed")
    observers: tuple[str, ...] = ("tosm",)
    grid: dict[str, tuple[float, ...]] = field(default_factory=dict)
    draw: dict[str, tuple[str, float, float]] = field(default_factory=dict)  # key → (distribution, low, high)
    n: int = 1
    seed: int = 0
    batch_size: int = 16  # scenarios per batch (one task on a cluster)
    path: Path | None = None

    @property
    def grid_points(self) -> list[dict[str, float]]:
        """Every combination of the grid's values, the first key varying slowest."""
        keys = list(self.grid)
        return [dict(zip(keys, values, strict=True)) for values in itertools.product(*self.grid.values())]

    @property
    def size(self) -> int:
        """Number of scenarios."""
        return len(self.grid_points) * self.n

    def draws(self) -> dict[str, np.ndarray]:
        """key → its n drawn values."""
        rng = np.random.default_rng(self.seed)
        values = {}
        for key, (distribution, low, high) in self.draw.items():
            if distribution == "uniform":
                values[key] = rng.uniform(low, high, self.n)
            else:
                values[key] = np.exp(rng.uniform(math.log(low), math.log(high), self.n))
        return values

    def parameters(self, index: int) -> dict[str, float]:
        """Scenario ``index``'s varied keys and their values."""
        point = self.grid_points[index // self.n]
        draws = self.draws()
        return {**point, **{key: float(values[index % self.n]) for key, values in draws.items()}}

    def config(self, index: int) -> Config:
        """The base config with scenario ``index``'s parameters set."""
        return with_values(self.base, self.parameters(index), self.path)


def with_values(config: Config, values: dict[str, float], file: object = None) -> Config:
    """``config`` with each ``section.key`` (or ``section.sub.key``) set to its value."""
    for key, value in values.items():
        config = _replace_path(config, key.split("."), float(value), key, file)
    return config


def _replace_path(node: Any, path: list[str], value: float, key: str, file: object) -> Any:
    name = path[0]
    if not dataclasses.is_dataclass(node) or name not in {f.name for f in dataclasses.fields(node)}:
        valid = sorted(f.name for f in dataclasses.fields(node)) if dataclasses.is_dataclass(node) else []
        raise ConfigError(f'"{key}" is not a config key ("{name}" is not one of {valid})', file=file,
                          key="sweep")
    section: Any = node  # a config section (a dataclass instance)
    current = getattr(section, name)
    if len(path) > 1:
        return dataclasses.replace(section, **{name: _replace_path(current, path[1:], value, key, file)})
    hint = typing.get_type_hints(type(node))[name]
    if not _numeric(hint):
        raise ConfigError(f'"{key}" is not a numeric key (its type is {hint})', file=file, key="sweep")
    if hint is int or (isinstance(current, int) and not isinstance(current, bool)):
        if value != int(value):
            raise ConfigError(f'"{key}" takes whole numbers, got {value}', file=file, key="sweep")
        return dataclasses.replace(section, **{name: int(value)})
    return dataclasses.replace(section, **{name: value})


def _numeric(hint: Any) -> bool:
    options = typing.get_args(hint) or (hint,)
    return any(option in (float, int) for option in options) and bool not in options


def load_study(path: str | Path) -> Study:
    """Read a study file (module docstring); errors name the file and the key."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("study file not found", file=path)
    try:
        table = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"not valid TOML ({err})", file=path) from None
    if "sweep" not in table:
        raise ConfigError("no [sweep] table: this is a robot config, not a study", file=path)
    sweep = table["sweep"]
    unknown = sorted(set(sweep) - set(SWEEP_KEYS))
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in [sweep]; valid keys are {sorted(SWEEP_KEYS)}", file=path,
                          key=f"sweep.{unknown[0]}")
    if "base" not in sweep:
        raise ConfigError("missing: the robot config the study varies", file=path, key="sweep.base")
    base = load_config(path.parent / sweep["base"])
    controllers = tuple(sweep.get("controllers", ("ctc", "proposed")))
    observers = tuple(sweep.get("observers", ("tosm",)))
    for names, valid, what in ((controllers, CONTROLLERS, "controllers"), (observers, OBSERVERS, "observers")):
        wrong = [name for name in names if name not in valid]
        if wrong or not names:
            raise ConfigError(f"{wrong or 'none given'}: expected names from {list(valid)}", file=path,
                              key=f"sweep.{what}")
    grid = {}
    for key, values in sweep.get("grid", {}).items():
        if not isinstance(values, list) or not values or not all(_is_number(v) for v in values):
            raise ConfigError(f"expected a non-empty list of numbers, got {values!r}", file=path,
                              key=f"sweep.grid.{key}")
        grid[key] = tuple(float(v) for v in values)
    draw = {}
    for key, spec in sweep.get("draw", {}).items():
        if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in DISTRIBUTIONS):
            raise ConfigError(f"expected {{uniform = [low, high]}} or {{log_uniform = [low, high]}}, got {spec!r}",
                              file=path, key=f"sweep.draw.{key}")
        (distribution, bounds), = spec.items()
        if not (isinstance(bounds, list) and len(bounds) == 2 and all(_is_number(b) for b in bounds)
                and bounds[0] <= bounds[1] and (distribution == "uniform" or bounds[0] > 0)):
            raise ConfigError(f"expected [low, high] with low ≤ high (and low > 0 for log_uniform), got {bounds!r}",
                              file=path, key=f"sweep.draw.{key}")
        draw[key] = (distribution, float(bounds[0]), float(bounds[1]))
    n = sweep.get("n", 1)
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"expected a whole number ≥ 1, got {n!r}", file=path, key="sweep.n")
    if not draw and n != 1:
        raise ConfigError(f"must be 1 when the study has no [sweep.draw] (n draws per grid point), got {n}",
                          file=path, key="sweep.n")
    study = Study(base, controllers, observers, grid, draw, n, int(sweep.get("seed", 0)),
                  int(sweep.get("batch_size", 16)), path)
    for key in list(grid) + list(draw):  # every key names a numeric config key
        with_values(base, {key: 1.0 if key not in grid else grid[key][0]}, path)
    return study


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
