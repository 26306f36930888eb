"""Engine benchmark: closed-loop real-time factor of Drake (several time steps) and Bullet (240 Hz).

Run: python bench/bench_engines.py [--terrain flat] [--seconds 10] [--steps 0.004 0.008 0.01 0.02]

The same SA controller and terrain in one run. For every Drake setting (time
step, resolution hint of the robot's compliant meshes) the episode is also run
at a 4x smaller step with the default 2 cm hint: the convergence check
(forward distance, lateral drift, yaw). Goal (issue): a Drake setting at least as
fast as Bullet at 240 Hz whose results stay converged.
"""

from __future__ import annotations

import argparse
import dataclasses

from hexdrake.diagram import WalkConfig, build_walking_diagram
from hexdrake.episode import Episode
from hexdrake.physics import BulletPhysicsConfig, DrakePhysicsConfig, PhysicsConfig


def run(terrain: str, seconds: float, physics: PhysicsConfig, resolution_hint: float | None = None):
    config = WalkConfig(terrain=terrain, physics=physics)
    if resolution_hint is not None:
        config = dataclasses.replace(config, robot=dataclasses.replace(config.robot, resolution_hint=resolution_hint))
    walking = build_walking_diagram(config)
    episode = Episode(walking)
    episode.run(0.5)  # warm caches outside the timing
    return episode.run(seconds)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--terrain", default="flat")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--steps", type=float, nargs="+", default=[0.004, 0.008, 0.01, 0.02])
    parser.add_argument("--resolution-hints", type=float, nargs="+", default=[0.02, 0.04],
                        help="robot compliant-mesh resolution hints (m) to try with each Drake step")
    args = parser.parse_args()
    bullet = run(args.terrain, args.seconds, BulletPhysicsConfig())
    print(f"SA forward on {args.terrain}, {args.seconds:g} s, generator period 20 ms")
    print(f"bullet            step {BulletPhysicsConfig().time_step * 1e3:6.2f} ms: "
          f"RTF {bullet.real_time_factor:6.2f}x, "
          f"dx {bullet.displacement_xy[0]:.3f} m")
    for hint, dt in [(h, d) for h in args.resolution_hints for d in args.steps]:
        coarse = run(args.terrain, args.seconds, DrakePhysicsConfig(time_step=dt), hint)
        fine = run(args.terrain, args.seconds, DrakePhysicsConfig(time_step=dt / 4), 0.02)
        diff = abs(coarse.displacement_xy[0] - fine.displacement_xy[0])
        print(f"drake hint {hint * 100:.0f} cm step {dt * 1e3:6.2f} ms: RTF {coarse.real_time_factor:6.2f}x "
              f"({coarse.real_time_factor / bullet.real_time_factor:.2f} x Bullet), "
              f"dx {coarse.displacement_xy[0]:.3f} m"
              f" | at {dt / 4 * 1e3:.2f} ms: dx {fine.displacement_xy[0]:.3f} m, difference {diff * 100:.1f} cm "
              f"({diff / max(abs(fine.displacement_xy[0]), 1e-9) * 100:.1f} %), dy {coarse.displacement_xy[1]:+.3f}/"
              f"{fine.displacement_xy[1]:+.3f} m, yaw {coarse.yaw_change:+.3f}/{fine.yaw_change:+.3f} rad")


if __name__ == "__main__":
    main()
