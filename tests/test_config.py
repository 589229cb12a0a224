"""Config files: every value checked, errors name the file and the key."""

from __future__ import annotations

import pytest

from framework.config import load_config
from framework.exceptions import ConfigError
from framework.scenario import Scenario
from framework.simulation import substeps_per_tick

from .conftest import PAPER_CONFIG


def _write(tmp_path, text: str):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def test_paper_config_loads_with_the_papers_values():
    config = load_config(PAPER_CONFIG)
    assert config.controller.kp == 20.0 and config.controller.kd == 100.0
    assert (config.observers.tosm.k1, config.observers.tosm.k2, config.observers.tosm.k3) == (90.0, 20.0, 50.0)
    assert config.onn.order == 10 and config.onn.learning_rate == 0.5 and config.onn.basis == "diagonal"
    assert config.uncertainty.position_friction == (1.2, 3.2)


@pytest.mark.parametrize("text,key,message", [
    ("[controler]\nkp = 1.0\n", "controler", "unknown key"),
    ("[controller]\nkpp = 1.0\n", "controller.kpp", "unknown key"),
    ("[controller]\nkp = 'high'\n", "controller.kp", "expected a number"),
    ("[controller]\nkd = -3.0\n", "controller.kd", "must be positive"),
    ("[observers.tosm]\nk1 = 0.0\n", "observers.tosm.k1", "must be positive"),
    ("[onn]\norder = 2.5\n", "onn.order", "expected an integer"),
    ("[simulation]\nduration = [1.0]\n", "simulation.duration", "expected a number"),
])
def test_bad_value_names_file_and_key(tmp_path, text, key, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(path) in str(info.value) and f"'{key}'" in str(info.value) and message in str(info.value)


def test_invalid_toml_names_the_file(tmp_path):
    path = _write(tmp_path, "[controller\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(path)


def test_per_joint_list_of_wrong_length_names_key(tmp_path):
    text = PAPER_CONFIG.read_text().replace("kp = 20.0", "kp = [20.0, 20.0, 20.0]")
    absolute = f'urdf = "{PAPER_CONFIG.parent.parent}/urdf/paper_2dof.urdf"'
    path = _write(tmp_path, text.replace('urdf = "../urdf/paper_2dof.urdf"', absolute))
    with pytest.raises(ConfigError, match="controller.kp.*expected 2 entries"):
        Scenario.from_config(load_config(path))  # as soon as the robot is known, used or not


@pytest.mark.parametrize("period,step", [(1e-3, 3e-4), (1e-4, 1e-3), (1.5e-4, 1e-4)])
def test_control_period_must_be_whole_multiple_of_plant_step(period, step):
    with pytest.raises(ConfigError, match="whole multiple"):
        substeps_per_tick(period, step)


def test_whole_multiples_are_accepted():
    assert substeps_per_tick(1e-3, 1e-4) == 10
    assert substeps_per_tick(1e-4, 1e-4) == 1


def test_the_config_reference_page_is_current():
    """docs/config.md is generated from the config dataclasses: regenerate it with
    python -m framework.config_reference > docs/config.md."""
    from framework.config_reference import markdown

    from .conftest import ROOT

    assert (ROOT / "docs" / "config.md").read_text() == markdown() + "\n"
    for key in ("`mass_mismatch`", "## [plant]", "## [observers.tosm]", "`joint_map`"):
        assert key in markdown()
