"""Property-based tests of bad input (Hypothesis): every config key, every numeric option, every number of a
URDF, every result file and every cut of a study's rows.

Each property states what must hold for any input of its kind, and Hypothesis searches for a counterexample
(seeded, so a failure repeats):

* a config value that is not finite, too large, of the wrong type or out of its key's range is refused by
  name (ConfigError with that key), on load and through the command line (exit 2, no traceback);
* a number of a command-line option is either read as a finite number in the option's range, or refused by
  argparse (exit 2 naming the option);
* a URDF number replaced by anything that is not a finite number is refused naming its link or joint;
* a number of an MJCF robot or of a MuJoCo plant file replaced by one no description can mean (not finite,
  beyond its bound, negative where it must not be, a range reversed) is refused naming the file, the element
  (its name, else its line) and the attribute, before MuJoCo compiles it;
* what the framework writes as JSON is strict JSON, whatever NaN and inf the results hold;
* a study's sweep.csv cut at any byte reads back as a prefix of its rows, never as a damaged row.
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
import xml.etree.ElementTree as ElementTree

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from framework.cli import build_parser, main
from framework.config import MAX_MAGNITUDE, Config, from_dict
from framework.exceptions import ConfigError, ModelError
from framework.json_files import dumps
from framework.model import RobotModel

from .conftest import PAPER_CONFIG, PAPER_URDF, ROOT

SETTINGS = settings(max_examples=150, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _keys(cls: type, prefix: str = "") -> list[tuple[str, typing.Any, dict]]:
    """(dotted key, type hint, metadata) of every leaf field of a config section."""
    hints = typing.get_type_hints(cls)
    found = []
    for f in dataclasses.fields(cls):
        if f.name == "path":
            continue
        if dataclasses.is_dataclass(hints[f.name]):
            found += _keys(hints[f.name], f"{prefix}{f.name}.")
        else:
            found.append((prefix + f.name, hints[f.name], dict(f.metadata)))
    return found


KEYS = _keys(Config)
NUMERIC = [(key, hint, meta) for key, hint, meta in KEYS
           if any(t in (float, int) for t in (typing.get_args(hint) or (hint,))) or "PerJoint" in str(hint)
           or "tuple[float" in str(hint)]


def _table(key: str, value: typing.Any) -> dict:
    table: dict = {}
    node = table
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return table


def _bad_numbers(meta: dict) -> st.SearchStrategy:
    """Numbers no key accepts (not finite, beyond the magnitude bound), and those this key's range refuses."""
    options = [st.sampled_from([math.nan, math.inf, -math.inf]),
               st.floats(min_value=MAX_MAGNITUDE * 1.01, max_value=1e308),
               st.floats(min_value=-1e308, max_value=-MAX_MAGNITUDE * 1.01)]
    if meta.get("allow_inf"):
        options[0] = st.just(math.nan)
    if meta.get("positive"):
        options.append(st.floats(max_value=0.0, min_value=-1e6))
    if meta.get("non_negative"):
        options.append(st.floats(max_value=-1e-9, min_value=-1e6))
    if "at_most" in meta:
        options.append(st.floats(min_value=meta["at_most"] * 1.001 + 1e-9, max_value=MAX_MAGNITUDE / 10))
    if "magnitude" in meta:
        options.append(st.floats(min_value=meta["magnitude"] * 1.001, max_value=MAX_MAGNITUDE / 10))
    return st.one_of(*options)


@st.composite
def bad_config_values(draw: st.DrawFn) -> tuple[str, typing.Any]:
    key, hint, meta = draw(st.sampled_from(NUMERIC))
    whole = int in (typing.get_args(hint) or (hint,)) and float not in (typing.get_args(hint) or (hint,))
    kind = draw(st.sampled_from(["number", "type", "list"]))
    if kind == "type":
        return key, draw(st.sampled_from(["abc", True, {"a": 1}, [[[]]]]))
    number = draw(_bad_numbers(meta))
    if whole:  # an integer key: a float is a wrong type, an out-of-range integer a wrong value
        if math.isfinite(number) and abs(number) < 2 ** 62 and ("positive" in meta or "non_negative" in meta
                                                                 or "at_most" in meta):
            number = draw(st.sampled_from([-1, -(2 ** 40)] + ([meta["at_most"] + 1] if "at_most" in meta else [])))
            if "non_negative" in meta and not meta.get("positive") and number == 0:
                number = -1
        return key, number
    if kind == "list" and ("PerJoint" in str(hint) or "tuple" in str(hint)):
        return key, [1.0, number]
    return key, number


@SETTINGS
@given(case=bad_config_values())
def test_every_config_key_refuses_what_it_cannot_mean_by_name(case):
    """Any key, any value outside its type or range: a ConfigError naming that key (on load, before any robot
    is read), never a silent default, a NaN passed on or another exception."""
    key, value = case
    with pytest.raises(ConfigError) as error:
        from_dict(_table(key, value), file="fuzz.toml")
    assert error.value.key is not None and error.value.key.startswith(key.rsplit(".", 1)[0]), (key, value, error)
    if error.value.key != key:  # a nested table given a value: the table is named
        assert isinstance(value, dict) or key.startswith(error.value.key), (key, value, error.value)


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=bad_config_values())
def test_a_bad_config_value_through_the_command_line_exits_2_naming_the_key(case, tmp_path_factory, capsys):
    key, value = case
    folder = tmp_path_factory.mktemp("config")
    lines = PAPER_CONFIG.read_text().replace('urdf = "../urdf/paper_2dof.urdf"', f'urdf = "{PAPER_URDF}"')
    table_key, _, leaf = key.rpartition(".")
    toml_value = json.dumps(value) if not isinstance(value, float) or math.isfinite(value) else (
        "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf"))
    if isinstance(value, bool):
        toml_value = "true"
    if isinstance(value, list):
        toml_value = "[" + ", ".join("nan" if isinstance(x, float) and math.isnan(x) else
                                     ("inf" if x == math.inf else "-inf" if x == -math.inf else json.dumps(x))
                                     for x in value) + "]"
    if isinstance(value, dict):
        toml_value = "{ a = 1 }"
    path = folder / "robot.toml"
    path.write_text(_set_in(lines, table_key, leaf, toml_value))
    code = main(["track", "--config", str(path), "--duration", "0.01", "--workers", "1", "--out",
                 str(folder / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, (key, value, err)
    assert f"key '{key}'" in err or f"key '{table_key}'" in err, (key, value, err)
    assert not (folder / "out").exists()


def _set_in(text: str, table: str, key: str, value: str) -> str:
    """``text`` with ``key = value`` in its ``[table]`` (replacing the key's line there if there is one)."""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.split("#")[0].strip() == f"[{table}]"), None)
    if start is None:
        return text + f"\n[{table}]\n{key} = {value}\n"
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    body = [line for line in lines[start + 1:end] if line.split("=")[0].strip() != key]
    return "\n".join(lines[:start + 1] + [f"{key} = {value}"] + body + lines[end:]) + "\n"


# -- the command line's numbers ------------------------------------------------------------------

OPTIONS = {  # option → (a command line that takes it, the range it must come back in)
    "--duration": (["track", "--robot", "ur5"], lambda x: 0 < x <= 1e12),
    "--seed": (["track", "--robot", "ur5"], lambda x: x >= 0),
    "--rate": (["track", "--robot", "ur5"], lambda x: 0 < x <= 1e6),
    "--noise": (["track", "--robot", "ur5"], lambda x: 0 <= x <= 1),
    "--delay": (["track", "--robot", "ur5"], lambda x: x >= 0),
    "--counts-per-rev": (["track", "--robot", "ur5"], lambda x: x >= 1),
    "--workers": (["track", "--robot", "ur5"], lambda x: 1 <= x <= 1024),
    "--n": (["sweep", "--robot", "ur5"], lambda x: x >= 1),
    "--threads": (["sweep", "--robot", "ur5"], lambda x: 1 <= x <= 1024),
    "--draws": (["robustness"], lambda x: x >= 1),
    "--realtime-factor": (["track", "--robot", "ur5"], lambda x: x >= 0),
}
TEXTS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "", " ", "1e308", "-0", "0x10", "1_000", "abc", "1e-320"]),
                  st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.integers(min_value=-(2 ** 70), max_value=2 ** 70).map(str),
                  st.text(max_size=8))


@SETTINGS
@given(option=st.sampled_from(sorted(OPTIONS)), text=TEXTS)
def test_every_numeric_option_is_read_in_range_or_refused_by_argparse(option, text, capsys):
    command, within = OPTIONS[option]
    attribute = option.lstrip("-").replace("-", "_")
    if option == "--counts-per-rev":
        attribute = "counts_per_rev"
    try:
        args = build_parser().parse_args([*command, f"{option}={text}"])
    except SystemExit as stop:
        err = capsys.readouterr().err
        assert stop.code == 2 and f"argument {option}" in err and "Traceback" not in err, (option, text, err)
        return
    value = getattr(args, attribute)
    assert math.isfinite(value) and within(value), (option, text, value)


def test_a_refused_option_ends_the_command_with_2_before_anything_runs(tmp_path, capsys):
    assert main(["track", "--robot", "ur5", "--rate", "inf", "--out", str(tmp_path / "out")]) == 2
    assert "argument --rate: must be a finite number > 0 and ≤ 1e+06 [Hz], got 'inf'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# -- a URDF's numbers ----------------------------------------------------------------------------

def _numeric_attributes() -> list[tuple[str, str, int, str]]:
    """(owner tag, owner name, index of the element in the owner, attribute) of every number in the paper URDF."""
    from framework.urdf_checks import NUMBERS

    root = ElementTree.parse(PAPER_URDF).getroot()
    found = []
    for owner in (*root.findall("link"), *root.findall("joint")):
        for i, element in enumerate(owner.iter()):
            for attribute in NUMBERS.get(element.tag, ()):
                if element.get(attribute) is not None:
                    found.append((owner.tag, owner.get("name"), i, attribute))
    return found


URDF_NUMBERS = _numeric_attributes()
BAD_TOKENS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "NaN", "abc", "", "1e308", "-1e308", "1e13"]),
                       st.floats(min_value=MAX_MAGNITUDE * 1.5, max_value=1e300).map(repr))


@SETTINGS
@given(where=st.sampled_from(URDF_NUMBERS), token=BAD_TOKENS, position=st.integers(min_value=0, max_value=2))
def test_a_urdf_number_that_is_not_a_finite_number_is_refused_naming_its_element(where, token, position,
                                                                                 tmp_path_factory):
    tag, name, index, attribute = where
    tree = ElementTree.parse(PAPER_URDF)
    owner = next(o for o in tree.getroot().findall(tag) if o.get("name") == name)
    element = list(owner.iter())[index]
    values = element.get(attribute).split()
    values[min(position, len(values) - 1)] = token
    element.set(attribute, " ".join(values) if token else "")
    path = tmp_path_factory.mktemp("urdf") / "robot.urdf"
    tree.write(path)
    with pytest.raises(ModelError) as error:
        RobotModel.from_urdf(path)
    assert f"{tag} '{name}'" in str(error.value) and f"<{element.tag} {attribute}=" in str(error.value), error.value


# -- an MJCF's and a MuJoCo plant file's numbers ---------------------------------------------------

MJCF_ARM = ROOT / "urdf" / "mjcf_arm.xml"
UR5_PLANT = ROOT / "urdf" / "ur5_mujoco_plant.xml"


def _mjcf_attributes(path) -> list[tuple[int, str, str]]:
    """(index in document order, tag, attribute) of every attribute of the file whose value is numbers."""
    from framework.mjcf_checks import STRINGS

    found = []
    for i, element in enumerate(ElementTree.parse(path).getroot().iter()):
        for attribute, text in element.attrib.items():
            try:
                [float(x) for x in text.split()]
            except ValueError:
                continue
            if attribute not in STRINGS and text.split():
                found.append((i, element.tag, attribute))
    return found


def _line_of(path, index: int) -> int:
    """The line the index-th element (document order) starts on, from expat."""
    from xml.parsers import expat

    lines: list[int] = []
    parser = expat.ParserCreate()
    parser.StartElementHandler = lambda tag, attributes: lines.append(parser.CurrentLineNumber)
    parser.Parse(path.read_bytes(), True)
    return lines[index]


@st.composite
def bad_mjcf_numbers(draw: st.DrawFn, path) -> tuple[int, str, str, str]:
    """(element index, tag, attribute, new text): one number made one the attribute cannot mean."""
    from framework.mjcf_checks import NON_NEGATIVE, PHYSICAL, RANGES

    index, tag, attribute = draw(st.sampled_from(_mjcf_attributes(path)))
    element = list(ElementTree.parse(path).getroot().iter())[index]
    values = element.get(attribute).split()
    options = [st.sampled_from(["nan", "inf", "-inf", "NaN", "1e308", "-1e308", "1e13"]),
               st.floats(min_value=MAX_MAGNITUDE * 1.5, max_value=1e300).map(repr)]
    if attribute in NON_NEGATIVE:
        options.append(st.floats(min_value=-1e6, max_value=-1e-9).map(repr))
    if attribute in PHYSICAL:
        options.append(st.floats(min_value=1.1e6, max_value=1e11).map(repr))
    kind = draw(st.sampled_from(["token"] + (["reversed"] if attribute in RANGES and len(values) == 2 else [])
                                + (["timestep"] if attribute == "timestep" else [])))
    if kind == "reversed":
        lower, upper = sorted(float(x) for x in values)
        return index, tag, attribute, f"{upper + draw(st.floats(0.001, 10.0))!r} {lower!r}"
    if kind == "timestep":
        return index, tag, attribute, draw(st.sampled_from(["0", "-0.001", "2"]))
    values[draw(st.integers(0, len(values) - 1))] = draw(st.one_of(*options))
    return index, tag, attribute, " ".join(values)


def _with_number(path, case, folder):
    index, tag, attribute, text = case
    tree = ElementTree.parse(path)
    element = list(tree.getroot().iter())[index]
    element.set(attribute, text)
    changed = folder / path.name
    tree.write(changed)
    name = element.get("name")
    where = f'<{tag} name="{name}">' if name else f"<{tag}> on line {_line_of(changed, index)}"
    return changed, f'{where} {attribute}="{text}"'


@SETTINGS
@given(case=bad_mjcf_numbers(MJCF_ARM))
def test_an_mjcf_number_no_description_can_mean_is_refused_naming_file_element_and_value(case, tmp_path_factory):
    path, where = _with_number(MJCF_ARM, case, tmp_path_factory.mktemp("mjcf"))
    with pytest.raises(ModelError) as error:
        RobotModel.from_mjcf(path)
    assert str(error.value).startswith(f"{path}: {where}: "), (where, error.value)
    assert "\n" not in str(error.value)


@SETTINGS
@given(case=bad_mjcf_numbers(UR5_PLANT))
def test_a_plant_files_number_no_description_can_mean_is_refused_naming_file_element_and_value(case,
                                                                                                tmp_path_factory):
    from framework.mjcf import plant_spec

    path, where = _with_number(UR5_PLANT, case, tmp_path_factory.mktemp("plant"))
    with pytest.raises(ModelError) as error:
        plant_spec(path, {}, False)  # what MujocoPlant.from_file reads the file with, before compiling it
    assert str(error.value).startswith(f"{path}: {where}: "), (where, error.value)


def test_a_plant_files_bad_number_exits_2_through_the_command(tmp_path, capsys):
    path, where = _with_number(UR5_PLANT, next(
        (i, tag, a, "nan") for i, tag, a in _mjcf_attributes(UR5_PLANT) if a == "timestep"), tmp_path)
    code = main(["track", "--robot", "ur5", "--plant-model", str(path), "--duration", "0.01", "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and f"error: {path}: {where}: not a finite number" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# -- result files ---------------------------------------------------------------------------------

RESULTS = st.recursive(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.text(max_size=5),
                                 st.none(), st.booleans()),
                       lambda inner: st.one_of(st.lists(inner, max_size=4),
                                               st.dictionaries(st.text(max_size=4), inner, max_size=4)),
                       max_leaves=20)


@SETTINGS
@given(data=RESULTS)
def test_what_the_framework_writes_as_json_is_strict_json(data):
    text = dumps(data)
    json.loads(text, parse_constant=lambda constant: pytest.fail(f"bare {constant} in {text}"))


# -- a study's rows, cut anywhere -----------------------------------------------------------------

@pytest.fixture(scope="module")
def finished_study(tmp_path_factory):
    from framework.studies.parameter_sweep import run_study

    folder = tmp_path_factory.mktemp("study")
    base = PAPER_CONFIG.read_text().replace('urdf = "../urdf/paper_2dof.urdf"', f'urdf = "{PAPER_URDF}"')
    (folder / "base.toml").write_text(base.replace("duration = 20.0", "duration = 0.02"))
    (folder / "study.toml").write_text('[sweep]\nbase = "base.toml"\ncontrollers = ["ctc", "proposed"]\n'
                                       'batch_size = 1\n[sweep.grid]\n"controller.kp" = [20.0, 40.0, 80.0]\n')
    run_study(folder / "study.toml", folder / "out", show_progress=False)
    return folder


@SETTINGS
@given(data=st.data())
def test_a_sweep_csv_cut_at_any_byte_reads_back_as_whole_rows_only(finished_study, data):
    from framework.studies.parameter_sweep import _header, _read_rows
    from framework.studies.study import load_study

    study = load_study(finished_study / "study.toml")
    joints = ["joint1", "joint2"]
    text = (finished_study / "out" / "sweep.csv").read_text()
    cut = data.draw(st.integers(min_value=len(text.splitlines()[0]) + 1, max_value=len(text)))
    damaged = finished_study / "cut.csv"
    damaged.write_text(text[:cut])
    whole = _read_rows(finished_study / "out" / "sweep.csv", _header(study, joints), study, joints)
    kept = _read_rows(damaged, _header(study, joints), study, joints)
    complete_lines = text[:cut].count("\n") - 1  # the header's newline is not a row's
    assert kept == whole[:complete_lines]


def test_a_resumed_study_runs_again_exactly_the_row_cut_inside_a_number(finished_study):
    import shutil

    from framework.studies.parameter_sweep import run_study

    resumed = finished_study / "resumed"
    shutil.copytree(finished_study / "out", resumed)
    text = (resumed / "sweep.csv").read_text()
    lines = text.splitlines(keepends=True)
    cut_inside = lines[-1].index(".") + 3  # three characters into the last row's first number with a point
    (resumed / "sweep.csv").write_text("".join(lines[:-1]) + lines[-1][:cut_inside])
    meta = json.loads((resumed / "sweep.json").read_text())
    meta["complete"] = False
    (resumed / "sweep.json").write_text(json.dumps(meta))
    run_study(None, resumed, resume=True, show_progress=False)
    assert (resumed / "sweep.csv").read_text() == text  # the same rows, the cut one run again, bit for bit
