"""The command line as a person uses it: exit codes on the real command, Ctrl-C, pipes, and every bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from .conftest import ROOT


def framework(*arguments, cwd=None, timeout=300):
    """The real command in a subprocess: (exit code, stdout, stderr)."""
    result = subprocess.run([sys.executable, "-m", "framework", *map(str, arguments)], capture_output=True,
                            text=True, timeout=timeout, cwd=cwd)
    return result.returncode, result.stdout, result.stderr


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


UR5 = '[robot]\nexample_robot_data = "ur5"\n'


# -- exit codes on the real command ----------------------------------------------------------

def test_a_run_exits_0(tmp_path):
    code, out, err = framework("track", "--robot", "ur5", "--duration", "0.01", "--controller", "ctc",
                               "--out", tmp_path)
    assert code == 0 and "tracking rms" in out and "Traceback" not in err


def test_bad_input_exits_2_with_the_name_and_no_traceback(tmp_path):
    code, _, err = framework("track", "--robot", "nosuch", "--out", tmp_path)
    assert code == 2 and 'unknown robot "nosuch"' in err and "Traceback" not in err


@pytest.mark.slow
def test_a_diverging_run_exits_3_naming_time_and_joint(tmp_path):
    config = write(tmp_path, "unstable.toml", f'[robot]\nurdf = "{ROOT / "urdf" / "paper_2dof.urdf"}"\n'
                   '[controller]\nkp = 1e6\nkd = 1e5\ntorque_limits = false\n[simulation]\nduration = 0.3\n')
    code, _, err = framework("track", "--config", config, "--controller", "ctc", "--out", tmp_path / "out")
    assert code == 3 and "simulation diverged at t = " in err and "on joint 'joint" in err
    assert "Traceback" not in err


@pytest.mark.slow
def test_a_closed_pipe_ends_quietly():
    process = subprocess.Popen(f'"{sys.executable}" -m framework list-robots | head -2', shell=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = process.communicate(timeout=120)
    assert len(out.splitlines()) == 2 and err == "", err


@pytest.mark.slow
def test_a_long_run_writes_its_series_at_1_khz_unless_asked(tmp_path):
    for option, rows in ((None, 501), ("--every-tick", 5001), ("--no-series", None)):
        out = tmp_path / str(option)
        code, _, err = framework("track", "--robot", "ur5", "--duration", "0.5", "--controller", "ctc",
                                 "--out", out, *([option] if option else []))
        assert code == 0, err
        files = list(out.glob("*.npz"))
        if rows is None:
            assert not files
        else:
            assert len(np.load(files[0])["time"]) == rows  # 10 kHz control
    metrics = json.loads((tmp_path / "None" / "metrics.json").read_text())
    assert metrics["series"] == {"written": "decimated", "every_nth_tick": 10}


# -- bad input, each named -------------------------------------------------------------------

CASES = [
    (["track", "--robot", "ur5", "--urdf", "x.urdf"], "not allowed with argument --robot"),
    (["track", "--robot", "ur5", "--controller", "ctc,foo"], 'unknown controller "foo"; valid controllers are'),
    (["track", "--robot", "ur5", "--observer", "tosm,bar"], 'unknown observer "bar"; valid observers are'),
    (["track", "--robot", "ur5", "--counts-per-rev", "0"],
     "argument --counts-per-rev: must be a whole number ≥ 1, got '0'"),
    (["track", "--robot", "ur5", "--noise", "-1"],
     "argument --noise: must be a finite number ≥ 0 and ≤ 1 [rad], got '-1'"),
    (["track", "--robot", "ur5", "--delay", "-2"], "argument --delay: must be a whole number ≥ 0, got '-2'"),
    (["track", "--config", "nosuch.toml"], "nosuch.toml: config file not found"),
    (["track", "--config", ("c.toml", UR5 + "[uncertainty]\nmass_mismatch = 1.5\n")],
     "key 'uncertainty.mass_mismatch': must be in [0, 1), got 1.5"),
    (["track", "--config", ("c.toml", UR5 + 'urdf = "x.urdf"\n')],
     "key 'robot': give exactly one of 'urdf', 'mjcf' and 'example_robot_data'"),
    (["track", "--config", ("c.toml", UR5 + 'locked_joints = ["nosuch_joint"]\n')],
     "locked joint(s) ['nosuch_joint'] not in the model"),
    (["track", "--config", ("c.toml", UR5 + '[trajectory]\nkind = "quintic"\n')],
     "key 'trajectory.via_points': missing (needed by kind = \"quintic\")"),
    (["track", "--config", ("c.toml", UR5 + '[trajectory]\nkind = "csv"\nfile = "none.csv"\n')],
     "none.csv: reference CSV not found"),
    (["track", "--config", ("c.toml", UR5 + '[trajectory]\nkind = "csv"\nfile = "bad.csv"\n')],
     "line 1: expected the header time,shoulder_pan_joint"),
    (["track", "--urdf", ("bad.urdf", '<robot name="r"><link name="a"/><link name="b"/><joint name="j" '
                          'type="revolute"><parent link="a"/><child link="b"/><limit lower="1" upper="-1" '
                          'effort="1" velocity="1"/></joint></robot>')],
     "bad.urdf: joint 'j' has lower limit 1 above its upper limit -1"),
]


@pytest.mark.slow
@pytest.mark.parametrize("arguments,message", CASES)
def test_bad_input_is_refused_by_name_on_the_real_command(tmp_path, arguments, message):
    (tmp_path / "bad.csv").write_text("time,shoulder_pan_joint\n0,0\n")
    resolved = []
    for argument in arguments:
        if isinstance(argument, tuple):
            argument = write(tmp_path, *argument)
        resolved.append(argument)
    code, _, err = framework(*resolved, "--duration", "0.01", "--out", tmp_path / "out", cwd=tmp_path)
    assert code == 2 and message in err and "Traceback" not in err, err


# -- the paths a user takes -------------------------------------------------------------------

@pytest.mark.slow
def test_quintic_and_csv_references_run(tmp_path):
    quintic = write(tmp_path, "q.toml", UR5 + '[trajectory]\nkind = "quintic"\n'
                    "via_points = [[0, 0, 0, 0, 0, 0], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]]\nsegment_time = 0.5\n")
    times = np.linspace(0, 1, 11)
    rows = "\n".join(",".join([f"{t:g}"] + [f"{0.1 * np.sin(t):.6f}"] * 6) for t in times)
    write(tmp_path, "ref.csv", "time,shoulder_pan_joint,shoulder_lift_joint,elbow_joint,wrist_1_joint,"
                               "wrist_2_joint,wrist_3_joint\n" + rows + "\n")
    csv = write(tmp_path, "c.toml", UR5 + '[trajectory]\nkind = "csv"\nfile = "ref.csv"\n')
    for config in (quintic, csv):
        code, out, err = framework("track", "--config", config, "--duration", "0.5", "--controller",
                                   "ctc,proposed", "--observer", "tosm,fd", "--out", tmp_path / config.stem)
        assert code == 0, err
        metrics = json.loads((tmp_path / config.stem / "metrics.json").read_text())
        assert set(metrics["tracking"]) >= {"ctc_tosm", "ctc_fd", "proposed_tosm", "proposed_fd"}


@pytest.mark.slow
def test_gamma_sweep_writes_one_row_per_value(tmp_path):
    code, out, err = framework("gamma-sweep", "--values", "20,100", "--out", tmp_path)
    assert code == 0, err
    rows = json.loads((tmp_path / "gamma_sweep.json").read_text())
    gammas = [row["gamma"] for row in rows if row["controller"] == "proposed"]
    assert gammas == [20.0, 100.0]


@pytest.mark.slow
def test_list_robots_names_robots_not_study_files():
    code, out, err = framework("list-robots")
    names = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert code == 0 and "ur5" in names and "panda" in names and "gamma-sweep" not in names, err


def test_a_duration_that_is_not_positive_is_refused_by_name(tmp_path, capsys):
    from framework.cli import main

    for value in ("-1", "0", "inf", "nan", "1e400", "abc"):
        assert main(["track", "--robot", "ur5", "--duration", value, "--out", str(tmp_path)]) == 2
        expected = f"argument --duration: must be a finite number > 0 and ≤ 1e+12 [s], got '{value}'"
        assert expected in capsys.readouterr().err
