"""The Gymnasium environments: the API contract, determinism, and the same episode CMA-ES scores."""

import re

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from hexdrake.contract.signals import GENERATOR_STATE  # noqa: E402
from hexdrake.control.networks import NetworkConfig, forward  # noqa: E402
from hexdrake.rl.actions import LSA_ACTION  # noqa: E402
from hexdrake.rl.environment import HexapodEnv  # noqa: E402
from hexdrake.rl.registration import ENVIRONMENT_IDS  # noqa: E402
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram  # noqa: E402
from hexdrake.simulation.episode import Episode  # noqa: E402


@pytest.mark.parametrize("action", ["lua", "lsa"])
def test_both_action_spaces_pass_gymnasiums_checker(action):
    env = HexapodEnv(action=action, terrain="bumps", terrain_seed=3, seconds=0.5)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == ({"lua": (18,), "lsa": (13,)}[action])
    assert env.observation_space.shape == ({"lua": (51,), "lsa": (6 * 25 + 25 + 6 * 8,)}[action])


def test_the_registered_ids_make_the_environment_with_its_keywords():
    for env_id, action in ENVIRONMENT_IDS.items():
        env = gymnasium.make(f"hexdrake.rl.registration:{env_id}", terrain="rocks", terrain_seed=4, seconds=0.2)
        inner = env.unwrapped
        assert isinstance(inner, HexapodEnv) and inner.kind == action
        assert (inner.walk.terrain, inner.walk.seed, inner.walk.physics.engine) == ("rocks", 4, "drake")
        env.close()
    with pytest.raises(ValueError, match=r"terrain: unknown preset 'moon'; accepted values are \['flat'"):
        HexapodEnv(terrain="moon")
    with pytest.raises(ValueError, match=r"action: 'ppo' is not one of \['lua', 'lsa'\]"):
        HexapodEnv(action="ppo")


@pytest.mark.parametrize(
    "keywords, message",
    [
        ({"reward": [1, 2]}, "reward: expected a RewardConfig, a mapping of its fields or None, got [1, 2]"),
        ({"reward": {"lateral": 1.0, "sideways": 2.0}}, "sideways"),
        ({"walk": {"terrain": "rocks"}}, "walk: expected a WalkConfig or None, got dict"),
        ({"reward_scale": "2"}, "reward_scale: must be a finite number > 0, got '2'"),
    ],
)
def test_a_bad_constructor_argument_is_refused_naming_it(keywords, message):
    with pytest.raises(ValueError) as error:
        HexapodEnv(seconds=0.2, **keywords)
    assert message in str(error.value)


def test_actions_that_are_not_finite_real_numbers_are_refused_before_they_reach_the_diagram():
    env = HexapodEnv(action="lsa", terrain="flat", terrain_seed=np.int64(2), seconds=0.2)
    assert env.walk.seed == 2
    with pytest.raises(gymnasium.error.ResetNeeded, match="call reset"):
        env.step(np.zeros(13))
    env.reset(seed=np.int64(5))
    good = env.step(np.zeros(13, dtype=np.float32))
    for bad, message in (
        (np.full(13, np.nan), "entries [0, 1, 2"),
        (np.zeros(13, complex), "dtype complex128"),
        (np.zeros(12), "expected 13 values"),
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            env.step(bad)
    after = env.step(np.zeros(13, dtype=np.float32))  # the refused actions changed nothing: the walk goes on
    assert np.all(np.isfinite(after[0])) and not after[2] and good[4]["distance"] <= after[4]["distance"] + 1e-3


def test_a_seeded_reset_repeats_the_episode_and_another_seed_changes_the_noise():
    env = HexapodEnv(action="lsa", terrain="bumps", terrain_seed=2, seconds=1.0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (50, env.action_space.shape[0])).astype(np.float32)

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        for a in actions:
            obs, reward, terminated, truncated, _ = env.step(a)
            trace.append(np.append(obs, reward))
            if terminated or truncated:
                break
        return trace, truncated

    first, truncated = rollout(7)
    again, _ = rollout(7)
    other, _ = rollout(8)
    assert truncated and len(first) == 51  # 1 s at the 20 ms generator period
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0], other[0])  # the observation noise is the reset's seed


def test_driving_the_lua_space_with_the_networks_own_actions_gives_the_episode_cma_es_scores():
    # Without observation noise: inside its update the network draws the noise of that instant, while an agent
    # sees the state after the step, at the next instant's noise.
    walk = WalkConfig(policy="lua", terrain="flat", seconds=2.0, network=NetworkConfig(observation_noise=0.0))
    walking = build_walking_diagram(walk)
    theta = np.random.default_rng(1).normal(0, 0.05, walking.num_parameters)
    episode = Episode(walking)
    episode.set_parameters(theta)
    result = episode.run(noise_seed=11)
    env = HexapodEnv(action="lua", terrain="flat", seconds=2.0, walk=walk)
    network = env.walking.networks["lua"]
    env.walking.set_parameters(env._clean, theta)  # the same noise scale and weights as the episode's network
    env.reset(seed=11)
    total, done = 0.0, False
    action = np.zeros(18)  # the network holds q_nominal until its first target is latched
    while not done:
        _, reward, terminated, truncated, info = env.step(action)
        obs = network.observation(network.GetMyContextFromRoot(env.context))
        action = np.clip(forward(theta, network.sizes, obs), -network.lua_range, network.lua_range) / network.lua_range
        total += reward
        done = terminated or truncated
    assert not result.fell
    # The return is the episode's D (the CMA-ES reward with no shaping), and the walk is the same.
    assert total == pytest.approx(result.D, rel=1e-6, abs=1e-12)
    assert info["distance"] == pytest.approx(result.episode_sums[0], rel=1e-6, abs=1e-9)


def test_the_lsa_space_feeds_the_generator_what_the_networks_would():
    env = HexapodEnv(action="lsa", terrain="flat", seconds=2.0)
    env.reset(seed=0)
    lo, hi = env.walk.network.lh_range
    a = np.zeros(LSA_ACTION.size)
    a[LSA_ACTION.gait] = [1, -1, 1, -1, 1, -1]
    a[LSA_ACTION.torso] = 0.5
    a[LSA_ACTION.lift] = 1.0
    env.step(a)
    source = env.walking.diagram.GetSubsystemByName("action_source")
    ctx = source.GetMyContextFromRoot(env.context)
    np.testing.assert_array_equal(source.GetOutputPort("gait_phase").Eval(ctx), [1, 0, 1, 0, 1, 0])
    assert source.GetOutputPort("torso_height_offset").Eval(ctx)[0] == pytest.approx(0.5 * env.walk.network.th_range)
    np.testing.assert_allclose(source.GetOutputPort("leg_lift_offset").Eval(ctx), hi)
    # The generator reads them: the tripod {lf, lr, rm} is swinging after a few steps, the others stand.
    for _ in range(5):
        env.step(a)
    phase = env.walking.generator.generator_state_port.Eval(env.walking.generator.GetMyContextFromRoot(env.context))
    np.testing.assert_array_equal(phase[GENERATOR_STATE.phase], [1, 0, 1, 0, 1, 0])


def test_render_mode_human_shows_the_walk_on_meshcat_and_saves_it_as_a_replay(tmp_path):
    env = HexapodEnv(action="lsa", terrain="flat", seconds=1.0, render_mode="human")
    assert env.meshcat_url is not None and env.meshcat_url.startswith(("http://localhost:", "http://127.0.0.1:"))
    sizes = []
    for steps in (5, 40):
        env.reset(seed=0)
        for _ in range(steps):
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            env.render()
        replay = env.save_replay(tmp_path / f"walk{steps}.html")
        html = replay.read_text()
        assert "meshcat" in html[:200_000].lower()
        sizes.append(len(html))
    # The replay holds the episode's frames: eight times the steps, a longer animation (30 frames per second).
    assert sizes[1] > sizes[0] + 1000, sizes
    with pytest.raises(ValueError, match="save_replay: needs render_mode 'human'"):
        HexapodEnv(action="lsa", terrain="flat", seconds=0.2).save_replay(tmp_path / "no.html")


def test_a_closed_environment_refuses_to_go_on_and_clears_its_meshcat_scene():
    env = HexapodEnv(action="lsa", terrain="flat", seconds=0.2, render_mode="human")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    meshcat = env._meshcat
    assert meshcat is not None and meshcat.HasPath("/drake")
    env.close()
    assert not meshcat.HasPath("/drake")
    with pytest.raises(gymnasium.error.ClosedEnvironmentError, match="step: the environment was closed"):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    with pytest.raises(gymnasium.error.ClosedEnvironmentError, match="reset: the environment was closed"):
        env.reset(seed=0)
