"""Checks every stepped engine's block must pass, shared by the engines' test modules."""

import numpy as np

from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode


def assert_two_diagrams_do_not_interfere(a_cfg: WalkConfig, b_cfg: WalkConfig) -> tuple[Episode, Episode]:
    """Diagram a, advanced in turn with diagram b in the same process, walks exactly as it walks alone."""
    alone = Episode(build_walking_diagram(a_cfg)).run(2.0).trajectory
    a, b = Episode(build_walking_diagram(a_cfg)), Episode(build_walking_diagram(b_cfg))
    a.reset()
    b.reset()
    port = a.walking.diagram.GetOutputPort("torso_state")
    xs = []
    for k in range(20):  # interleave: each advance of one diagram is followed by the other's
        a.simulator.AdvanceTo(0.1 * (k + 1))
        b.simulator.AdvanceTo(0.1 * (k + 1))
        xs.append(port.Eval(a.context)[:2].copy())
    np.testing.assert_array_equal(np.array(xs), alone[1:, 1:3])
    return a, b


def straight_flat_walks(engines: tuple[str, ...], seconds: float) -> dict[str, float]:
    """SA walked forward on flat ground for `seconds` in each engine: each walk checked upright and straight
    (drift under 10 % of the distance, yaw under 10 deg); returns the forward distances (m)."""
    from hexdrake.physics.config import physics_config_for
    from hexdrake.simulation.diagram import COMMANDS

    distances = {}
    for engine in engines:
        walking = build_walking_diagram(WalkConfig(terrain="flat", physics=physics_config_for(engine)))
        r = Episode(walking).run(seconds, COMMANDS["forward"])
        dx, dy = r.displacement_xy
        assert not r.fell, engine
        assert abs(dy) <= 0.1 * dx and abs(np.degrees(r.yaw_change)) <= 10, (engine, r.displacement_xy)
        distances[engine] = dx
    return distances
