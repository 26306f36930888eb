"""Is each engine converged in its step: every engine's SA walk against its own run at a 4x smaller step.

Run: python bench/study_engine_steps.py [--seeds 10] [--seconds 10] [--terrains flat rocks]
                                        [--engines drake bullet mujoco]

SA walks `seconds` forward on held-out terrain seeds 1000.. (noise seed 0) with Drake at its preset step and
at a quarter of it; with Bullet at 240 Hz (the thesis's) and 960 Hz, the latter also with its servo gains
rescaled so that the fraction of the position error corrected per second stays the same
(1 - (1 - g)^(1/4) per step: Bullet's POSITION_CONTROL gains act per step); with MuJoCo at 2 ms and 0.5 ms
(its servos are a PD law in N*m/rad, independent of the step). It prints each configuration's forward
distances per seed and their mean, then each engine's default over its finer step and each other engine over
Drake, as a ratio of mean distances and per seed (median and range over the seeds whose denominator walked at
least 5 cm: a stalled walk makes a per-seed ratio meaningless).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hexdrake.common.seeds import EVALUATION_BASE
from hexdrake.contract.names import ENGINES
from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig, MujocoPhysicsConfig, PhysicsConfig
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode


def configurations(terrain: str, engines: list[str]) -> dict[str, dict[str, PhysicsConfig]]:
    """Per engine: its default first, then its finer-step references."""
    drake = DrakePhysicsConfig()
    step = drake.time_step_for_preset(terrain)
    finer = dict(drake.terrain_time_steps, **{terrain: step / 4})
    bullet = BulletPhysicsConfig()
    gain = 1.0 - (1.0 - bullet.position_gain) ** 0.25
    mujoco = MujocoPhysicsConfig()
    every = {
        "drake": {
            f"drake {1000 * step:g} ms": drake,
            f"drake {1000 * step / 4:g} ms": DrakePhysicsConfig(terrain_time_steps=finer),
        },
        "bullet": {
            "bullet 240 Hz": bullet,
            "bullet 960 Hz": BulletPhysicsConfig(time_step=1 / 960),
            "bullet 960 Hz, gains per second": BulletPhysicsConfig(
                time_step=1 / 960, position_gain=gain, velocity_gain=gain
            ),
        },
        "mujoco": {
            f"mujoco {1000 * mujoco.time_step:g} ms": mujoco,
            f"mujoco {1000 * mujoco.time_step / 4:g} ms": MujocoPhysicsConfig(time_step=mujoco.time_step / 4),
        },
    }
    return {engine: every[engine] for engine in engines}


def ratio_line(name: str, a: np.ndarray, b: np.ndarray) -> str:
    walked = np.abs(b) >= 0.05
    per_seed = a[walked] / b[walked]
    spread = (
        f"per seed median {np.median(per_seed):.2f}, range {per_seed.min():.2f}-{per_seed.max():.2f} over "
        f"{walked.sum()} seeds"
        if walked.any()
        else "no seed to compare"
    )
    return f"| {name} | {a.mean() / b.mean():.2f} | {spread} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--terrains", nargs="+", default=["flat", "rocks"])
    parser.add_argument("--engines", nargs="+", default=list(ENGINES), choices=list(ENGINES))
    args = parser.parse_args()
    for terrain in args.terrains:
        seeds = [EVALUATION_BASE + k for k in range(1 if terrain == "flat" else args.seeds)]
        distances: dict[str, np.ndarray] = {}
        print(f"\n{terrain}, SA {args.seconds:g} s, seeds {seeds[0]}-{seeds[-1]}\n")
        print("| configuration | forward distance per seed, m | mean m | wall s |")
        print("| --- | --- | --- | --- |")
        per_engine = configurations(terrain, args.engines)
        for name, physics in ((n, c) for engine in per_engine.values() for n, c in engine.items()):
            t0 = time.perf_counter()
            values = []
            for seed in seeds:
                walk = WalkConfig(policy="sa", terrain=terrain, seed=seed, seconds=args.seconds, physics=physics)
                values.append(Episode(build_walking_diagram(walk)).run(noise_seed=0).displacement_xy[0])
            distances[name] = np.asarray(values)
            print(
                f"| {name} | {' '.join(f'{v:.3f}' for v in values)} | {np.mean(values):.3f} | "
                f"{time.perf_counter() - t0:.0f} |",
                flush=True,
            )
        pairs = [(names[0], names[1]) for names in map(list, per_engine.values())]
        if "drake" in per_engine:
            drake = list(per_engine["drake"])
            pairs += [(list(per_engine[e])[k], drake[k]) for e in per_engine if e != "drake" for k in (0, 1)]
        print("\n| ratio | of means | per seed |")
        print("| --- | --- | --- |")
        for a, b in pairs:
            print(ratio_line(f"{a} / {b}", distances[a], distances[b]))


if __name__ == "__main__":
    main()
