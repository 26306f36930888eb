"""The physics block alone, replaying a closed loop's joint targets: the floor of a walk's wall time.

A walk's wall time is the physics' plus the Python systems'. Replaying the joint
targets the closed loop commanded into the same physics block (any engine), with
no controller in the loop, does the same contact work and measures the physics'
share: the floor a closed loop on that engine cannot go below.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from hexdrake.contract.signals import eval_vector
from hexdrake.physics.backend import make_physics
from hexdrake.physics.config import PhysicsBlock
from hexdrake.simulation.diagram import WalkConfig, WalkingDiagram


def run_recording_targets(
    walking: WalkingDiagram, simulator: Simulator, seconds: float
) -> tuple[float, PiecewisePolynomial]:
    """Runs the closed loop from the simulator's current state for `seconds`, sampling the joint targets just after
    each generator step; returns the wall seconds and the targets as a zero-order hold (for replays)."""
    context = simulator.get_mutable_context()
    period = walking.config.generator.period
    targets_port = walking.diagram.GetOutputPort("joint_position_target")
    times, targets = [], []
    steps = int(round(seconds / period))
    t0 = time.perf_counter()
    for k in range(steps):
        simulator.AdvanceTo(k * period + 0.5 * period)
        times.append(k * period)
        targets.append(eval_vector(targets_port, context).copy())
    simulator.AdvanceTo(steps * period)
    wall = time.perf_counter() - t0
    return wall, PiecewisePolynomial.ZeroOrderHold(np.array(times + [seconds]), np.array(targets + [targets[-1]]).T)


def physics_alone_wall(
    config: WalkConfig,
    walking: WalkingDiagram,
    trajectory: PiecewisePolynomial,
    seconds: float,
    prepare: Callable[[PhysicsBlock, Context], None] | None = None,
) -> float:
    """Wall seconds per simulated second of a fresh physics block of `config` on `walking`'s terrain, from the
    standing pose, fed `trajectory` (joint targets, rad) for `seconds`; `prepare(block, context)`, if given, runs
    on the standing context first (a benchmark that switches contact off, say)."""
    physics = make_physics(config.physics, config.robot, walking.terrain)
    builder = DiagramBuilder()
    block = builder.AddNamedSystem("physics", physics.system)
    source = builder.AddNamedSystem("targets", TrajectorySource(trajectory))
    builder.Connect(source.get_output_port(), block.GetInputPort("joint_position_target"))
    simulator = Simulator(builder.Build())
    physics.set_standing_state(simulator.get_mutable_context(), float(walking.terrain.height_at(np.zeros(2))))
    if prepare is not None:
        prepare(physics, simulator.get_mutable_context())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(seconds)
    return (time.perf_counter() - start) / seconds
