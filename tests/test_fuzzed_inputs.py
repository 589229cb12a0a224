"""The cases a systematic fuzz of the command line found (crashes, hangs, allocations beyond memory, tracebacks,
bad input run as results, nonsense accepted): each now exits 2 naming the file, key or option at fault, with
no traceback, and without running (tests/test_properties.py generates such inputs at large)."""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from framework.cli import main

from .conftest import PAPER_CONFIG, PAPER_URDF, ROOT

LINK = ('<link name="{n}"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')
JOINT = ('<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 1 0"/>'
         '<limit lower="-1" upper="1" effort="10" velocity="1"/></joint>')


def _robot(*parts: str) -> str:
    return '<?xml version="1.0"?><robot name="r">' + "".join(parts) + "</robot>"


def _chain(n: int) -> str:
    return _robot('<link name="l0"/>', *(LINK.format(n=f"l{i}") for i in range(1, n + 1)),
                  *(JOINT.format(n=f"j{i}", p=f"l{i - 1}", c=f"l{i}") for i in range(1, n + 1)))


ONE = ('<link name="base"/>', LINK.format(n="a"), JOINT.format(n="j1", p="base", c="a"))
URDFS = {
    "cycle": (_robot('<link name="base"/>', LINK.format(n="a"), LINK.format(n="b"),
                     JOINT.format(n="j1", p="base", c="a"), JOINT.format(n="j2", p="a", c="b"),
                     JOINT.format(n="j3", p="b", c="a")),
              "link 'a' is the child of joints 'j1' and 'j3': a URDF is a tree"),
    "chain": (_chain(10_000), "10000 joints; at most 512 are supported"),
    "inertial without mass": (_robot(ONE[0], '<link name="a"><inertial><inertia ixx="0.01" ixy="0" ixz="0" '
                                              'iyy="0.01" iyz="0" izz="0.01"/></inertial></link>', ONE[2]),
                              "link 'a': its <inertial> has no <mass value=...>"),
    "inertial without inertia": (_robot(ONE[0], '<link name="a"><inertial><mass value="1"/></inertial></link>',
                                        ONE[2]), "link 'a': its <inertial> has no <inertia> ixx ixy ixz iyy iyz izz"),
    "mass NaN": (_robot(ONE[0], LINK.format(n="a").replace('value="1"', 'value="nan"'), ONE[2]),
                 "link 'a': <mass value=\"nan\">: not a finite number"),
    "izz NaN": (_robot(ONE[0], LINK.format(n="a").replace('izz="0.01"', 'izz="nan"'), ONE[2]),
                "link 'a': <inertia izz=\"nan\">: not a finite number"),
    "negative damping": (_robot(ONE[0], ONE[1], ONE[2].replace("</joint>", '<dynamics damping="-1"/></joint>')),
                         "joint 'j1': <dynamics damping=\"-1\">: must be ≥ 0"),
    "zero axis": (_robot(ONE[0], ONE[1], ONE[2].replace('xyz="0 1 0"', 'xyz="0 0 0"')),
                  "joint 'j1': <axis xyz=\"0 0 0\">: not a direction"),
}


@pytest.mark.parametrize("name", sorted(URDFS))
def test_a_broken_robot_description_is_refused_by_element(name, tmp_path, capsys):
    text, message = URDFS[name]
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    code = main(["track", "--urdf", str(path), "--duration", "0.01", "--workers", "1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err


def _config(tmp_path: Path, *lines: str, name: str = "robot.toml") -> str:
    """The paper's config, 0.05 s long, with ``lines`` (``[table]`` headers and ``key = value``) appended."""
    text = PAPER_CONFIG.read_text().replace('urdf = "../urdf/paper_2dof.urdf"', f'urdf = "{PAPER_URDF}"')
    tables: dict[str, list[str]] = {}
    current = ""
    for line in lines:
        if line.startswith("["):
            current = line.strip("[]")
        else:
            tables.setdefault(current, []).append(line)
    for table, entries in tables.items():
        keys = {entry.split("=")[0].strip() for entry in entries}
        out, inside = [], False
        for row in text.splitlines():
            header = row.split("#")[0].strip()
            if header.startswith("["):
                inside = header == f"[{table}]"
            if inside and "=" in row and row.split("=")[0].strip() in keys:
                continue
            out.append(row)
            if header == f"[{table}]":
                out += entries
        if f"[{table}]" not in text:
            out += [f"[{table}]", *entries]
        text = "\n".join(out) + "\n"
    path = tmp_path / name
    path.write_text(text.replace("duration = 20.0", "duration = 0.05"))
    return str(path)


CONFIGS = [  # (lines of the config, what the error says)
    (["[observers.tosm]", "substeps = 1000000000"], "key 'observers.tosm.substeps': must be at most 1000"),
    (["[observers.sosm]", "substeps = 1000000000"], "key 'observers.sosm.substeps': must be at most 1000"),
    (["[sensor]", "delay = 1000000000"], "key 'sensor.delay': a delay of 1000000000 samples is not shorter than"),
    (["[initial_state]", "velocity = 1e308"], "key 'initial_state.velocity': must be at most 1e+06 in magnitude"),
    (["[initial_state]", "position_error = nan"], "key 'initial_state.position_error': must be a finite number"),
    (["[trajectory]", "amplitude = [inf, 1.0]"], "key 'trajectory.amplitude': must be a finite number"),
    (["[trajectory]", "ramp_time = -1.0"], "key 'trajectory.ramp_time': must be ≥ 0"),
    (["[trajectory]", "ramp_time = 1e-300"], "key 'trajectory': the reference's acceleration is nan on joint"),
    (["[trajectory]", 'file = "missing.csv"'], "key 'trajectory.file': is read only with kind = \"csv\""),
    (["[uncertainty]", "payload_mass = nan"], "key 'uncertainty.payload_mass': must be a finite number"),
    (["[uncertainty]", "payload_mass = -1.0"], "key 'uncertainty.payload_mass': must be ≥ 0"),
    (["[uncertainty]", "viscous_friction = -1.0"], "key 'uncertainty.viscous_friction': must be ≥ 0"),
    (["[uncertainty]", "payload_offset = [1.0, 2.0]"], "key 'uncertainty.payload_offset': must be a list of 3"),
    (["[uncertainty]", "stiction_band = inf"], "key 'uncertainty.stiction_band': must be a finite number"),
    (["[onn]", "learning_rate = nan"], "key 'onn.learning_rate': must be a finite number"),
    (["[onn]", "learning_rate = [1.0, 2.0, 3.0]"], "key 'onn.learning_rate': expected 2 entries"),
    (["[observers.sosm]", "k1 = [1.0, 2.0, 3.0]"], "key 'observers.sosm.k1': expected 2 entries"),
    (["[observers]", "uncertainty_bound = inf"], "key 'observers.uncertainty_bound': must be a finite number"),
    (["[simulation]", "metrics_start = nan"], "key 'simulation.metrics_start': must be a finite number"),
    (["[simulation]", "duration = 1e308"], "key 'simulation.duration': must be at most 1e+12 in magnitude"),
    (["[simulation]", "duration = 1e9"], "needs 2.56 PiB; this machine has"),
    (["[simulation]", "plant_step = 1e-300"], "key 'simulation.plant_step': plant_step = 1e-300 s makes"),
    (["[sensor]", "stuck_duration = -1.0"], "key 'sensor.stuck_duration': must be ≥ 0"),
    (["[sensor]", "noise = nan"], "key 'sensor.noise': must be a finite number"),
    (["[plant]", 'model = "plant.xml"'], "key 'plant.model': is read by the MuJoCo plant only"),
    (["[controller]", "kp = 1e308"], "key 'controller.kp': must be at most 1e+12 in magnitude"),
]


@pytest.mark.parametrize("lines,message", CONFIGS, ids=[c[0][-1] for c in CONFIGS])
def test_a_bad_config_value_is_refused_by_key_before_any_run(lines, message, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["track", "--config", _config(tmp_path, *lines), "--workers", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err
    assert "robot.toml" in err or "PiB" in err  # the file named (the memory check names the run's size)
    assert not (out / "metrics.json").exists()


OPTIONS = [  # (a command line, what argparse or the command says)
    (["track", "--robot", "ur5", "--duration", "inf"], "argument --duration: must be a finite number > 0"),
    (["track", "--robot", "ur5", "--duration", "1e308"], "argument --duration: must be a finite number > 0 and ≤"),
    (["reproduce", "--duration", "1e308"], "argument --duration"),
    (["check-defaults", "--duration", "nan"], "argument --duration"),
    (["compare", "--config", str(PAPER_CONFIG), "--duration", "-1"], "argument --duration"),
    (["compare", "--config", str(PAPER_CONFIG), "--duration", "0"], "argument --duration"),
    (["robustness", "--duration", "inf"], "argument --duration"),
    (["sweep", "--robot", "ur5", "--n", "2", "--duration", "1e308"], "argument --duration"),
    (["track", "--robot", "ur5", "--rate", "inf"], "argument --rate"),
    (["track", "--robot", "ur5", "--rate", "1e9"], "argument --rate: must be a finite number > 0 and ≤ 1e+06"),
    (["track", "--robot", "ur5", "--seed", "-1"], "argument --seed: must be a whole number ≥ 0"),
    (["track", "--robot", "ur5", "--noise", "nan"], "argument --noise"),
    (["track", "--robot", "ur5", "--noise", "inf"], "argument --noise"),
    (["track", "--robot", "ur5", "--workers", "0"], "argument --workers: must be a whole number ≥ 1"),
    (["sweep", "--robot", "ur5", "--n", "2", "--threads", "0"], "argument --threads"),
    (["sweep", "--robot", "ur5", "--n", "0"], "argument --n: must be a whole number ≥ 1"),
    (["sweep", "--robot", "ur5", "--n", "1000000000"], "needs"),
    (["robustness", "--draws", "1000000000"], "needs"),
    (["gamma-sweep", "--values", "abc"], "argument --values: must be a finite number > 0"),
    (["gamma-sweep", "--values", "nan,-5,0"], "argument --values"),
    (["gamma-sweep", "--values", "1,,2"], "argument --values: must be comma-separated numbers"),
    (["robustness", "--robots", ""], "argument --robots: must be comma-separated names"),
    (["track", "--robot", "ur5", "--controller", "ctc,,proposed"], "argument --controller"),
    (["track", "--robot", "ur5", "--out", ""], "--out is empty"),
    (["track", "--robot", "ur5", "--out", "/dev/null"], "--out /dev/null: exists and is not a directory"),
    (["sweep", "--robot", "ur5", "--n", "2", "--scheduler", "local:100000"],
     "argument --scheduler: local:N needs a whole number of worker processes N from 1 to"),
    (["robustness", "--scheduler", "local:0"], "argument --scheduler: local:N needs a whole number"),
    (["robustness", "--scheduler", "local:two"], "argument --scheduler: local:N needs a whole number"),
    (["sweep", "--robot", "ur5", "--n", "2", "--scheduler", "tcp://host"],
     "argument --scheduler: tcp://HOST:PORT needs a host and a port from 1 to 65535"),
    (["sweep", "--robot", "ur5", "--n", "2", "--scheduler", "tcp://host:99999"], "argument --scheduler: tcp://"),
    (["robustness", "--scheduler", "udp://host:1"], "argument --scheduler: must be local:N or tcp://HOST:PORT"),
    (["robustness", "--plant-model", "plant.xml"], "unrecognized arguments: --plant-model"),
    (["robustness", "--joint-map", "a=b"], "unrecognized arguments: --joint-map"),
    (["check-defaults", "--robots", "ur5,panda", "--plant", "mujoco", "--plant-model", str(PAPER_URDF)],
     "--plant-model and --joint-map describe one robot's plant, and --robots names 2 robots"),
]


@pytest.mark.parametrize("argv,message", OPTIONS, ids=[" ".join(o[0][:1] + o[0][-2:]) for o in OPTIONS])
def test_a_bad_option_is_refused_by_name(argv, message, tmp_path, capsys):
    if "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out")]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_the_scheduler_bound_is_cores_times_a_small_factor(capsys):
    """local:N is refused beyond WORKERS_PER_CORE workers per core of this machine, and accepted up to it."""
    from framework.cli_types import WORKERS_PER_CORE, cores, scheduler

    most = WORKERS_PER_CORE * cores()
    assert scheduler(f"local:{most}") == f"local:{most}" and scheduler("local:1") == "local:1"
    assert main(["sweep", "--robot", "ur5", "--n", "2", "--scheduler", f"local:{most + 1}"]) == 2
    assert f"from 1 to {most} ({WORKERS_PER_CORE} per core of this machine's {cores()})" in capsys.readouterr().err


SCHEDULERS = st.one_of(
    st.builds("local:{}".format, st.one_of(st.integers(-10 ** 6, 10 ** 6).map(str), st.text(max_size=6))),
    st.builds("tcp://{}:{}".format, st.text(max_size=6), st.one_of(st.integers(-10, 10 ** 6).map(str),
                                                                   st.text(max_size=4))),
    st.text(max_size=12))


@settings(max_examples=300, deadline=None)
@given(text=SCHEDULERS)
def test_every_scheduler_value_is_a_cluster_this_machine_runs_or_refused_by_name(text):
    """Whatever --scheduler is given, argparse returns local:N with 1 ≤ N ≤ WORKERS_PER_CORE × the cores, or
    tcp://HOST:PORT with a host and a port in 1–65535, or ends with exit 2 naming the option."""
    from framework.cli import build_parser
    from framework.cli_types import WORKERS_PER_CORE, cores

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            value = build_parser().parse_args(["sweep", "--robot", "ur5", "--n", "2", f"--scheduler={text}"]).scheduler
    except SystemExit as stop:
        assert stop.code == 2 and "argument --scheduler: " in err.getvalue(), (text, err.getvalue())
        return
    if value.startswith("local:"):
        assert 1 <= int(value[6:]) <= WORKERS_PER_CORE * cores(), value
    else:
        host, _, port = value[len("tcp://"):].rpartition(":")
        assert value.startswith("tcp://") and host and 1 <= int(port) <= 65535, value


def test_every_option_robustness_advertises_is_one_it_takes(capsys):
    """--help lists no plant-file option (a plant file is one robot's and cannot be perturbed); each option it
    lists parses."""
    assert main(["robustness", "--help"]) == 0
    text = capsys.readouterr().out
    assert "--plant-model" not in text and "--joint-map" not in text and "--plant-timestep" in text


def test_an_out_below_a_file_or_an_existing_file_is_refused_before_the_first_tick(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    for out, message in ((afile, "exists and is not a directory"), (afile / "below", f"{afile} is not a directory")):
        assert main(["track", "--robot", "ur5", "--duration", "0.01", "--out", str(out)]) == 2
        assert message in capsys.readouterr().err


def test_files_that_are_not_utf8_are_refused_by_name(tmp_path, capsys):
    latin = tmp_path / "latin.toml"
    latin.write_bytes(PAPER_CONFIG.read_bytes() + b"\n# caf\xe9\n")
    assert main(["track", "--config", str(latin), "--out", str(tmp_path / "o")]) == 2
    assert f"{latin}: not UTF-8 text" in capsys.readouterr().err
    (tmp_path / "ref.csv").write_bytes(b"time,joint1,joint2\n0,0,0\n1,0,0\n2,0,\xe9\n")
    config = _config(tmp_path, "[trajectory]", 'kind = "csv"', 'file = "ref.csv"', "amplitude = 1.0")
    assert main(["track", "--config", config, "--out", str(tmp_path / "o")]) == 2
    assert "ref.csv: not UTF-8 text" in capsys.readouterr().err


def test_every_joint_locked_is_refused(tmp_path, capsys):
    config = _config(tmp_path, "[robot]", 'locked_joints = ["joint1", "joint2"]')
    assert main(["track", "--config", config, "--out", str(tmp_path / "o")]) == 2
    assert "locking ['joint1', 'joint2'] leaves no joint that moves" in capsys.readouterr().err


STUDIES = [  # (the [sweep] table's text, what the error says)
    ('sweep = 5\n', "key 'sweep': expected a table, got 5"),
    ('[sweep]\nbase = "robot.toml"\nbatch_size = 0\n', "key 'sweep.batch_size': expected a whole number ≥ 1, got 0"),
    ('[sweep]\nbase = "robot.toml"\nbatch_size = -1\n', "key 'sweep.batch_size': expected a whole number ≥ 1"),
    ('[sweep]\nbase = "robot.toml"\n[sweep.grid]\n"onn.sliding_gain" = [nan]\n', "must be a finite number"),
    ('[sweep]\nbase = "robot.toml"\n[sweep.grid]\n"onn.sliding_gain" = [-5.0]\n', "must be positive"),
    ('[sweep]\nbase = "robot.toml"\nn = 2\n[sweep.draw]\n"controller.kp" = {uniform = [5.0, 1.0]}\n', "low ≤ high"),
    ('[sweep]\nbase = "robot.toml"\nn = 1000000000\n[sweep.draw]\n"controller.kp" = {uniform = [1.0, 2.0]}\n',
     "1,000,000,000 scenarios"),
    ('[sweep]\nbase = "robot.toml"\n[sweep.grid]\n' + "".join(
        f'"{key}" = [{", ".join(str(1.0 + i) for i in range(100))}]\n' for key in (
            "onn.sliding_gain", "onn.learning_rate", "controller.kp", "controller.kd", "onn.leakage",
            "onn.error_range")), "1,000,000,000,000 grid points"),
]


@pytest.mark.parametrize("text,message", STUDIES, ids=[f"study{i}" for i in range(len(STUDIES))])
def test_a_bad_study_is_refused_by_key_before_anything_is_allocated(text, message, tmp_path, capsys):
    _config(tmp_path)
    (tmp_path / "study.toml").write_text(text)
    code = main(["sweep", "--config", str(tmp_path / "study.toml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err


@pytest.mark.parametrize("option", ["--duration 5", "--seed 1", "--controller ctc,proposed", "--observer tosm",
                                    "--lock joint1", "--rate 500", "--plant mujoco", "--n 3"])
def test_an_option_a_study_file_does_not_use_is_refused(option, tmp_path, capsys):
    """A study file sets its runs in its [sweep] table and base config: an option that would be ignored is refused
    by name."""
    _config(tmp_path)
    (tmp_path / "study.toml").write_text('[sweep]\nbase = "robot.toml"\n')
    assert main(["sweep", "--config", str(tmp_path / "study.toml"), *option.split(), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{option.split()[0]}: not used here (a study file sets them" in err, err
    assert not (tmp_path / "o").exists()


SETTINGS = {"robots": ["double_pendulum"], "draws": 1, "modes": ["ideal-10k"], "duration": 0.05,
            "plant": [None, None, None, None], "identified": False}


@pytest.mark.parametrize("key,value,message", [
    ("robots", [1], "key 'robots': expected a non-empty list of robot names, none twice, got [1]"),
    ("robots", [], "key 'robots': expected a non-empty list of robot names"),
    ("robots", ["ur5", "ur5"], "key 'robots': expected a non-empty list of robot names, none twice"),
    ("robots", "ur5", "key 'robots': expected a non-empty list"),
    ("draws", "20", "key 'draws': expected a whole number from 1 to 1000000, got \"20\""),
    ("draws", 0, "key 'draws': expected a whole number from 1"),
    ("draws", True, "key 'draws': expected a whole number"),
    ("draws", 2.5, "key 'draws': expected a whole number"),
    ("duration", "5", "key 'duration': expected a number of seconds > 0"),
    ("duration", -1, "key 'duration': expected a number of seconds > 0"),
    ("duration", False, "key 'duration': expected a number"),
    ("modes", ["ideal-1M"], "key 'modes': expected a non-empty list of sensing modes from ['ideal-10k'"),
    ("modes", [], "key 'modes': expected a non-empty list of sensing modes"),
    ("plant", ["rk9", None, None, None], "key 'plant': expected [engine, null, null, timestep]"),
    ("plant", [None, "plant.xml", None, None], "key 'plant': expected [engine, null, null, timestep]"),
    ("plant", [None, None, None, 0], "key 'plant': expected [engine, null, null, timestep]"),
    ("plant", "mujoco", "key 'plant': expected [engine, null, null, timestep]"),
    ("identified", "yes", "key 'identified': expected true or false, got \"yes\""),
    ("seed", 3, "the benchmark's settings.json is damaged (unknown keys ['seed'])"),
    ("draws", None, "the benchmark's settings.json is damaged (no ['draws'])"),
])
def test_a_damaged_settings_json_is_refused_by_key(key, value, message, tmp_path, capsys):
    settings = dict(SETTINGS)
    if key == "draws" and value is None:
        del settings["draws"]
    else:
        settings[key] = value
    (tmp_path / "settings.json").write_text(json.dumps(settings))
    assert main(["robustness", "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'settings.json'}: {message}" in err and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["settings.json"]  # nothing run, nothing written


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    folder = tmp_path_factory.mktemp("finished")
    _config(folder)
    (folder / "study.toml").write_text('[sweep]\nbase = "robot.toml"\ncontrollers = ["ctc"]\n'
                                       '[sweep.grid]\n"controller.kp" = [20.0, 40.0]\n')
    assert main(["sweep", "--config", str(folder / "study.toml"), "--out", str(folder / "out")]) == 0
    return folder / "out"


@pytest.mark.parametrize("text,message", [
    ("", "the study's sweep.json is damaged (empty)"),
    ("{not json", "the study's sweep.json is damaged"),
    ("[1, 2]", "the study's sweep.json is damaged (not a JSON object)"),
    ("{}", "the study's sweep.json is damaged (no 'study_file')"),
    ('{"study_file": "S", "fingerprint": "f", "complete": "yes"}', "key 'complete': expected true or false, got"),
    ('{"study_file": "S", "fingerprint": "f", "backend": 2}', "key 'backend': expected a name, got 2"),
])
def test_a_damaged_resume_file_is_refused_by_name(text, message, finished, tmp_path, capsys):
    damaged = tmp_path / "damaged"
    shutil.copytree(finished, damaged)
    study_file = json.loads((finished / "sweep.json").read_text())["study_file"]
    (damaged / "sweep.json").write_text(text.replace('"S"', json.dumps(study_file)))
    assert main(["sweep", "--resume", str(damaged)]) == 2
    err = capsys.readouterr().err
    assert f"{damaged / 'sweep.json'}: {message}" in err and "Traceback" not in err, err


@pytest.mark.parametrize("left", ["", "cut header", "header"])
def test_a_study_killed_before_its_first_row_resumes_from_nothing(left, finished, tmp_path, capsys):
    """SIGKILL before the first task's rows leaves sweep.csv empty, or its header whole or cut: a study with no
    finished row, resumed as such, to the rows of an undisturbed run."""
    study = tmp_path / "study"
    shutil.copytree(finished, study)
    expected = (finished / "sweep.csv").read_text()
    header = expected.splitlines(keepends=True)[0]
    (study / "sweep.csv").write_text({"": "", "cut header": header[: len(header) // 2], "header": header}[left])
    meta = json.loads((study / "sweep.json").read_text())
    (study / "sweep.json").write_text(json.dumps({key: meta[key] for key in ("study_file", "fingerprint")}
                                                 | {"complete": False}))
    assert main(["sweep", "--resume", str(study)]) == 0, capsys.readouterr().err
    assert (study / "sweep.csv").read_text() == expected
    assert json.loads((study / "sweep.json").read_text())["complete"] is True


def test_metrics_json_is_strict_json_and_tables_show_no_nan(tmp_path, capsys):
    """A run that diverges has NaN and inf among its numbers: metrics.json holds null there, the table a dash."""
    config = _config(tmp_path, "[controller]", "kp = 1e9")
    assert main(["track", "--config", config, "--workers", "1", "--out", str(tmp_path / "out")]) == 3
    out = capsys.readouterr().out
    text = (tmp_path / "out" / "metrics.json").read_text()
    metrics = json.loads(text, parse_constant=lambda constant: pytest.fail(f"bare {constant} in metrics.json"))
    assert metrics["diverged"] or metrics["limits_left"]
    assert not re.search(r"\bnan\b|\binf\b", out), out


def test_no_series_says_none_are_written(tmp_path, capsys):
    assert main(["track", "--robot", "double_pendulum", "--duration", "0.02", "--workers", "1", "--no-series",
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert ".npz" not in out and not list(tmp_path.glob("*.npz"))
    assert (ROOT / "MUJOCO_LOG.TXT").exists() is False
