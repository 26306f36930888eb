"""Engine benchmark: closed-loop real-time factor of Drake (several time steps) and Bullet (240 Hz).

Run: python bench/bench_engines.py [--terrain flat] [--seconds 10] [--steps 0.004 0.008 0.01 0.02]

The same SA controller and terrain in one run. For every Drake step the
episode is also run at a 4x smaller step: the convergence check (forward
distance, lateral drift, yaw). Goal (issue): a Drake setting at least as
fast as Bullet at 240 Hz whose results stay converged.
"""

from __future__ import annotations

import argparse

from hexdrake.diagram import WalkConfig, build_walking_diagram
from hexdrake.episode import Episode
from hexdrake.plant import PhysicsConfig


def run(terrain: str, seconds: float, physics: PhysicsConfig):
    walking = build_walking_diagram(WalkConfig(terrain=terrain, physics=physics))
    episode = Episode(walking)
    episode.run(0.5)  # warm caches outside the timing
    return episode.run(seconds)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--terrain", default="flat")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--steps", type=float, nargs="+", default=[0.004, 0.008, 0.01, 0.02])
    args = parser.parse_args()
    bullet = run(args.terrain, args.seconds, PhysicsConfig(engine="bullet"))
    print(f"SA forward on {args.terrain}, {args.seconds:g} s, generator period 20 ms")
    print(f"bullet  step {PhysicsConfig().bullet_time_step * 1e3:6.2f} ms: RTF {bullet.real_time_factor:6.2f}x, "
          f"dx {bullet.displacement_xy[0]:.3f} m")
    for dt in args.steps:
        coarse = run(args.terrain, args.seconds, PhysicsConfig(time_step=dt))
        fine = run(args.terrain, args.seconds, PhysicsConfig(time_step=dt / 4))
        diff = abs(coarse.displacement_xy[0] - fine.displacement_xy[0])
        print(f"drake   step {dt * 1e3:6.2f} ms: RTF {coarse.real_time_factor:6.2f}x "
              f"({coarse.real_time_factor / bullet.real_time_factor:.2f} x Bullet), dx {coarse.displacement_xy[0]:.3f} m"
              f" | at {dt / 4 * 1e3:.2f} ms: dx {fine.displacement_xy[0]:.3f} m, difference {diff * 100:.1f} cm "
              f"({diff / max(abs(fine.displacement_xy[0]), 1e-9) * 100:.1f} %), dy {coarse.displacement_xy[1]:+.3f}/"
              f"{fine.displacement_xy[1]:+.3f} m, yaw {coarse.yaw_change:+.3f}/{fine.yaw_change:+.3f} rad")


if __name__ == "__main__":
    main()
