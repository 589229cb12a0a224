"""Batched runs (framework/batch.py) against single runs, and the Monte-Carlo sweep built on them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from framework.batch import SERIES, Batch, BatchError, simulate_batch
from framework.config import load_config
from framework.exceptions import SimulationDiverged
from framework.metrics import tracking_metrics, velocity_metrics
from framework.onn import ChebyshevBasis, chebyshev_table, scale_to_unit
from framework.scenario import Scenario
from framework.simulation import DIVERGENCE_BOUND, _bounded, check_finite
from framework.studies.sweep import draw, scenarios_for, sweep
from framework.studies.track import config_for

from .conftest import ROOT

#: A batched scenario must reproduce its single run to this [rad, rad/s, N·m] (issue 5).
TOLERANCE = 1e-10


def _config(robot: str, duration: float, **sections):
    config = load_config(ROOT / "robots" / f"{robot}.toml")
    changes = {name: dataclasses.replace(getattr(config, name), **values) for name, values in sections.items()}
    simulation = dataclasses.replace(config.simulation, duration=duration)
    return dataclasses.replace(config, simulation=simulation, **changes)


def _replace(config, **sections):
    return dataclasses.replace(config, **{name: dataclasses.replace(getattr(config, name), **values)
                                          for name, values in sections.items()})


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


def _assert_same(run, i, log):
    batched = run.log(i)
    assert (batched.diverged is None) == (log.diverged is None)
    assert len(batched.time) == len(log.time)
    for name in SERIES:
        difference = np.max(np.abs(getattr(batched, name) - getattr(log, name)))
        assert difference <= TOLERANCE, (i, name, difference)
    start = 0.0  # short runs: the whole run is the metrics window
    for key, value in tracking_metrics(log, start).items():
        np.testing.assert_allclose(run.metrics[i]["tracking"][key], value, rtol=1e-12, atol=1e-15)
    for key, value in velocity_metrics(log, start).items():
        np.testing.assert_allclose(run.metrics[i]["velocity"][key], value, rtol=1e-9, atol=1e-15)


CASES = [
    # robot, duration [s], controller, section overrides: both ONN structures and outputs, both discretisations
    ("paper_2dof", 0.5, "proposed", {}),  # single network, torque output (the paper)
    ("paper_2dof", 0.5, "ctc", {}),
    ("paper_2dof", 0.3, "ctc-z", {}),
    ("paper_2dof", 0.3, "proposed", {"onn": {"structure": "per-joint", "output": "acceleration"}}),
    ("paper_2dof", 0.3, "proposed", {"onn": {"structure": "single", "output": "acceleration", "basis": "tensor",
                                             "order": 3}}),
    ("paper_2dof", 0.3, "proposed", {"observers": {"tosm": dataclasses.replace(
        load_config(ROOT / "robots" / "paper_2dof.toml").observers.tosm, discretisation="euler", substeps=2)}}),
    ("ur5", 0.2, "proposed", {}),  # per-joint networks, acceleration output (the n-DOF default)
    ("ur5", 0.2, "proposed", {"onn": {"structure": "per-joint", "output": "torque", "learning_rate": 0.5}}),
    ("ur5", 0.2, "ctc", {"controller": {"torque_limits": True}}),
]


@pytest.mark.parametrize("robot,duration,controller,sections", CASES)
def test_batched_scenarios_reproduce_their_single_runs(robot, duration, controller, sections):
    configs = _variants(_config(robot, duration, **sections))
    scenarios = _scenarios(configs)
    run = simulate_batch(scenarios, controller, record=SERIES, threads=1)
    for i, scenario in enumerate(scenarios):
        _assert_same(run, i, scenario.run(controller, "tosm"))


@pytest.mark.parametrize("robot,duration,threads", [("ur5", 0.03, 2)])
def test_batches_on_two_threads_reproduce_single_runs(robot, duration, threads):
    scenarios = _scenarios(_variants(_config(robot, duration)))
    run = simulate_batch(scenarios, "proposed", record=SERIES, threads=threads)
    for i, scenario in enumerate(scenarios):
        _assert_same(run, i, scenario.run("proposed", "tosm"))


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
    run = simulate_batch(scenarios, "ctc", record=SERIES, threads=1)
    single = scenarios[1].run("ctc", "tosm")
    assert single.diverged is not None and run.diverged[0] is None
    assert str(run.diverged[1]) == str(single.diverged)
    assert run.last_tick[1] + 1 == len(single.time)
    assert np.all(np.isnan(run.series["torque"][run.last_tick[1] + 1:, 1]))
    _assert_same(run, 0, scenarios[0].run("ctc", "tosm"))


CONTINUOUS_ARM = """<?xml version="1.0"?>
<robot name="wheel">
  <link name="base"/>
  <joint name="spin" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
  </inertial></link>
</robot>
"""


def test_models_with_nq_not_nv_are_refused_with_the_joint_named(tmp_path):
    path = tmp_path / "wheel.urdf"
    path.write_text(CONTINUOUS_ARM)
    config = config_for(urdf=str(path))
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=0.01))
    with pytest.raises(BatchError, match=r"nq != nv.*spin|spin.*nq != nv"):
        Batch([Scenario.from_config(config)], "ctc")


@pytest.mark.parametrize("change,message", [
    (lambda c: _replace(c, observers={"tosm": dataclasses.replace(c.observers.tosm,
                                                                   discretisation="semi-implicit")}),
     "semi-implicit"),
    (lambda c: _replace(c, sensor={"noise": 1e-6}), "ideal sensor.*noise"),
    (lambda c: _replace(c, simulation={"control_period": 2e-4}), "control_period"),
    (lambda c: _replace(c, onn={"order": 4}), "order 4"),
])
def test_scenarios_that_cannot_share_a_batch_are_refused_with_the_reason(change, message):
    config = _config("paper_2dof", 0.01)
    with pytest.raises(BatchError, match=message):
        Batch(_scenarios([config, change(config)]), "proposed")


def test_a_batch_needs_one_nominal_model_and_the_tosm_observer():
    config = _config("ur5", 0.01)
    other_seed = _replace(config, simulation={"seed": 1})  # another mass-mismatch draw
    with pytest.raises(BatchError, match="nominal model differs"):
        Batch([Scenario.from_config(config), Scenario.from_config(other_seed)], "ctc")
    with pytest.raises(BatchError, match='observer "sosm"'):
        Batch([Scenario.from_config(config)], "ctc", "sosm")


# -- the sweep ---------------------------------------------------------------------


def test_sweep_writes_one_row_per_scenario_and_controller(tmp_path):
    config = _config("paper_2dof", 0.05)
    result = sweep(config, 3, tmp_path, seed=7, threads=1, show_progress=False)
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert len(lines) == 1 + 2 * 3
    assert len(header) == 4 + 4 * 2 + 1  # ids and draws, 4 per-joint quantities × 2 joints, diverged
    assert all(len(line.split(",")) == len(header) for line in lines[1:])
    stored = json.loads((tmp_path / "sweep.json").read_text())
    assert stored["n"] == 3 and len(stored["scenarios"]) == 6 == len(result["scenarios"])
    assert {row["controller"] for row in stored["scenarios"]} == {"ctc", "proposed"}
    assert all(len(row["tracking_rms"]) == 2 for row in stored["scenarios"])
    assert (tmp_path / "sweep.png").stat().st_size > 0
    for row in stored["scenarios"]:
        assert 0.5 <= row["friction_scale"] <= 1.5 and 0.5 <= row["load_scale"] <= 1.5
        assert all(abs(e) <= 0.05 for e in row["initial_error"])  # [rad]


def test_sweep_is_determined_by_its_seed(tmp_path):
    config = _config("paper_2dof", 0.05)
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        sweep(config, 2, tmp_path / name, seed=seed, threads=1, show_progress=False)
    csv = {name: (tmp_path / name / "sweep.csv").read_text() for name in "abc"}
    assert csv["a"] == csv["b"]
    assert csv["a"] != csv["c"]


def test_sweep_scenarios_match_their_single_runs(tmp_path):
    config = _config("ur5", 0.05)
    result = sweep(config, 2, tmp_path, seed=5, threads=1, show_progress=False)
    base = Scenario.from_config(config)
    scenarios = scenarios_for(base, draw(2, 5, base.true_model.dof_kinds))
    for row in result["scenarios"]:
        log = scenarios[row["scenario"]].run(row["controller"], "tosm")
        expected = tracking_metrics(log, config.simulation.metrics_start)["rms"]
        np.testing.assert_allclose(row["tracking_rms"], expected, rtol=1e-12)


def test_a_sweep_the_batch_cannot_run_runs_one_by_one_with_the_same_numbers(tmp_path, monkeypatch):
    """Where Batch refuses (a BatchError), the sweep runs the scenarios singly, on all cores: the same
    draws and, here where both can run, the same metrics to the last bit; sweep.json says which ran."""
    import framework.studies.sweep as sweep_module

    config = _config("paper_2dof", 0.05)
    batched = sweep(config, 3, tmp_path / "batch", seed=4, threads=1, show_progress=False)

    def refuse(*args, **kwargs):
        raise BatchError("refused for the test")

    monkeypatch.setattr(sweep_module, "Batch", refuse)
    single = sweep(config, 3, tmp_path / "single", seed=4, threads=1, show_progress=False)
    assert batched["engine"] == "batch" and single["engine"] == "single runs: refused for the test"
    assert single["scenarios"] == batched["scenarios"]
    assert (tmp_path / "single" / "sweep.csv").read_text() == (tmp_path / "batch" / "sweep.csv").read_text()


def test_a_sweep_on_an_arm_with_continuous_joints(tmp_path):
    """The Kinova Jaco 2 (`kinova`: continuous joints, which Batch refuses) sweeps through single runs."""
    config = config_for(robot="kinova")
    result = sweep(config, 2, tmp_path, seed=1, duration=0.05, show_progress=False)
    assert result["engine"].startswith("single runs: ") and "nq != nv" in result["engine"]
    assert len(result["scenarios"]) == 4 and all(len(r["tracking_rms"]) == 6 for r in result["scenarios"])
    assert all(r["diverged"] is None for r in result["scenarios"])


# -- the faster paths issue 5 added to the single-scenario code: same numbers as the plain ones ----------


def _special_values(rng, n):
    x = rng.uniform(-3, 3, n) * 10.0 ** rng.uniform(-20, 3, n)
    x[:8] = [np.nan, np.inf, -np.inf, 0.0, -0.0, 1.0, -1.0, 1e6]
    return x


def test_scale_to_unit_clips_exactly_as_np_clip():
    rng = np.random.default_rng(0)
    x, lower, upper = _special_values(rng, 2000), -rng.uniform(0.1, 2, 2000), rng.uniform(0.1, 2, 2000)
    plain = np.clip((2.0 * x - (lower + upper)) / (upper - lower), -1.0, 1.0)
    with np.errstate(invalid="ignore"):
        fast = scale_to_unit(x, lower, upper)
    assert fast.tobytes() == plain.tobytes()  # bit for bit, NaN and signed zeros included


@pytest.mark.parametrize("basis,inputs,order", [("diagonal", 4, 10), ("diagonal", 12, 3), ("tensor", 3, 3),
                                                ("total-degree", 4, 4)])
def test_chebyshev_basis_evaluates_as_the_plain_gather(basis, inputs, order):
    hidden = ChebyshevBasis(basis, inputs, order)
    rng = np.random.default_rng(1)
    for _ in range(200):  # the diagonal basis skips the gather: the same products
        x = rng.uniform(-1, 1, inputs) * 10.0 ** rng.uniform(-8, 0)
        plain = chebyshev_table(x, order)[hidden.indices, np.arange(inputs)].prod(axis=1)
        assert hidden.evaluate(x).tobytes() == plain.tobytes()


def test_network_output_is_summed_in_node_order_and_the_update_is_the_outer_product():
    """Ψ_0 W_0 + Ψ_1 W_1 + … left to right (the compiled kernel's order), then W += dt η Ψ sᵀ."""
    config = _config("paper_2dof", 0.01)
    network = Scenario.from_config(config).network()
    weights = network.weights.copy()
    rng = np.random.default_rng(2)
    for _ in range(100):
        x, s = rng.uniform(-0.5, 0.5, 4), rng.normal(size=2)
        psi = network.basis.evaluate(scale_to_unit(x, network.input_lower, network.input_upper))
        expected_output = psi[0] * weights[0]
        for i in range(1, len(psi)):
            expected_output = expected_output + psi[i] * weights[i]
        weights = weights + (1e-4 * network.learning_rate) * np.outer(psi, s)
        assert network.step(x, s, 1e-4).tobytes() == expected_output.tobytes()
        assert network.weights.tobytes() == weights.tobytes()


def test_the_loops_bound_check_agrees_with_the_one_that_names_the_joint():
    rng = np.random.default_rng(3)
    values = _special_values(rng, 4000)
    values[8:12] = [DIVERGENCE_BOUND, -DIVERGENCE_BOUND, np.nextafter(DIVERGENCE_BOUND, 0), -5e5]
    for pair in values.reshape(-1, 2):
        try:
            check_finite(0.0, pair, pair, ("a", "b"), ("a", "b"))
            named = True
        except SimulationDiverged:
            named = False
        assert _bounded(pair) == named, pair


def test_a_diverged_single_run_keeps_its_reference_rows_truncated_with_the_rest():
    config = _replace(_config("paper_2dof", 0.3), controller={"kp": 1e6, "kd": 1e5})
    log = Scenario.from_config(config).run("ctc", "tosm")
    assert log.diverged is not None
    rows = len(log.time)
    assert all(len(getattr(log, name)) == rows for name in log.array_names())
    np.testing.assert_array_equal(log.time, np.arange(rows) * config.simulation.control_period)


def test_sweep_command_line(tmp_path, capsys):
    from framework.cli import main

    assert main(["sweep", "--robot", "ur5", "--n", "3", "--duration", "0.1", "--out", str(tmp_path)]) == 0
    assert "median proposed / CTC" in capsys.readouterr().out
    for name in ("sweep.csv", "sweep.json", "sweep.png"):
        assert (tmp_path / name).stat().st_size > 0
