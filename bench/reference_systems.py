"""The per-tick Python systems on their numpy oracles, for timing them side by side with the library's kernels.

hexdrake runs the movement generator's step, the tripod decision, the evaluator's sample and the GP / TH / LH
observations as compiled kernels, and keeps each network's noise draws; the numpy oracles in tests/reference/
compute the same numbers (tests/test_compiled.py, tests/test_system_kernels.py). `numpy_reference_systems()` puts
this process's systems on the oracles -- the generator's numpy stages, numpy decisions, samples and observations,
a freshly seeded noise generator every step -- so a benchmark can time both in one run. It patches classes in
this process only (not in pool workers).
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from hexdrake.contract.signals import GENERATOR_STATE, eval_vector
from hexdrake.control.generator import MovementGenerator
from hexdrake.control.movement import SWING_PLACE
from hexdrake.control.networks import GaitPhaseNetwork, LegLiftNetwork, PolicyNetwork, TorsoHeightNetwork
from hexdrake.control.tripod import TripodController
from hexdrake.scoring.evaluator import Evaluator

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the oracles live in the checkout's tests/
from tests.reference.movement import generator_step  # noqa: E402
from tests.reference.systems import OBSERVATIONS, evaluator_accumulate, tripod_decide  # noqa: E402


def _generator_update(self: MovementGenerator, context, discrete_state) -> None:
    x = context.get_discrete_state(self._state_index).value()
    inputs, joint_state = self.step_inputs(context)
    new = generator_step(self.params, self.config, x, *inputs, joint_state=joint_state)
    discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)


def _tripod_calc_phase(self: TripodController, context, output) -> None:
    state = eval_vector(self.generator_state_port, context)
    L = GENERATOR_STATE
    placing = np.any((state[L.phase] > 0.5) & (state[L.swing_subphase] == SWING_PLACE))
    force = eval_vector(self.foot_contact_force_port, context) if placing else np.zeros(6)
    output.SetFromVector(tripod_decide(self, state, force))


def _fresh_noise(self: PolicyNetwork, seed: int, step: int, shape: tuple[int, ...]) -> np.ndarray:
    return np.random.default_rng([seed, step, self.num_parameters]).normal(0.0, self.noise, shape)


@contextmanager
def numpy_reference_systems(active: bool = True) -> Iterator[None]:
    """Within the block, the systems compute through their numpy oracles (nothing changes if not `active`)."""
    patches = (
        [
            (MovementGenerator, "_update", _generator_update),
            (TripodController, "_calc_phase", _tripod_calc_phase),
            (Evaluator, "accumulate", evaluator_accumulate),  # the oracles take the system as `self`
            *(
                (cls, "observation", OBSERVATIONS[cls])
                for cls in (GaitPhaseNetwork, TorsoHeightNetwork, LegLiftNetwork)
            ),
            (PolicyNetwork, "_noise_draw", _fresh_noise),
        ]
        if active
        else []
    )
    saved = [(cls, name, cls.__dict__[name]) for cls, name, _ in patches]
    try:
        for cls, name, replacement in patches:
            setattr(cls, name, replacement)
        yield
    finally:
        for cls, name, original in saved:
            setattr(cls, name, original)
