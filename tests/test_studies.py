"""Studies as data, on every backend: the same rows in process, on a LocalCluster and on a Dask cluster of
separate processes; nothing lost when a worker or the sweep itself is killed."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from framework.exceptions import ConfigError
from framework.studies.parameter_sweep import run_study
from framework.studies.study import load_study

from .conftest import ROOT

pytestmark = pytest.mark.slow

STUDY = """
[sweep]
base = "{base}"
controllers = ["ctc", "proposed"]
observers = ["tosm"]
n = {n}
seed = 5
batch_size = 2

[sweep.grid]
"onn.sliding_gain" = [20, 100]

[sweep.draw]
"uncertainty.position_friction" = {{uniform = [0.5, 2.0]}}
"onn.learning_rate" = {{log_uniform = [0.2, 1.0]}}
"""


def _study(tmp_path, duration=0.1, n=3):
    base = (ROOT / "robots" / "paper_2dof.toml").read_text()
    base = base.replace('urdf = "../urdf/paper_2dof.urdf"', f'urdf = "{ROOT / "urdf" / "paper_2dof.urdf"}"')
    base = base.replace("duration = 20.0", f"duration = {duration}")
    (tmp_path / "base.toml").write_text(base)
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(base="base.toml", n=n))
    return path


def test_a_study_is_its_grid_times_its_seeded_draws(tmp_path):
    study = load_study(_study(tmp_path))
    assert study.size == 6 and [p["onn.sliding_gain"] for p in study.grid_points] == [20.0, 100.0]
    first, again = study.parameters(4), load_study(_study(tmp_path)).parameters(4)
    assert first == again and first["onn.sliding_gain"] == 100.0  # scenario 4: grid point 1, draw 1
    assert study.parameters(1)["onn.learning_rate"] == study.parameters(4)["onn.learning_rate"]  # same draws
    assert 0.2 <= first["onn.learning_rate"] <= 1.0 and 0.5 <= first["uncertainty.position_friction"] <= 2.0
    config = study.config(4)
    assert config.onn.sliding_gain == 100.0 and config.onn.learning_rate == first["onn.learning_rate"]


@pytest.mark.parametrize("table,message", [
    ('[sweep]\nbase = "base.toml"\n[sweep.grid]\n"onn.nosuch" = [1]\n', '"onn.nosuch" is not a config key'),
    ('[sweep]\nbase = "base.toml"\n[sweep.grid]\n"onn.basis" = [1]\n', '"onn.basis" is not a numeric key'),
    ('[sweep]\nbase = "base.toml"\nn = 4\n', "key 'sweep.n'"),
    ('[sweep]\nbase = "base.toml"\n[sweep.draw]\n"onn.order" = {normal = [1, 2]}\n', "key 'sweep.draw.onn.order'"),
    ('[sweep]\nbase = "base.toml"\ncontrollers = ["pid"]\n', "key 'sweep.controllers'"),
    ('[sweep]\nbased = "base.toml"\n', "unknown key(s) ['based'] in [sweep]"),
])
def test_bad_study_files_are_refused_by_key(tmp_path, table, message):
    _study(tmp_path)
    path = tmp_path / "bad.toml"
    path.write_text(table)
    with pytest.raises(ConfigError, match=re_escape(message)):
        load_study(path)


def re_escape(text):
    import re

    return re.escape(text)


def test_in_process_and_a_local_cluster_write_the_same_csv(tmp_path):
    path = _study(tmp_path)
    alone = run_study(path, tmp_path / "alone", show_progress=False)
    cluster = run_study(path, tmp_path / "cluster", scheduler="local:2", show_progress=False)
    assert (tmp_path / "alone" / "sweep.csv").read_text() == (tmp_path / "cluster" / "sweep.csv").read_text()
    assert alone["runs"] == cluster["runs"] == 12 and cluster["backend"] == "local:2" and cluster["dashboard"]
    assert alone["summary"] == cluster["summary"]
    assert (tmp_path / "cluster" / "sweep.png").stat().st_size > 0


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_worker_killed_mid_sweep_costs_only_its_batch(tmp_path):
    path = _study(tmp_path, duration=0.4, n=4)
    expected = run_study(path, tmp_path / "undisturbed", show_progress=False)
    port = _free_port()
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--dashboard-address", ":0"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = [subprocess.Popen([dask, "worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1", "--no-nanny",
                                 "--name", f"w{i}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
               for i in range(2)]
    try:
        from dask.distributed import Client

        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        killed = []

        def kill_one(done):
            if not killed and done >= 4:  # two tasks in: kill a worker by its process id
                os.kill(workers[0].pid, signal.SIGKILL)
                killed.append(done)

        result = run_study(path, tmp_path / "cluster", scheduler=f"tcp://127.0.0.1:{port}", show_progress=False,
                           on_rows=kill_one)
        assert killed and workers[0].wait(timeout=10) is not None
    finally:
        for process in workers + [scheduler]:
            process.kill()
            process.wait()
    rows = (tmp_path / "cluster" / "sweep.csv").read_text().splitlines()
    keys = [tuple(line.split(",")[:3]) for line in rows[1:]]
    assert len(keys) == len(set(keys)) == 16  # every scenario and controller exactly once
    assert (tmp_path / "cluster" / "sweep.csv").read_text() == (tmp_path / "undisturbed" / "sweep.csv").read_text()
    assert result["summary"] == expected["summary"]


def test_a_killed_sweep_resumes_to_the_undisturbed_result(tmp_path):
    path = _study(tmp_path, duration=0.4, n=4)
    expected = run_study(path, tmp_path / "undisturbed", show_progress=False)
    out = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "framework", "sweep", "--config", str(path), "--out", str(out)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    csv = out / "sweep.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not csv.is_file() or csv.read_text().count("\n") < 5):
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    partial = csv.read_text().splitlines()
    assert 4 < len(partial) < 17, len(partial)  # killed halfway: some rows, readable, not all
    assert not json.loads((out / "sweep.json").read_text())["complete"]
    result = subprocess.run([sys.executable, "-m", "framework", "sweep", "--resume", str(out)], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert csv.read_text() == (tmp_path / "undisturbed" / "sweep.csv").read_text()
    resumed = json.loads((out / "sweep.json").read_text())
    assert resumed["complete"] and resumed["summary"] == expected["summary"]
    metrics = np.array([[float(x) for x in line.split(",")[6:8]] for line in csv.read_text().splitlines()[1:]])
    assert np.all(np.isfinite(metrics))


def test_diverged_runs_are_counted_and_left_out_of_the_ratios(tmp_path):
    path = _study(tmp_path)
    text = path.read_text().replace('"onn.sliding_gain" = [20, 100]', '"controller.kp" = [20, 1e12]')
    path.write_text(text)
    meta = run_study(path, tmp_path / "out", show_progress=False)
    stable, unstable = meta["summary"]
    assert meta["diverged"] == 6 and unstable["diverged"] == {"ctc": 3, "proposed": 3}
    assert unstable["scenarios"] == 0 and stable["scenarios"] == 3 and stable["diverged"] == {"ctc": 0, "proposed": 0}


def test_the_monte_carlo_sweep_runs_on_a_local_cluster_with_the_in_process_rows(tmp_path):
    """``sweep --robot ... --n N --scheduler local:2``: the draw is a study, so every backend runs it."""
    from framework.cli import main

    common = ["sweep", "--robot", "paper_2dof", "--n", "4", "--duration", "0.05", "--seed", "9"]
    assert main([*common, "--out", str(tmp_path / "alone")]) == 0
    assert main([*common, "--scheduler", "local:2", "--out", str(tmp_path / "cluster")]) == 0
    assert (tmp_path / "cluster" / "sweep.csv").read_bytes() == (tmp_path / "alone" / "sweep.csv").read_bytes()
    assert json.loads((tmp_path / "cluster" / "sweep.json").read_text())["backend"] == "local:2"


def test_a_benchmark_killed_before_its_first_row_resumes_and_its_out_is_reused(tmp_path):
    """robustness: a study whose sweep.csv is empty (SIGKILL before its first row) resumes from nothing, to the
    undisturbed benchmark's result; and the same --out runs a new benchmark."""
    from framework.cli import main

    out = tmp_path / "bench"
    argv = ["robustness", "--robots", "double_pendulum", "--draws", "2", "--modes", "ideal-10k", "--duration", "0.05"]
    assert main([*argv, "--out", str(out)]) == 0
    expected = json.loads((out / "robustness.json").read_text())
    study = out / "double_pendulum" / "ideal-10k"
    (study / "sweep.csv").write_text("")
    meta = json.loads((study / "sweep.json").read_text())
    (study / "sweep.json").write_text(json.dumps({key: meta[key] for key in ("study_file", "fingerprint")}
                                                 | {"complete": False}))
    (out / "robustness.json").unlink()
    assert main(["robustness", "--resume", str(out)]) == 0
    assert json.loads((out / "robustness.json").read_text())["overall"] == expected["overall"]
    (study / "sweep.csv").write_text("")
    assert main([*argv, "--out", str(out)]) == 0
    assert json.loads((out / "robustness.json").read_text())["overall"] == expected["overall"]
