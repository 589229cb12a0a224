"""A built wheel carries the robot configs and descriptions: the main jobs run from any directory."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from .conftest import ROOT

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The project built as a wheel and installed (without dependencies: this environment's serve) into a
    folder of its own, put first on the path of the commands below."""
    folder = tmp_path_factory.mktemp("wheel")
    # Built from a copy of the tree: setuptools leaves a build/ folder beside the sources it builds.
    source = folder / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv", ".ci-venv", "build", "results",
                                                                "*.egg-info", "__pycache__", ".pytest_cache"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", str(source),
                    "-w", str(folder / "dist")], check=True, timeout=600)
    (wheel,) = (folder / "dist").glob("*.whl")
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                    str(folder / "site"), str(wheel)], check=True, timeout=600)
    return folder


def _run(installed, *arguments):
    # A numba cache of its own: the installed copy's first run is a first run after installing.
    env = {**os.environ, "PYTHONPATH": str(installed / "site"), "NUMBA_CACHE_DIR": str(installed / "cache")}
    return subprocess.run([sys.executable, *arguments], cwd=installed, env=env, capture_output=True, text=True,
                          timeout=600)


def test_the_installed_package_is_the_wheel_and_carries_the_data(installed):
    result = _run(installed, "-c", "import framework, framework.resources as r; print(framework.__file__); "
                                   "print(r.ROBOTS_DIR); print(sorted(p.name for p in r.ROBOTS_DIR.glob('*.toml')))")
    assert result.returncode == 0, result.stderr
    package, robots, names = result.stdout.splitlines()
    assert package.startswith(str(installed / "site")) and robots.startswith(str(installed / "site"))
    assert "'paper_2dof.toml'" in names and "'ur5.toml'" in names and "'panda.toml'" in names


def test_the_first_run_compiles_once_and_says_so_then_the_jobs_run_from_another_directory(installed):
    """The installed package's first run compiles the kernels and says so, once; the next runs do not (the
    cache is kept); reproduce and track by name find their configs inside the package."""
    result = _run(installed, "-m", "framework", "reproduce", "--duration", "0.02", "--out", "out")
    assert result.returncode == 0, result.stderr
    assert result.stderr.count("compiling the simulation kernels") == 1
    metrics = json.loads((installed / "out" / "metrics.json").read_text())
    assert metrics["settings"]["path"].startswith(str(installed / "site"))
    result = _run(installed, "-m", "framework", "track", "--robot", "ur5", "--duration", "0.01", "--controller",
                  "ctc", "--out", "ur5")
    assert result.returncode == 0, result.stderr
    assert "compiling" not in result.stderr
    settings = json.loads((installed / "ur5" / "metrics.json").read_text())["settings"]
    assert settings["path"].endswith("framework/data/robots/ur5.toml")
    result = _run(installed, "-m", "framework", "list-robots")
    assert result.returncode == 0 and "ur5" in result.stdout
