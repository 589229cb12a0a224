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
for a nested one); a value sets every joint of a per-joint key. A draw with
``per_joint = true`` draws each joint of a per-joint key on its own, its
bounds one number or a list with one per joint (``{uniform = [[-0.05, -0.05],
[0.05, 0.05]], per_joint = true}``). Scenario i is grid point ``i // n`` with
draw ``i % n``; each row of the result carries its parameters and its
metrics. Draws come from ``numpy.random.default_rng(seed)``, key by key in the
file's order, n values each (n rows of one per joint for a per-joint draw):
the same study gives the same scenarios on every backend.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, _toml_value, check, children, load_config, read_toml, to_toml, with_child
from ..exceptions import ConfigError
from ..memory import check_fits
from ..scenario import CONTROLLERS, OBSERVERS

DISTRIBUTIONS = ("uniform", "log_uniform")
#: A draw: (distribution, low, high, per joint); low and high are numbers, or tuples with one per joint.
Draw = tuple[str, Any, Any, bool]
SWEEP_KEYS = ("base", "controllers", "observers", "n", "seed", "grid", "draw", "batch_size")


@dataclass(frozen=True)
class Study:
    """A parsed study (module docstring)."""

    base: Config
    controllers: tuple[str, ...] = CONTROLLERS.defaults()
    observers: tuple[str, ...] = OBSERVERS.defaults()
    grid: dict[str, tuple[float, ...]] = field(default_factory=dict)
    draw: dict[str, Draw] = field(default_factory=dict)  # key → (distribution, low, high, per joint)
    n: int = 1
    seed: int = 0
    batch_size: int = 16  # scenarios per batch (one task on a cluster)
    path: Path | None = None
    nv: int | None = None  # the robot's degrees of freedom, where a draw is per joint

    @property
    def grid_points(self) -> list[dict[str, float]]:
        """Every combination of the grid's values, the first key varying slowest."""
        keys = list(self.grid)
        return [dict(zip(keys, values, strict=True)) for values in itertools.product(*self.grid.values())]

    @property
    def grid_size(self) -> int:
        """Number of grid points (without building them)."""
        return math.prod(len(values) for values in self.grid.values())

    def grid_point(self, point: int) -> dict[str, float]:
        """Grid point ``point`` of :attr:`grid_points` (the first key varying slowest), built alone."""
        values = {}
        for key, options in reversed(self.grid.items()):
            point, digit = divmod(point, len(options))
            values[key] = options[digit]
        return dict(reversed(values.items()))

    @property
    def size(self) -> int:
        """Number of scenarios."""
        return self.grid_size * self.n

    def draws(self) -> dict[str, np.ndarray]:
        """key → its n drawn values (n rows of one per joint for a per-joint draw), drawn once per study."""
        cached = self.__dict__.get("_draws")
        if cached is None:
            cached = self._draw()
            self.__dict__["_draws"] = cached  # a frozen dataclass: the draws are derived, not a field
        return cached

    def _draw(self) -> dict[str, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        values = {}
        for key, (distribution, low, high, per_joint) in self.draw.items():
            lo, hi = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
            shape = (self.n, self.joints) if per_joint else self.n
            if distribution == "uniform":
                values[key] = rng.uniform(lo, hi, shape)
            else:
                values[key] = np.exp(rng.uniform(np.log(lo), np.log(hi), shape))
        return values

    @property
    def joints(self) -> int:
        """The degrees of freedom of the base config's robot (per-joint draws draw one value each)."""
        if self.nv is None:
            raise ConfigError("a per-joint draw needs the robot's number of joints", file=self.path, key="sweep.draw")
        return self.nv

    def parameters(self, index: int) -> dict[str, float | tuple[float, ...]]:
        """Scenario ``index``'s varied keys and their values (a tuple per joint for a per-joint draw)."""
        point = self.grid_point(index // self.n)
        draws = self.draws()
        drawn: dict[str, float | tuple[float, ...]] = {}
        for key, values in draws.items():
            row = values[index % self.n]
            drawn[key] = tuple(float(x) for x in row) if np.ndim(row) else float(row)
        return {**point, **drawn}

    def config(self, index: int) -> Config:
        """The base config with scenario ``index``'s parameters set (checked as a config file is)."""
        return check(with_values(self.base, self.parameters(index), self.path))


def with_values(config: Config, values: dict[str, Any], file: object = None) -> Config:
    """``config`` with each ``section.key`` (or ``section.sub.key``) set to its value (a number, or a tuple
    with one per joint)."""
    for key, value in values.items():
        given = tuple(float(v) for v in value) if isinstance(value, tuple) else float(value)
        config = _replace_path(config, key.split("."), given, key, file)
    return config


def _replace_path(node: Any, path: list[str], value: Any, key: str, file: object) -> Any:
    name = path[0]
    names = [child for child, _ in children(node)] if dataclasses.is_dataclass(node) else []
    if name not in names:
        raise ConfigError(f'"{key}" is not a config key ("{name}" is not one of {sorted(names)})', file=file,
                          key="sweep")
    section: Any = node  # a config section (a dataclass instance)
    current = getattr(section, name)
    if len(path) > 1:
        return with_child(section, name, _replace_path(current, path[1:], value, key, file))
    if dataclasses.is_dataclass(current):
        raise ConfigError(f'"{key}" is a table, not a numeric key', file=file, key="sweep")
    hint = typing.get_type_hints(type(node))[name]
    if not _numeric(hint):
        raise ConfigError(f'"{key}" is not a numeric key (its type is {hint})', file=file, key="sweep")
    if isinstance(value, tuple):
        if not _per_joint(hint):
            raise ConfigError(f'"{key}" is not a per-joint key: draw it without per_joint', file=file, key="sweep")
        return dataclasses.replace(section, **{name: value})
    whole = int in (typing.get_args(hint) or (hint,)) and float not in (typing.get_args(hint) or (hint,))
    if whole or (isinstance(current, int) and not isinstance(current, bool)):
        if not math.isfinite(value) or value != int(value):
            raise ConfigError(f'"{key}" takes whole numbers, got {value}', file=file, key="sweep")
        return dataclasses.replace(section, **{name: int(value)})
    return dataclasses.replace(section, **{name: value})


def _numeric(hint: Any) -> bool:
    options = typing.get_args(hint) or (hint,)
    return any(option in (float, int) for option in options) and bool not in options


def _per_joint(hint: Any) -> bool:
    return any(typing.get_origin(option) is tuple for option in typing.get_args(hint))


def load_study(path: str | Path) -> Study:
    """Read a study file (module docstring); errors name the file and the key."""
    path = Path(path)
    table = read_toml(path, "study file")
    if "sweep" not in table:
        raise ConfigError("no [sweep] table: this is a robot config, not a study", file=path)
    sweep = table["sweep"]
    if not isinstance(sweep, dict):
        raise ConfigError(f"expected a table, got {sweep!r}", file=path, key="sweep")
    for name in ("grid", "draw"):
        if not isinstance(sweep.get(name, {}), dict):
            raise ConfigError(f"expected a table of keys, got {sweep[name]!r}", file=path, key=f"sweep.{name}")
    for name in ("controllers", "observers"):
        if name in sweep and not (isinstance(sweep[name], list) and all(isinstance(x, str) for x in sweep[name])):
            raise ConfigError(f"expected a list of names, got {sweep[name]!r}", file=path, key=f"sweep.{name}")
    if not isinstance(sweep.get("base", ""), str):
        raise ConfigError(f"expected a file name, got {sweep['base']!r}", file=path, key="sweep.base")
    for name, low in (("n", 1), ("seed", 0), ("batch_size", 1)):
        value = sweep.get(name, low)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ConfigError(f"expected a whole number ≥ {low}, got {value!r}", file=path, key=f"sweep.{name}")
    unknown = sorted(set(sweep) - set(SWEEP_KEYS))
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} in [sweep]; valid keys are {sorted(SWEEP_KEYS)}", file=path,
                          key=f"sweep.{unknown[0]}")
    if "base" not in sweep:
        raise ConfigError("missing: the robot config the study varies", file=path, key="sweep.base")
    base = load_config(path.parent / sweep["base"])
    controllers = tuple(sweep.get("controllers", CONTROLLERS.defaults()))
    observers = tuple(sweep.get("observers", OBSERVERS.defaults()))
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
    draw: dict[str, Draw] = {}
    for key, spec in sweep.get("draw", {}).items():
        draw[key] = _parse_draw(spec, path, key)
    n = sweep.get("n", 1)
    if not draw and n != 1:
        raise ConfigError(f"must be 1 when the study has no [sweep.draw] (n draws per grid point), got {n}",
                          file=path, key="sweep.n")
    nv = None
    if any(spec[3] for spec in draw.values()):
        from ..scenario import load_robot

        nv = load_robot(base).nv
        for key, (_, low, high, _) in draw.items():
            for bound in (low, high):
                if isinstance(bound, tuple) and len(bound) != nv:
                    raise ConfigError(f"expected one bound per joint ({nv}), got {len(bound)}", file=path,
                                      key=f"sweep.draw.{key}")
    study = Study(base, controllers, observers, grid, draw, n, int(sweep.get("seed", 0)),
                  int(sweep.get("batch_size", 16)), path, nv)
    check_size(study)
    # Every key names a numeric config key (a per-joint one if drawn so), and every value it can take is one
    # the config accepts (a grid's values, a draw's bounds).
    for key in grid:
        for value in grid[key]:
            _checked(base, key, value, path, f"sweep.grid.{key}")
    for key, (_, low, high, per_joint) in draw.items():
        for bound in (low, high):
            drawn: Any = (bound if isinstance(bound, tuple) else (bound,) * (nv or 1)) if per_joint else bound
            _checked(base, key, drawn, path, f"sweep.draw.{key}")
    return study


def row_bytes(joints: int) -> float:
    """What one row of a study's results holds in memory while the study runs [bytes]: its dictionary and
    its per-joint lists of floats (2.5 KB for a 7-joint arm, measured with tracemalloc; this rounds up)."""
    return 1024.0 + 256.0 * joints


def check_size(study: Study) -> None:
    """An InputError before anything is allocated if the study's rows and draws would not fit in memory."""
    joints = study.nv or 7  # the robot's joints where the study loaded it (per-joint draws), else an arm's
    rows = float(study.size) * len(study.controllers) * len(study.observers)
    needed = rows * row_bytes(joints) + 8.0 * study.n * joints * len(study.draw) + 8.0 * study.size * 3
    check_fits(needed, f"the study {study.path} ({study.grid_size:,} grid points × n = {study.n:,} draws = "
                       f"{study.size:,} scenarios, {rows:,.0f} runs)",
               "fewer grid values ([sweep.grid]) or a smaller n, or several studies")


def _checked(base: Config, key: str, value: Any, path: Path, where: str) -> None:
    """A ConfigError naming the study's key if ``value`` is not one ``key`` of the base config accepts."""
    try:
        check(with_values(base, {key: value}, path))
    except ConfigError as err:
        if err.key == "sweep":  # not a key of the config, or of the wrong kind: said with the study's key
            raise ConfigError(str(err).split("key 'sweep': ", 1)[-1], file=path, key=where) from None
        raise ConfigError(f"{value!r} for {key}: {str(err).rsplit(': ', 1)[-1]}", file=path, key=where) from None


def _parse_draw(spec: Any, path: Path, key: str) -> Draw:
    """One ``[sweep.draw]`` entry: {uniform = [low, high]} or {log_uniform = [low, high]}, optionally
    ``per_joint = true`` (then low and high may be lists, one per joint)."""
    where = f"sweep.draw.{key}"
    expected = "expected {uniform = [low, high]} or {log_uniform = [low, high]} (and optionally per_joint = true)"
    if not isinstance(spec, dict):
        raise ConfigError(f"{expected}, got {spec!r}", file=path, key=where)
    per_joint = spec.get("per_joint", False)
    names = [name for name in spec if name != "per_joint"]
    if not isinstance(per_joint, bool) or len(names) != 1 or names[0] not in DISTRIBUTIONS:
        raise ConfigError(f"{expected}, got {spec!r}", file=path, key=where)
    distribution, bounds = names[0], spec[names[0]]
    if not (isinstance(bounds, list) and len(bounds) == 2):
        raise ConfigError(f"expected [low, high], got {bounds!r}", file=path, key=where)
    parsed: list[Any] = []
    for bound in bounds:
        if per_joint and isinstance(bound, list) and bound and all(_is_number(b) for b in bound):
            parsed.append(tuple(float(b) for b in bound))
        elif _is_number(bound):
            parsed.append(float(bound))
        else:
            raise ConfigError(f"expected [low, high] of numbers{' or per-joint lists' if per_joint else ''}, "
                              f"got {bounds!r}", file=path, key=where)
    low, high = (np.asarray(b, dtype=float) for b in parsed)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))) or np.any(low > high) or (
            distribution == "log_uniform" and np.any(low <= 0)):
        raise ConfigError(f"expected finite [low, high] with low ≤ high (and low > 0 for log_uniform), got "
                          f"{bounds!r}", file=path, key=where)
    return distribution, parsed[0], parsed[1], per_joint


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def write_study(study: Study, directory: Path) -> Path:
    """The study as files a sweep can run and resume: ``directory/base.toml`` (its base config, paths made
    absolute) and ``directory/study.toml``; returns the study file's path."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "base.toml").write_text(to_toml(study.base))
    lines = ["[sweep]", 'base = "base.toml"', f"controllers = {_toml_value(study.controllers)}",
             f"observers = {_toml_value(study.observers)}", f"n = {study.n}", f"seed = {study.seed}",
             f"batch_size = {study.batch_size}", "", "[sweep.grid]"]
    lines += [f"{_toml_value(key)} = {_toml_value(values)}" for key, values in study.grid.items()]
    lines += ["", "[sweep.draw]"]
    for key, (distribution, low, high, per_joint) in study.draw.items():
        joint = ", per_joint = true" if per_joint else ""
        lines.append(f"{_toml_value(key)} = {{{distribution} = [{_toml_value(low)}, {_toml_value(high)}]{joint}}}")
    path = directory / "study.toml"
    path.write_text("\n".join(lines) + "\n")
    return path
