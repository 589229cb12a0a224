"""A logged motion: sample times, measured joint positions and commanded torques, from a run or from a file.

What identification reads is what an arm measures and commands, nothing else: the encoder positions and the
torque the controller sent. Three sources give it:

* a run of the framework (:func:`from_log`): its ``measured_position`` and ``torque``;
* a run's ``.npz`` (``SimulationLog.save_npz``; ``track --every-tick`` writes one per run);
* a CSV from a real arm: a header ``time`` then ``position:JOINT`` and ``torque:JOINT`` for every joint of the
  robot (in any order), one row per sample, time in s, positions in rad or m, torques in N·m or N.

The torque of row k is taken to act from t_k until the next sample, as a drive holds a command. Samples
should be evenly spaced; a log with jitter (steps within ``JITTER`` of their median) is interpolated linearly
onto an even grid of its mean step, and a log with a gap (a step beyond that) is refused, naming the line.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..exceptions import InputError
from ..log import SimulationLog
from ..model import RobotModel

#: Sample steps within this share of their median count as even (jitter); beyond it, the log has a gap.
JITTER = 0.5
#: The fewest samples a motion has.
MIN_SAMPLES = 10
#: The arrays a run's .npz must hold for identification.
NPZ_KEYS = ("time", "measured_position", "torque", "joint_names")


class Motion(NamedTuple):
    """A motion as identification reads it (every array one row per sample).

    Attributes:
        time: Evenly spaced sample times [s] (T,).
        position: Measured joint coordinates [rad or m] (T, nv), continuous joints unwrapped.
        torque: Commanded torque [N·m or N] (T, nv), held from each sample to the next.
        source: Where it came from, for messages and reports.
    """

    time: np.ndarray
    position: np.ndarray
    torque: np.ndarray
    source: str

    @property
    def step(self) -> float:
        """The sample step [s]."""
        return float(self.time[1] - self.time[0])


def joint_coordinates(model: RobotModel, configurations: np.ndarray) -> np.ndarray:
    """Joint coordinates (T, nv) of configuration rows (T, nq): the identity on vector-space joints, a continuous
    joint's (cos θ, sin θ) as θ, unwrapped along the rows."""
    q = np.asarray(configurations, dtype=float)
    if model.nq == model.nv:
        return q - model.neutral()
    theta = np.empty((len(q), model.nv))
    pm = model.model
    for j in range(1, pm.njoints):
        joint = pm.joints[j]
        if joint.nv == 0:
            continue
        iq, iv = joint.idx_q, joint.idx_v
        if joint.nq == 2 and joint.nv == 1:
            theta[:, iv] = np.unwrap(np.arctan2(q[:, iq + 1], q[:, iq]))
        elif joint.nq == joint.nv:
            theta[:, iv:iv + joint.nv] = q[:, iq:iq + joint.nq] - model.neutral()[iq:iq + joint.nq]
        else:
            raise InputError(f"joint '{pm.names[j]}' ({joint.shortname()}) has no joint coordinates to identify on")
    return theta


def _checked(time: np.ndarray, position: np.ndarray, torque: np.ndarray, source: str,
             lines: list[int] | None = None) -> Motion:
    """The motion, its samples evened out where they jitter; an InputError naming ``source`` for too few samples,
    values that are not finite, a time that does not increase or a gap."""
    def where(row: int) -> str:
        return f"line {lines[row]}" if lines is not None else f"sample {row}"

    if len(time) < MIN_SAMPLES:
        raise InputError(f"{source}: {len(time)} samples; identification needs at least {MIN_SAMPLES}")
    for name, values in (("time", time), ("position", position), ("torque", torque)):
        if not np.all(np.isfinite(values)):
            row = int(np.argwhere(~np.isfinite(np.atleast_2d(values.T).T))[0][0])
            raise InputError(f"{source}: {where(row)}: a {name} that is not a finite number")
    steps = np.diff(time)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{source}: {where(row)}: time must increase strictly")
    median = float(np.median(steps))
    off = np.abs(steps - median) > JITTER * median
    if np.any(off):
        row = int(np.argmax(off)) + 1
        raise InputError(f"{source}: {where(row)}: a step of {steps[row - 1]:.6g} s where the log's is {median:.6g} "
                         "s (a gap, or several rates in one log): give evenly spaced samples")
    if np.max(np.abs(steps - median)) > 1e-9 * max(median, 1e-300) + 1e-12:  # jitter: onto an even grid
        mean = float(time[-1] - time[0]) / (len(time) - 1)
        even = time[0] + mean * np.arange(len(time))
        position = np.column_stack([np.interp(even, time, position[:, j]) for j in range(position.shape[1])])
        torque = np.column_stack([np.interp(even, time, torque[:, j]) for j in range(torque.shape[1])])
        time = even
    return Motion(np.asarray(time, dtype=float), np.asarray(position, dtype=float), np.asarray(torque, dtype=float),
                  source)


def from_log(log: SimulationLog, model: RobotModel, source: str = "the run") -> Motion:
    """The motion of a run: its encoder samples and commanded torques (a run that diverged is refused)."""
    if log.diverged is not None:
        raise InputError(f"{source}: {log.diverged}: a run that diverged is no motion to identify from")
    return _checked(log.time, joint_coordinates(model, log.measured_position), log.torque, source)


def read_npz(path: str | Path, model: RobotModel) -> Motion:
    """A run's ``.npz`` (``SimulationLog.save_npz``), checked against ``model``'s joints."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: log file not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [key for key in NPZ_KEYS if key not in data.files]
            if missing:
                raise InputError(f"{path}: not a run's series: no {missing} (a run's .npz holds {list(NPZ_KEYS)} "
                                 "among others)")
            arrays: dict[str, Any] = {key: np.array(data[key]) for key in NPZ_KEYS}
            diverged = bool(data["diverged"]) if "diverged" in data.files else False
            message = str(data["diverged_message"]) if "diverged_message" in data.files else ""
    except InputError:
        raise
    except (OSError, ValueError, EOFError) as err:
        raise InputError(f"{path}: not a readable .npz ({err})") from None
    if diverged:
        raise InputError(f"{path}: the run diverged ({message}): no motion to identify from")
    names = tuple(str(n) for n in arrays["joint_names"].tolist())
    if names != model.dof_names:
        raise InputError(f"{path}: the run's joints {list(names)} are not the robot's {list(model.dof_names)}")
    time, q, tau = (np.asarray(arrays[k], dtype=float) for k in ("time", "measured_position", "torque"))
    if time.ndim != 1 or q.shape != (len(time), model.nq) or tau.shape != (len(time), model.nv):
        raise InputError(f"{path}: expected time (T,), measured_position (T, {model.nq}) and torque (T, {model.nv}); "
                         f"got {time.shape}, {q.shape} and {tau.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError(f"{path}: a measured position that is not a finite number")
    return _checked(time, joint_coordinates(model, q), tau, str(path))


def read_csv(path: str | Path, model: RobotModel) -> Motion:
    """A CSV of time, encoder positions and commanded torques (module docstring), checked against ``model``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: log file not found")
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            rows = [(line, row) for line, row in enumerate(csv.reader(stream), start=1)
                    if row and not row[0].lstrip().startswith("#")]
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text") from None
    except (OSError, csv.Error) as err:
        raise InputError(f"{path}: cannot be read ({err})") from None
    if not rows:
        raise InputError(f"{path}: empty log")
    header_line, header = rows[0]
    header = [name.strip() for name in header]
    joints = model.dof_names
    expected = ["time"] + [f"position:{j}" for j in joints] + [f"torque:{j}" for j in joints]
    form = f"time, then position:JOINT and torque:JOINT for each of {list(joints)}"
    unknown = [name for name in header if name not in expected]
    repeated = sorted({name for name in header if header.count(name) > 1})
    missing = [name for name in expected if name not in header]
    if unknown or repeated or missing:
        what = (f"unknown column {unknown[0]!r}" if unknown else f"column {repeated[0]!r} given twice" if repeated
                else f"no column {missing[0]!r}")
        raise InputError(f"{path}: line {header_line}: {what}; expected the header {form}")
    data = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(f"{path}: line {line}: expected {len(header)} values, got {len(row)}")
        try:
            data.append([float(x) for x in row])
        except ValueError:
            raise InputError(f"{path}: line {line}: not a number in {row}") from None
    if not data:
        raise InputError(f"{path}: a header and no samples")
    table = np.array(data)
    column = {name: i for i, name in enumerate(header)}
    time = table[:, column["time"]]
    position = table[:, [column[f"position:{j}"] for j in joints]]
    torque = table[:, [column[f"torque:{j}"] for j in joints]]
    return _checked(time, position, torque, str(path), lines=[line for line, _ in rows[1:]])


def read_motion(path: str | Path, model: RobotModel) -> Motion:
    """A logged motion from a ``.npz`` (a run's series) or a ``.csv`` (an arm's log), by its suffix."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        return read_npz(path, model)
    if path.suffix.lower() == ".csv":
        return read_csv(path, model)
    raise InputError(f"{path}: a log is a run's .npz or a .csv of time, positions and torques; got a "
                     f"'{path.suffix or 'suffixless'}' file")


def write_csv(path: str | Path, motion: Motion, joint_names: tuple[str, ...]) -> None:
    """``motion`` as the CSV :func:`read_csv` reads (to hand a simulated log to another tool, or back)."""
    header = ["time"] + [f"position:{j}" for j in joint_names] + [f"torque:{j}" for j in joint_names]
    table = np.column_stack([motion.time, motion.position, motion.torque])
    with Path(path).open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows([[repr(float(x)) for x in row] for row in table])
