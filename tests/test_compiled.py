"""The library's compiled generator step computes what the numpy oracle computes, tick by tick, on every preset,
for every feedback, lift terrain and IK.

Each tick of a real episode hands the same state and inputs to both; the new states must be the same bits (both
sum in one order, call the same libm and contract no multiply-add).
Whole episodes are not compared: on rocks and stairs a foot target that lands a rounding error from a tile's edge
samples the neighbouring tile, and the walk diverges from there (chaos, not a difference in the step).
"""

import dataclasses

import numpy as np
import pytest

from hexdrake.contract.signals import GENERATOR_STATE
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.world.terrain import PRESET_NAMES
from tests.reference.movement import generator_step
from tests.ticks import between_ticks

_SLOW = pytest.mark.slow


def _worst_difference(walk: WalkConfig, seconds: float) -> tuple[float, int, float]:
    """(the largest state difference between the library's step and the oracle's, the swings seen, the largest
    change of a joint target) over every generator tick of an episode of `walk`."""
    worst, swings, q_moved = 0.0, 0, 0.0
    for walking, root in between_ticks(walk, seconds):
        generator = walking.generator
        context = generator.GetMyContextFromRoot(root)
        x = context.get_discrete_state(generator._state_index).value().copy()
        inputs, joint_state = generator.step_inputs(context)
        reference = generator_step(generator.params, generator.config, x, *inputs, joint_state=joint_state)
        library = generator._step.step(x, *inputs, joint_state)
        worst = max(worst, float(np.max(np.abs(reference - library))))
        swings += int(np.sum(reference[GENERATOR_STATE.phase]))
        q = GENERATOR_STATE.q_target
        q_moved = max(q_moved, float(np.max(np.abs(reference[q] - x[q]))))
    return worst, swings, q_moved


@pytest.mark.parametrize("terrain", PRESET_NAMES)
@pytest.mark.parametrize(
    "policy, lift_terrain",
    [
        ("sa", "lift_off"),
        pytest.param("lsa", "lift_off", marks=_SLOW),
        pytest.param("sa", "path_max", marks=_SLOW),
        pytest.param("sa", "under_foot", marks=_SLOW),
    ],
)
def test_every_step_agrees_with_the_numpy_stages(terrain, policy, lift_terrain):
    walk = WalkConfig(terrain=terrain, policy=policy, seconds=3.0)
    walk = dataclasses.replace(walk, generator=dataclasses.replace(walk.generator, lift_terrain=lift_terrain))
    worst, swings, _ = _worst_difference(walk, 3.0 if policy == "sa" else 2.0)
    assert worst == 0.0, f"largest difference {worst:.3g}"
    assert swings > 0  # the episode stepped: legs swung


@pytest.mark.parametrize("terrain", ["bumps", pytest.param("stairs", marks=_SLOW)])
@pytest.mark.parametrize(
    "feedback, ik",
    [
        ("joint_fk", "analytic"),
        ("joint_fk_stance", "analytic"),
        ("registration", "ccd"),
        pytest.param("joint_fk_stance", "ccd", marks=_SLOW),
    ],
)
def test_the_joint_feedbacks_and_the_ccd_agree_with_the_numpy_stages(terrain, feedback, ik):
    walk = WalkConfig(terrain=terrain, policy="sa", seconds=2.0)
    walk = dataclasses.replace(walk, generator=dataclasses.replace(walk.generator, feedback=feedback, ik=ik))
    worst, swings, q_moved = _worst_difference(walk, 2.0)
    assert worst == 0.0, f"largest difference {worst:.3g}"
    assert swings > 0 and q_moved > 1e-3  # legs swung and the joint targets moved
