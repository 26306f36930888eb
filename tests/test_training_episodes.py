"""A training's episodes read as D, and the rerun of a shipped run that recovers them, checked against its log."""

from __future__ import annotations

import csv
import math
import shutil

import pytest

from hexdrake.learning.config import TrainConfig, trained_config
from hexdrake.learning.parameters import load_parameters
from hexdrake.learning.run import train_run
from hexdrake.learning.shipping import EPISODES_SUFFIX, ship_run
from hexdrake.learning.training_episodes import (
    RerunRefused,
    check_rerun,
    rerun_generations,
    rerun_shaped_runs,
    shipped_generations,
    training_d_log,
)
from hexdrake.scoring.reward import RewardConfig
from hexdrake.simulation.diagram import WalkConfig


def _config(policy: str, **overrides) -> TrainConfig:
    base = dict(
        generations=3,
        population=4,
        workers=1,
        terrain_seeds=[0, 1],
        walk=WalkConfig(policy=policy, terrain="bumps", seconds=1.0),
    )
    base.update(overrides)
    return TrainConfig(**base)


def _log(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_a_structured_runs_training_d_from_its_episodes_is_its_logged_reward(tmp_path):
    config = _config("sa_lh")
    train_run(config, tmp_path / "run", compare=False)
    got = training_d_log(tmp_path / "run" / "episodes.csv", config)
    want = _log(tmp_path / "run" / "log.csv")
    assert [r["evaluations"] for r in got] == [float(r["evaluations"]) for r in want] == [4, 8, 12]
    # The reward of a structured policy is D: Eq. 2.26 over the episodes gives the log's numbers to its 9 digits.
    assert [float(f"{r['best_so_far']:.9g}") for r in got] == [float(r["best_so_far"]) for r in want]
    assert [float(f"{r['best_D']:.9g}") for r in got] == [float(r["best_reward"]) for r in want]


@pytest.mark.slow
def test_a_shaped_run_ships_its_episodes_and_a_rerun_reproduces_them_or_is_refused(tmp_path):
    shaped = _config("lua", reward=RewardConfig(lateral=0.5, fall=0.002))
    train_run(shaped, tmp_path / "run", compare=False)
    ship = tmp_path / "ship"
    ship.mkdir()
    ship_run(tmp_path / "run", "lua_bumps_s0", "lua", [ship], "small", 1.0)
    shipped = ship / f"lua_bumps_s0{EPISODES_SUFFIX}"
    assert shipped.read_bytes() == (tmp_path / "run" / "episodes.csv").read_bytes()
    assert shipped_generations(shipped) == 3
    # The shaped reward is not D: the log's best reward differs from the training D its episodes give.
    d_log = training_d_log(
        shipped, trained_config(ship / "lua_bumps_s0.npz", load_parameters(ship / "lua_bumps_s0.npz")["config"])
    )
    assert [float(r["best_reward"]) for r in _log(ship / "lua_bumps_s0.log.csv")] != [r["best_D"] for r in d_log]

    # A run shipped without its episodes gets them back from a rerun of its first two generations.
    shipped.unlink()
    written = rerun_shaped_runs(ship, ["lua_bumps_s0"], 2, tmp_path / "rerun", workers=2)
    assert written == [shipped]
    rows = _log(shipped)
    assert {r["generation"] for r in rows} == {"1", "2"}
    whole = _log(tmp_path / "run" / "episodes.csv")
    assert rows == [r for r in whole if r["generation"] in ("1", "2")]  # the same candidates walked the same
    assert rerun_shaped_runs(ship, ["lua_bumps_s0"], 2, tmp_path / "again") == []  # shipped already: nothing rerun

    # A rerun that does not reproduce the shipped log is refused, and nothing is shipped.
    shipped.unlink()
    log = ship / "lua_bumps_s0.log.csv"
    rows = _log(log)
    rows[1]["mean_reward"] = repr(float(rows[1]["mean_reward"]) * 1.001)
    with open(log, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    shutil.rmtree(tmp_path / "rerun")
    with pytest.raises(RerunRefused, match="generation 2's mean_reward .* the rerun does not reproduce the training"):
        rerun_generations(ship / "lua_bumps_s0.npz", 2, tmp_path / "rerun")
    assert not shipped.exists()
    # Among several runs, a refused one ships nothing and the refusals are said together at the end.
    with pytest.raises(RerunRefused, match=r"1 of 1 reruns refused, the others shipped:\n.*generation 2's mean_reward"):
        rerun_shaped_runs(ship, ["lua_bumps_s0"], 2, tmp_path)
    assert not shipped.exists()


def test_a_rerun_log_longer_than_the_shipped_one_is_refused(tmp_path):
    header = "generation,evaluations,best_reward,mean_reward,std_reward,best_so_far,fell,errors\n"
    (tmp_path / "rerun.csv").write_text(header + "1,4,1,0,0,1,0,0\n2,8,1,0,0,1,0,0\n")
    (tmp_path / "shipped.csv").write_text(header + "1,4,1,0,0,1,0,0\n")
    with pytest.raises(ValueError, match="2 generations, but .*shipped.csv holds 1"):
        check_rerun(tmp_path / "rerun.csv", tmp_path / "shipped.csv")
    check_rerun(tmp_path / "shipped.csv", tmp_path / "rerun.csv")  # a shorter rerun checks its own generations


def test_training_d_needs_every_episode_of_a_candidate(tmp_path):
    config = _config("lsa")
    path = tmp_path / "episodes.csv"
    path.write_text(
        "generation,candidate,terrain_seed,eval,termination,distance\n"
        "1,0,0,0,time_limit,0.5\n1,0,1,0,time_limit,0.3\n"  # both episodes: D = 0.8 / (S * 2)
        "1,1,0,0,time_limit,2.0\n1,1,1,0,error,0\n"  # an episode failed: no D
        "2,0,0,0,tilt,0.1\n2,0,1,0,time_limit,0.1\n"
    )
    rows = training_d_log(path, config)
    samples = round(config.walk.seconds / config.walk.generator.period)
    assert [r["evaluations"] for r in rows] == [2, 3]
    assert rows[0]["best_D"] == pytest.approx(0.8 / (2 * samples))
    assert rows[1]["best_D"] == pytest.approx(0.2 / (2 * samples)) and rows[1]["best_so_far"] == rows[0]["best_D"]
    (tmp_path / "other.csv").write_text("generation,candidate\n1,0\n")
    with pytest.raises(ValueError, match="not a training's episodes.csv"):
        training_d_log(tmp_path / "other.csv", config)


def test_the_training_speed_claim_reads_luas_training_d_from_its_shipped_episodes(tmp_path):
    from pathlib import Path

    from hexdrake.report.conclusions import learning_judged, training_speed_markdown
    from hexdrake.report.primary import LearningComparison
    from hexdrake.scoring.evaluator import planned_samples

    policies = Path(__file__).resolve().parents[1] / "models" / "policies"
    for name in [f"{p}_flat_s{s}" for p in ("lsa", "lua") for s in range(3)]:
        for suffix in (".npz", ".log.csv"):
            shutil.copyfile(policies / f"{name}{suffix}", tmp_path / f"{name}{suffix}")
    summary = {(p, "flat", 1.0): {"runs": {0: {}, 1: {}, 2: {}}} for p in ("lsa", "lua")}
    comparison = LearningComparison("lsa", "lua", "flat")
    assert learning_judged(comparison, summary, tmp_path) is None  # LUA's log is its shaped reward: no D yet
    lua = trained_config(tmp_path / "lua_flat_s0.npz", load_parameters(tmp_path / "lua_flat_s0.npz")["config"])
    samples = planned_samples(lua.walk.seconds, lua.walk.generator.period)
    walked = [(t, e) for t in lua.terrain_seeds for e in range(lua.evals)]
    for run in range(3):
        lines = ["generation,candidate,terrain_seed,eval,termination,distance"]
        for g in range(1, 9):  # 8 generations of 24: the 192 candidates of an LSA run
            lines += [f"{g},{k},{t},{e},time_limit,{0.01 * g * (run + 1)}" for k in range(24) for t, e in walked]
        (tmp_path / f"lua_flat_s{run}{EPISODES_SUFFIX}").write_text("\n".join(lines) + "\n")
    judged = learning_judged(comparison, summary, tmp_path)
    assert judged is not None
    lsa_final = [float(_log(tmp_path / f"lsa_flat_s{s}.log.csv")[-1]["best_so_far"]) for s in range(3)]
    lua_at_192 = [0.08 * (s + 1) / samples for s in range(3)]  # Eq. 2.26: the sum of d over S x E
    geometric = math.exp(sum(math.log(a) - math.log(b) for a, b in zip(lsa_final, lua_at_192)) / 3)
    assert judged.ratio.ratio == pytest.approx(geometric, rel=1e-9)
    # The section's table holds the comparison (the other cells lack their logs here).
    table = training_speed_markdown(summary, tmp_path)
    assert f"| lsa | {judged.ratio.ratio:.3g} [" in table and "(192) |" in table
    # A LUA run without its episodes is left out and the table says so; with one run left, no test.
    (tmp_path / f"lua_flat_s2{EPISODES_SUFFIX}").unlink()
    fewer = learning_judged(comparison, summary, tmp_path)
    assert fewer is not None and (fewer.ratio.n_a, fewer.ratio.n_b) == (3, 2)
    assert "(192, 2 of 3 LUA runs) |" in training_speed_markdown(summary, tmp_path)
    (tmp_path / f"lua_flat_s1{EPISODES_SUFFIX}").unlink()
    assert learning_judged(comparison, summary, tmp_path) is None


def test_the_side_a_learning_claim_has_behind_is_read_at_no_less_experience():
    from hexdrake.report.conclusions import best_at, best_from

    lsa = [{"evaluations": 16.0 * g, "best_so_far": float(g)} for g in range(1, 13)]  # 16 candidates a generation
    assert best_at(lsa, 120) == 7.0  # 112 candidates: the last generation within 120
    assert best_from(lsa, 120) == 8.0  # 128: the first that has seen 120
    assert best_from(lsa, 192) == 12.0 and math.isnan(best_from(lsa, 193))  # past the run's end
