"""How a learned gait differs from the hand-designed one: GP decisions against Algorithm 4's, step by step.

In a diagram with a GP network the tripod controller is still built (it
provides the default torso height and leg lifts), so at every generator step
both decisions can be read from the same context: the GP's `gait_phase`,
which drives the generator, and the controller's, which Algorithm 4 would
have taken in that very state. Their disagreement is a measure of how far the
learned gait left the structured algorithm's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexdrake.contract.signals import eval_vector
from hexdrake.simulation.diagram import WalkingDiagram
from hexdrake.simulation.episode import Episode


@dataclass
class GaitComparison:
    """Per-leg decisions at every generator step of one episode (1 swing, 0 stance)."""

    learned: np.ndarray  # (steps, 6)
    algorithm4: np.ndarray  # (steps, 6)

    @property
    def differing_leg_steps(self) -> float:
        """Fraction of (step, leg) decisions where the learned gait and Algorithm 4 disagree."""
        return float(np.mean(self.learned != self.algorithm4)) if self.learned.size else 0.0

    @property
    def differing_steps(self) -> float:
        """Fraction of steps where at least one leg's decision differs."""
        return float(np.mean(np.any(self.learned != self.algorithm4, axis=1))) if self.learned.size else 0.0

    @property
    def swing_share(self) -> tuple[float, float]:
        """Fraction of leg-steps in swing, learned and Algorithm 4."""
        return float(self.learned.mean()), float(self.algorithm4.mean())


def compare_gait(
    walking: WalkingDiagram, theta: np.ndarray, seconds: float | None = None, noise_seed: int = 0
) -> GaitComparison:
    """Runs one episode of a policy with a GP network and records both decisions at every generator step."""
    if "gp" not in walking.networks or walking.controller is None:
        raise ValueError(f"policy {walking.config.policy!r} has no GP network to compare with Algorithm 4")
    gp, controller = walking.networks["gp"], walking.controller
    episode = Episode(walking)
    episode.set_parameters(theta)
    episode.reset(noise_seed)
    period = walking.config.generator.period
    steps = int(round((walking.config.seconds if seconds is None else seconds) / period))
    learned, reference = [], []
    context = episode.context
    for k in range(steps):
        # At t = k period the generator's update at t will read these decisions.
        episode.simulator.AdvanceTo(k * period)
        learned.append(eval_vector(gp.GetOutputPort("gait_phase"), gp.GetMyContextFromRoot(context)).copy())
        reference.append(eval_vector(controller.gait_phase_port, controller.GetMyContextFromRoot(context)).copy())
    return GaitComparison(np.array(learned) > 0.5, np.array(reference) > 0.5)
