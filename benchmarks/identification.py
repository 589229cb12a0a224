"""Benchmark of identification: accuracy on drawn plants, CTC with the identified model, and the command's time.

    python benchmarks/identification.py [--robots panda,xarm7,kinova] [--draws 3] [--out DIR]

For each robot and draw i, the plant is the robot's description with a tool, armature, viscous damping and dry
friction drawn around it (``[perturbation]`` tool_mass = 0.05, armature = 1, damping = 0.1, friction = 0.05,
seed i: framework/perturbation.py) and nothing else unknown to the controller (``track --as-described``: no
synthetic friction, load, payload or mass mismatch), sampled at 1 kHz through a 2¹⁶-count encoder with
quarter-count noise. Then:

1. ``framework.studies.identify.identify`` (what ``python -m framework identify`` runs: the excitation designed,
   its 20 s run on the plant, the fit with its 100-resample bootstrap), timed by wall clock, the kernels already
   compiled;
2. the tool mass's error relative to the drawn tool mass, and each armature's relative to the drawn armature
   (the plant's values are known here: its true model);
3. CTC (TOSM observer) on the config's own reference for 10 s with the description's model, the identified
   overlay (identified.toml) and the plant's own values (plant.toml, "the true model"): the per-joint tracking
   RMS from t = 1 s, and identified / true per joint.

Targets (docs/identification.md): the tool mass within 5 %, each armature within 10 %, CTC with the identified
model within 1.2 × CTC with the true model on every joint, ``identify`` on a 7-joint arm within 60 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from framework.config import PerturbationSection, to_toml
from framework.json_files import write_json
from framework.studies.identify import identify
from framework.studies.track import as_described, config_for, track, with_overrides
from framework.warm_up import warm_up

PERTURBATION = PerturbationSection(tool_mass=0.05, armature=1.0, damping=0.1, friction=0.05)
COUNTS = 2**16


def drawn_config(robot: str, seed: int, folder: Path) -> Path:
    """The robot's config at 1 kHz with the 2¹⁶-count encoder and the drawn plant, written to ``folder``."""
    config = with_overrides(config_for(robot=robot), None, None, None, 1000.0, COUNTS, 0.25 * 2 * math.pi / COUNTS)
    config = as_described(config)
    config = dataclasses.replace(config, perturbation=dataclasses.replace(PERTURBATION, seed=seed),
                                 name=f"{robot}-plant{seed}")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{robot}-plant{seed}.toml"
    path.write_text(to_toml(config))
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="panda,xarm7,kinova")
    parser.add_argument("--draws", type=int, default=3)
    parser.add_argument("--out", default="results/identification_benchmark")
    args = parser.parse_args(argv)
    from framework.config import load_config

    out = Path(args.out)
    warm_up()
    rows = []
    for robot in args.robots.split(","):
        for seed in range(args.draws):
            folder = out / f"{robot}-plant{seed}"
            config = load_config(drawn_config(robot, seed, folder))
            started = time.perf_counter()
            report = identify(config, folder / "identify", show_progress=False)
            elapsed = time.perf_counter() - started
            payload = report["payload"]
            tool = payload["plant_added_mass"]
            armature = np.array(report["plant_errors"]["armature_relative"], dtype=float)
            tracking = {}
            for name, overlay in (("description", None), ("identified", "identified.toml"), ("true", "plant.toml")):
                run = config if overlay is None else dataclasses.replace(
                    config, robot=dataclasses.replace(config.robot, overlay=str(folder / "identify" / overlay)))
                run = with_overrides(run, 10.0)
                metrics = track(run, folder / f"track-{name}", ("ctc",), ("tosm",), workers=1, show_progress=False,
                                series="none")
                tracking[name] = metrics["tracking"]["ctc"]["rms"]
            ratio = np.array(tracking["identified"]) / np.array(tracking["true"])
            row = {"robot": robot, "seed": seed, "joints": len(report["joints"]), "identify_s": elapsed,
                   "timings": report["timings"], "tool_mass": tool, "tool_mass_error": abs(payload["mass"]
                   - payload["plant_mass"]) / abs(tool) if tool else None,
                   "armature_error": np.abs(armature).tolist(), "condition_number": report["condition_number"],
                   "tracking_rms": tracking, "identified_over_true": ratio.tolist(),
                   "description_over_true": (np.array(tracking["description"]) / np.array(tracking["true"])).tolist()}
            rows.append(row)
            print(f"{robot} draw {seed}: identify {elapsed:.1f} s ({len(report['joints'])} joints); tool "
                  f"{tool:+.4f} kg, error {row['tool_mass_error']:.2%}; armature error max "
                  f"{np.max(np.abs(armature)):.2%}; CTC identified / true max {np.max(ratio):.3f} (description / "
                  f"true max {np.max(row['description_over_true']):.1f})", flush=True)
    summary = {
        "draws": len(rows),
        "tool_mass_within_5_percent": float(np.mean([r["tool_mass_error"] <= 0.05 for r in rows])),
        "armature_within_10_percent": float(np.mean([max(r["armature_error"]) <= 0.10 for r in rows])),
        "ctc_within_1_2": float(np.mean([max(r["identified_over_true"]) <= 1.2 for r in rows])),
        "identify_s_max_7_joints": max((r["identify_s"] for r in rows if r["joints"] == 7), default=None),
    }
    write_json(out / "identification_benchmark.json", {"rows": rows, "summary": summary})
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
