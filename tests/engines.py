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
