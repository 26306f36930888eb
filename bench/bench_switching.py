"""What a switched walk costs: the estimator and switcher beside LSA's own diagram, on one course.

Run: python bench/bench_switching.py [--seconds 20] [--seed 3] [--repeats 3]

Side by side in one run, on course `seed` from the start on the terrain: LSA with one file (lsa_flat_s0), as
commanded and steered along the course (hexdrake.control.steering, one Python output per generator tick), the bank
of its five files switched on the classifier's estimate, and on the true segment (the oracle); the wall seconds
per simulated second of each (the best of `repeats` episodes, each from a reset, after one warm-up), and the ratio
to the single file's (the walks differ: each goes as far as its policies take it, onto other segments). The
window features and the filter run every 0.1 s, the switcher every generator tick.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from hexdrake.common.files import load_parameters
from hexdrake.control.steering import SteeringConfig
from hexdrake.control.switcher import SwitchConfig
from hexdrake.learning.parameters import read_policy_bank
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode


def wall_per_second(walk: WalkConfig, theta, repeats: int) -> float:
    episode = Episode(build_walking_diagram(walk))
    episode.set_parameters(theta)
    episode.run(1.0)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        episode.run()
        best = min(best, time.perf_counter() - start)
    return best / walk.seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    walk = WalkConfig(terrain="course", seed=args.seed, policy="lsa", start="on_terrain", seconds=args.seconds)
    theta = load_parameters("models/policies/lsa_flat_s0.npz")["theta"]
    single = wall_per_second(walk, theta, args.repeats)
    steered = wall_per_second(dataclasses.replace(walk, steer=SteeringConfig()), theta, args.repeats)
    print(f"course {args.seed}, {args.seconds:g} s episodes, best of {args.repeats}: wall s per simulated s")
    print(f"  single file        {single:.4f}  1.00x")
    print(f"  single, steered    {steered:.4f}  {steered / single:.2f}x")
    for estimator in ("classifier", "oracle"):
        bank = read_policy_bank("models/policies", dataclasses.replace(walk, switch=SwitchConfig(estimator=estimator)))
        figure = wall_per_second(bank.walk, bank.theta, args.repeats)
        print(f"  switched, {estimator:10s} {figure:.4f}  {figure / single:.2f}x")


if __name__ == "__main__":
    main()
