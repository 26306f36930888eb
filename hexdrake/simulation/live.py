"""Driving a walking diagram live in Meshcat: the teleoperation diagram and its real-time loop.

`build_teleop` wraps the walking diagram with a `MeshcatTeleop`
(hexdrake.viewing.teleop) feeding its `command` input; `run_teleop` simulates
it at real time while the page's buttons and keys steer the robot.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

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


def run_teleop(config: WalkConfig, meshcat: Meshcat, seconds: float, theta: np.ndarray | None = None,
               realtime: float = 1.0) -> float:
    """Drives the robot live from Meshcat's buttons for `seconds` of simulated time; returns the wall seconds."""
    diagram, walking, teleop = build_teleop(config, meshcat, theta)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    walking.set_initial_conditions(context, fix_command=False)
    if theta is not None and np.asarray(theta).size:
        walking.set_parameters(context, theta)
    simulator.set_target_realtime_rate(realtime)
    simulator.Initialize()
    t0 = time.perf_counter()
    try:
        simulator.AdvanceTo(seconds)
    finally:
        teleop.remove_controls()
    return time.perf_counter() - t0
