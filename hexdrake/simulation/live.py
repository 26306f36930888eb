"""Driving a walking diagram live in Meshcat: the teleoperation diagram and its real-time loop.

`build_teleop` wraps the walking diagram with a `MeshcatTeleop`
(hexdrake.viewing.teleop) feeding its `command` input; `run_teleop` simulates
it at real time while the page's buttons and keys steer the robot.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.viewing.teleop import MeshcatTeleop


def build_teleop(config: WalkConfig, meshcat: Meshcat, theta: np.ndarray | None = None):
    """The walking diagram with its command input fed by a MeshcatTeleop; returns (diagram, walking, teleop)."""
    walking = build_walking_diagram(config, meshcat=meshcat)
    builder = DiagramBuilder()
    walk = builder.AddNamedSystem("walking", walking.diagram)
    teleop = MeshcatTeleop(meshcat, initial="nothing")
    builder.AddNamedSystem("teleop", teleop)
    builder.Connect(teleop.GetOutputPort("command"), walk.GetInputPort("command"))
    diagram = builder.Build()
    diagram.set_name("hexdrake_teleop")
    return diagram, walking, teleop


@dataclass
class TeleopResult:
    """How a live session ended: wall seconds, the torso's planar displacement (m, in W) and yaw change (rad)
    from its start, and the commands that were driven, in order."""

    wall_seconds: float
    displacement_xy: tuple[float, float]
    yaw_change: float
    commands: list[str]


def run_teleop(
    config: WalkConfig, meshcat: Meshcat, seconds: float, theta: np.ndarray | None = None, realtime: float = 1.0
) -> TeleopResult:
    """Drives the robot live from Meshcat's buttons for `seconds` of simulated time, in real time."""
    diagram, walking, teleop = build_teleop(config, meshcat, theta)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    walking.set_initial_conditions(context, fix_command=False)
    if theta is not None and np.asarray(theta).size:
        walking.set_parameters(context, theta)
    simulator.set_target_realtime_rate(realtime)
    simulator.Initialize()
    torso_port = diagram.GetSubsystemByName("walking").GetOutputPort("torso_state")
    walk_context = diagram.GetSubsystemByName("walking").GetMyContextFromRoot(context)

    def pose() -> tuple[np.ndarray, float]:
        x = np.asarray(torso_port.Eval(walk_context))
        return x[:2].copy(), float(quaternion_to_rpy(x[3:7])[2])

    start_xy, start_yaw = pose()
    commands = [teleop.current_command(context)]
    t0 = time.perf_counter()
    try:
        while context.get_time() < seconds - 1e-9:
            simulator.AdvanceTo(min(seconds, context.get_time() + 0.25))
            if teleop.current_command(context) != commands[-1]:
                commands.append(teleop.current_command(context))
    finally:
        teleop.remove_controls()
    end_xy, end_yaw = pose()
    yaw = float(np.angle(np.exp(1j * (end_yaw - start_yaw))))
    return TeleopResult(
        time.perf_counter() - t0, (float(end_xy[0] - start_xy[0]), float(end_xy[1] - start_xy[1])), yaw, commands
    )
