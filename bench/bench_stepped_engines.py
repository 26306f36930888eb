"""Where a stepped engine's time goes: its own step, the block's Python around it, and Drake's update event.

Run: python bench/bench_stepped_engines.py [--steps 5000] [--terrain flat]

For MuJoCo and Bullet, standing at rest on `terrain` (seed 0) with the nominal joint targets, measured side by
side in one run: the engine's own step alone (`mj_step`, `stepSimulation`), the block's `_step` (targets in,
the step, the state and foot forces read back), and the block in a Diagram advanced by the Simulator (the
periodic discrete update dispatched into Python), in microseconds per step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from hexdrake.physics.config import BulletPhysicsConfig, MujocoPhysicsConfig
from hexdrake.physics.stepped import STEPPED_STATE, SteppedPhysics
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.terrain import make_terrain


def _per_step(run, steps: int) -> float:
    start = time.perf_counter()
    run(steps)
    return (time.perf_counter() - start) / steps * 1e6


def measure(block: SteppedPhysics, raw_step, steps: int) -> tuple[float, float, float]:
    rest = block.standing_state(0.0)
    targets = rest[STEPPED_STATE.joint_state][:18].copy()

    def restore() -> None:
        block._restore(rest[STEPPED_STATE.torso_state], rest[STEPPED_STATE.joint_state])

    restore()
    raw = _per_step(lambda n: [raw_step() for _ in range(n)], steps)
    restore()
    out = np.empty(STEPPED_STATE.size)
    python = _per_step(lambda n: [block._step(targets, out) for _ in range(n)], steps)
    builder = DiagramBuilder()
    physics = builder.AddNamedSystem("physics", block)
    source = builder.AddNamedSystem("targets", ConstantVectorSource(targets))
    builder.Connect(source.get_output_port(), physics.GetInputPort("joint_position_target"))
    simulator = Simulator(builder.Build())
    block.set_standing_state(simulator.get_mutable_context(), 0.0)
    simulator.Initialize()
    diagram = _per_step(lambda n: simulator.AdvanceTo(n * block.time_step), steps)
    return raw, python, diagram


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--terrain", default="flat")
    args = parser.parse_args()
    params, terrain = HexapodParams(), make_terrain(args.terrain)
    rows = []
    try:
        import mujoco

        from hexdrake.physics.mujoco_block import MujocoPhysics

        block = MujocoPhysics(params, terrain, MujocoPhysicsConfig())
        rows.append(("mujoco 2 ms", *measure(block, lambda: mujoco.mj_step(block.model, block.data), args.steps)))
    except ImportError:
        print("mujoco is not installed: its row is left out")
    try:
        from hexdrake.physics.bullet import BulletPhysics

        bullet = BulletPhysics(params, terrain, BulletPhysicsConfig())
        rows.append(
            (
                "bullet 240 Hz",
                *measure(bullet, lambda: bullet._pb.stepSimulation(physicsClientId=bullet._client), args.steps),
            )
        )
    except ImportError:
        print("pybullet is not installed: its row is left out")
    print(f"\nstanding on {args.terrain}, {args.steps} steps, us per step\n")
    print("| engine | its own step | the block's _step | in a Diagram (Simulator) | per simulated s, ms |")
    print("| --- | --- | --- | --- | --- |")
    for name, raw, python, diagram in rows:
        step = 0.002 if name.startswith("mujoco") else 1 / 240
        print(f"| {name} | {raw:.1f} | {python:.1f} | {diagram:.1f} | {diagram / step / 1000:.0f} |")


if __name__ == "__main__":
    main()
