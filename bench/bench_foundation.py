"""Foundation benchmark: heightmap build and sampling throughput, IK cost per six-leg solve.

Run: python bench/bench_foundation.py
Targets (issue): build >= 5e6 points/s, sampling >= 1e7 queries/s, six-leg IK <= 200 us.
"""

from __future__ import annotations

import time

import numpy as np

from hexdrake.robot.hexapod import HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics, forward_kinematics, inverse_kinematics
from hexdrake.world.heightmap import Heightmap


def best_of(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    n = 1_000_000
    points = np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.normal(0, 0.05, n)])
    t = best_of(lambda: Heightmap.from_points(points, 0.02), 5)
    print(f"heightmap build: {n:.0e} points in {t * 1e3:.1f} ms -> {n / t:.3g} points/s (target >= 5e6)")
    hm = Heightmap.from_points(points, 0.02)
    queries = rng.uniform(-2.2, 2.2, (n, 2))
    t = best_of(lambda: hm.sample(queries), 5)
    print(
        f"heightmap sample (vectorized): {n:.0e} queries in {t * 1e3:.1f} ms -> {n / t:.3g} queries/s (target >= 1e7)"
    )
    t = best_of(lambda: [hm.sample_one(x, y) for x, y in queries[:20000]], 3)
    print(f"heightmap sample_one (scalar): {t / 20000 * 1e9:.0f} ns per query")

    params = HexapodParams()
    # Typical movement-generator targets: the nominal stance perturbed within the leg range.
    feet = params.nominal_feet_B() + rng.uniform(-0.05, 0.05, (2000, 6, 3))
    for name, solver, count in (("analytic", analytic_inverse_kinematics, 2000), ("CCD", inverse_kinematics, 300)):
        t = best_of(lambda solver=solver, count=count: [solver(params, feet[k]) for k in range(count)], 3) / count
        err = np.abs(forward_kinematics(params, solver(params, feet[:count])) - feet[:count])
        reach = np.linalg.norm(err, axis=-1).max()
        print(
            f"six-leg IK, {name:8s}: {t * 1e6:7.1f} us per solve (target <= 200 us), "
            f"max residual on these targets {reach:.2e} m"
        )
    t_batch = best_of(lambda: analytic_inverse_kinematics(params, feet), 5) / len(feet)
    print(f"six-leg IK, analytic batched over {len(feet)} solves: {t_batch * 1e6:.2f} us per solve")


if __name__ == "__main__":
    main()
