"""Benchmarks: the closed-loop tick, the paper reproduction, batched runs.

    python benchmarks/run.py [--quick] [--json FILE]

Measures, in this one process, with time.perf_counter:

The proposed controller is timed without its structured adaptation of the payload and the drives
(``[controller.proposed] payload = false, drives = false``: the paper's config has it off anyway), so that the
ratios below measure the tick itself; the adaptation's own cost is its ratio in 1 (``adapted``).

1. for the paper arm, ``ur5`` and ``panda`` (robots/*.toml), per control tick:
   * *bare*: the rigid-body calls one tick makes, called directly in a
     tight loop on states taken from a run: per plant substep 4 ABA (RK4),
     per observer substep 1 ABA, and the controller's 1 RNEA;
   * *full*: ``Scenario.run`` of the proposed controller with the TOSM
     observer (plant + observer + ONN + controller + logging) divided by
     its ticks;
   * their ratio, full / bare: what the kernels and the loop add to the
     Pinocchio calls. Both are timed in interleaved rounds (each round
     times each once), so that a slow spell of a shared machine falls on
     both alike;
   * *adapted*: the same run with the structured adaptation on (the n-DOF default; the paper arm has it off),
     against *full*: what the adaptation adds to the tick (target ≤ 1.3);
   * *unfused*: the same run with the tick unfused (``Simulation.run(fused=False)``: the loop as
     framework/simulation.py writes it, the reference the fused tick equals bit for bit), to show what the
     fused kernels save;
2. the wall time of ``framework.studies.reproduce.reproduce`` (the four
   20 s runs; 2 s runs with --quick), with the kernels already compiled,
   and the one-off compilation of the kernels with an empty numba cache
   (in a subprocess, which a first run after installing pays once);
3. batches of the proposed controller (``framework.simulation.simulate``: one
   ``pin.abaInParallel`` / ``rneaInParallel`` per call of the tick) against
   those parallel calls alone on the same batch of states, per scenario and
   tick, with 1 thread and with every CPU: with the TOSM observer and the
   ideal sensor, and with the SOSM observer and a quantised, noisy encoder.

4. ``ControlLoop.step`` (the controller side alone: the proposed controller with the TOSM observer)
   against its own Pinocchio calls, one ABA (the observer's) and one RNEA, in interleaved rounds;
5. a 64-scenario ur5 study (the proposed controller, 1 s each, batches of 16) on a Dask ``local:2``
   cluster against the same study in this process on one core, and on ``local:1`` against in process
   (the Dask path's overhead per scenario); the clusters are started before the timing;
6. a ur5 study on the MuJoCo plant, per run, against the same scenarios run one at a time as ``track``
   runs them (``Scenario.run``), in interleaved rounds.

Every figure is the minimum over repeats (the least disturbed by other
processes, which is what the code costs); medians are in the JSON too.
Every ratio in the JSON is a number under a key containing ``ratio``, and no other key contains it.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib.metadata
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from framework.config import load_config, with_child
from framework.scenario import Scenario
from framework.simulation import run_scenario, simulate, substeps_per_tick, tick_count
from framework.studies.reproduce import reproduce
from framework.studies.sweep import monte_carlo_study

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
ROBOT_NAMES = ("paper_2dof", "ur5", "panda")

#: Targets.
TARGET_STEP_RATIO = 1.5  # full tick / its bare Pinocchio calls
TARGET_REPRODUCTION_S = 10.0  # on 2 cores
TARGET_BATCH_RATIO = 2.0  # batched tick per scenario / the parallel calls it makes, per scenario
TARGET_ADAPTATION_RATIO = 1.3  # the tick with the structured adaptation / without it

#: The batch variants: name → section overrides.
BATCH_VARIANTS = {
    "tosm": ("tosm", {}),
    "sosm_quantised_noisy": ("sosm", {"sensor": {"counts_per_revolution": 2 ** 16, "noise": 2.4e-5}}),
}


def machine() -> dict:
    """nproc, CPU model, Python and library versions."""
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "usable_cpus": len(os.sched_getaffinity(0)), "cpu": model,
            "python": platform.python_version(), "pinocchio": pin.__version__, "numpy": np.__version__,
            "numba": importlib.metadata.version("numba"),
            "load_average_at_start": list(os.getloadavg())}


def config_of(name: str, duration: float | None = None, sections: dict | None = None, adapted: bool = False):
    """robots/NAME.toml, its structured adaptation off unless ``adapted`` (module docstring)."""
    config = load_config(ROBOTS / f"{name}.toml")
    simulation = dataclasses.replace(config.simulation, **({"duration": duration} if duration is not None else {}))
    changes = {key: dataclasses.replace(getattr(config, key), **values) for key, values in (sections or {}).items()}
    config = dataclasses.replace(config, simulation=simulation, **changes)
    if not adapted:
        config = without_adaptation(config)
    return config


def without_adaptation(config):
    """The config with the proposed controller's structured adaptation off."""
    section = dataclasses.replace(config.controller.proposed, payload=False, drives=False)
    return dataclasses.replace(config, controller=with_child(config.controller, "proposed", section))


# -- 1. single step ---------------------------------------------------------------

def bare_tick(scenario: Scenario, states: dict, rounds: int) -> float:
    """Seconds per tick of the rigid-body calls one tick makes, on the logged states.

    Each tick's states are bound to local names once, before its calls, as the loop binds its rows:
    indexing a NumPy row inside every call would add about 0.075 µs per argument and flatter the ratio.
    """
    sim, tosm = scenario.config.simulation, scenario.config.observers.tosm
    plant_substeps = substeps_per_tick(sim.control_period, sim.plant_step)
    observer_substeps = tosm.substeps
    true, nominal = scenario.true_model.model, scenario.nominal_model.model
    true_data, nominal_data = true.createData(), nominal.createData()
    names = ("q", "v", "tau", "y", "x2", "a")
    ticks = list(zip(*(list(states[name]) for name in names)))  # rows as 1-D arrays
    aba, rnea, world = pin.aba, pin.rnea, pin.Convention.WORLD
    start = time.perf_counter()
    for _ in range(rounds):
        for q, v, tau, y, x2, a in ticks:
            for _ in range(plant_substeps):
                aba(true, true_data, q, v, tau, world)
                aba(true, true_data, q, v, tau, world)
                aba(true, true_data, q, v, tau, world)
                aba(true, true_data, q, v, tau, world)
            for _ in range(observer_substeps):
                aba(nominal, nominal_data, y, x2, tau, world)
            rnea(nominal, nominal_data, y, x2, a)
    return (time.perf_counter() - start) / (rounds * len(ticks))


def representative_states(scenario: Scenario, count: int = 64) -> dict:
    """States of a short proposed/TOSM run, every few ticks (q, q̇, τ, samples, estimates, q_d, a)."""
    log = run_scenario(scenario, "proposed", "tosm")
    rows = np.linspace(0, len(log.time) - 1, count).astype(int)
    a = np.gradient(log.velocity, log.time, axis=0)
    return {"q": log.position[rows], "v": log.velocity[rows], "tau": log.torque[rows],
            "y": log.measured_position[rows], "x2": log.velocity_estimate[rows], "a": a[rows]}


def single_step(name: str, quick: bool) -> dict:
    """Bare calls, the full tick and the same tick unfused, measured in interleaved rounds; each figure the
    minimum (and median)."""
    from framework.simulation import Simulation

    duration = 1.0  # [s] of the timed full runs (10001 ticks at 10 kHz: the run's setup is about 1 % of it)
    scenario = Scenario.from_config(config_of(name, duration))
    states = representative_states(Scenario(config_of(name, 0.05), scenario.true_model, scenario.nominal_model))
    bare_rounds, rounds = (20, 4) if quick else (60, 12)
    sim = scenario.config.simulation
    ticks = tick_count(duration, sim.control_period)
    adapted_scenario = Scenario(config_of(name, duration, adapted=True), scenario.true_model, scenario.nominal_model)
    run_scenario(scenario, "proposed", "tosm")  # warm up (and compile)
    run_scenario(adapted_scenario, "proposed", "tosm")

    def full(which: Scenario = scenario) -> float:
        start = time.perf_counter()
        run_scenario(which, "proposed", "tosm")
        return (time.perf_counter() - start) / ticks

    def unfused() -> float:
        simulation = Simulation([scenario.build("proposed", "tosm")], scenario.trajectory, duration=duration,
                                control_period=sim.control_period, plant_step=sim.plant_step)
        start = time.perf_counter()
        simulation.run(fused=False)
        return (time.perf_counter() - start) / ticks

    unfused()  # warm up its kernels
    measured: dict[str, list[float]] = {"bare": [], "full": [], "unfused": [], "adapted": []}
    for _ in range(rounds):
        measured["bare"].append(bare_tick(scenario, states, bare_rounds))
        measured["full"].append(full())
        measured["unfused"].append(unfused())
        measured["adapted"].append(full(adapted_scenario))
    (bare, bare_median), (tick, tick_median), (loose, loose_median), (adapted, adapted_median) = (
        (min(v), statistics.median(v)) for v in measured.values())
    onn = scenario.config.onn
    adapts = adapted_scenario.build("proposed", "tosm").controller.adaptation is not None
    return {"bare_us": 1e6 * bare, "bare_us_median": 1e6 * bare_median,
            "full_us": 1e6 * tick, "full_us_median": 1e6 * tick_median,
            "adapted_us": 1e6 * adapted, "adapted_us_median": 1e6 * adapted_median, "adapts": adapts,
            "adapted_to_full_ratio": adapted / tick, "adapted_to_full_ratio_median": adapted_median / tick_median,
            "unfused_us": 1e6 * loose, "unfused_us_median": 1e6 * loose_median,
            "full_to_bare_ratio": tick / bare, "full_to_bare_ratio_median": tick_median / bare_median,
            "unfused_to_bare_ratio": loose / bare,
            "ticks_timed": ticks, "rounds": rounds, "onn": f"{onn.structure}/{onn.output}/{onn.basis}{onn.order}"}


# -- 2. reproduction ----------------------------------------------------------------

def reproduction(quick: bool) -> dict:
    duration = 2.0 if quick else None
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        reproduce(Path(out), duration=duration, show_progress=False)
        wall = time.perf_counter() - start
    return {"wall_s": wall, "run_length_s": duration or 20.0, "shortened": quick,
            "workers": os.cpu_count(), "target_s": TARGET_REPRODUCTION_S,
            "wall_to_target_ratio": wall / TARGET_REPRODUCTION_S,
            "kernel_compilation_s": kernel_compilation()}


def kernel_compilation() -> float:
    """Seconds a fresh process with an empty numba cache spends on a 1-tick run beyond one with the cache
    filled: the one-off cost of compiling the kernels (a first run after installing pays it)."""
    code = ("import time; t = time.perf_counter(); from framework.studies.reproduce import reproduce; "
            "import tempfile, pathlib; reproduce(pathlib.Path(tempfile.mkdtemp()), duration=1e-4, workers=1, "
            "show_progress=False); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout.split()[-1])
        warm = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout.split()[-1])
    return cold - warm


# -- 3. batches -----------------------------------------------------------------------

def _build_runs(scenarios: list, observer: str) -> list:
    return [scenario.build("proposed", observer) for scenario in scenarios]


def _time_batch_run(runs, trajectory, sim, threads: int, count: int) -> float:
    """Seconds per scenario and tick of one batch of ``runs()``."""
    batch_runs = runs()
    start = time.perf_counter()
    simulate(batch_runs, trajectory, duration=sim.duration, control_period=sim.control_period,
             plant_step=sim.plant_step, threads=threads)
    return (time.perf_counter() - start) / count


def _time_parallel_calls(threads: int, pools: tuple, states: tuple, size: int, reps: int = 20) -> tuple[float, float]:
    """Seconds per scenario of one abaInParallel (true model) and one rneaInParallel (nominal model)."""
    (true_pool, nominal_pool), (q, v, tau, out) = pools, states
    start = time.perf_counter()
    for _ in range(reps):
        pin.abaInParallel(threads, true_pool, q.T, v.T, tau.T, out.T)
    middle = time.perf_counter()
    for _ in range(reps):
        pin.rneaInParallel(threads, nominal_pool, q.T, v.T, tau.T, out.T)
    end = time.perf_counter()
    return (middle - start) / (reps * size), (end - middle) / (reps * size)


def batch(name: str, size: int, quick: bool) -> dict:
    duration = 0.02 if quick else 0.05  # [s] of batched run per timing
    results = {}
    for variant, (observer, sections) in BATCH_VARIANTS.items():
        config = config_of(name, duration, sections)
        base = Scenario.from_config(config)
        study = monte_carlo_study(config, size, 0)  # the Monte-Carlo sweep's draws, on the base's models
        scenarios = [Scenario(study.config(i), base.true_model, base.nominal_model) for i in range(size)]
        sim = config.simulation
        ticks = tick_count(duration, sim.control_period)
        model = base.true_model
        rng = np.random.default_rng(0)
        q = np.array([model.random_configuration(rng) for _ in range(size)])
        v, tau = rng.uniform(-1, 1, (2, size, model.nv))
        out = np.empty_like(v)
        substeps = substeps_per_tick(sim.control_period, sim.plant_step)
        observer_calls = getattr(config.observers, observer).substeps
        for threads in sorted({1, os.cpu_count() or 1}):
            pools = (pin.ModelPool(model.model, threads), pin.ModelPool(base.nominal_model.model, threads))
            runs = functools.partial(_build_runs, scenarios, observer)
            _time_batch_run(runs, base.trajectory, sim, threads, ticks * size)  # warm up
            steps, abas, rneas = [], [], []
            for _ in range(3 if quick else 5):  # interleaved rounds, as in single_step
                steps.append(_time_batch_run(runs, base.trajectory, sim, threads, ticks * size))
                aba, rnea = _time_parallel_calls(threads, pools, (q, v, tau, out), size)
                abas.append(aba)
                rneas.append(rnea)
            (step, step_median), (aba, aba_median), (rnea, _) = (
                (min(x), statistics.median(x)) for x in (steps, abas, rneas))
            tick_calls = (4 * substeps + observer_calls) * aba + rnea
            key = f"threads_{threads}" if variant == "tosm" else f"{variant}_threads_{threads}"
            results[key] = {
                "observer": observer, "sensor": sections.get("sensor", "ideal"),
                "batch_size": size, "ticks_timed": ticks,
                "step_us_per_scenario": 1e6 * step, "step_us_per_scenario_median": 1e6 * step_median,
                "aba_in_parallel_us_per_scenario": 1e6 * aba,
                "aba_in_parallel_us_per_scenario_median": 1e6 * aba_median,
                "rnea_in_parallel_us_per_scenario": 1e6 * rnea,
                "tick_parallel_calls_us_per_scenario": 1e6 * tick_calls,
                "step_to_tick_parallel_calls_ratio": step / tick_calls,
            }
    return results


# -- 4. the controller side alone ------------------------------------------------------

def control_loop(name: str, quick: bool) -> dict:
    from framework import ControlLoop

    loop = ControlLoop.from_config(config_of(name), controller="proposed", observer="tosm")
    rng = np.random.default_rng(0)
    model = loop.model
    samples = [model.random_configuration(rng) for _ in range(64)]
    calls = 2000 if quick else 10000
    pin_model, data = model.model, model.model.createData()
    v = np.zeros(model.nv)

    def steps() -> float:
        loop.reset(samples[0])
        start = time.perf_counter()
        for i in range(calls):
            loop.step(samples[i % 64])
        return (time.perf_counter() - start) / calls

    def bare() -> float:
        aba, rnea, world = pin.aba, pin.rnea, pin.Convention.WORLD
        start = time.perf_counter()
        for i in range(calls):
            q = samples[i % 64]
            aba(pin_model, data, q, v, v, world)
            rnea(pin_model, data, q, v, v)
        return (time.perf_counter() - start) / calls

    steps()  # warm up
    rounds = [(steps(), bare()) for _ in range(4 if quick else 10)]
    step, calls_time = min(r[0] for r in rounds), min(r[1] for r in rounds)
    return {"step_us": 1e6 * step, "bare_us": 1e6 * calls_time, "step_to_bare_ratio": step / calls_time,
            "calls_timed": calls}


# -- 5. studies on a cluster ---------------------------------------------------------------

STUDY = """
[sweep]
base = "{base}"
controllers = ["proposed"]
observers = ["tosm"]
n = 64
seed = 0
batch_size = 16

[sweep.draw]
"uncertainty.payload_mass" = {{uniform = [0, 2]}}
"""


def studies(quick: bool) -> dict:
    from framework.studies.parameter_sweep import DaskBackend, run_study

    duration = 0.2 if quick else 1.0
    with tempfile.TemporaryDirectory() as folder:
        folder_path = Path(folder)
        base = (ROBOTS / "ur5.toml").read_text().replace("duration = 10.0", f"duration = {duration}")
        (folder_path / "ur5.toml").write_text(base)
        path = folder_path / "study.toml"
        path.write_text(STUDY.format(base="ur5.toml"))

        def timed(out: str, backend=None) -> float:
            start = time.perf_counter()
            run_study(path, folder_path / out, show_progress=False, backend=backend)
            return time.perf_counter() - start

        repeats = 1 if quick else 2  # the minimum over repeats, as everywhere in this file
        timed("warm")
        alone = min(timed("alone") for _ in range(repeats))
        results = {"scenarios": 64, "run_length_s": duration, "in_process_s": alone}
        for workers in (1, 2):
            backend = DaskBackend(f"local:{workers}")
            try:
                timed("warm", backend)
                results[f"local_{workers}_s"] = min(timed(f"local{workers}", backend) for _ in range(repeats))
            finally:
                backend.close()
    results["local_2_speedup_ratio"] = alone / results["local_2_s"]
    results["local_1_to_in_process_ratio"] = results["local_1_s"] / alone
    return results


MUJOCO_STUDY = """
[sweep]
base = "{base}"
controllers = ["proposed"]
observers = ["tosm"]
n = {n}
seed = 0
batch_size = {n}

[sweep.draw]
"uncertainty.payload_mass" = {{uniform = [0, 2]}}
"""


def mujoco_study(quick: bool) -> dict:
    """A study on the MuJoCo plant (in process, one batch) against the same scenarios run one by one on MuJoCo
    as ``track`` runs them, per run: a study must cost no more per run than the command that runs one."""
    from framework.studies.parameter_sweep import run_study
    from framework.studies.study import load_study

    n, duration = (4, 0.2) if quick else (8, 0.5)
    with tempfile.TemporaryDirectory() as folder:
        folder_path = Path(folder)
        base = (ROBOTS / "ur5.toml").read_text().replace("duration = 10.0", f"duration = {duration}")
        (folder_path / "ur5.toml").write_text(base + '\n[plant]\nengine = "mujoco"\n')
        path = folder_path / "study.toml"
        path.write_text(MUJOCO_STUDY.format(base="ur5.toml", n=n))
        study = load_study(path)

        def in_study(out: str) -> float:
            start = time.perf_counter()
            run_study(path, folder_path / out, show_progress=False)
            return (time.perf_counter() - start) / n

        def one_by_one() -> float:
            start = time.perf_counter()
            for i in range(n):
                run_scenario(Scenario.from_config(study.config(i)), "proposed", "tosm")
            return (time.perf_counter() - start) / n

        in_study("warm")
        rounds = [(in_study(f"r{r}"), one_by_one()) for r in range(1 if quick else 2)]
    per_run, alone = min(r[0] for r in rounds), min(r[1] for r in rounds)
    return {"scenarios": n, "run_length_s": duration, "study_s_per_run": per_run, "track_s_per_run": alone,
            "study_to_track_per_run_ratio": per_run / alone}


# -- report ---------------------------------------------------------------------------

def table(report: dict) -> str:
    lines = [f"machine: {report['machine']['nproc']} CPUs ({report['machine']['cpu']}), "
             f"Python {report['machine']['python']}, Pinocchio {report['machine']['pinocchio']}, "
             f"load average at start {report['machine']['load_average_at_start'][0]:.2f}",
             "all figures: minimum over repeats",
             "",
             "1. one closed-loop tick (proposed controller, TOSM observer) [µs]",
             f"{'robot':<12}{'bare':>8}{'full':>8}{'full/bare':>11}{'unfused':>9}{'unfused/bare':>14}"
             f"{'adapted':>9}{'adapted/full':>14}"]
    for name, row in report["single_step"].items():
        adapted = (f"{row['adapted_us']:>9.2f}{row['adapted_to_full_ratio']:>14.2f}" if row["adapts"]
                   else f"{'(off)':>9}{'':>14}")
        lines.append(f"{name:<12}{row['bare_us']:>8.2f}{row['full_us']:>8.2f}{row['full_to_bare_ratio']:>11.2f}"
                     f"{row['unfused_us']:>9.2f}{row['unfused_to_bare_ratio']:>14.2f}{adapted}")
    lines.append(f"   (target ≤ {TARGET_STEP_RATIO:g}; bare = the tick's ABA and RNEA calls alone; unfused = the same "
                 "tick, the loop as simulation.py writes it; adapted = with the structured adaptation, target "
                 f"adapted/full ≤ {TARGET_ADAPTATION_RATIO:g})")
    rep = report["reproduction"]
    lines += ["", f"2. paper reproduction (4 runs of {rep['run_length_s']:g} s"
                  f"{', SHORTENED by --quick' if rep['shortened'] else ''}, {rep['workers']} workers): "
                  f"{rep['wall_s']:.1f} s   target < {TARGET_REPRODUCTION_S:g} s (for 20 s runs)",
              f"   one-off kernel compilation with an empty numba cache: {rep['kernel_compilation_s']:.1f} s",
              "", "3. batched proposed step vs the parallel Pinocchio calls it makes [µs per scenario and tick]",
              f"{'robot':<12}{'variant':<30}{'N':>5}{'batch step':>12}{'tick calls':>12}{'step/calls':>11}"]
    for name, by_key in report["batch"].items():
        for key, row in by_key.items():
            lines.append(f"{name:<12}{key:<30}{row['batch_size']:>5}{row['step_us_per_scenario']:>12.2f}"
                         f"{row['tick_parallel_calls_us_per_scenario']:>12.2f}"
                         f"{row['step_to_tick_parallel_calls_ratio']:>11.2f}")
    lines.append(f"   ('tick calls': the abaInParallel and rneaInParallel calls one batched tick makes; "
                 f"target ≤ {TARGET_BATCH_RATIO:g})")
    lines += ["", "4. ControlLoop.step (proposed, TOSM) vs its own ABA + RNEA calls [µs]",
              f"{'robot':<12}{'bare':>8}{'step':>8}{'step/bare':>11}"]
    for name, row in report["control_loop"].items():
        lines.append(f"{name:<12}{row['bare_us']:>8.2f}{row['step_us']:>8.2f}{row['step_to_bare_ratio']:>11.2f}")
    st = report["studies"]
    lines += ["", f"5. a {st['scenarios']}-scenario ur5 study ({st['run_length_s']:g} s runs): in process "
                  f"{st['in_process_s']:.1f} s, Dask local:1 {st['local_1_s']:.1f} s, local:2 {st['local_2_s']:.1f} s",
              f"   local:2 speed-up over in process {st['local_2_speedup_ratio']:.2f} (target ≥ 1.7); "
              f"local:1 / in process {st['local_1_to_in_process_ratio']:.2f} (target ≤ 1.1)"]
    mj = report["mujoco_study"]
    lines += ["", f"6. a {mj['scenarios']}-scenario ur5 study on the MuJoCo plant ({mj['run_length_s']:g} s runs), "
                  f"per run: in the study {mj['study_s_per_run']:.2f} s, alone as track runs it "
                  f"{mj['track_s_per_run']:.2f} s, ratio {mj['study_to_track_per_run_ratio']:.2f} (target ≤ 1)"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs and fewer repeats (reproduction: 2 s runs)")
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    report = {"machine": machine(), "timing": "time.perf_counter; minimum over repeats (median in *_median)",
              "quick": args.quick, "single_step": {}, "batch": {}, "control_loop": {}}
    for name in ROBOT_NAMES:
        report["single_step"][name] = single_step(name, args.quick)
    size = 64 if args.quick else 256
    for name in ROBOT_NAMES:
        report["batch"][name] = batch(name, size, args.quick)
    for name in ROBOT_NAMES:
        report["control_loop"][name] = control_loop(name, args.quick)
    report["studies"] = studies(args.quick)
    report["mujoco_study"] = mujoco_study(args.quick)
    report["reproduction"] = reproduction(args.quick)
    print(table(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
