"""The per-tick kernels of the tripod controller, the evaluator and the GP / TH / LH observations give the numpy
oracles' numbers (tests/reference/systems.py) bit for bit, at every tick of real episodes; the networks' cached
noise is the noise.

Bit for bit, not to a tolerance: these kernels only copy, compare and add in the oracles' order, so any
difference is a bug.
"""

import numpy as np
import pytest

from hexdrake.contract.signals import GENERATOR_STATE, eval_vector
from hexdrake.control import networks
from hexdrake.control.movement import SWING_PLACE
from hexdrake.control.networks import GaitPhaseNetwork, LegLiftNetwork, NetworkConfig, TorsoHeightNetwork
from hexdrake.control.tripod import placing
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.scoring.evaluator import ACCUMULATOR, Evaluator
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.world.terrain import PRESET_NAMES
from tests.reference.systems import OBSERVATIONS, evaluator_accumulate, tripod_decide
from tests.ticks import between_ticks


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("terrain", PRESET_NAMES)
def test_tripod_and_evaluator_kernels_match_the_references_at_every_tick(terrain):
    placed = touched_down = 0
    for walking, root in between_ticks(WalkConfig(terrain=terrain, policy="sa", seconds=3.0, seed=11), 3.0):
        controller, evaluator = walking.controller, walking.evaluator
        c = controller.GetMyContextFromRoot(root)
        state = eval_vector(controller.generator_state_port, c).copy()
        force = eval_vector(controller.foot_contact_force_port, c).copy()  # every tick, not only when placing
        L = GENERATOR_STATE
        being_placed = (state[L.phase] > 0.5) & (state[L.swing_subphase] == SWING_PLACE)
        assert placing(state) == bool(being_placed.any())
        placed += int(being_placed.any())
        touched_down += int(np.any(being_placed & (force > controller.touchdown_force)))
        assert _same_bits(controller.decide(state, force), tripod_decide(controller, state, force))

        e = evaluator.GetMyContextFromRoot(root)
        x = e.get_discrete_state(0).value().copy()
        torso, torque = eval_vector(evaluator.torso_state_port, e), eval_vector(evaluator.joint_torque_port, e)
        assert _same_bits(evaluator.accumulate(x, torso, torque), evaluator_accumulate(evaluator, x, torso, torque))
    assert placed > 0
    if terrain != "flat":  # on rough ground some foot lands early, on higher ground: the touchdown rule acts
        assert touched_down > 0


def test_evaluator_kernel_matches_on_arbitrary_samples():
    rng = np.random.default_rng(5)
    evaluator = Evaluator(0.02)
    for trial in range(300):
        x = rng.normal(size=ACCUMULATOR.size) * 10.0 ** rng.integers(-3, 4)
        x[ACCUMULATOR.index("started")] = float(trial % 5 != 0)  # some first samples
        torso = rng.normal(size=13) * 10.0 ** rng.integers(-3, 4)
        torque = rng.normal(size=18) * 10.0 ** rng.integers(-3, 4)
        assert _same_bits(evaluator.accumulate(x, torso, torque), evaluator_accumulate(evaluator, x, torso, torque))


@pytest.mark.parametrize("terrain, noise", [("big_bumps", 0.01), ("stairs", 0.01), ("bumps", 0.0)])
def test_observation_kernels_match_the_references_at_every_tick(terrain, noise):
    contacts = 0
    kinds = set()
    walk = WalkConfig(
        terrain=terrain, policy="lsa", seconds=2.0, seed=12, network=NetworkConfig(observation_noise=noise)
    )
    for walking, root in between_ticks(walk, 2.0):
        for network in walking.networks.values():
            c = network.GetMyContextFromRoot(root)
            fast, reference = network.observation(c), OBSERVATIONS[type(network)](network, c)
            assert _same_bits(fast, reference), type(network).__name__
            kinds.add(type(network))
            if isinstance(network, GaitPhaseNetwork):
                contacts += int(np.sum(reference[:, 12:18]))
    assert kinds == {GaitPhaseNetwork, TorsoHeightNetwork, LegLiftNetwork}
    assert contacts > 0  # feet were on the ground: the contact entries were exercised


def test_cached_noise_is_the_seeded_draw_and_cannot_be_changed():
    params = HexapodParams()
    network = GaitPhaseNetwork(params, hidden=[], period=0.02, noise=0.01)
    columns = int(network.observation_layout.noisy_mask().sum())
    for seed in range(networks.NOISE_CACHE_SEEDS + 3):  # more seeds than are kept: the oldest are dropped
        for step in (0, 7, 7):
            draw = network._noise_draw(seed, step, (6, columns))
            fresh = np.random.default_rng([seed, step, network.num_parameters]).normal(0.0, 0.01, (6, columns))
            assert _same_bits(draw, fresh)
    assert len(network._noise_draws) == networks.NOISE_CACHE_SEEDS
    with pytest.raises(ValueError):
        draw[0, 0] = 1.0  # a caller adding in place would change every later episode's noise
