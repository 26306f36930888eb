"""The compiled generator step computes what the numpy stages compute, step by step, on every preset.

Each tick of a real episode (run with the numpy reference) hands the same state and inputs to both; the new
states must agree to rounding. Whole episodes are not compared: on rocks and stairs a foot target that lands a
rounding error from a tile's edge samples the neighbouring tile, and the walk diverges from there (chaos, not a
difference in the step).
"""

import dataclasses

import numpy as np
import pytest

from hexdrake.contract.signals import GENERATOR_STATE, eval_vector
from hexdrake.control.compiled import CompiledStep
from hexdrake.control.movement import generator_step
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.world.perception import eval_heightmap
from hexdrake.world.terrain import PRESET_NAMES
from tests.ticks import between_ticks


def _ticks(walk: WalkConfig, seconds: float):
    """(generator, its context) at every generator tick of an episode with the numpy reference."""
    for walking, context in between_ticks(walk, seconds):
        yield walking.generator, walking.generator.GetMyContextFromRoot(context)


_SLOW = pytest.mark.slow


@pytest.mark.parametrize("terrain", PRESET_NAMES)
@pytest.mark.parametrize("policy, lift_terrain", [("sa", "lift_off"), pytest.param("lsa", "lift_off", marks=_SLOW),
                                                  pytest.param("sa", "path_max", marks=_SLOW),
                                                  pytest.param("sa", "under_foot", marks=_SLOW)])
def test_every_step_agrees_with_the_numpy_stages(terrain, policy, lift_terrain):
    walk = WalkConfig(terrain=terrain, policy=policy, seconds=3.0)
    walk = dataclasses.replace(walk, generator=dataclasses.replace(walk.generator, lift_terrain=lift_terrain,
                                                                   kernel="numpy"))
    compiled = None
    worst = 0.0
    swings = 0
    for generator, context in _ticks(walk, 3.0 if policy == "sa" else 2.0):
        if compiled is None:
            compiled = CompiledStep(generator.params, generator.config, generator._centers_B, generator._turn_dirs_B)
        x = context.get_discrete_state(generator._state_index).value().copy()
        inputs = (eval_vector(generator.command_port, context), eval_vector(generator.gait_phase_port, context),
                  float(eval_vector(generator.torso_height_offset_port, context)[0]),
                  eval_vector(generator.leg_lift_offset_port, context),
                  eval_heightmap(generator.heightmap_port, context), eval_vector(generator.torso_state_port, context))
        reference = generator_step(generator.params, generator.config, x, *inputs, generator._centers_B,
                                   generator._turn_dirs_B)
        fast = compiled.step(x, *inputs)
        worst = max(worst, float(np.max(np.abs(reference - fast))))
        swings += int(np.sum(reference[GENERATOR_STATE.phase]))
    assert worst < 1e-12, f"largest difference {worst:.3g}"
    assert swings > 0  # the episode stepped: legs swung
