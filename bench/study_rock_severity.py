"""Study: the shipped rocks policies on rocks made rougher than the preset they trained on.

Run: python bench/study_rock_severity.py [--policies sa lsa sa_gp sa_lh lua] [--scales 1 1.5 2]
     [--seeds 5] [--seconds 10] [--workers 2] [--params-dir models/policies]

The thesis's rocks cost SA 65 % of its flat-ground distance per step (Tables
3.2 and 3.5: D 16.31 against 46.50), the preset here only 16 % -- the preset
is milder for its robot than the thesis's was for its. This scales the rocks'
amplitude and height quantum together (scale 1 = the preset: 0.10 m amplitude,
0.03 m steps) and walks every policy, with its parameters trained on the
preset, on the held-out seeds of the evaluation (1000 and up, one noise seed
each). It prints, per policy and scale, distance (mean +- std over seeds),
its fraction of the same policy's distance at scale 1, and the fraction of
episodes that tipped over.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from hexdrake.experiment.grid import EvaluationConfig, load_grid_parameters, noise_seed
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.simulation.runners import Task, make_runner
from hexdrake.world.terrain import terrain_params


def rough_rocks(scale: float) -> dict[str, float]:
    """terrain_overrides of the rocks preset with amplitude and height quantum multiplied by `scale`."""
    preset = terrain_params("rocks")
    return {"height": preset.height * scale, "rock_step": preset.rock_step * scale}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+", default=["sa", "lsa", "sa_gp", "sa_lh", "lua"])
    parser.add_argument("--scales", nargs="+", type=float, default=[1.0, 1.5, 2.0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--params-dir", default=EvaluationConfig().params_dir)
    args = parser.parse_args(argv)
    if any(not 0.25 <= s <= 3.0 for s in args.scales):
        parser.error(f"--scales: each in [0.25, 3], got {args.scales}")
    config = EvaluationConfig(policies=args.policies, terrains=["rocks"], seeds=args.seeds, evals=1,
                              seconds=args.seconds, params_dir=args.params_dir, workers=args.workers,
                              speed_sweep=[])
    parameters = load_grid_parameters(config)
    seeds = config.terrain_seeds()
    samples = planned_samples(config.seconds, config.walk("sa", "rocks").generator.period)
    with make_runner(config.walk(args.policies[0], "rocks"), config.workers) as runner:
        t0 = time.perf_counter()
        distance: dict[tuple[str, float], np.ndarray] = {}
        falls: dict[tuple[str, float], float] = {}
        for scale in args.scales:
            for policy in args.policies:
                walk = dataclasses.replace(config.walk(policy, "rocks"), terrain_overrides=rough_rocks(scale))
                theta = parameters[policy, "rocks"].theta
                results = runner.map([Task(theta, s, noise_seed(s, 0), walk) for s in seeds])
                failed = [r.error for r in results if not r.ok]
                if failed:
                    print(f"{policy} x{scale:g}: {len(failed)} episodes failed: {failed[0]}", file=sys.stderr)
                distance[policy, scale] = np.array([Scores.from_sums(r.sums, samples).distance if r.ok else np.nan
                                                    for r in results])
                falls[policy, scale] = float(np.mean([r.termination.value == "tilt" for r in results]))
                print(f"  {policy} x{scale:g}: {np.nanmean(distance[policy, scale]):.3f} m", file=sys.stderr)
    base = args.scales[0]
    print(f"\nrocks x scale (amplitude, height quantum): {len(seeds)} held-out seeds from {seeds[0]}, "
          f"{config.seconds:g} s, parameters trained on the preset (x1); {time.perf_counter() - t0:.0f} s\n")
    print("| policy | " + " | ".join(f"x{s:g} ({rough_rocks(s)['height']:.3f} m, {rough_rocks(s)['rock_step']:.3f} m)"
                                      for s in args.scales) + " |")
    print("| --- |" + " --- |" * len(args.scales))
    for policy in args.policies:
        cells = []
        for scale in args.scales:
            d = distance[policy, scale]
            ratio = np.nanmean(d) / np.nanmean(distance[policy, base])
            cells.append(f"{np.nanmean(d):.3f} ± {np.nanstd(d, ddof=1):.3f} m ({ratio:.0%}), "
                         f"falls {falls[policy, scale]:.0%}")
        print(f"| {policy} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
