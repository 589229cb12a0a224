"""Every script in demos/ and every Python example of README.md runs as a user runs it, with short settings.

Each script runs in its own interpreter from a scratch directory (what it writes goes there); each must exit 0
and print the line that says what it did. The README's examples run as written, from the repository's root.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from .conftest import ROOT

DEMOS = ROOT / "demos"

#: Each script, its short arguments, and a pattern its output must match.
SCRIPTS = {
    "track_robot.py": (["ur5", "--duration", "0.2"], r"proposed / CTC per joint: \[[0-9. ]+\]"),
    "reproduce_paper.py": (["out", "--duration", "0.5"], r"tosm velocity RMS \[rad/s\]"),
    "mujoco_loop.py": (["--duration", "0.2"], r"tracking RMS over the second half \[rad\]: [0-9.e -]+"),
    "watch_live.py": (["--duration", "0.2", "--realtime-factor", "0", "--html", "replay.html"],
                      r"wrote the replay .*replay\.html"),
    "make_mujoco_plant.py": (["--out", "plant.xml"], r"wrote plant\.xml"),
}


def _run(script: str, arguments: list[str], cwd: os.PathLike) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(DEMOS / script), *arguments], cwd=cwd, capture_output=True,
                          text=True, timeout=300, stdin=subprocess.DEVNULL)


def test_every_script_in_demos_is_tested():
    assert sorted(p.name for p in DEMOS.glob("*.py")) == sorted(SCRIPTS)


@pytest.mark.parametrize("script", [pytest.param(name, marks=() if name in ("track_robot.py", "make_mujoco_plant.py")
                                                 else pytest.mark.slow) for name in SCRIPTS])
def test_a_demo_runs_with_short_settings(script, tmp_path):
    """Each script exits 0 saying what it did; urdf/ur5_mujoco_plant.xml, which the tests and docs use, is what
    demos/make_mujoco_plant.py writes."""
    arguments, pattern = SCRIPTS[script]
    result = _run(script, arguments, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert re.search(pattern, result.stdout), result.stdout[-2000:]
    assert "Traceback" not in result.stderr
    if script == "make_mujoco_plant.py":
        assert (tmp_path / "plant.xml").read_text() == (ROOT / "urdf" / "ur5_mujoco_plant.xml").read_text()


def _readme_examples() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


def test_readme_has_python_examples():
    assert len(_readme_examples()) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(_readme_examples())))
def test_a_readme_example_runs_as_written(index, tmp_path):
    code = _readme_examples()[index]
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    assert result.returncode == 0, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
