"""Benchmarks of issue 5: closed-loop step, paper reproduction, batched runs.

    python benchmarks/run.py [--quick] [--json FILE]

Measures, in this one process, with time.perf_counter:

1. for the paper arm, ``ur5`` and ``panda`` (robots/*.toml): the *bare*
   cost per control tick of the Pinocchio calls one closed-loop tick makes
   (per plant substep 4 ABA and 4 integrate for RK4; per observer substep
   1 difference, 1 ABA and 1 integrate; the controller's 1 difference and
   1 RNEA; the log's 1 difference), called directly in a tight loop on
   states taken from a run; the framework's *full* step (Scenario.run of
   the proposed controller with the TOSM observer: plant + observer + ONN +
   controller + logging) divided by its ticks; and their ratio;
2. the wall time of ``framework.studies.reproduce.reproduce`` (the four
   20 s runs; 2 s runs with --quick);
3. batched runs (framework/batch.py) of the proposed controller against
   ``pin.abaInParallel`` on the same batch of states, per scenario and tick,
   with 1 thread and with every CPU.

Every figure is the minimum over repeats (the least disturbed by other
processes, which is what the code costs); medians are in the JSON too.
Every ratio in the JSON is a number under a key containing ``ratio``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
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
            "load_average_at_start": list(os.getloadavg())}


def repeat(function, repeats: int) -> tuple[float, float]:
    """(min, median) over ``repeats`` calls of the seconds ``function()`` returns."""
    values = [function() for _ in range(repeats)]
    return min(values), statistics.median(values)


def config_of(name: str, duration: float | None = None):
    config = load_config(ROBOTS / f"{name}.toml")
    if duration is not None:
        config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=duration))
    return config


# -- 1. single step ---------------------------------------------------------------

def bare_tick(scenario: Scenario, states: dict, rounds: int) -> float:
    """Seconds per tick of exactly the Pinocchio calls one tick makes, on the logged states."""
    sim, tosm = scenario.config.simulation, scenario.config.observers.tosm
    plant_substeps = substeps_per_tick(sim.control_period, sim.plant_step)
    observer_substeps = tosm.substeps
    true, nominal = scenario.true_model.model, scenario.nominal_model.model
    true_data, nominal_data = true.createData(), nominal.createData()
    q, v, tau, y, x1, x2, qd, a = (states[k] for k in ("q", "v", "tau", "y", "x1", "x2", "qd", "a"))
    dq = 1e-5 * v
    aba, rnea, integrate, difference = pin.aba, pin.rnea, pin.integrate, pin.difference
    count = len(q)
    start = time.perf_counter()
    for _ in range(rounds):
        for k in range(count):
            for _ in range(plant_substeps):
                aba(true, true_data, q[k], v[k], tau[k])
                integrate(true, q[k], dq[k])
                aba(true, true_data, q[k], v[k], tau[k])
                integrate(true, q[k], dq[k])
                aba(true, true_data, q[k], v[k], tau[k])
                integrate(true, q[k], dq[k])
                aba(true, true_data, q[k], v[k], tau[k])
                integrate(true, q[k], dq[k])
            for _ in range(observer_substeps):
                difference(nominal, x1[k], y[k])
                aba(nominal, nominal_data, y[k], x2[k], tau[k])
                integrate(nominal, x1[k], dq[k])
            difference(nominal, y[k], qd[k])
            rnea(nominal, nominal_data, y[k], x2[k], a[k])
            difference(true, q[k], qd[k])
    return (time.perf_counter() - start) / (rounds * count)


def representative_states(scenario: Scenario, count: int = 64) -> dict:
    """States of a short proposed/TOSM run, every few ticks (q, q̇, τ, samples, estimates, q_d, a)."""
    log = scenario.run("proposed", "tosm")
    rows = np.linspace(0, len(log.time) - 1, count).astype(int)
    a = np.gradient(log.velocity, log.time, axis=0)
    return {"q": log.position[rows], "v": log.velocity[rows], "tau": log.torque[rows],
            "y": log.measured_position[rows], "x1": log.measured_position[rows],
            "x2": log.velocity_estimate[rows], "qd": log.reference_position[rows], "a": a[rows]}


def single_step(name: str, quick: bool) -> dict:
    duration = 0.2 if quick else 0.5  # [s] of the timed full runs
    scenario = Scenario.from_config(config_of(name, duration))
    states = representative_states(Scenario(config_of(name, 0.05), scenario.true_model, scenario.nominal_model))
    bare, bare_median = repeat(lambda: bare_tick(scenario, states, 20 if quick else 60), 5 if quick else 9)
    ticks = int(duration / scenario.config.simulation.control_period + 1e-9) + 1
    scenario.run("proposed", "tosm")  # warm up

    def full() -> float:
        start = time.perf_counter()
        scenario.run("proposed", "tosm")
        return (time.perf_counter() - start) / ticks

    full_min, full_median = repeat(full, 3 if quick else 5)
    return {"bare_us": 1e6 * bare, "bare_us_median": 1e6 * bare_median, "full_us": 1e6 * full_min,
            "full_us_median": 1e6 * full_median, "full_to_bare_ratio": full_min / bare,
            "full_to_bare_ratio_median": full_median / bare_median, "ticks_timed": ticks,
            "onn": f"{scenario.config.onn.structure}/{scenario.config.onn.output}/{scenario.config.onn.basis}"
                   f"{scenario.config.onn.order}"}


# -- 2. reproduction ----------------------------------------------------------------

def reproduction(quick: bool) -> dict:
    duration = 2.0 if quick else None
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        reproduce(Path(out), duration=duration, show_progress=False)
        wall = time.perf_counter() - start
    return {"wall_s": wall, "duration_s": duration or 20.0, "shortened": quick,
            "workers": os.cpu_count(), "target_s": TARGET_REPRODUCTION_S,
            "wall_to_target_ratio": wall / TARGET_REPRODUCTION_S}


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
        step, step_median = repeat(run, 3)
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

        aba, aba_median = repeat(aba_call, 5)
        rnea, _ = repeat(rnea_call, 5)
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
             f"{'robot':<12}{'bare pin calls':>16}{'full step':>12}{'full/bare':>11}   target ≤ {TARGET_STEP_RATIO:g}"]
    for name, row in report["single_step"].items():
        lines.append(f"{name:<12}{row['bare_us']:>16.1f}{row['full_us']:>12.1f}{row['full_to_bare_ratio']:>11.2f}")
    rep = report["reproduction"]
    lines += ["", f"2. paper reproduction (4 runs of {rep['duration_s']:g} s{', SHORTENED by --quick' if rep['shortened'] else ''},"
                  f" {rep['workers']} workers): {rep['wall_s']:.1f} s   target < {TARGET_REPRODUCTION_S:g} s (for 20 s runs)",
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
