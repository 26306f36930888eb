"""How rough each preset is for SA: its retention (D on the preset / D on flat) against the thesis's.

Run: python bench/calibrate_terrains.py [--seeds 40] [--seed-base 500] [--evals 1] [--presets P ...]
         [--override 'big_bumps:{"height": 0.29}' ...]

The presets of hexdrake.world.terrain are calibrated with this script on the calibration terrain seeds
(hexdrake.common.seeds: 500-539, which no training or evaluation uses): SA's 10 s forward D over those
seeds, each preset with any TerrainParams overrides given, divided by its D on flat ground, printed with a
bootstrap interval over the seeds and the per-seed spread, beside the thesis's SA retention (Tables
3.2-3.6) and the corridor relief (hexdrake.world.relief). The target is the thesis's retention within 10
percentage points on every rough preset; the report checks it again on the held-out evaluation seeds.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from hexdrake.common.seeds import CALIBRATION_BASE, CALIBRATION_COUNT, EVALUATION_BASE, evaluation_noise_seed
from hexdrake.report.thesis import thesis_retention
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.runners import make_runner
from hexdrake.simulation.tasks import Task
from hexdrake.world.relief import corridor_relief
from hexdrake.world.terrain import PRESET_NAMES, Terrain, terrain_params


def sa_D(terrain: str, overrides: dict, seeds: list[int], evals: int, workers: int) -> list[float]:
    walk = WalkConfig(terrain=terrain, policy="sa", seconds=10.0, terrain_overrides=overrides)
    tasks = [Task(np.zeros(0), s, evaluation_noise_seed(s, e), walk) for s in seeds for e in range(evals)]
    samples = planned_samples(walk.seconds, walk.generator.period)
    with make_runner(walk, workers) as runner:
        results = runner.map(tasks)
    return [Scores.from_sums([r.sums], samples).D for r in results]


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=CALIBRATION_COUNT)
    parser.add_argument(
        "--seed-base",
        type=int,
        default=CALIBRATION_BASE,
        help=f"first terrain seed (default the calibration seeds'; {EVALUATION_BASE} for the evaluation grid's)",
    )
    parser.add_argument("--evals", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--override", action="append", default=[], help='PRESET:{"field": value, ...} (repeatable)')
    parser.add_argument(
        "--presets",
        nargs="*",
        choices=PRESET_NAMES,
        default=list(PRESET_NAMES),
        help="presets measured as they are (default all; flat is always measured)",
    )
    args = parser.parse_args()
    cases: list[tuple[str, dict]] = [(name, {}) for name in args.presets]
    for text in args.override:
        name, _, data = text.partition(":")
        cases.append((name, json.loads(data)))
    seeds = [args.seed_base + k for k in range(args.seeds)]
    flat_D = np.array(sa_D("flat", {}, seeds, args.evals, args.workers))
    flat = float(np.mean(flat_D))
    rng = np.random.default_rng(0)
    print(
        "| preset | overrides | SA D x 1000 | retention [95 % over seeds] | per-seed retention 10-90 % | thesis | "
        "peak to valley m | edge max m | wall s |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, overrides in cases:
        t0 = time.perf_counter()
        per_episode = np.array(sa_D(name, overrides, seeds, args.evals, args.workers))
        D = float(np.mean(per_episode))
        # The retention's interval resamples the terrain seeds of the preset and of flat (a bootstrap of the
        # ratio of means); the per-seed spread is each seed's D over flat's mean.
        per_seed = per_episode.reshape(len(seeds), args.evals).mean(axis=1)
        flat_seed = flat_D.reshape(len(seeds), args.evals).mean(axis=1)
        boot = [rng.choice(per_seed, len(seeds)).mean() / rng.choice(flat_seed, len(seeds)).mean() for _ in range(4000)]
        low, high = np.percentile(boot, [2.5, 97.5])
        spread = np.percentile(per_seed / flat, [10, 90])
        reliefs = [corridor_relief(Terrain(terrain_params(name, s, overrides), name=name)) for s in seeds]
        thesis = f"{100 * thesis_retention(name):.0f} %" if name != "flat" else "100 %"
        print(
            f"| {name} | {json.dumps(overrides) if overrides else '-'} | {1000 * D:.4g} | {100 * D / flat:.0f} % "
            f"[{100 * low:.0f}, {100 * high:.0f}] | {100 * spread[0]:.0f}-{100 * spread[1]:.0f} % | {thesis} | "
            f"{np.mean([r.peak_to_valley for r in reliefs]):.3f} | "
            f"{max(r.edge_max for r in reliefs):.3f} | {time.perf_counter() - t0:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
