"""Which engine is off on rocks: each engine's SA walk against its own run at a 4x smaller step.

Run: python bench/study_engine_steps.py [--seeds 10] [--seconds 10] [--terrains flat rocks]

SA walks `seconds` forward on held-out terrain seeds 1000.. (noise seed 0) with Drake at its preset step and
at a quarter of it, and with Bullet at 240 Hz (the thesis's) and 960 Hz, the latter also with its servo gains
rescaled so that the fraction of the position error corrected per second stays the same
(1 - (1 - g)^(1/4) per step: Bullet's POSITION_CONTROL gains act per step). It prints each configuration's
forward distances per seed and their mean, then each engine's default over its finer step and Drake over
Bullet, as a ratio of mean distances and per seed (median and range over the seeds whose denominator walked
at least 5 cm: a stalled walk makes a per-seed ratio meaningless).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hexdrake.common.seeds import EVALUATION_BASE
from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig, PhysicsConfig
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode


def configurations(terrain: str) -> dict[str, PhysicsConfig]:
    drake = DrakePhysicsConfig()
    step = drake.time_step_for_preset(terrain)
    finer = dict(drake.terrain_time_steps, **{terrain: step / 4})
    bullet = BulletPhysicsConfig()
    gain = 1.0 - (1.0 - bullet.position_gain) ** 0.25
    return {f"drake {1000 * step:g} ms": drake,
            f"drake {1000 * step / 4:g} ms": DrakePhysicsConfig(terrain_time_steps=finer),
            "bullet 240 Hz": bullet,
            "bullet 960 Hz": BulletPhysicsConfig(time_step=1 / 960),
            "bullet 960 Hz, gains per second": BulletPhysicsConfig(time_step=1 / 960, position_gain=gain,
                                                                   velocity_gain=gain)}


def ratio_line(name: str, a: np.ndarray, b: np.ndarray) -> str:
    walked = np.abs(b) >= 0.05
    per_seed = a[walked] / b[walked]
    spread = (f"per seed median {np.median(per_seed):.2f}, range {per_seed.min():.2f}-{per_seed.max():.2f} over "
              f"{walked.sum()} seeds" if walked.any() else "no seed to compare")
    return f"| {name} | {a.mean() / b.mean():.2f} | {spread} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--terrains", nargs="+", default=["flat", "rocks"])
    args = parser.parse_args()
    for terrain in args.terrains:
        seeds = [EVALUATION_BASE + k for k in range(1 if terrain == "flat" else args.seeds)]
        distances: dict[str, np.ndarray] = {}
        print(f"\n{terrain}, SA {args.seconds:g} s, seeds {seeds[0]}-{seeds[-1]}\n")
        print("| configuration | forward distance per seed, m | mean m | wall s |")
        print("| --- | --- | --- | --- |")
        for name, physics in configurations(terrain).items():
            t0 = time.perf_counter()
            values = []
            for seed in seeds:
                walk = WalkConfig(policy="sa", terrain=terrain, seed=seed, seconds=args.seconds, physics=physics)
                values.append(Episode(build_walking_diagram(walk)).run(noise_seed=0).displacement_xy[0])
            distances[name] = np.asarray(values)
            print(f"| {name} | {' '.join(f'{v:.3f}' for v in values)} | {np.mean(values):.3f} | "
                  f"{time.perf_counter() - t0:.0f} |", flush=True)
        names = list(distances)
        print("\n| ratio | of means | per seed |")
        print("| --- | --- | --- |")
        for a, b in ((names[0], names[1]), (names[2], names[3]), (names[0], names[2]), (names[1], names[3])):
            print(ratio_line(f"{a} / {b}", distances[a], distances[b]))


if __name__ == "__main__":
    main()
