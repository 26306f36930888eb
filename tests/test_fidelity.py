"""What is trained and scored is the thesis's: D over the configured S, seeded stairs, GP that can leave SA."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from hexdrake.contract.signals import EPISODE_SUMS
from hexdrake.control.networks import NetworkConfig, tripod_like_gp_weights
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.trainer import TERMINATIONS, Trainer
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.scoring.reward import SHAPING_FEATURES, RewardConfig
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Termination
from hexdrake.simulation.runners import SerialRunner
from hexdrake.world.terrain import STAIRS_RANGES, make_terrain, preset, seeded_stairs


def test_scores_divide_the_distance_by_the_configured_samples_not_by_those_taken():
    fell_early = np.array([0.1, 10.0, 5.0, 100.0])  # 0.1 m, then it fell after 100 samples
    walked = np.array([0.25, 10.0, 5.0, 300.0])  # 0.25 m over the full 300 samples
    assert Scores.from_sums(fell_early, planned_samples=300).D == pytest.approx(0.1 / 300)
    assert Scores.from_sums(fell_early, 300).D < Scores.from_sums(walked, 300).D
    assert planned_samples(6.0, 0.02) == 300


def _walk_json(*args: str) -> dict:
    run = subprocess.run(
        [sys.executable, "-m", "hexdrake.walk", "--seconds", "8", "--json", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.slow
def test_an_episode_that_falls_scores_below_a_full_walk_that_went_further(tmp_path):
    # An 8 deg threshold makes SA 'fall' on big bumps: its torso tilts toward the plane of the feet, which start on
    # the relief, within the first half second.
    (tmp_path / "tilt.yaml").write_text("max_tilt_deg: 8.0\n")
    fell = _walk_json("--terrain", "big_bumps", "--seed", "3", "--config", str(tmp_path / "tilt.yaml"))
    full = _walk_json("--terrain", "flat", "--seed", "3", "--speed", "0.5", "--config", str(tmp_path / "tilt.yaml"))
    assert fell["termination"] == "tilt" and fell["fell"] and full["termination"] == "time_limit"
    assert full["distance"] > fell["distance"]
    samples_taken = fell["episode_sums"][EPISODE_SUMS.index("samples")]
    assert samples_taken < 400
    # Per sample actually taken the faller was faster: normalising by the samples taken would rank it first.
    assert fell["distance"] / samples_taken > full["D"]
    assert fell["D"] == pytest.approx(fell["distance"] / 400) and fell["D"] < full["D"]
    # Through training: the same fall gets its distance over the full S as reward, and is recorded.
    config = TrainConfig(
        terrain_seeds=[3],
        generations=1,
        population=2,
        workers=1,
        walk=WalkConfig(policy="sa_lh", terrain="big_bumps", seconds=8.0, max_tilt_deg=8.0),
    )
    trainer = Trainer(config, tmp_path / "run", SerialRunner(config.walk), progress=False)
    rewards, episodes = trainer.evaluate([trainer.theta0, trainer.theta0], generation=0)
    assert TERMINATIONS[int(episodes[0, 0, 0])] is Termination.TILT
    assert rewards[0] == pytest.approx(episodes[0, 0, 1] / 400) and rewards[0] == pytest.approx(fell["D"])
    trainer.run()
    assert "fell" in (tmp_path / "run" / "log.csv").read_text().splitlines()[0]
    assert (tmp_path / "run" / "log.csv").read_text().splitlines()[1].split(",")[-2] == "2"  # both fell


def test_shaping_penalises_drift_and_falls_and_is_off_by_default():
    F = SHAPING_FEATURES
    features = np.zeros((2, F.size))
    features[:, F.index("lateral")] = [0.1, 0.3]
    features[1, F.index("fell")] = 1.0
    assert RewardConfig().reward(0.001, 50.0, features, 300) == 0.001
    shaped = RewardConfig(lateral=0.5, fall=0.002).reward(0.001, 50.0, features, 300)
    assert shaped == pytest.approx(0.001 - 0.5 * 0.4 / 600 - 0.002 / 2)


def test_stairs_are_seeded_and_seed_0_is_the_preset():
    assert seeded_stairs(0) == {}
    zero, preset_stairs = make_terrain("stairs", seed=0).params, preset("stairs")
    for name in STAIRS_RANGES:
        assert getattr(zero, name) == getattr(preset_stairs, name)
    one, two = make_terrain("stairs", seed=1), make_terrain("stairs", seed=2)
    assert one.obj_text() != two.obj_text()
    for seed in (1, 2, 101):
        for name, value in seeded_stairs(seed).items():
            low, high = STAIRS_RANGES[name]
            assert low <= value <= high
    assert one.params.step_height == seeded_stairs(1)["step_height"]
    # A user's override wins over the seed's draw.
    assert make_terrain("stairs", seed=1, step_height=0.07).params.step_height == 0.07


def test_the_gp_starts_at_o1_logits_with_algorithm_4s_decisions():
    theta = tripod_like_gp_weights()
    assert np.abs(theta).max() == pytest.approx(1.0)
    x5_start = tripod_like_gp_weights(5.0)
    np.testing.assert_array_equal(np.sign(theta), np.sign(x5_start))
    walking = build_walking_diagram(WalkConfig(terrain="flat", policy="sa_gp", seconds=3.0))
    np.testing.assert_array_equal(walking.initial_parameters(), theta)
    assert NetworkConfig().gp_initial_scale == pytest.approx(1 / 30)


@pytest.mark.slow
def test_a_short_gp_training_leaves_algorithm_4s_gait(tmp_path):
    from hexdrake.common.seeds import train_heldout_noise_seed
    from hexdrake.learning.gait import compare_gait
    from hexdrake.learning.heldout import compare_on_heldout, format_comparison
    from hexdrake.simulation.replay import run_episode

    config = TrainConfig(
        terrain_seeds=[0],
        heldout_seeds=[101, 102],
        generations=3,
        population=6,
        workers=2,
        walk=WalkConfig(policy="sa_gp", terrain="bumps", seconds=3.0),
    )
    with config.make_runner() as runner:
        trainer = Trainer(config, tmp_path, runner, progress=False)
        trainer.run()
    walking = build_walking_diagram(dataclasses.replace(config.walk, seed=101))
    start = compare_gait(walking, trainer.theta0)
    best = compare_gait(walking, trainer.best_theta)
    print(
        f"GP decisions differing from Algorithm 4: initial {start.differing_leg_steps:.1%} of leg-steps, "
        f"best {best.differing_leg_steps:.1%} ({best.differing_steps:.1%} of steps); swing share "
        f"{best.swing_share[0]:.2f} vs {best.swing_share[1]:.2f}"
    )
    comparison = compare_on_heldout(config, {"best.npz": trainer.best_theta}, config.make_runner)
    # The held-out comparison walks the trained parameters and SA on every held-out seed, with the seed's own noise:
    # SA's distances are what one episode of SA on that seed walks.
    assert set(comparison) == {"best.npz", "sa"}
    for seed, distance in zip(config.heldout_seeds, comparison["sa"]["per_seed_distance"]):
        sa_walk = dataclasses.replace(config.walk, policy="sa", seed=seed)
        alone = run_episode(sa_walk, noise_seed=train_heldout_noise_seed(seed))
        assert distance == pytest.approx(alone.distance, abs=1e-12)
    table = format_comparison(config, comparison)
    assert all(f"{d:.3f}" in table for row in comparison.values() for d in row["per_seed_distance"])
    # Some candidate of three generations changed the gait (from the x5 tripod-like start none could).
    rates = [compare_gait(walking, trainer.theta(z)).differing_leg_steps for z in trainer.history_z[-1]]
    assert max(rates) > 0.0
