"""One loop: a scenario in a batch gives exactly its single run's numbers, the fused tick exactly the unfused
loop's; the Monte-Carlo sweep as a study of batches."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from framework.config import load_config, with_child
from framework.exceptions import BatchError
from framework.log import SimulationLog
from framework.metrics import tracking_metrics, velocity_metrics
from framework.scenario import Scenario
from framework.simulation import Simulation, run_scenario
from framework.studies.study import load_study
from framework.studies.sweep import monte_carlo_study, monte_carlo_sweep
from framework.studies.track import config_for

from .conftest import ROOT


def _config(robot: str, duration: float, **sections):
    path = ROOT / "robots" / f"{robot}.toml"
    config = load_config(path) if path.is_file() else config_for(robot=robot)
    sections = {**sections, "simulation": {**sections.get("simulation", {}), "duration": duration}}
    return _replace(config, **sections)


def _replace(config, **sections):
    """``config`` with each section's keys (or its blocks' tables, ``observers={"tosm": ...}``) replaced."""
    for name, values in sections.items():
        section = getattr(config, name)
        for key, value in values.items():
            section = with_child(section, key, value)
        config = dataclasses.replace(config, **{name: section})
    return config


def _variants(config):
    """Three scenarios of one robot: the config, and two with other gains, uncertainty and start."""
    nv = Scenario.from_config(config).true_model.nv
    second = _replace(config, controller={"kp": 1.3 * np.asarray(config.controller.kp).item(0)},
                      initial_state={"position_error": tuple(0.02 * (-1) ** j for j in range(nv)), "velocity": 0.05},
                      onn={"learning_rate": 1.5 * config.onn.learning_rate, "sliding_gain": 30.0},
                      uncertainty={"velocity_sine_amplitude": 0.0, "load_disturbance": 0.0})  # fewer terms
    tosm = config.observers.tosm
    observers = ({"uncertainty_bound": 80.0} if tosm.k1 is None else  # other derived gains, or other given ones
                 {"tosm": dataclasses.replace(tosm, k1=1.2 * tosm.k1, k2=0.9 * tosm.k2, k3=1.5 * tosm.k3)})
    third = _replace(config, controller={"kd": 0.8 * np.asarray(config.controller.kd).item(0)},
                     initial_state={"observer_velocity": 0.1}, observers=observers,
                     uncertainty=_scaled_uncertainty(config, 1.4))
    return [config, second, third]


#: Uncertainty term attribute → config key (uncertainty.py, scenario.py).
TERM_KEYS = {
    "PositionQuadraticFriction": {"coefficients": "position_friction"},
    "VelocitySineDisturbance": {"amplitude": "velocity_sine_amplitude"},
    "ViscousCoulombFriction": {"viscous": "viscous_friction", "coulomb": "coulomb_friction"},
    "LoadDisturbance": {"amplitude": "load_disturbance"},
}


def _scaled_uncertainty(config, factor):
    """Explicit uncertainty coefficients, the robot-scaled defaults included, times ``factor``."""
    values = {}
    for term in Scenario.from_config(config).uncertainty.terms:
        for attribute, key in TERM_KEYS[type(term).__name__].items():
            values[key] = tuple(factor * float(x) for x in getattr(term, attribute))
    return values


def _scenarios(configs):
    base = Scenario.from_config(configs[0])
    return [Scenario(c, base.true_model, base.nominal_model) for c in configs]


def _batch(scenarios, controller, observer="tosm", threads=1, fused=True):
    sim = scenarios[0].config.simulation
    return Simulation([s.build(controller, observer) for s in scenarios], scenarios[0].trajectory,
                      duration=sim.duration, control_period=sim.control_period, plant_step=sim.plant_step,
                      threads=threads).run(fused=fused)


def _assert_same(batched, log):
    """Every logged series equal to the last bit, and the divergence the same."""
    assert str(batched.diverged) == str(log.diverged)
    for name in SimulationLog.array_names():
        assert np.array_equal(getattr(batched, name), getattr(log, name), equal_nan=True), name
    assert batched.meta.get("saturated_ticks") == log.meta.get("saturated_ticks")
    assert batched.meta["faulty_samples"] == log.meta["faulty_samples"]


PAPER_TOSM = load_config(ROOT / "robots" / "paper_2dof.toml").observers.tosm
QUANTISED_NOISY = {"sensor": {"counts_per_revolution": 2 ** 16, "noise": 2.4e-5, "delay": 2}}
FAULTS = {"sensor": {"stuck_start": 0.1, "stuck_duration": 0.05, "spike_time": 0.2, "spike": 0.01}}

CASES = [
    # robot, duration [s], controller, observer, section overrides: every observer, discretisation, sensor
    # setting, both ONN structures and outputs, torque limits, continuous joints
    ("paper_2dof", 0.5, "proposed", "tosm", {}),  # single network, torque output (the paper)
    ("paper_2dof", 0.3, "ctc", "sosm", {}),
    ("paper_2dof", 0.3, "ctc-z", "tosm", {}),
    ("paper_2dof", 0.3, "proposed", "tosm", {"onn": {"structure": "per-joint", "output": "acceleration"}}),
    ("paper_2dof", 0.3, "proposed", "tosm", {"onn": {"structure": "single", "output": "acceleration",
                                                     "basis": "tensor", "order": 3}}),
    ("paper_2dof", 0.3, "proposed", "tosm", {"observers": {"tosm": dataclasses.replace(
        PAPER_TOSM, discretisation="euler", substeps=2)}}),
    ("paper_2dof", 0.3, "proposed", "sosm", {"observers": {"sosm": dataclasses.replace(
        load_config(ROOT / "robots" / "paper_2dof.toml").observers.sosm, discretisation="semi-implicit")}}),
    ("paper_2dof", 0.3, "ctc", "fd", {"simulation": {"plant_step": 5e-5}}),  # two plant steps per tick
    ("paper_2dof", 0.3, "ctc", "true", {}),
    ("paper_2dof", 0.3, "ctc", "levant", {}),
    ("paper_2dof", 0.3, "proposed", "tosm", FAULTS),
    ("ur5", 0.2, "proposed", "tosm", {}),  # per-joint networks, acceleration output (the n-DOF default)
    ("ur5", 0.2, "proposed", "sosm", QUANTISED_NOISY),
    ("ur5", 0.2, "proposed", "tosm", {"onn": {"structure": "per-joint", "output": "torque", "learning_rate": 0.5}}),
    ("ur5", 0.2, "ctc", "tosm", {"controller": {"torque_limits": True}}),
    ("kinova", 0.1, "proposed", "tosm", QUANTISED_NOISY),  # continuous joints
]


@pytest.mark.parametrize("robot,duration,controller,observer,sections", CASES)
def test_batched_scenarios_give_exactly_their_single_runs(robot, duration, controller, observer, sections):
    configs = _variants(_config(robot, duration, **sections))
    scenarios = _scenarios(configs)
    for batched, scenario in zip(_batch(scenarios, controller, observer), scenarios):
        _assert_same(batched, run_scenario(scenario, controller, observer))


@pytest.mark.parametrize("robot,duration,controller,observer,sections", CASES)
def test_the_fused_tick_gives_exactly_the_unfused_loop(robot, duration, controller, observer, sections):
    """The reference: ControlLoop.step, the log row, the plant backend's step, the sampler's read, as
    framework/simulation.py writes the tick; the fused kernels must change nothing, in a batch or alone."""
    scenarios = _scenarios(_variants(_config(robot, duration, **sections)))
    fused, unfused = _batch(scenarios, controller, observer), _batch(scenarios, controller, observer, fused=False)
    for a, b in zip(fused, unfused, strict=True):
        _assert_same(a, b)


def test_batches_on_two_threads_give_exactly_the_single_runs():
    scenarios = _scenarios(_variants(_config("ur5", 0.03)))
    for batched, scenario in zip(_batch(scenarios, "proposed", threads=2), scenarios):
        _assert_same(batched, run_scenario(scenario, "proposed", "tosm"))


def test_scenarios_with_their_own_models_batch_exactly():
    """Each scenario's own mass-mismatch draw and payload: one Pinocchio call per scenario, the same numbers."""
    config = _config("ur5", 0.05)
    configs = [config, _replace(config, simulation={"seed": 1}),
               _replace(config, uncertainty={"payload_mass": 1.5, "mass_mismatch": 0.2})]
    scenarios = [Scenario.from_config(c) for c in configs]
    assert scenarios[0].nominal_model.model != scenarios[1].nominal_model.model
    for batched, scenario in zip(_batch(scenarios, "proposed"), scenarios):
        _assert_same(batched, run_scenario(scenario, "proposed", "tosm"))


@pytest.mark.parametrize("robot", ["paper_2dof", "ur5", "panda"])
def test_aba_in_parallel_equals_the_models_aba(robot):
    """Both in Pinocchio's WORLD convention (RobotModel.forward_dynamics says why)."""
    model = Scenario.from_config(_config(robot, 1.0)).true_model
    rng = np.random.default_rng(3)
    q = np.array([model.random_configuration(rng) for _ in range(50)])
    v, tau = rng.uniform(-2, 2, (2, 50, model.nv))
    batched = np.empty((50, model.nv))
    pin.abaInParallel(1, pin.ModelPool(model.model, 1), q.T, v.T, tau.T, batched.T)
    single = np.array([model.forward_dynamics(*row) for row in zip(q, v, tau)])
    np.testing.assert_array_equal(batched, single)


def test_a_diverging_scenario_stops_alone_and_names_the_joint_as_a_single_run_does():
    config = _config("paper_2dof", 0.3)
    unstable = _replace(config, controller={"kp": 1e6, "kd": 1e5})  # far beyond what 10 kHz sampling holds
    scenarios = _scenarios([config, unstable])
    stable, diverged = _batch(scenarios, "ctc")
    single = run_scenario(scenarios[1], "ctc", "tosm")
    assert single.diverged is not None and stable.diverged is None
    assert "on joint 'joint" in str(single.diverged)
    _assert_same(diverged, single)
    _assert_same(stable, run_scenario(scenarios[0], "ctc", "tosm"))


@pytest.mark.parametrize("change,observer,message", [
    (lambda c: _replace(c, onn={"order": 4}), "tosm", "network differs in structure"),
    (lambda c: _replace(c, observers={"tosm": dataclasses.replace(c.observers.tosm, substeps=2)}), "tosm",
     "observer .* differs in kind or internal steps"),
    (lambda c: c, "sosm", "observer .* differs in kind or internal steps"),
])
def test_scenarios_that_cannot_share_a_batch_are_refused_with_the_reason(change, observer, message):
    config = _config("paper_2dof", 0.01)
    first, second = _scenarios([config, change(config)])
    runs = [first.build("proposed", "tosm"), second.build("proposed", observer)]
    with pytest.raises(BatchError, match=message):
        Simulation(runs, first.trajectory, duration=0.01, control_period=1e-4, plant_step=1e-4)


# -- the Monte-Carlo sweep, a study ---------------------------------------------------------


def _rows(path):
    import csv

    with path.open() as stream:
        return list(csv.DictReader(stream))


def test_the_monte_carlo_sweep_writes_its_study_and_one_row_per_scenario_and_controller(tmp_path):
    config = _config("paper_2dof", 0.05)
    meta = monte_carlo_sweep(config, 3, tmp_path, seed=7, show_progress=False)
    study = load_study(tmp_path / "study.toml")  # the draw as a study file, with its base config beside it
    assert study.n == 3 and study.seed == 7 and set(study.draw) == {
        "uncertainty.friction_scale", "uncertainty.load_scale", "initial_state.position_error"}
    rows = _rows(tmp_path / "sweep.csv")
    assert len(rows) == 2 * 3 and {r["controller"] for r in rows} == {"ctc", "proposed"}
    assert meta["complete"] and meta["runs"] == 6 and (tmp_path / "sweep.png").stat().st_size > 0
    for row in rows:
        assert 0.5 <= float(row["uncertainty.friction_scale"]) <= 1.5
        assert 0.5 <= float(row["uncertainty.load_scale"]) <= 1.5
        assert all(abs(float(row[f"initial_state.position_error_{j}"])) <= 0.05 for j in ("joint1", "joint2"))


def test_the_monte_carlo_sweep_is_determined_by_its_seed(tmp_path):
    config = _config("paper_2dof", 0.05)
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        monte_carlo_sweep(config, 2, tmp_path / name, seed=seed, show_progress=False)
    csv = {name: (tmp_path / name / "sweep.csv").read_text() for name in "abc"}
    assert csv["a"] == csv["b"]
    assert csv["a"] != csv["c"]


def test_monte_carlo_scenarios_match_their_single_runs(tmp_path):
    config = _config("ur5", 0.05)
    monte_carlo_sweep(config, 2, tmp_path, seed=5, show_progress=False)
    study = monte_carlo_study(config, 2, 5)
    for row in _rows(tmp_path / "sweep.csv"):
        log = run_scenario(Scenario.from_config(study.config(int(row["scenario"]))), row["controller"], "tosm")
        expected = tracking_metrics(log, config.simulation.metrics_start)["rms"]
        assert [float(row[f"tracking_rms_{j}"]) for j in log.joint_names] == expected  # to the last bit


@pytest.mark.slow  # a sweep and each of its runs alone
def test_a_kinova_sweep_with_sosm_and_a_real_encoder_equals_its_single_runs(tmp_path):
    """Continuous joints, the SOSM observer, a quantised and noisy encoder: batches, the same numbers."""
    config = _replace(config_for(robot="kinova"), sensor={"counts_per_revolution": 65536, "noise": 2.4e-5},
                      simulation={"duration": 0.05})
    meta = monte_carlo_sweep(config, 3, tmp_path, seed=2, show_progress=False, observer="sosm")
    assert meta["observers"] == ["sosm"] and meta["diverged"] == 0
    study = monte_carlo_study(config, 3, 2, observer="sosm")
    start = config.simulation.metrics_start
    for row in _rows(tmp_path / "sweep.csv"):
        log = run_scenario(Scenario.from_config(study.config(int(row["scenario"]))), row["controller"], "sosm")
        assert [float(row[f"tracking_rms_{j}"]) for j in log.joint_names] == tracking_metrics(log, start)["rms"]
        assert [float(row[f"velocity_rms_{j}"]) for j in log.joint_names] == velocity_metrics(log, start)["rms"]


def test_a_diverged_single_run_keeps_its_reference_rows_truncated_with_the_rest():
    config = _replace(_config("paper_2dof", 0.3), controller={"kp": 1e6, "kd": 1e5})
    log = run_scenario(Scenario.from_config(config), "ctc", "tosm")
    assert log.diverged is not None
    rows = len(log.time)
    assert all(len(getattr(log, name)) == rows for name in log.array_names())
    np.testing.assert_array_equal(log.time, np.arange(rows) * config.simulation.control_period)


def test_sweep_command_line(tmp_path, capsys):
    from framework.cli import main

    assert main(["sweep", "--robot", "ur5", "--n", "3", "--duration", "0.1", "--out", str(tmp_path)]) == 0
    assert "proposed/ctc" in capsys.readouterr().out
    for name in ("sweep.csv", "sweep.json", "sweep.png", "study.toml", "base.toml"):
        assert (tmp_path / name).stat().st_size > 0


def test_a_divergence_survives_pickling_as_a_worker_process_returns_it():
    import pickle

    from framework.exceptions import SimulationDiverged

    error = SimulationDiverged(2.5, "joint1", "velocity", 1e7)
    copy = pickle.loads(pickle.dumps(error))
    assert str(copy) == str(error) and (copy.time, copy.joint, copy.quantity, copy.value) == (2.5, "joint1",
                                                                                                "velocity", 1e7)


def test_levant_differentiator_tracks_the_paper_arm_without_the_model():
    """The model-free observer on the paper's arm and gains (CTC, K_v = 100): stable, with its bound L from
    the reference and the start's error transient (Scenario.motion_bound)."""
    config = _config("paper_2dof", 3.0)
    log = run_scenario(Scenario.from_config(config), "ctc", "levant")
    assert log.diverged is None
    assert np.all(np.array(velocity_metrics(log, 1.0)["rms"]) < 1e-3)  # measured 2.0e-4, 2.2e-4 rad/s


def test_a_batch_too_large_for_the_memory_runs_in_pieces_with_the_same_rows(tmp_path, monkeypatch):
    """A task whose scenarios would not fit in memory in one batch runs them a few at a time (the rows are the
    same: a batch is bit for bit its single runs), instead of stopping the study."""
    import framework.simulation as simulation
    import framework.studies.parameter_sweep as sweep
    from framework.memory import SHARE, run_bytes
    from framework.studies.study import load_study

    from .test_studies import _study

    study = load_study(_study(tmp_path, duration=0.1, n=3))
    task = sweep.tasks_of(study)[0]
    whole = sweep.run_task(study, task)
    sim = study.base.simulation
    one = run_bytes(sim.duration / sim.control_period + 1, 1, 2)
    monkeypatch.setattr(simulation, "available_bytes", lambda: int(1.5 * one / (simulation.BATCH_SHARE * SHARE)))
    assert simulation.batch_that_fits([Scenario.from_config(study.config(i)) for i in task[0]]) == 1 < len(task[0])
    pieces = sweep.run_task(study, task)
    assert json.dumps(pieces, default=str) == json.dumps(whole, default=str)
