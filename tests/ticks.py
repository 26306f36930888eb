"""Stepping a real walking diagram tick by tick, for tests that compare a kernel with its reference."""

from collections.abc import Iterator

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context

from hexdrake.simulation.diagram import WalkConfig, WalkingDiagram, build_walking_diagram


def between_ticks(walk: WalkConfig, seconds: float) -> Iterator[tuple[WalkingDiagram, Context]]:
    """(walking diagram, root context) halfway between every two generator ticks of an episode of `walk`: the
    inputs the next update reads."""
    walking = build_walking_diagram(walk)
    simulator = Simulator(walking.diagram)
    context = simulator.get_mutable_context()
    walking.set_initial_conditions(context)
    simulator.Initialize()
    period = walk.generator.period
    for k in range(1, int(seconds / period)):
        simulator.AdvanceTo(k * period + 0.5 * period)
        yield walking, context
