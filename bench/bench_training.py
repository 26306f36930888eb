"""Training benchmark: episodes per minute (1 vs 2 workers), the kernels vs the numpy references, the defaults vs
the 4 ms single-mesh physics and vs MuJoCo, reset cost.

Run: python bench/bench_training.py [--policy lsa] [--terrain big_bumps] [--seconds 6] [--candidates 12]

Every candidate is scored on the same two episodes (terrain seed 0, noise seeds 0 and 1), as a CMA-ES
generation scores its candidates (common random numbers). Both worker counts evaluate the same candidates, in
one run, at the current defaults and on the 4 ms single-mesh physics (4 ms step everywhere, the terrain as one
closed mesh, 2 cm hints) and in MuJoCo at its defaults (where the extra is installed); the numpy
oracles of the per-tick systems (the generator's stages among them, bench/reference_systems.py) are timed with
1 worker, in this process. The pool's start-up (spawn + one diagram
build per worker) is timed separately and left out of the throughput. Targets: 2 workers >= 1.8x one.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import time

import numpy as np
from reference_systems import numpy_reference_systems  # bench/ is the script's directory

from hexdrake.physics.config import DrakePhysicsConfig, MujocoPhysicsConfig
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.simulation.runners import PoolRunner, SerialRunner, Task

#: The 4 ms single-mesh physics (4 ms step, one terrain mesh, 2 cm hints), for the side-by-side figure.
SINGLE_MESH_PHYSICS = DrakePhysicsConfig(
    time_step=0.004, terrain_time_steps={}, terrain_contact_approximations={}, terrain_collision="mesh"
)


def on_single_mesh_physics(config: WalkConfig) -> WalkConfig:
    robot = dataclasses.replace(config.robot, resolution_hint=0.02, foot_resolution_hint=0.02)
    return dataclasses.replace(config, physics=SINGLE_MESH_PHYSICS, robot=robot)


def generation(config: WalkConfig, candidates: int) -> list[Task]:
    """`candidates` perturbed parameter vectors, each on the same two episodes (noise seeds 0 and 1)."""
    theta0 = build_walking_diagram(config).initial_parameters()
    rng = np.random.default_rng(0)
    thetas = [theta0 + 0.01 * rng.normal(size=theta0.shape) for _ in range(candidates)]
    return [Task(theta, 0, noise_seed) for theta in thetas for noise_seed in (0, 1)]


def serial_throughput(config: WalkConfig, candidates: int) -> tuple[float, list]:
    """Episodes per minute with 1 worker in this process, and the results."""
    tasks = generation(config, candidates)
    serial = SerialRunner(config)
    serial.map(tasks[:1])  # build its diagram (and load the kernels) outside the timing
    t0 = time.perf_counter()
    results = serial.map(tasks)
    return len(tasks) / (time.perf_counter() - t0) * 60, results


def throughput(config: WalkConfig, candidates: int) -> tuple[float, float, float, bool]:
    """Episodes per minute with 1 and 2 workers, the pool's start-up (s), and whether both gave the same sums."""
    tasks = generation(config, candidates)
    theta0 = tasks[0].theta
    rate_one, one = serial_throughput(config, candidates)
    t0 = time.perf_counter()
    with PoolRunner(config, 2) as pool:
        pool.map([Task(theta0, 0, 0)] * 2)  # spawn and build in both workers
        t_start = time.perf_counter() - t0
        t0 = time.perf_counter()
        two = pool.map(tasks)
        t_two = time.perf_counter() - t0
    same = all(np.array_equal(a.sums, b.sums) for a, b in zip(one, two))
    return rate_one, len(tasks) / t_two * 60, t_start, same


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--policy", default="lsa")
    parser.add_argument("--terrain", default="big_bumps")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--candidates", type=int, default=12)
    args = parser.parse_args()
    config = WalkConfig(terrain=args.terrain, policy=args.policy, seconds=args.seconds)
    print(f"{args.policy} on {args.terrain}, {args.seconds:g} s episodes, {args.candidates} candidates")
    rates = {}
    variants = [("defaults", config), ("4 ms single-mesh", on_single_mesh_physics(config))]
    if importlib.util.find_spec("mujoco") is not None:
        variants.append(("mujoco", dataclasses.replace(config, physics=MujocoPhysicsConfig())))
    for label, cfg in variants:
        one, two, t_start, same = throughput(cfg, args.candidates)
        rates[label] = (one, two)
        print(
            f"  {label:22s} 1 worker {one:6.1f} episodes/min, 2 workers {two:6.1f} episodes/min "
            f"({two / one:.2f}x, target >= 1.8x); pool start-up {t_start:.1f} s; identical results: {same}",
            flush=True,
        )
    (new_one, new_two), (old_one, old_two) = rates["defaults"], rates["4 ms single-mesh"]
    print(f"  defaults / 4 ms single-mesh: {new_one / old_one:.2f}x with 1 worker, {new_two / old_two:.2f}x with 2")
    if "mujoco" in rates:
        mujoco_one, mujoco_two = rates["mujoco"]
        print(
            f"  mujoco / defaults (Drake): {mujoco_one / new_one:.2f}x with 1 worker, "
            f"{mujoco_two / new_two:.2f}x with 2"
        )
    kernels, kernel_results = serial_throughput(config, args.candidates)
    with numpy_reference_systems():
        reference, reference_results = serial_throughput(config, args.candidates)
    # The kernels give the oracles' numbers bit for bit: the gap is 0 unless something broke.
    distance_gap = max(abs(float(a.sums[0]) - float(b.sums[0])) for a, b in zip(kernel_results, reference_results))
    print(
        f"  kernels {kernels:6.1f} / numpy oracles {reference:6.1f} episodes/min with 1 worker: "
        f"{kernels / reference:.2f}x; largest distance difference {distance_gap:.2g} m",
        flush=True,
    )

    walking = build_walking_diagram(config)
    theta0 = walking.initial_parameters()
    # Per-candidate reset (parameters + clean context) versus building the diagram again.
    episode = Episode(walking)
    t0 = time.perf_counter()
    for k in range(50):
        episode.set_parameters(theta0 + 0.001 * k)
        episode.reset()
    t_reset = (time.perf_counter() - t0) / 50
    t0 = time.perf_counter()
    for _ in range(3):
        Episode(build_walking_diagram(config))
    t_build = (time.perf_counter() - t0) / 3
    print(
        f"  reset for a new candidate: {t_reset * 1e3:.2f} ms; rebuild diagram + simulator: "
        f"{t_build * 1e3:.0f} ms ({t_build / t_reset:.0f}x)"
    )


if __name__ == "__main__":
    main()
