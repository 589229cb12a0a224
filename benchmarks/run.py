"""Benchmarks of issue 5: closed-loop step, paper reproduction, batched runs.

    python benchmarks/run.py [--quick] [--json FILE]

Measures, in this one process, with time.perf_counter:

1. for the paper arm, ``ur5`` and ``panda`` (robots/*.toml), per control tick:
   * *bare*: the rigid-body calls one tick has to make, called directly in
     a tight loop on states taken from a run: per plant substep 4 ABA (RK4),
     per observer substep 1 ABA, and the controller's 1 RNEA. This is what
     the compiled loop calls; the plain loop also calls Pinocchio's
     integrate/difference (5 integrate and 3 difference per tick), timed
     as *bare + geometry*;
   * *full*: ``Scenario.run`` of the proposed controller with the TOSM
     observer (plant + observer + ONN + controller + logging) divided by
     its ticks, with the compiled engine and with the plain one;
   * ratios: compiled full / bare (the issue's target ≤ 2), plain full /
     (bare + geometry), and plain / compiled;
   * all four timed in interleaved rounds (each round times each once), so
     that a slow spell of a shared machine does not fall on one of them only;
2. the wall time of ``framework.studies.reproduce.reproduce`` (the four
   20 s runs; 2 s runs with --quick), with the kernels already compiled,
   and the one-off compilation of the kernels with an empty numba cache
   (in a subprocess, which a first run after installing pays once);
3. batched runs (framework/batch.py) of the proposed controller against
   ``pin.abaInParallel`` on the same batch of states, per scenario and tick,
   with 1 thread and with every CPU.

Every figure is the minimum over repeats (the least disturbed by other
processes, which is what the code costs); medians are in the JSON too. The
tick's and the batch's figures and their yardsticks are timed in
interleaved rounds (one of each per round), so that their ratios compare
timings taken under the same load.
Every ratio in the JSON is a number under a key containing ``ratio``, and no other key contains it.
"""

from __future__ import annotations

import argparse
import dataclasses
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

from framework.batch import Batch
from framework.config import load_config
from framework.scenario import Scenario
from framework.simulation import substeps_per_tick
from framework.studies.reproduce import reproduce
from framework.studies.sweep import draw, scenarios_for

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
ROBOT_NAMES = ("paper_2dof", "ur5", "panda")

#: Targets of issue 5.
TARGET_STEP_RATIO = 2.0  # full step / bare Pinocchio calls
TARGET_REPRODUCTION_S = 10.0  # on 2 cores
TARGET_BATCH_RATIO = 2.0  # batched step per scenario / abaInParallel per scenario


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


def config_of(name: str, duration: float | None = None, engine: str = "auto"):
    config = load_config(ROBOTS / f"{name}.toml")
    simulation = dataclasses.replace(config.simulation, engine=engine,
                                     **({"duration": duration} if duration is not None else {}))
    return dataclasses.replace(config, simulation=simulation)


# -- 1. single step ---------------------------------------------------------------

def bare_tick(scenario: Scenario, states: dict, rounds: int, geometry: bool) -> float:
    """Seconds per tick of the rigid-body calls one tick makes (with ``geometry``: also the plain
    loop's integrate/difference calls), on the logged states.

    Each tick's states are bound to local names once, before its calls, as the loops bind theirs:
    indexing a NumPy row inside every call would add about 0.075 µs per argument (0.22 µs per ABA
    call, a fifth of a 2-DOF ABA) and flatter the ratio.
    """
    sim, tosm = scenario.config.simulation, scenario.config.observers.tosm
    plant_substeps = substeps_per_tick(sim.control_period, sim.plant_step)
    observer_substeps = tosm.substeps
    true, nominal = scenario.true_model.model, scenario.nominal_model.model
    true_data, nominal_data = true.createData(), nominal.createData()
    names = ("q", "v", "tau", "y", "x1", "x2", "qd", "a")
    ticks = list(zip(*(list(states[name]) for name in names), list(1e-5 * states["v"])))  # rows as 1-D arrays
    aba, rnea, integrate, difference, world = pin.aba, pin.rnea, pin.integrate, pin.difference, pin.Convention.WORLD
    start = time.perf_counter()
    if geometry:
        for _ in range(rounds):
            for q, v, tau, y, x1, x2, qd, a, dq in ticks:
                for _ in range(plant_substeps):
                    aba(true, true_data, q, v, tau, world)
                    integrate(true, q, dq)
                    aba(true, true_data, q, v, tau, world)
                    integrate(true, q, dq)
                    aba(true, true_data, q, v, tau, world)
                    integrate(true, q, dq)
                    aba(true, true_data, q, v, tau, world)
                    integrate(true, q, dq)
                for _ in range(observer_substeps):
                    difference(nominal, x1, y)
                    aba(nominal, nominal_data, y, x2, tau, world)
                    integrate(nominal, x1, dq)
                difference(nominal, y, qd)
                rnea(nominal, nominal_data, y, x2, a)
                difference(true, q, qd)
    else:
        for _ in range(rounds):
            for q, v, tau, y, x1, x2, qd, a, dq in ticks:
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
    log = scenario.run("proposed", "tosm")
    rows = np.linspace(0, len(log.time) - 1, count).astype(int)
    a = np.gradient(log.velocity, log.time, axis=0)
    return {"q": log.position[rows], "v": log.velocity[rows], "tau": log.torque[rows],
            "y": log.measured_position[rows], "x1": log.measured_position[rows],
            "x2": log.velocity_estimate[rows], "qd": log.reference_position[rows], "a": a[rows]}


def single_step(name: str, quick: bool) -> dict:
    """Bare calls, bare + geometry, and the full tick on both engines, measured in rounds: each round
    times each of them once, so that a slow spell of this shared machine falls on all of them alike,
    and each figure is the minimum (and median) over the rounds."""
    duration = 1.0  # [s] of the timed full runs (10001 ticks at 10 kHz: the run's setup is about 1 % of it)
    scenarios = {engine: Scenario.from_config(config_of(name, duration, engine)) for engine in ("compiled", "plain")}
    base = scenarios["compiled"]
    states = representative_states(Scenario(config_of(name, 0.05), base.true_model, base.nominal_model))
    bare_rounds, rounds = (20, 4) if quick else (60, 12)
    ticks = int(duration / base.config.simulation.control_period + 1e-9) + 1
    for engine, scenario in scenarios.items():
        log = scenario.run("proposed", "tosm")  # warm up (and compile)
        assert log.meta["engine"] == engine, log.meta

    def full(scenario: Scenario) -> float:
        start = time.perf_counter()
        scenario.run("proposed", "tosm")
        return (time.perf_counter() - start) / ticks

    measured = {"bare": [], "bare_geometry": [], "compiled": [], "plain": []}
    for round_ in range(rounds):
        measured["bare"].append(bare_tick(base, states, bare_rounds, geometry=False))
        measured["bare_geometry"].append(bare_tick(base, states, bare_rounds, geometry=True))
        measured["compiled"].append(full(scenarios["compiled"]))
        if round_ % 3 == 0:  # the plain tick is 5-10x longer: fewer rounds give it as many seconds
            measured["plain"].append(full(scenarios["plain"]))
    (bare, bare_median), (bare_geometry, _), (compiled, compiled_median), (plain, plain_median) = (
        (min(v), statistics.median(v)) for v in measured.values())
    onn = base.config.onn
    return {"bare_us": 1e6 * bare, "bare_us_median": 1e6 * bare_median, "bare_with_geometry_us": 1e6 * bare_geometry,
            "full_us": 1e6 * compiled, "full_us_median": 1e6 * compiled_median,
            "plain_full_us": 1e6 * plain, "plain_full_us_median": 1e6 * plain_median,
            "full_to_bare_ratio": compiled / bare, "full_to_bare_ratio_median": compiled_median / bare_median,
            "plain_full_to_bare_with_geometry_ratio": plain / bare_geometry,
            "plain_to_compiled_ratio": plain / compiled, "ticks_timed": ticks, "rounds": rounds,
            "onn": f"{onn.structure}/{onn.output}/{onn.basis}{onn.order}"}


# -- 2. reproduction ----------------------------------------------------------------

def reproduction(quick: bool) -> dict:
    duration = 2.0 if quick else None
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        metrics = reproduce(Path(out), duration=duration, show_progress=False)
        wall = time.perf_counter() - start
    return {"wall_s": wall, "run_length_s": duration or 20.0, "shortened": quick,
            "workers": os.cpu_count(), "target_s": TARGET_REPRODUCTION_S,
            "wall_to_target_ratio": wall / TARGET_REPRODUCTION_S, "engines": metrics["engines"],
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

def batch(name: str, size: int, quick: bool) -> dict:
    duration = 0.02 if quick else 0.05  # [s] of batched run per timing
    config = config_of(name, duration)
    base = Scenario.from_config(config)
    scenarios = scenarios_for(base, draw(size, 0, base.true_model.dof_kinds))
    results = {}
    for threads in sorted({1, os.cpu_count() or 1}):
        engine = Batch(scenarios, "proposed", threads=threads)
        ticks = int(duration / config.simulation.control_period + 1e-9) + 1

        def run() -> float:
            start = time.perf_counter()
            engine.run()
            return (time.perf_counter() - start) / (ticks * size)

        run()  # warm up
        plant = engine.plant
        q, v = plant.position, plant.velocity
        tau = engine.controller.dynamics.inverse(q, v, np.zeros_like(v))
        true_pool, nominal_pool = plant.dynamics.pool, engine.observer.dynamics.pool
        out = np.empty_like(v)

        def aba_call(reps=50) -> float:
            start = time.perf_counter()
            for _ in range(reps):
                pin.abaInParallel(threads, true_pool, q.T, v.T, tau.T, out.T)
            return (time.perf_counter() - start) / (reps * size)

        def rnea_call(reps=50) -> float:
            start = time.perf_counter()
            for _ in range(reps):
                pin.rneaInParallel(threads, nominal_pool, q.T, v.T, tau.T, out.T)
            return (time.perf_counter() - start) / (reps * size)

        steps, abas, rneas = [], [], []
        for _ in range(3 if quick else 5):  # interleaved rounds, as in single_step
            steps.append(run())
            abas.append(aba_call())
            rneas.append(rnea_call())
        (step, step_median), (aba, aba_median), (rnea, _) = (
            (min(v), statistics.median(v)) for v in (steps, abas, rneas))
        substeps = substeps_per_tick(config.simulation.control_period, config.simulation.plant_step)
        tick_calls = (4 * substeps + config.observers.tosm.substeps) * aba + rnea
        results[f"threads_{threads}"] = {
            "batch_size": size, "ticks_timed": ticks,
            "step_us_per_scenario": 1e6 * step, "step_us_per_scenario_median": 1e6 * step_median,
            "aba_in_parallel_us_per_scenario": 1e6 * aba, "aba_in_parallel_us_per_scenario_median": 1e6 * aba_median,
            "rnea_in_parallel_us_per_scenario": 1e6 * rnea,
            "tick_parallel_calls_us_per_scenario": 1e6 * tick_calls,
            "step_to_aba_in_parallel_ratio": step / aba,
            "step_to_tick_parallel_calls_ratio": step / tick_calls,
        }
    return results


# -- report ---------------------------------------------------------------------------

def table(report: dict) -> str:
    lines = [f"machine: {report['machine']['nproc']} CPUs ({report['machine']['cpu']}), "
             f"Python {report['machine']['python']}, Pinocchio {report['machine']['pinocchio']}, "
             f"load average at start {report['machine']['load_average_at_start'][0]:.2f}",
             "all figures: minimum over repeats",
             "",
             "1. one closed-loop tick (proposed controller, TOSM observer) [µs]",
             f"{'robot':<12}{'bare':>8}{'compiled':>10}{'ratio':>7}   {'bare+geom':>10}{'plain':>8}{'ratio':>7}"
             f"{'plain/compiled':>16}",
             f"{'':<12}{'':>8}{'full':>10}{'':>7}   {'':>10}{'full':>8}"]
    for name, row in report["single_step"].items():
        lines.append(f"{name:<12}{row['bare_us']:>8.1f}{row['full_us']:>10.1f}{row['full_to_bare_ratio']:>7.2f}   "
                     f"{row['bare_with_geometry_us']:>10.1f}{row['plain_full_us']:>8.1f}"
                     f"{row['plain_full_to_bare_with_geometry_ratio']:>7.2f}{row['plain_to_compiled_ratio']:>16.2f}")
    lines.append(f"   (compiled full / bare: target ≤ {TARGET_STEP_RATIO:g}; bare = the tick's ABA and RNEA calls, "
                 "bare+geom = with the plain loop's integrate/difference calls)")
    rep = report["reproduction"]
    lines += ["", f"2. paper reproduction (4 runs of {rep['run_length_s']:g} s{', SHORTENED by --quick' if rep['shortened'] else ''},"
                  f" {rep['workers']} workers, engines {sorted(set(rep['engines'].values()))}): {rep['wall_s']:.1f} s"
                  f"   target < {TARGET_REPRODUCTION_S:g} s (for 20 s runs)",
              f"   one-off kernel compilation with an empty numba cache: {rep['kernel_compilation_s']:.1f} s",
              "", "3. batched proposed/TOSM step vs pin.abaInParallel on the same batch [µs per scenario]",
              f"{'robot':<12}{'N':>5}{'threads':>8}{'batch step':>12}{'1 abaInPar':>12}{'step/aba':>10}"
              f"{'tick calls':>12}{'step/calls':>11}"]
    for name, by_threads in report["batch"].items():
        for key, row in by_threads.items():
            lines.append(f"{name:<12}{row['batch_size']:>5}{key.split('_')[1]:>8}{row['step_us_per_scenario']:>12.2f}"
                         f"{row['aba_in_parallel_us_per_scenario']:>12.2f}{row['step_to_aba_in_parallel_ratio']:>10.2f}"
                         f"{row['tick_parallel_calls_us_per_scenario']:>12.2f}"
                         f"{row['step_to_tick_parallel_calls_ratio']:>11.2f}")
    lines.append(f"   ('tick calls': the 5 abaInParallel + 1 rneaInParallel one batched tick makes; "
                 f"target ≤ {TARGET_BATCH_RATIO:g})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs and fewer repeats (reproduction: 2 s runs)")
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    report = {"machine": machine(), "timing": "time.perf_counter; minimum over repeats (median in *_median)",
              "quick": args.quick, "single_step": {}, "batch": {}}
    for name in ROBOT_NAMES:
        report["single_step"][name] = single_step(name, args.quick)
    size = 64 if args.quick else 256
    for name in ROBOT_NAMES:
        report["batch"][name] = batch(name, size, args.quick)
    report["reproduction"] = reproduction(args.quick)
    print(table(report))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
