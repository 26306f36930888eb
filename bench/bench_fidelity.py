"""Measurements behind the fidelity choices (docs/fidelity.md): generator feedback, lift height, speed.

Run: python bench/bench_fidelity.py [--seconds 10] [--seeds 0 1 2] [--parts feedback lift speed]

  feedback  SA forward on every preset with feedback "registration", "joint_fk" and "joint_fk_stance"
  lift      SA forward on stairs and rocks with lift_terrain "lift_off", "under_foot", "path_max"
  speed     SA forward on flat at speeds 0.3, 0.5, 1.0, and standing still: D, S_d, P_d, and the
            actuation integral per second, which explains P_d's dependence on speed
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from hexdrake.contract.signals import EPISODE_SUMS
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.terrain import PRESET_NAMES


def episode(terrain: str, seed: int, seconds: float, command: str = "forward", **generator):
    config = WalkConfig(terrain=terrain, seed=seed, seconds=seconds, command=command)
    config = dataclasses.replace(config, generator=dataclasses.replace(config.generator, **generator))
    return Episode(build_walking_diagram(config)).run()


def summary(results) -> str:
    d = [r.distance for r in results]
    fell = sum(r.fell for r in results)
    p = [r.P_d for r in results if r.P_d == r.P_d]
    return (
        f"distance {np.mean(d):.3f} m (min {np.min(d):.3f}, max {np.max(d):.3f}), fell {fell}/{len(results)}, "
        f"P_d {np.mean(p) if p else float('nan'):.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--parts", nargs="+", default=["feedback", "lift", "speed"])
    args = parser.parse_args()
    if "feedback" in args.parts:
        print(f"feedback: SA forward, {args.seconds:g} s, seeds {args.seeds}")
        for terrain in PRESET_NAMES:
            for feedback in ("registration", "joint_fk", "joint_fk_stance"):
                runs = [episode(terrain, s, args.seconds, feedback=feedback) for s in args.seeds]
                print(f"  {terrain:9s} {feedback:12s} {summary(runs)}", flush=True)
    if "lift" in args.parts:
        print(f"lift height h_t: SA forward, {args.seconds:g} s, seeds {args.seeds}")
        for terrain in ("stairs", "rocks"):
            for lift in ("lift_off", "under_foot", "path_max"):
                runs = [episode(terrain, s, args.seconds, lift_terrain=lift) for s in args.seeds]
                print(f"  {terrain:9s} {lift:12s} {summary(runs)}", flush=True)
    if "speed" in args.parts:
        print(f"speed: SA forward on flat, {args.seconds:g} s, seed 0")
        still = episode("flat", 0, args.seconds, command="nothing")
        hold = still.episode_sums[EPISODE_SUMS.index("power_sum")] / still.sim_seconds
        print(f"  standing still: sum |tau| dt per second = {hold:.3f} N m")
        for speed in (0.3, 0.5, 1.0):
            r = episode("flat", 0, args.seconds, speed=speed)
            per_second = r.episode_sums[EPISODE_SUMS.index("power_sum")] / r.sim_seconds
            print(
                f"  speed {speed:.1f}: D {r.D:.3g} m/step, distance {r.distance:.3f} m, S_d {r.S_d:.4g}, "
                f"P_d {r.P_d:.3g} N m s/m; sum |tau| dt per second {per_second:.3f} N m "
                f"({per_second / hold:.2f} x standing)",
                flush=True,
            )


if __name__ == "__main__":
    main()
