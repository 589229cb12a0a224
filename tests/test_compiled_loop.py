"""The compiled loop (framework/compiled_loop.py) against the plain one: the same numbers, bit for bit.

"The same" is exact (np.array_equal) because the closed loop amplifies its
last bits: a one-ulp change in the TOSM's cube root grows to 1e-5 rad in q
and 2e-3 rad/s in q̇̂ over a 20 s paper run (measured), so any tolerance
loose enough to pass a different computation would hide a wrong one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from framework import compiled_loop
from framework.config import load_config
from framework.exceptions import DIVERGENCE_BOUND, ConfigError
from framework.scenario import Scenario
from framework.simulation import SimulationLog
from framework.studies.track import config_for

from .conftest import ROOT


def _config(robot: str, duration: float, **sections):
    config = load_config(ROOT / "robots" / f"{robot}.toml")
    changes = {name: dataclasses.replace(getattr(config, name), **values) for name, values in sections.items()}
    return dataclasses.replace(config, **{"simulation": dataclasses.replace(config.simulation, duration=duration),
                                          **changes})


def _with_engine(config, engine: str):
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, engine=engine))


def _both(config, controller: str, observer: str, **run):
    """(plain log, compiled log, plain scenario, compiled scenario) of one config, on one loaded model."""
    plain = Scenario.from_config(_with_engine(config, "plain"))
    compiled = Scenario(_with_engine(config, "compiled"), plain.true_model, plain.nominal_model)
    return plain.run(controller, observer, **run), compiled.run(controller, observer, **run), plain, compiled


def _assert_identical(plain: SimulationLog, compiled: SimulationLog) -> None:
    assert plain.meta["engine"] == "plain" and compiled.meta["engine"] == "compiled"
    for name in SimulationLog.array_names():
        a, b = getattr(plain, name), getattr(compiled, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), f"{name}: max difference {np.nanmax(np.abs(a - b)):.3g}"
    assert (plain.diverged is None) == (compiled.diverged is None)
    for key in ("saturated_ticks", "faulty_samples"):
        assert plain.meta.get(key) == compiled.meta.get(key), key


@pytest.mark.parametrize("controller", ["ctc", "ctc-z", "proposed"])
@pytest.mark.parametrize("observer", ["tosm", "sosm"])
@pytest.mark.parametrize("robot", ["paper_2dof", "ur5", "panda"])
def test_every_controller_and_observer_on_each_config(robot, controller, observer):
    """The shipped configs: paper (single diagonal network, torque output, the paper's friction) and the
    n-DOF defaults (per-joint tensor networks, acceleration output, q̇_d input, viscous/Coulomb + load)."""
    plain, compiled, *_ = _both(_config(robot, 0.15), controller, observer)
    _assert_identical(plain, compiled)


def test_a_whole_second_of_the_paper_run_is_identical():
    """Long enough for the sliding modes to chatter: a single differing bit would show by then."""
    plain, compiled, *_ = _both(_config("paper_2dof", 1.0), "proposed", "tosm")
    _assert_identical(plain, compiled)


@pytest.mark.parametrize("onn", [
    {"structure": "single", "basis": "tensor", "order": 3},
    {"structure": "single", "basis": "total-degree", "order": 4, "output": "acceleration"},
    {"structure": "single", "basis": "diagonal", "order": 6, "reference_velocity_input": True},
    {"structure": "per-joint", "basis": "diagonal", "order": 5, "output": "torque"},
    {"structure": "per-joint", "basis": "total-degree", "order": 3, "reference_velocity_input": False},
])
def test_network_variants(onn):
    plain, compiled, *_ = _both(_config("paper_2dof", 0.3, onn=onn), "proposed", "tosm")
    _assert_identical(plain, compiled)


@pytest.mark.parametrize("observers", [
    {"tosm": {"discretisation": "euler"}},
    {"tosm": {"substeps": 3}},
    {"sosm": {"discretisation": "euler", "substeps": 2}},
])
def test_observer_variants(observers):
    config = load_config(ROOT / "robots" / "paper_2dof.toml")
    sections = {name: dataclasses.replace(getattr(config.observers, name), **values)
                for name, values in observers.items()}
    observer = next(iter(observers))
    plain, compiled, *_ = _both(_config("paper_2dof", 0.3, observers=sections), "proposed", observer)
    _assert_identical(plain, compiled)


def test_plant_substeps_uncertainty_mix_and_torque_limits():
    """Two RK4 steps per tick; all four uncertainty terms at once; effort limits that saturate."""
    config = _config("ur5", 0.2,
                     simulation={"duration": 0.2, "control_period": 2e-4, "plant_step": 1e-4},
                     uncertainty={"position_friction": 0.5, "velocity_sine_amplitude": 0.3},
                     controller={"torque_limits": True})
    plain, compiled, scenario, _ = _both(config, "proposed", "tosm")
    kinds = {type(term).__name__ for term in scenario.uncertainty.terms}
    assert kinds == {"PositionQuadraticFriction", "VelocitySineDisturbance", "ViscousCoulombFriction",
                     "LoadDisturbance"}
    _assert_identical(plain, compiled)


def test_saturation_is_counted_the_same():
    config = _config("paper_2dof", 0.3, controller={"torque_limits": True})
    plain_scenario = Scenario.from_config(_with_engine(config, "plain"))
    # The paper URDF's efforts are large; lower them so the start saturates.
    plain_scenario.true_model.model.effortLimit = np.array([20.0, 5.0])
    compiled_scenario = Scenario(_with_engine(config, "compiled"), plain_scenario.true_model,
                                 plain_scenario.nominal_model)
    plain, compiled = (s.run("proposed", "tosm") for s in (plain_scenario, compiled_scenario))
    assert sum(plain.meta["saturated_ticks"]) > 0
    _assert_identical(plain, compiled)


def test_the_blocks_end_in_the_same_state_and_hooks_see_the_same_calls():
    config = _config("paper_2dof", 0.05)
    calls = {"plain": [], "compiled": []}
    progress = {"plain": [], "compiled": []}
    logs, states = {}, {}
    base = Scenario.from_config(config)
    for engine in ("plain", "compiled"):
        scenario = Scenario(_with_engine(config, engine), base.true_model, base.nominal_model)
        plant_holder = {}
        original = scenario.observer

        def observer(name, plant, original=original, holder=plant_holder):
            holder["plant"] = plant
            holder["observer"] = original(name, plant)
            return holder["observer"]

        scenario.observer = observer
        logs[engine] = scenario.run("proposed", "tosm", progress=progress[engine].append,
                                    monitor=lambda t, q, qd, c=calls[engine]: c.append((t, q, qd)))
        plant, obs = plant_holder["plant"], plant_holder["observer"]
        states[engine] = (plant.time, plant.position, plant.velocity, obs.position, obs.velocity,
                          obs.uncertainty, obs.last_measurement)
    _assert_identical(logs["plain"], logs["compiled"])
    assert progress["plain"] == progress["compiled"] and sum(progress["plain"]) > 0
    assert len(calls["plain"]) == len(calls["compiled"]) == len(logs["plain"].time)
    for (t1, q1, d1), (t2, q2, d2) in zip(calls["plain"], calls["compiled"]):
        assert t1 == t2 and np.array_equal(q1, q2) and np.array_equal(d1, d2)
    for a, b in zip(states["plain"], states["compiled"]):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("control_period", [1e-4, 4e-4])  # 1 and 4 plant steps per tick
def test_divergence_stops_both_at_the_same_tick_naming_the_same_joint(control_period):
    """A 10⁹ N·m load throws the arm far out within a few ticks. The state is checked once per tick, after
    its last plant step, by both engines: the same time, joint and value in the message."""
    config = _config("paper_2dof", 0.2, uncertainty={"load_disturbance": 1e9, "load_disturbance_frequency": 1.0},
                     simulation={"duration": 0.2, "control_period": control_period, "plant_step": 1e-4})
    plain, compiled, *_ = _both(config, "ctc", "tosm")
    assert plain.diverged is not None and compiled.diverged is not None
    assert str(plain.diverged) == str(compiled.diverged)
    assert len(plain.time) < 2001
    _assert_identical(plain, compiled)


def test_the_kernels_bound_check_is_the_plain_loops(paper_model):
    """rk4_stage's bound check against simulation._bounded: strict, and False for NaN, on q and q̇ alike."""
    from framework.simulation import _bounded

    S = np.zeros((compiled_loop.UNCERTAINTY, 2))
    S[compiled_loop.NV], S[compiled_loop.IQ] = 2, [0, 1]  # two revolute joints; PLANT_STEP 0: the state stays
    edge = np.nextafter(DIVERGENCE_BOUND, 0.0)
    for row in (compiled_loop.Q, compiled_loop.V):
        for value in (edge, DIVERGENCE_BOUND, -DIVERGENCE_BOUND, -edge, np.nan, np.inf, 0.0):
            S[compiled_loop.Q], S[compiled_loop.V] = 0.0, 0.0
            S[row, 1] = value
            bounded = compiled_loop.rk4_stage(S, np.zeros(2), 3, 0.0)
            assert bounded == (_bounded(S[compiled_loop.Q]) and _bounded(S[compiled_loop.V])), (row, value)


def test_auto_uses_the_compiled_loop_and_says_so():
    log = Scenario.from_config(_config("paper_2dof", 0.01)).run("proposed", "tosm")
    assert log.meta["engine"] == "compiled" and "engine_note" not in log.meta


@pytest.mark.parametrize("observer", ["fd", "true"])
@pytest.mark.parametrize("robot", ["paper_2dof", "ur5"])
def test_the_baseline_observers(robot, observer):
    for controller in ("ctc-z", "proposed"):
        plain, compiled, *_ = _both(_config(robot, 0.1), controller, observer)
        _assert_identical(plain, compiled)


@pytest.mark.parametrize("sensor, observer", [
    ({"counts_per_revolution": 65536}, "tosm"),
    ({"counts_per_revolution": 4096, "noise": 1e-4, "delay": 2}, "sosm"),
    ({"noise": 2e-5, "seed": 3}, "fd"),
    ({"stuck_start": 0.1, "stuck_duration": 0.05, "spike_time": 0.12, "spike": 0.05}, "tosm"),  # spike while stuck
    ({"stuck_start": 0.05, "stuck_duration": 0.02, "spike_time": 0.2, "spike": (0.05, -0.02), "delay": 1,
      "counts_per_revolution": 65536, "noise": 1e-5}, "tosm"),
])
def test_sensor_quantisation_noise_delay_and_faults(sensor, observer):
    """Issue 7's encoder on the paper arm at 1 kHz (10 RK4 steps per tick) and 10 kHz."""
    seed = sensor.pop("seed", 0)
    for period in (1e-3, 1e-4):
        config = _config("paper_2dof", 0.3, sensor=dict(sensor),
                         simulation={"duration": 0.3, "control_period": period, "seed": seed})
        plain, compiled, *_ = _both(config, "proposed", observer)
        _assert_identical(plain, compiled)
        if "stuck_start" in sensor:
            assert plain.meta["faulty_samples"] > 0


def test_what_it_does_not_cover_runs_plain_with_the_reason():
    config = load_config(ROOT / "robots" / "paper_2dof.toml")
    tosm = dataclasses.replace(config.observers.tosm, discretisation="semi-implicit")
    config = _config("paper_2dof", 0.01, observers={"tosm": tosm})
    log = Scenario.from_config(config).run("ctc", "tosm")
    assert log.meta["engine"] == "plain"
    assert 'discretisation "semi-implicit" has no kernel' in log.meta["engine_note"]
    with pytest.raises(ConfigError, match="compiled engine cannot run this loop"):
        Scenario.from_config(_with_engine(config, "compiled")).run("ctc", "tosm")


def _paper_arm_with_a_continuous_joint(tmp_path, duration: float, **sections):
    """The paper's config on its arm with the first joint continuous: q = (cos θ1, sin θ1, θ2)."""
    urdf = (ROOT / "urdf" / "paper_2dof.urdf").read_text()
    first = urdf.index('type="revolute"')
    (tmp_path / "arm.urdf").write_text(urdf[:first] + 'type="continuous"' + urdf[first + len('type="revolute"'):])
    config_text = (ROOT / "robots" / "paper_2dof.toml").read_text()
    config_text = config_text.replace('urdf = "../urdf/paper_2dof.urdf"', f'urdf = "{tmp_path / "arm.urdf"}"')
    assert str(tmp_path / "arm.urdf") in config_text
    (tmp_path / "arm.toml").write_text(config_text)
    config = load_config(tmp_path / "arm.toml")
    changes = {name: dataclasses.replace(getattr(config, name), **values) for name, values in sections.items()}
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=duration),
                               uncertainty=dataclasses.replace(config.uncertainty, position_friction=0.0),
                               **changes)


@pytest.mark.parametrize("observer", ["tosm", "sosm", "fd"])
def test_a_continuous_joint(tmp_path, observer):
    """SO(2) ⊕ and ⊖ as Pinocchio forms them (rotation, first-order renormalisation; the log's branches)."""
    config = _paper_arm_with_a_continuous_joint(tmp_path, 0.5)
    plain, compiled, scenario, _ = _both(config, "proposed", observer)
    assert scenario.true_model.nq == 3 and scenario.true_model.nv == 2
    _assert_identical(plain, compiled)


def test_a_continuous_joint_behind_a_shaped_sensor(tmp_path):
    """Quantisation, noise, delay, a stuck window and a spike, all on the circle."""
    config = _paper_arm_with_a_continuous_joint(
        tmp_path, 0.3, sensor={"counts_per_revolution": 65536, "noise": 1e-5, "delay": 2, "stuck_start": 0.1,
                               "stuck_duration": 0.02, "spike_time": 0.2, "spike": 0.01})
    plain, compiled, *_ = _both(config, "proposed", "tosm")
    assert plain.meta["faulty_samples"] > 0
    _assert_identical(plain, compiled)


@pytest.mark.parametrize("robot", ["kinova", "bravo7_no_ee"])
def test_arms_with_continuous_joints(robot):
    """The Kinova Jaco 2 (`kinova`, three continuous joints) and the Bravo 7 with their n-DOF defaults."""
    config = config_for(robot=robot)
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=0.1))
    plain, compiled, scenario, _ = _both(config, "proposed", "tosm")
    assert scenario.true_model.nq > scenario.true_model.nv
    _assert_identical(plain, compiled)


def test_the_kernels_so2_equals_pinocchios():
    assert compiled_loop._so2_matches_pinocchio() is None


def test_an_unknown_engine_names_the_key():
    config = _config("paper_2dof", 0.01, simulation={"duration": 0.01, "engine": "fast"})
    with pytest.raises(ConfigError, match="simulation.engine"):
        Scenario.from_config(config).run("ctc", "tosm")


def test_a_machine_whose_libm_differs_from_numpy_runs_plain(monkeypatch):
    """The probe's verdict decides: if the kernels' sin/cos/sqrt/tanh/cbrt/sums/products did not
    equal the plain blocks' on this machine, auto would run plain and say why."""
    monkeypatch.setattr(compiled_loop, "_kernels_match_reference",
                        lambda: "the kernels' sin differ from the plain blocks' on this machine")
    log = Scenario.from_config(_config("paper_2dof", 0.01)).run("proposed", "tosm")
    assert log.meta["engine"] == "plain" and "sin differ" in log.meta["engine_note"]
    monkeypatch.undo()
    compiled_loop._kernels_match_reference.cache_clear()
    assert compiled_loop._kernels_match_reference() is None  # recomputed: on this machine they do match


def test_noise_drawn_block_by_block_is_the_same_stream(monkeypatch):
    """Runs longer than one noise block (here 64 samples) draw it block by block, with no seam."""
    monkeypatch.setattr(compiled_loop, "NOISE_BLOCK", 64)
    config = _config("paper_2dof", 0.05, sensor={"noise": 1e-4, "delay": 3})
    plain, compiled, *_ = _both(config, "proposed", "tosm")
    _assert_identical(plain, compiled)


def test_quantisation_rounds_half_to_even_as_the_plain_sensor(paper_model):
    """Exact half-counts (binary-exact here) are where rounding rules differ: both engines round to even."""
    from framework.sensor import PositionSensor

    step = 0.25
    sensor = PositionSensor(paper_model, resolution=np.array([step, step]))
    S = np.zeros((compiled_loop.UNCERTAINTY, 2))
    S[compiled_loop.SHAPES_READING], S[compiled_loop.RESOLUTION], S[compiled_loop.CONTROL_PERIOD] = 1.0, step, 1e-3
    S[compiled_loop.NV], S[compiled_loop.IQ] = 2, [0, 1]  # two revolute joints, neutral 0
    for q in ([0.625, -0.125], [0.375, 2.625], [-0.375, 0.1]):
        S[compiled_loop.Q] = q
        compiled_loop.sample_sensor(S, np.zeros((1, 2)), np.zeros((1, 2)), 0, 0)
        expected = sensor.read(np.array(q))
        assert np.array_equal(S[compiled_loop.SAMPLE], expected), (q, S[compiled_loop.SAMPLE], expected)


def test_a_division_by_zero_is_ieee_in_both_engines():
    """Through the API one can build a network input with an empty range: both engines divide by zero
    the IEEE way (the kernels use NumPy's error model: (2x − 2a) / 0 = +inf, clipped to 1), with no
    exception and the same numbers."""
    logs = []
    base = Scenario.from_config(_config("paper_2dof", 0.05))
    for engine in ("plain", "compiled"):
        scenario = Scenario(_with_engine(_config("paper_2dof", 0.05), engine), base.true_model, base.nominal_model)
        build = scenario.network

        def network(build=build):
            net = build()
            net.input_upper[0] = net.input_lower[0]  # e_1 scaled by 1 / 0
            return net

        scenario.network = network
        with np.errstate(divide="ignore"):
            logs.append(scenario.run("proposed", "tosm"))
    plain, compiled = logs
    assert plain.diverged is None and compiled.diverged is None
    _assert_identical(plain, compiled)


def test_the_command_line_engines_write_the_same_metrics(tmp_path):
    """`track --engine plain` and `--engine compiled`: the same metrics.json but for the engine records."""
    import json

    from framework.cli import main

    written = {}
    for engine in ("plain", "compiled"):
        out = tmp_path / engine
        assert main(["track", "--robot", "ur5", "--duration", "0.2", "--engine", engine, "--workers", "1",
                     "--out", str(out)]) == 0
        metrics = json.loads((out / "metrics.json").read_text())
        assert set(metrics.pop("engines").values()) == {engine}
        assert metrics["settings"]["simulation"].pop("engine") == engine
        written[engine] = metrics
    assert written["plain"] == written["compiled"]


def test_the_kernels_sign_is_numpys_on_special_values():
    """sign_of replaces np.sign in the observer kernel: ±1, 0.0 for both zeros, NaN kept, ±inf, subnormals."""
    values = [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 1e-320, -1e-320, 2.5, -3.0, 5e-324]
    for x in values:
        ours, numpy_s = compiled_loop.sign_of(x), np.sign(x)
        assert np.array([ours]).tobytes() == np.array([numpy_s]).tobytes(), x


def _one_joint_arm(duration: float):
    """The paper's config on its arm with joint2 locked: a 1-DOF pendulum."""
    config = _config("paper_2dof", duration)
    return dataclasses.replace(
        config, robot=dataclasses.replace(config.robot, locked_joints=("joint2",)),
        trajectory=dataclasses.replace(config.trajectory, amplitude=(1.0,), angular_frequency=(0.6366197723675814,),
                                       phase=(0.0,), offset=(-1.0,)),
        uncertainty=dataclasses.replace(config.uncertainty, position_friction=(1.2,), velocity_sine_amplitude=(0.25,)))


@pytest.mark.parametrize("structure", ["single", "per-joint"])
def test_a_network_on_one_degree_of_freedom(structure):
    """With one output, NumPy's own reductions would sum a network's output pairwise (a contiguous axis);
    onn.node_order_sum keeps node order there too, so the compiled loop runs it, bit for bit."""
    config = _one_joint_arm(0.5)
    config = dataclasses.replace(config, onn=dataclasses.replace(config.onn, structure=structure))
    plain, compiled, scenario, _ = _both(config, "proposed", "tosm")
    assert scenario.true_model.nv == 1
    _assert_identical(plain, compiled)
    plain, compiled, *_ = _both(config, "ctc", "tosm")
    _assert_identical(plain, compiled)
