"""Robot configs: ``robots/*.toml`` read with :mod:`tomllib` into frozen dataclasses.

Every table and key is checked: an unknown key, a wrong type, a missing
required value or a non-positive gain is a :class:`ConfigError` naming the
file and the dotted key. Per-joint values may be given as one number (the
same for every joint) or as a list with one entry per joint; their length is
checked against the robot when the run is built. Values left out take the
defaults below; ``None`` means "derive it from the robot" where a derivation
exists (see ``defaults.py``).
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from .exceptions import DIVERGENCE_BOUND, ConfigError
from .registry import BY_TABLE, REGISTRIES

PerJoint = float | tuple[float, ...]


def positive(**meta: Any) -> dict[str, Any]:
    return {"positive": True, **meta}


def non_negative(**meta: Any) -> dict[str, Any]:
    return {"non_negative": True, **meta}


def state_value(**meta: Any) -> dict[str, Any]:
    """A state at t = 0: within the divergence bound (a state beyond it has diverged before the first tick)."""
    return {"magnitude": STATE_BOUND, **meta}


def spread(at_most: float) -> dict[str, Any]:
    """A perturbation's range r: ≥ 0, and at most ``at_most`` (beyond it, no plant of the description)."""
    return {"non_negative": True, "at_most": at_most}


def choice(*values: str) -> dict[str, Any]:
    return {"choices": values}


def pairs_of(values: type) -> dict[str, Any]:
    """A list of "NAME=VALUE" strings that a TOML table ``{ NAME = VALUE, ... }`` may also give (the values of
    the table being of type ``values``)."""
    return {"pairs": values}


def fraction(**meta: Any) -> dict[str, Any]:
    return {"non_negative": True, "below": 1.0, **meta}


#: No number of a config is larger than this in magnitude (SI units: no robot has a quantity of 10¹² of
#: them; beyond it, sums and squares of such numbers overflow long before a run would say so).
MAX_MAGNITUDE = 1e12
#: A state at t = 0 stays below the divergence bound (framework/exceptions.py's DIVERGENCE_BOUND).
STATE_BOUND = DIVERGENCE_BOUND
#: Internal steps per sample of an observer, at most.
MAX_SUBSTEPS = 1000

#: The names a config's choice keys take (the blocks check them again where they are built).
TRAJECTORY_KINDS = ("auto", "sinusoid", "quintic", "csv")
STRUCTURES = ("single", "per-joint")
OUTPUTS = ("torque", "acceleration")
BASES = ("diagonal", "tensor", "total-degree")
INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


@dataclass(frozen=True)
class RobotSection:
    """Which robot: a URDF or MJCF file (relative to the config file) or an example-robot-data name."""

    urdf: str | None = None  # the robot's URDF, relative to the config file (give one of urdf, mjcf,
    # example_robot_data)
    mjcf: str | None = None  # the robot's MJCF (MuJoCo's XML), relative to the config file; its default plant
    # is MuJoCo on the same file (docs/robots.md)
    example_robot_data: str | None = None  # an example-robot-data name (python -m framework list-robots)
    package_dirs: tuple[str, ...] = ()  # where package:// mesh paths resolve (the viewer only)
    locked_joints: tuple[str, ...] = field(default=(), metadata=pairs_of(float))  # joints held fixed and removed:
    # "JOINT" (at 0) or "JOINT=VALUE" [rad or m] entries, or a table { JOINT = VALUE }
    balance_inertia: bool = False  # a link breaking the triangle inequality gets its principal moments' mean
    # (as MuJoCo's balanceinertia); false: kept as stated, with a note (docs/robots.md)
    root: str | None = None  # the body (MJCF) or link (URDF) the robot starts from, fixed where the file places
    # it (default: an MJCF's tree of actuated joints, a URDF's root link; docs/robots.md)
    drop: tuple[str, ...] = ()  # bodies or links left out of the robot with everything below them
    overlay: str | None = None  # a model overlay for the controller's model (identify's identified.toml: the bodies
    # identified, each joint's armature, damping and friction), relative to the config file (docs/identification.md)


@dataclass(frozen=True)
class SimulationSection:
    """Time discretisation and run length."""

    duration: float = field(default=10.0, metadata=positive())  # [s]
    plant_step: float = field(default=1e-4, metadata=positive())  # RK4 step [s]
    control_period: float = field(default=1e-4, metadata=positive())  # sampling = control [s]
    metrics_start: float = field(default=1.0, metadata=non_negative())  # metrics use t ≥ this [s]
    seed: int = field(default=0, metadata=non_negative())  # seeds the mass-mismatch draw and the sensor noise


@dataclass(frozen=True)
class InitialStateSection:
    """State at t = 0, relative to the reference."""

    position_error: PerJoint = field(default=0.0, metadata=state_value())  # q(0) = q_d(0) ⊕ this [rad or m]
    velocity: PerJoint = field(default=0.0, metadata=state_value())  # q̇(0) [rad/s or m/s]
    observer_velocity: PerJoint = field(default=0.0, metadata=state_value())  # estimate [rad/s]; x̂1(0) = y(0), ẑ(0) = 0


@dataclass(frozen=True)
class TrajectorySection:
    """Reference motion in joint coordinates.

    ``auto``: derived from the URDF limits (defaults.reference_motion);
    ``sinusoid``: θ = offset + r(t) amplitude sin(ω t + phase), r a start-up ramp;
    ``quintic``: rest-to-rest quintic segments through ``via_points``;
    ``csv``: samples of θ(t) in ``file`` (header ``time,<joint names>``),
    joined by a C² piecewise quintic.
    Every kind is checked against the URDF's position limits.
    """

    kind: str = field(default="auto", metadata=choice(*TRAJECTORY_KINDS))  # auto: derived from the joint limits
    amplitude: PerJoint | None = None  # [rad or m]
    angular_frequency: PerJoint | None = None  # ω [rad/s]
    phase: PerJoint = 0.0  # [rad]
    offset: PerJoint = 0.0  # [rad or m]
    ramp_time: float = field(default=0.0, metadata=non_negative())  # [s]
    via_points: tuple[tuple[float, ...], ...] | None = None  # one row per point [rad or m]
    segment_time: float = field(default=2.0, metadata=positive())  # [s]
    file: str | None = None  # CSV of θ(t), relative to the config file


class BlockTables:
    """A section that also holds the tables of the blocks registered under it (framework/registry.py): the
    observers' under ``[observers]``, the controllers' own under ``[controller]``. ``blocks`` keeps the tables a
    config gives, (key, section) sorted by key, without those equal to their defaults; an attribute of a block's
    key reads its table (``config.observers.tosm``), its default where the config gives none."""

    TABLE = ""
    blocks: tuple[tuple[str, Any], ...]

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        for key, section in object.__getattribute__(self, "blocks"):
            if key == name:
                return section
        sections = block_sections(type(self))
        if name in sections:
            return sections[name]()
        raise AttributeError(f"[{self.TABLE}] has no key or table '{name}'")


def block_sections(cls: type) -> dict[str, type]:
    """Key → section class of the blocks registered under a :class:`BlockTables` section (none for others)."""
    table = getattr(cls, "TABLE", "")
    return BY_TABLE[table].sections() if table in BY_TABLE else {}


def children(section: Any) -> list[tuple[str, Any]]:
    """A section's keys and tables with their values: its fields, then (for a :class:`BlockTables`) every
    registered block's table, given or default, in key order."""
    found = [(f.name, getattr(section, f.name)) for f in dataclasses.fields(section)
             if f.name not in ("path", "blocks")]
    if isinstance(section, BlockTables):
        found += [(key, getattr(section, key)) for key in sorted(block_sections(type(section)))]
    return found


def with_child(section: Any, name: str, value: Any) -> Any:
    """``section`` with its key or block table ``name`` set to ``value``."""
    if isinstance(section, BlockTables) and name in block_sections(type(section)):
        tables = _blocks({**dict(section.blocks), name: value}, type(section))
        return dataclasses.replace(section, blocks=tables)  # type: ignore[type-var]  # a dataclass subclass
    return dataclasses.replace(section, **{name: value})


def _blocks(tables: dict[str, Any], cls: type) -> tuple[tuple[str, Any], ...]:
    """The ``blocks`` of a :class:`BlockTables` section: the tables that differ from their defaults, by key."""
    defaults = block_sections(cls)
    return tuple(sorted((key, value) for key, value in tables.items() if value != defaults[key]()))


@dataclass(frozen=True)
class ControllerSection(BlockTables):
    """Computed-torque gains (and the tables of the controllers that have settings of their own)."""

    TABLE = "controller"

    kp: PerJoint = field(default=225.0, metadata=positive())  # K_e [1/s²] (ω_n = 15 rad/s)
    kd: PerJoint = field(default=30.0, metadata=positive())  # K_v [1/s] (critically damped)
    torque_limits: bool | None = None  # saturate τ at the URDF's effort limits; unset: where they carry the reference
    dissipation_gain: float = field(default=15.0, metadata=positive())  # λ of q̇_r = q̇_d + λ e [1/s]
    blocks: tuple[tuple[str, Any], ...] = field(default=(), repr=False)  # the controllers' own tables


@dataclass(frozen=True)
class OnnSection:
    """The Chebyshev ONN of the proposed controller."""

    structure: str = field(default="per-joint", metadata=choice(*STRUCTURES))  # single: one net (the paper)
    output: str = field(default="acceleration", metadata=choice(*OUTPUTS))  # torque (eq. 15) or added to a_ref
    basis: str = field(default="tensor", metadata=choice(*BASES))  # diagonal: the paper's (eq. 13)
    order: int = field(default=3, metadata=positive())  # highest Chebyshev order n (paper: 10)
    learning_rate: PerJoint = field(default=10.0, metadata=positive())  # η (paper: 0.5 with torque output)
    leakage: float = field(default=5.0, metadata=non_negative())  # σ in W' = η s Ψ − σ W [1/s] (paper: 0)
    sliding_gain: PerJoint = field(default=15.0, metadata=positive())  # Γ [1/s] (docs/robots.md: the n-DOF defaults)
    error_range: float = field(default=1.0, metadata=positive())  # e scaled from [−r, r] [rad]
    error_rate_range: float = field(default=1.0, metadata=positive())  # ė from [−r, r] [rad/s]
    reference_velocity_input: bool = True  # also feed q̇_d,j (scaled by its peak along the reference)


@dataclass(frozen=True)
class ObserversSection(BlockTables):
    """What the observers share, and each observer's own table ([observers.tosm] ...)."""

    TABLE = "observers"
    uncertainty_bound: float | None = field(default=None, metadata=positive())  # L [rad/s³]; unset: 3 max |φ̇|
    adaptive_gains: bool = True  # gains from a derived L follow L on line (docs/sensing.md); stated ones stay
    model_free_twin: bool = True  # with adaptive_gains, TOSM runs beside a model-free twin (docs/sensing.md)
    blocks: tuple[tuple[str, Any], ...] = field(default=(), repr=False)  # the observers' own tables


@dataclass(frozen=True)
class UncertaintySection:
    """What the plant adds and the controller does not know; 0 switches a term off.

    None (the default) means the robot-scaled default of ``scenario.py``:
    5 % of each joint's torque scale for friction and load, a payload of
    5 % of the robot's mass, and masses and inertias mis-scaled by up to ±10 %.
    """

    position_friction: PerJoint = field(default=0.0, metadata=non_negative())  # paper's F_f = c q² [N·m/rad²]
    velocity_sine_amplitude: PerJoint = field(default=0.0, metadata=non_negative())  # paper's A sin(ω q̇) [N·m]
    velocity_sine_frequency: PerJoint = field(default=2.0, metadata=non_negative())  # ω [s/rad]
    viscous_friction: PerJoint | None = field(default=None, metadata=non_negative())  # b [N·m·s/rad]; unset: 5 %
    coulomb_friction: PerJoint | None = field(default=None, metadata=non_negative())  # F_c [N·m]; unset: 5 %
    coulomb_smoothing: float = field(default=0.01, metadata=positive())  # ε of tanh(q̇/ε) [rad/s]
    load_disturbance: PerJoint | None = field(default=None, metadata=non_negative())  # A of A sin(ω t + φ_j) [N·m]
    load_disturbance_frequency: float = field(default=2.0, metadata=non_negative())  # ω [rad/s]
    payload_mass: float | None = field(default=None, metadata=non_negative())  # on the last link [kg]; unset: 5 %
    payload_offset: tuple[float, ...] | None = field(default=None, metadata={"length": 3})  # last joint's frame [m]
    mass_mismatch: float | None = field(default=None, metadata=fraction())  # δ: inertias × U(1 ± δ); unset: 0.1
    armature: PerJoint = field(default=0.0, metadata=non_negative())  # plant's rotor inertia [kg·m² or kg]
    damping: PerJoint = field(default=0.0, metadata=non_negative())  # not in the URDF [N·m·s/rad or N·s/m]
    dry_friction: PerJoint = field(default=0.0, metadata=non_negative())  # Karnopp, not in the URDF [N·m or N]
    stiction_band: float = field(default=1e-3, metadata=positive())  # |q̇| below which a joint sticks [rad/s]
    friction_scale: float = field(default=1.0, metadata=non_negative())  # × position, viscous and Coulomb friction
    load_scale: float = field(default=1.0, metadata=non_negative())  # × the velocity sine and the load amplitudes
    # × the description's own damping and friction, in the plant (0: none, 2: twice)
    described_dissipation: PerJoint = field(default=1.0, metadata=non_negative())


@dataclass(frozen=True)
class SensorSection:
    """Encoder model and measurement faults (the ideal encoder if none is set)."""

    counts_per_revolution: int | None = field(default=None, metadata=positive())  # revolute joints
    linear_resolution: float | None = field(default=None, metadata=positive())  # prismatic joints [m]
    noise: PerJoint = field(default=0.0, metadata=non_negative(at_most=1.0))  # standard deviation [rad or m]
    delay: int = field(default=0, metadata=non_negative())  # transport delay [samples], shorter than the run

    stuck_start: float | None = field(default=None, metadata=non_negative())  # the reading freezes from then [s]
    stuck_duration: float = field(default=0.0, metadata=non_negative())  # for this long [s]
    spike_time: float | None = field(default=None, metadata=non_negative())  # a one-sample outlier then [s]
    spike: PerJoint = 0.0  # added to each joint coordinate [rad or m]


@dataclass(frozen=True)
class PerturbationSection:
    """A plant drawn around the robot's description, physically consistent (framework/perturbation.py); 0: off.

    Each range r draws, per link or joint, from the seeded generator: links' masses × U(1 − r, 1 + r), centres
    of mass moved, principal moments scaled (the triangle inequality kept), a tool mass added or removed at the
    last link; joints' armature, viscous damping and dry friction scaled to each joint's own size.
    """

    seed: int | None = field(default=None, metadata=non_negative())  # the draws' seed; unset: simulation.seed
    mass: float = field(default=0.0, metadata=fraction())  # r: each link's mass × U(1 − r, 1 + r)
    com: float = field(default=0.0, metadata=spread(10.0))  # r: each link's CoM ± r × its radius of gyration
    inertia: float = field(default=0.0, metadata=fraction())  # r: each principal moment × U(1 − r, 1 + r)
    tool_mass: float = field(default=0.0, metadata=spread(10.0))  # r: ± U(0, r) × robot mass at the last link
    armature: float = field(default=0.0, metadata=spread(100.0))  # r: U(0, r) × the drive's torque / 100 rad/s²
    damping: float = field(default=0.0, metadata=spread(10.0))  # r: U(0, r) × torque used / peak speed
    friction: float = field(default=0.0, metadata=spread(10.0))  # r: Karnopp, U(0, r) × the torque used
    dissipation: float = field(default=0.0, metadata=spread(1.0))  # r: described damping, friction × U(1 ± r)


@dataclass(frozen=True)
class PlantSection:
    """The simulated robot's engine: the framework's own (RK4 on Pinocchio) or MuJoCo's."""

    engine: str | None = field(default=None, metadata={"registry": "plant"})  # pinocchio: the framework's RK4;
    # unset: mujoco for an MJCF robot, else pinocchio
    model: str | None = None  # mujoco: an MJCF or URDF of the plant, used as it is (relative to the config);
    # default: the robot's own URDF or MJCF
    joint_map: tuple[str, ...] = field(default=(), metadata=pairs_of(str))  # mujoco: "CONTROLLER_JOINT=PLANT_JOINT"
    # entries, or a table { CONTROLLER_JOINT = "PLANT_JOINT" }, for joints named differently
    timestep: float | None = field(default=None, metadata=positive())  # mujoco: its step [s]; default: plant_step
    # mujoco: any; pinocchio: RK4 or implicitfast (its dissipation implicit); unset: RK4 (or the model's own), and
    # implicitfast on the framework's plant where the joints' dissipation is stiff for the step
    integrator: str | None = field(default=None, metadata=choice(*INTEGRATORS))


@dataclass(frozen=True)
class Config:
    """A whole robot config."""

    robot: RobotSection = RobotSection()
    simulation: SimulationSection = SimulationSection()
    initial_state: InitialStateSection = InitialStateSection()
    trajectory: TrajectorySection = TrajectorySection()
    controller: ControllerSection = ControllerSection()
    onn: OnnSection = OnnSection()
    observers: ObserversSection = ObserversSection()
    uncertainty: UncertaintySection = UncertaintySection()
    sensor: SensorSection = SensorSection()
    perturbation: PerturbationSection = PerturbationSection()
    plant: PlantSection = PlantSection()
    name: str = ""  # the robot's name in outputs; default: the file's stem
    path: Path | None = None  # the file it was read from


# -- reading ----------------------------------------------------------------

def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The TOML document in ``path``, or a ConfigError naming the file: ``what`` (a config file, a study file, a
    model overlay) not found, not UTF-8, not readable or not valid TOML."""
    if not path.is_file():
        raise ConfigError(f"{what} not found", file=path)
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"not valid TOML: {err}", file=path) from None
    except UnicodeDecodeError:
        raise ConfigError("not UTF-8 text (TOML files are UTF-8)", file=path) from None
    except OSError as err:
        raise ConfigError(f"cannot be read ({err.strerror})", file=path) from None


def load_config(path: str | Path) -> Config:
    """Read and check a robot config file."""
    path = Path(path)
    config = from_dict(read_toml(path, "config file"), file=path)
    return dataclasses.replace(config, name=config.name or path.stem, path=path.resolve())


def from_dict(table: dict[str, Any], *, file: object = "<dict>") -> Config:
    """Build a Config from nested dicts (as TOML gives them), checking everything."""
    return _build(Config, table, file, prefix="", exclude=("path",))


def _build(cls: Any, table: Any, file: object, prefix: str, exclude: tuple[str, ...] = ()) -> Any:
    # cls: a dataclass type; Any, as dataclasses.is_dataclass narrows a hint to a type or an instance
    if not isinstance(table, dict):
        raise ConfigError(f"expected a table, got {type(table).__name__}", file=file, key=prefix.rstrip("."))
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in exclude + ("blocks",)}
    blocks = block_sections(cls)
    unknown = sorted(set(table) - set(fields) - set(blocks))
    if unknown:
        where = prefix.rstrip(".") or "top level"
        raise ConfigError(
            f"unknown key(s) {unknown} in [{where}]; valid keys are {sorted(fields) + sorted(blocks)}",
            file=file, key=prefix + unknown[0],
        )
    values: dict[str, Any] = {}
    tables = {}
    for name, value in table.items():
        key = prefix + name
        if name in blocks:  # a registered block's own table
            tables[name] = _build(blocks[name], value, file, key + ".")
            continue
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            values[name] = _build(hint, value, file, key + ".")
            continue
        if "pairs" in fields[name].metadata and isinstance(value, dict):
            value = _table_aspairs_of(value, fields[name].metadata["pairs"], key, file)
        converted = _coerce(value, hint, key, file)
        _check_value(fields[name].metadata, converted, key, file)
        values[name] = converted
    if blocks:
        values["blocks"] = _blocks(tables, cls)
    return cls(**values)


def _table_aspairs_of(table: dict, values: type, key: str, file: object) -> list[str]:
    """A TOML table ``{ A = B, ... }`` as the list ``["A=B", ...]`` its key also takes."""
    if not table:
        raise ConfigError("an empty table: leave the key out", file=file, key=key)
    pairs = []
    for name, value in table.items():
        ok = isinstance(value, str) if values is str else (isinstance(value, (int, float))
                                                           and not isinstance(value, bool))
        if not ok:
            wanted = "a string" if values is str else "a number"
            raise ConfigError(f"entry '{name}' must be {wanted}, got {value!r}", file=file, key=key)
        pairs.append(f"{name}={value!r}" if values is not str else f"{name}={value}")
    return pairs


def pairs(entries: tuple[str, ...], key: str, values: type = str, file: object = None) -> dict[str, Any]:
    """``"A=B"`` entries (``values`` float: ``"A"`` alone means ``A=0``) as a dict, checked: a ConfigError
    names the key and the entry that is not of that form, a name given twice, or a value that is not a
    finite number."""
    import math

    found: dict[str, Any] = {}
    for entry in entries:
        name, sep, value = (part.strip() for part in entry.partition("="))
        if not name or (values is str and (not sep or not value)):
            form = "CONTROLLER_JOINT=PLANT_JOINT" if values is str else "JOINT or JOINT=VALUE"
            raise ConfigError(f"entry {entry!r} is not of the form the key takes; expected {form}", file=file, key=key)
        if name in found:
            raise ConfigError(f"joint '{name}' is given twice", file=file, key=key)
        if values is str:
            found[name] = value
            continue
        try:
            number = float(value) if sep else 0.0
        except ValueError:
            number = math.nan
        if not (math.isfinite(number) and abs(number) <= MAX_MAGNITUDE):
            raise ConfigError(f"entry {entry!r}: the value must be a finite number [rad or m]", file=file, key=key)
        found[name] = number
    return found


def _numbers(value: Any) -> list[float]:
    """Every number in a config value (a number, a tuple of them, a tuple of tuples), none for other values."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, tuple):
        return [x for item in value for x in _numbers(item)]
    return [value]


def _check_value(meta: Any, value: Any, key: str, file: object) -> None:
    """A ConfigError naming the key if ``value`` breaks its field's rule: finite (unless the field allows
    inf), positive, ≥ 0, below a bound, one of its choices."""
    import math

    numbers = _numbers(value)
    for x in numbers:
        if math.isnan(x) or (math.isinf(x) and not meta.get("allow_inf")):
            raise ConfigError(f"must be a finite number, got {_shown(value)}", file=file, key=key)
        bound = meta.get("magnitude", MAX_MAGNITUDE)
        if math.isfinite(x) and abs(x) > bound:
            why = ("a state beyond the divergence bound has diverged before the first tick"
                   if "magnitude" in meta else "no robot's quantity in SI units is that large")
            raise ConfigError(f"must be at most {bound:g} in magnitude ({why}), got {_shown(value)}", file=file,
                              key=key)
    if "at_most" in meta and not all(x <= meta["at_most"] for x in numbers):
        raise ConfigError(f"must be at most {meta['at_most']:g}, got {_shown(value)}", file=file, key=key)
    if "length" in meta and value is not None and len(value) != meta["length"]:
        raise ConfigError(f"must be a list of {meta['length']} numbers, got {_shown(value)}", file=file, key=key)
    if meta.get("positive") and not all(x > 0 for x in numbers):
        raise ConfigError(f"must be positive, got {_shown(value)}", file=file, key=key)
    if meta.get("non_negative") and not all(x >= 0 for x in numbers):
        raise ConfigError(f"must be ≥ 0, got {_shown(value)}", file=file, key=key)
    if "below" in meta and not all(x < meta["below"] for x in numbers):
        low = "0" if meta.get("non_negative") else "-inf"
        raise ConfigError(f"must be in [{low}, {meta['below']:g}), got {_shown(value)}", file=file, key=key)
    if "pairs" in meta and value:
        pairs(value, key, meta["pairs"], file)
    choices = meta.get("choices") or (tuple(REGISTRIES[meta["registry"]]) if "registry" in meta else None)
    if choices and value is not None and value not in choices:
        raise ConfigError(f'"{value}" is not one of {list(choices)}', file=file, key=key)


def _shown(value: Any) -> str:
    return repr(list(value) if isinstance(value, tuple) else value)


def check(config: Config, prefix: str = "") -> Config:
    """Check every value of a built config against its field's rule (as :func:`from_dict` does for a file):
    for configs changed in code, by the command line's options or by a study. Returns the config."""
    node: Any = config
    file = getattr(config, "path", None)
    _check_section(node, prefix, file)
    return config


def _check_section(node: Any, prefix: str, file: object) -> None:
    metadata = {f.name: f.metadata for f in dataclasses.fields(node)}
    for name, value in children(node):
        if dataclasses.is_dataclass(value):
            _check_section(value, f"{prefix}{name}.", file)
        else:
            _check_value(metadata[name], value, prefix + name, file)


def _coerce(value: Any, hint: Any, key: str, file: object) -> Any:
    """Check ``value`` against a type hint; return it converted (lists → tuples, ints → floats)."""
    options = typing.get_args(hint) if typing.get_origin(hint) in (Union, types.UnionType) else (hint,)
    for option in options:
        ok, converted = _try(value, option)
        if ok:
            return converted
    raise ConfigError(f"expected {_describe(hint)}, got {value!r}", file=file, key=key)


def _try(value: Any, option: Any) -> tuple[bool, Any]:
    if option is type(None):
        return False, None  # TOML has no null; None is only ever a default
    if option is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return True, float(value)
        return False, None
    if option is str and isinstance(value, str):
        return True, value
    if option in (int, str, bool):
        ok = isinstance(value, option) and not (option is int and isinstance(value, bool))
        return ok, value
    if typing.get_origin(option) is tuple:
        (item,) = typing.get_args(option)[:1]
        if not isinstance(value, list) or not value:
            return False, None
        items = [_try(v, item) for v in value]
        if all(ok for ok, _ in items):
            return True, tuple(v for _, v in items)
        return False, None
    raise TypeError(f"unsupported config type {option}")


def _describe(hint: Any) -> str:
    names = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}
    options = typing.get_args(hint) if typing.get_origin(hint) in (Union, types.UnionType) else (hint,)
    parts = []
    for option in options:
        if option is type(None):
            continue
        if typing.get_origin(option) is tuple:
            item = typing.get_args(option)[0]
            inner = "lists of numbers" if typing.get_origin(item) is tuple else names[item].split(" ", 1)[1] + "s"
            parts.append(f"a non-empty list of {inner}")
        else:
            parts.append(names[option])
    return " or ".join(parts)


def as_dict(section: Any) -> Any:
    """A config (or one of its sections) as JSON-ready nested dicts, keyed as its TOML file is: every key
    and table, the blocks' tables (``observers.tosm``) under their keys, tuples as lists, paths as strings."""
    if dataclasses.is_dataclass(section) and not isinstance(section, type):
        found = dict(children(section))
        if isinstance(section, Config):
            found["path"] = section.path
        return {key: as_dict(value) for key, value in found.items()}
    if isinstance(section, tuple):
        return [as_dict(value) for value in section]
    if isinstance(section, Path):
        return str(section)
    return section


def to_toml(config: Config) -> str:
    """The config as a robot config file that :func:`load_config` reads back to an equal config (its
    ``path`` aside): every key that has a value, the paths it names made absolute."""
    base = config.path.parent if config.path else Path.cwd()

    def absolute(value: str) -> str:
        return str((base / value).resolve())

    resolved = dataclasses.replace(
        config,
        robot=dataclasses.replace(config.robot, urdf=None if config.robot.urdf is None else absolute(config.robot.urdf),
                                  mjcf=None if config.robot.mjcf is None else absolute(config.robot.mjcf),
                                  package_dirs=tuple(absolute(d) for d in config.robot.package_dirs),
                                  overlay=None if config.robot.overlay is None else absolute(config.robot.overlay)),
        trajectory=dataclasses.replace(config.trajectory, file=None if config.trajectory.file is None
                                       else absolute(config.trajectory.file)),
        plant=dataclasses.replace(config.plant, model=None if config.plant.model is None
                                  else absolute(config.plant.model)))
    lines = [f"name = {_toml_value(resolved.name)}"]

    def table(prefix: str, section: Any) -> None:
        scalars, nested = [], []
        for name, value in children(section):
            if dataclasses.is_dataclass(value):
                nested.append((f"{prefix}.{name}", value))
            elif value is not None and not (isinstance(value, tuple) and not value):
                scalars.append(f"{name} = {_toml_value(value)}")
        lines.extend(["", f"[{prefix}]", *scalars])
        for name, value in nested:
            table(name, value)

    for f in dataclasses.fields(resolved):
        value = getattr(resolved, f.name)
        if dataclasses.is_dataclass(value):
            table(f.name, value)
    return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    import json
    import math

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")) if not math.isfinite(value) \
            else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def plant_of(config: Config) -> PlantSection:
    """``[plant]`` with its engine decided: as the config states it; unset, MuJoCo for an MJCF robot (on
    the robot's own file, framework/plants/mujoco.py), else the framework's plant."""
    section = config.plant
    if section.engine is not None:
        return section
    return dataclasses.replace(section, engine="mujoco" if config.robot.mjcf is not None else "pinocchio")


#: The [plant] keys only the MuJoCo plant reads, and the integrators the framework's plant has.
MUJOCO_KEYS = ("model", "joint_map", "timestep")
PLANT_INTEGRATORS = ("RK4", "implicitfast")
#: The [trajectory] keys only one kind reads.
KIND_KEYS = {"file": "csv", "via_points": "quintic"}


def check_for_robot(config: Config, nv: int) -> None:
    """What a config can only be checked against once its robot is loaded, and what it states that its run
    would not read: every per-joint list has ``nv`` entries (used or not); no MuJoCo key on the framework's
    plant; no trajectory key of another kind. A ConfigError names the key."""
    _check_lengths(config, "", nv, config.path)
    engine = plant_of(config).engine
    if engine != "mujoco":
        for name in MUJOCO_KEYS:
            if getattr(config.plant, name) not in (None, ()):
                raise ConfigError(f'is read by the MuJoCo plant only, and [plant] engine is "{engine}" '
                                  '(set engine = "mujoco", or --plant mujoco)', file=config.path, key=f"plant.{name}")
        integrator = config.plant.integrator
        if integrator is not None and integrator not in PLANT_INTEGRATORS:
            raise ConfigError(f'"{integrator}" is MuJoCo\'s; the framework\'s plant integrates with one of '
                              f'{list(PLANT_INTEGRATORS)}', file=config.path, key="plant.integrator")
    for name, kind in KIND_KEYS.items():
        if getattr(config.trajectory, name) is not None and config.trajectory.kind != kind:
            raise ConfigError(f'is read only with kind = "{kind}", and trajectory.kind is "{config.trajectory.kind}"',
                              file=config.path, key=f"trajectory.{name}")


def _check_lengths(node: Any, prefix: str, nv: int, file: object) -> None:
    hints = typing.get_type_hints(type(node))
    for name, value in children(node):
        if dataclasses.is_dataclass(value):
            _check_lengths(value, f"{prefix}{name}.", nv, file)
        elif isinstance(value, tuple) and value and _is_per_joint(hints[name]):
            per_joint(value, nv, prefix + name, file)


def _is_per_joint(hint: Any) -> bool:
    options = typing.get_args(hint) if typing.get_origin(hint) in (Union, types.UnionType) else (hint,)
    return float in options and any(typing.get_origin(o) is tuple for o in options)


def per_joint(value: PerJoint, nv: int, key: str, file: object = None) -> tuple[float, ...]:
    """Expand a scalar to ``nv`` entries, or check a list has ``nv`` entries."""
    if isinstance(value, tuple):
        if len(value) != nv:
            raise ConfigError(f"expected {nv} entries (one per degree of freedom), got {len(value)}",
                              file=file, key=key)
        return value
    return (float(value),) * nv
