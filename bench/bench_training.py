"""Training benchmark: candidate evaluations per minute (1 vs 2 workers), reset vs rebuild cost.

Run: python bench/bench_training.py [--policy lsa] [--terrain big_bumps] [--seconds 4] [--candidates 8]

Both worker counts evaluate the same candidates, in one run; the pool's
start-up (spawn + one diagram build per worker) is timed separately and
left out of the throughput. Target (issue): 2 workers >= 1.8x one.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hexdrake.diagram import WalkConfig, build_walking_diagram
from hexdrake.episode import Episode
from hexdrake.parallel import PoolRunner, SerialRunner, Task


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--policy", default="lsa")
    parser.add_argument("--terrain", default="big_bumps")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--candidates", type=int, default=8)
    args = parser.parse_args()
    config = WalkConfig(terrain=args.terrain, policy=args.policy, seconds=args.seconds)

    walking = build_walking_diagram(config)
    theta0 = walking.initial_parameters()
    rng = np.random.default_rng(0)
    tasks = [Task(theta0 + 0.01 * rng.normal(size=theta0.shape), 0, k) for k in range(args.candidates)]

    serial = SerialRunner(config)
    serial.map(tasks[:1])  # build its diagram outside the timing
    t0 = time.perf_counter()
    one = serial.map(tasks)
    t_one = time.perf_counter() - t0

    t0 = time.perf_counter()
    pool = PoolRunner(config, 2)
    pool.map([Task(theta0, 0, 0)] * 2)  # spawn and build in both workers
    t_start = time.perf_counter() - t0
    t0 = time.perf_counter()
    two = pool.map(tasks)
    t_two = time.perf_counter() - t0
    pool.close()
    same = all(np.array_equal(a.sums, b.sums) for a, b in zip(one, two))
    per_min_one = len(tasks) / t_one * 60
    per_min_two = len(tasks) / t_two * 60
    print(f"{args.policy} on {args.terrain}, {args.seconds:g} s episodes, {len(tasks)} candidates")
    print(f"  1 worker : {per_min_one:6.1f} candidate evaluations/min")
    print(f"  2 workers: {per_min_two:6.1f} candidate evaluations/min  -> {per_min_two / per_min_one:.2f}x "
          f"(target >= 1.8x); pool start-up {t_start:.1f} s; identical results: {same}")

    # Per-candidate reset (parameters + clean context) versus building the diagram again.
    episode = Episode(walking)
    t0 = time.perf_counter()
    for k in range(50):
        episode.set_parameters(tasks[k % len(tasks)].theta)
        episode.reset()
    t_reset = (time.perf_counter() - t0) / 50
    t0 = time.perf_counter()
    for _ in range(3):
        Episode(build_walking_diagram(config))
    t_build = (time.perf_counter() - t0) / 3
    print(f"  reset for a new candidate: {t_reset * 1e3:.2f} ms; rebuild diagram + simulator: "
          f"{t_build * 1e3:.0f} ms ({t_build / t_reset:.0f}x)")


if __name__ == "__main__":
    main()
