"""Walking benchmark: real-time factors and the time-step convergence study.

Run: python bench/bench_walking.py [--seconds 10] [--terrains flat bumps ...] [--skip-convergence]

Per terrain, measured side by side in one run with the same time step:
  closed  -- the whole walking diagram (generator + controller + plant);
  hold    -- the same physics block alone holding the nominal pose (constant targets);
  replay  -- the same physics block alone replaying the closed loop's recorded joint
             targets (same contact work as `closed`, no Python systems in the loop).
closed / replay is the share of time left to the physics: the issue's target is
closed >= 0.85 x plant alone.

Convergence: the SA episode (forward) at the chosen step and at a 4x smaller one;
reports forward distance, lateral drift, yaw and mean torso height for both.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource

from hexdrake.physics.config import DrakePhysicsConfig
from hexdrake.physics.drake_plant import make_drake_physics
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.simulation.physics_alone import run_recording_targets
from hexdrake.world.terrain import PRESET_NAMES


def _physics_alone(config: WalkConfig, terrain, source) -> tuple[Simulator, object, object]:
    physics = make_drake_physics(config.robot, terrain, config.physics)
    builder = DiagramBuilder()
    block = builder.AddNamedSystem("physics", physics.diagram)
    src = builder.AddNamedSystem("targets", source)
    builder.Connect(src.get_output_port(), block.GetInputPort("joint_position_target"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    physics.set_standing_state(simulator.get_mutable_context(), float(terrain.height_at(np.zeros(2))))
    simulator.Initialize()
    return simulator, block, diagram


def real_time_factors(terrain_name: str, seconds: float, time_step: float) -> dict[str, float]:
    config = WalkConfig(terrain=terrain_name, physics=DrakePhysicsConfig(time_step=time_step))
    walking = build_walking_diagram(config)
    episode = Episode(walking)
    episode.reset()
    wall, trajectory = run_recording_targets(walking, episode.simulator, seconds)
    closed = seconds / wall
    x_closed = walking.diagram.GetOutputPort("torso_state").Eval(episode.context)[0]

    hold_sim, _, _ = _physics_alone(config, walking.terrain, ConstantVectorSource(trajectory.value(0.0).ravel()))
    t0 = time.perf_counter()
    hold_sim.AdvanceTo(seconds)
    hold = seconds / (time.perf_counter() - t0)

    replay_sim, block, _ = _physics_alone(config, walking.terrain, TrajectorySource(trajectory))
    t0 = time.perf_counter()
    replay_sim.AdvanceTo(seconds)
    replay = seconds / (time.perf_counter() - t0)
    x_replay = block.GetOutputPort("torso_state").Eval(block.GetMyContextFromRoot(replay_sim.get_context()))[0]
    return {"closed": closed, "hold": hold, "replay": replay, "x_closed": x_closed, "x_replay": x_replay}


def convergence(terrain_name: str, seconds: float, time_step: float, seed: int = 0) -> list[dict[str, float]]:
    rows = []
    for dt in (time_step, time_step / 4):
        config = WalkConfig(terrain=terrain_name, seed=seed, physics=DrakePhysicsConfig(time_step=dt))
        walking = build_walking_diagram(config)
        episode = Episode(walking, check_period=0.1)
        t0 = time.perf_counter()
        r = episode.run(seconds)
        rows.append(
            {
                "dt": dt,
                "dx": r.displacement_xy[0],
                "dy": r.displacement_xy[1],
                "yaw": r.yaw_change,
                "fell": r.fell,
                "wall": time.perf_counter() - t0,
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--time-step", type=float, default=DrakePhysicsConfig().time_step)
    parser.add_argument("--terrains", nargs="+", default=list(PRESET_NAMES))
    parser.add_argument("--skip-convergence", action="store_true")
    args = parser.parse_args()
    print(
        f"time step {args.time_step * 1e3:.2f} ms, generator period {WalkConfig().generator.period * 1e3:.0f} ms, "
        f"{args.seconds:.0f} s episodes"
    )
    print(
        f"{'terrain':10s} {'closed':>7s} {'hold':>7s} {'replay':>7s} {'closed/hold':>12s} {'closed/replay':>14s}"
        f" {'x closed':>9s} {'x replay':>9s}"
    )
    for name in args.terrains:
        f = real_time_factors(name, args.seconds, args.time_step)
        print(
            f"{name:10s} {f['closed']:6.2f}x {f['hold']:6.2f}x {f['replay']:6.2f}x {f['closed'] / f['hold']:12.3f}"
            f" {f['closed'] / f['replay']:14.3f} {f['x_closed']:9.3f} {f['x_replay']:9.3f}"
        )
    if args.skip_convergence:
        return
    print("\nconvergence: forward SA episode at dt and dt/4")
    print(f"{'terrain':10s} {'dt ms':>6s} {'dx m':>7s} {'dy m':>7s} {'yaw rad':>8s} {'fell':>5s} {'wall s':>7s}")
    for name in args.terrains:
        rows = convergence(name, args.seconds, args.time_step)
        for row in rows:
            print(
                f"{name:10s} {row['dt'] * 1e3:6.2f} {row['dx']:7.3f} {row['dy']:7.3f} {row['yaw']:8.3f} "
                f"{str(row['fell']):>5s} {row['wall']:7.1f}"
            )
        a, b = rows
        print(
            f"{'':10s} difference in forward distance: {abs(a['dx'] - b['dx']) * 100:.1f} cm "
            f"({abs(a['dx'] - b['dx']) / max(abs(b['dx']), 1e-9) * 100:.1f} %)"
        )


if __name__ == "__main__":
    main()
