"""The per-tick Python systems on their numpy references, for timing them side by side with the kernels.

hexdrake runs the tripod decision, the evaluator's sample, the GP / TH / LH observations and the movement generator's
step as compiled kernels, and keeps each network's noise draws; the numpy references compute the same numbers
(tests/test_system_kernels.py, tests/test_compiled.py). `numpy_reference_systems()` puts this process's systems
back on the references -- numpy decisions, samples and observations, a freshly seeded noise generator every step
-- so a benchmark can time both in one run. Combine it with `generator.kernel: numpy` for the generator's step.
It patches classes in this process only (not in pool workers).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from hexdrake.contract.signals import GENERATOR_STATE, eval_vector
from hexdrake.control.movement import SWING_PLACE
from hexdrake.control.networks import GaitPhaseNetwork, LegLiftNetwork, PolicyNetwork, TorsoHeightNetwork
from hexdrake.control.tripod import TripodController
from hexdrake.scoring.evaluator import Evaluator


def _tripod_calc_phase(self: TripodController, context, output) -> None:
    state = eval_vector(self.generator_state_port, context)
    L = GENERATOR_STATE
    placing = np.any((state[L.phase] > 0.5) & (state[L.swing_subphase] == SWING_PLACE))
    force = eval_vector(self.foot_contact_force_port, context) if placing else np.zeros(6)
    output.SetFromVector(self.decide(state, force))


def _fresh_noise(self: PolicyNetwork, seed: int, step: int, shape: tuple[int, ...]) -> np.ndarray:
    return np.random.default_rng([seed, step, self.num_parameters]).normal(0.0, self.noise, shape)


@contextmanager
def numpy_reference_systems(active: bool = True) -> Iterator[None]:
    """Within the block, the systems compute through their numpy references (nothing changes if not `active`)."""
    patches = [(TripodController, "_calc_phase", _tripod_calc_phase),
               (Evaluator, "compiled_accumulate", Evaluator.accumulate),
               (GaitPhaseNetwork, "observation", GaitPhaseNetwork.reference_observation),
               (TorsoHeightNetwork, "observation", TorsoHeightNetwork.reference_observation),
               (LegLiftNetwork, "observation", LegLiftNetwork.reference_observation),
               (PolicyNetwork, "_noise_draw", _fresh_noise)] if active else []
    saved = [(cls, name, cls.__dict__[name]) for cls, name, _ in patches]
    try:
        for cls, name, replacement in patches:
            setattr(cls, name, replacement)
        yield
    finally:
        for cls, name, original in saved:
            setattr(cls, name, original)
