"""PPO on the Gymnasium environments: a short run trains, checkpoints, resumes, and exports a parameter file whose
numpy forward pass in the walking diagram acts as Stable-Baselines3's deterministic policy."""

import dataclasses
import json
import re

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")
pytestmark = pytest.mark.slow  # each test trains PPO for a few hundred steps: not the quick loop

from hexdrake.common.config import ConfigError  # noqa: E402
from hexdrake.common.files import load_parameters  # noqa: E402
from hexdrake.control.networks import GP_OBSERVATION, LH_OBSERVATION, TH_OBSERVATION, forward, network_sizes  # noqa: E402
from hexdrake.rl.actions import LSA_ACTION  # noqa: E402
from hexdrake.rl.ppo import LOG_COLUMNS, make_environment, make_model, make_vector_environment, train_ppo  # noqa: E402
from hexdrake.rl.ppo_config import PPOConfig  # noqa: E402


def small(action: str, terrain: str = "flat", **changes) -> PPOConfig:
    base = PPOConfig()
    walk = dataclasses.replace(base.walk, policy=action, terrain=terrain, seconds=1.0)
    fields = {"walk": walk, "timesteps": 256, "n_steps": 64, "batch_size": 32, "n_epochs": 2, "workers": 1}
    return dataclasses.replace(base, **(fields | changes))


def read_log(path):
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == list(LOG_COLUMNS)
    return [dict(zip(LOG_COLUMNS, map(float, line.split(",")), strict=True)) for line in lines[1:]]


def network_actions(config: PPOConfig, theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """The action in [-1, 1] the diagram's networks take with parameter file `theta` on the env's observation:
    hexdrake's numpy forward pass (Eq. 2.22-2.24) and the networks' output clips, mapped back to action units."""
    net = config.walk.network
    if config.policy == "lua":
        out = forward(theta, network_sizes("lua", net), obs)
        return np.clip(out, -net.lua_range, net.lua_range) / net.lua_range
    sizes = {kind: network_sizes(kind, net) for kind in ("gp", "th", "lh")}
    counts = [sum(r * c for r, c in ((s[k + 1], s[k] + 1) for k in range(len(s) - 1))) for s in sizes.values()]
    gp_theta, th_theta, lh_theta = np.split(theta, np.cumsum(counts)[:-1])
    n_gp, n_th = 6 * GP_OBSERVATION.size, TH_OBSERVATION.size
    gait = forward(gp_theta, sizes["gp"], obs[:n_gp].reshape(6, -1))[:, 0]
    torso = np.clip(forward(th_theta, sizes["th"], obs[n_gp : n_gp + n_th]), -net.th_range, net.th_range) / net.th_range
    lo, hi = net.lh_range
    lift = forward(lh_theta, sizes["lh"], obs[n_gp + n_th :].reshape(6, LH_OBSERVATION.size))[:, 0]
    lift = 2.0 * (np.clip(lift, lo, hi) - lo) / (hi - lo) - 1.0
    a = np.concatenate([np.clip(gait, -1.0, 1.0), torso, lift])
    assert a.size == LSA_ACTION.size
    return a


@pytest.mark.parametrize("action,terrain", [("lsa", "bumps"), ("lua", "flat")])
def test_a_short_run_trains_and_its_export_acts_as_the_librarys_deterministic_policy(tmp_path, action, terrain):
    config = small(action, terrain)
    env = make_vector_environment(config)
    initial = make_model(config, env).policy.state_dict()
    env.close()
    run = train_ppo(config, tmp_path / "run")
    rows = read_log(run.log_path)
    assert [r["timesteps"] for r in rows] == [128.0, 256.0]
    assert all(np.isfinite(r["eval_D"]) for r in rows) and rows[-1]["episodes"] >= 1
    stored = load_parameters(run.policy_path, policy=f"ppo_{action}")
    assert stored["reward"] == pytest.approx(rows[-1]["eval_D"], rel=1e-8)  # the log keeps 9 digits

    # The trained model, rebuilt from the checkpoint, against the exported file on observations of a walk.
    import torch

    env = make_vector_environment(config)
    model = make_model(config, env)
    model.policy.load_state_dict(torch.load(run.checkpoint_path, weights_only=True)["policy"])
    trained = model.policy.state_dict()
    assert any(not torch.equal(trained[k], initial[k]) for k in initial), "the update changed nothing"
    walk_env = make_environment(config, 0)
    obs, _ = walk_env.reset(seed=3)
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(40):
        expected, _ = model.predict(obs, deterministic=True)
        exported = network_actions(config, stored["theta"], obs.astype(float))
        worst = max(worst, float(np.max(np.abs(exported - expected))))
        obs, *_ = walk_env.step(rng.uniform(-1, 1, walk_env.action_space.shape).astype(np.float32))
    env.close()
    assert worst < 1e-5, worst


def test_the_export_walks_in_the_diagram_as_the_run_evaluated_it(tmp_path, capsys):
    from hexdrake.commands.walk import main as walk

    config = small("lsa", "flat", timesteps=128)
    run = train_ppo(config, tmp_path / "run")
    evaluated = load_parameters(run.policy_path)["reward"]
    assert (
        walk(["--policy", "ppo_lsa", "--terrain", "flat", "--seconds", "1", "--params", str(run.policy_path), "--json"])
        == 0
    )
    walked = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # The file's network (simultaneous GP decisions) is the walk's: the same D as the run's own evaluation.
    assert walked["D"] == pytest.approx(evaluated, rel=1e-9, abs=1e-12)


def test_an_export_is_a_grid_policy_evaluated_in_the_networks_it_was_trained_in(tmp_path, capsys):
    import shutil

    from hexdrake.commands.walk import main as walk
    from hexdrake.common.seeds import evaluation_noise_seed
    from hexdrake.experiment.grid import EvaluationConfig, load_grid_parameters, run_grid
    from hexdrake.learning.shipping import policy_file_name

    run = train_ppo(small("lsa", "bumps", timesteps=128), tmp_path / "run")
    shipped = tmp_path / "policies"
    shipped.mkdir()
    shutil.copy(run.policy_path, shipped / policy_file_name("ppo_lsa", "bumps"))
    grid = EvaluationConfig(
        policies=["ppo_lsa"],
        terrains=["bumps"],
        seeds=1,
        evals=1,
        seconds=1.0,
        params_dir=str(shipped),
        workers=1,
        speed_sweep=[],
    )
    parameters = load_grid_parameters(grid)
    assert parameters["ppo_lsa", "bumps", 0].network.gp_decisions == "simultaneous"
    (row,) = run_grid(grid, parameters, progress=False)
    assert (
        walk(
            [
                "--policy",
                "ppo_lsa",
                "--terrain",
                "bumps",
                "--seed",
                "1000",
                "--seconds",
                "1",
                "--noise-seed",
                str(evaluation_noise_seed(1000, 0)),
                "--params",
                str(shipped / policy_file_name("ppo_lsa", "bumps")),
                "--json",
            ]
        )
        == 0
    )
    walked = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["D"] == pytest.approx(walked["D"], rel=1e-12) and row["policy"] == "ppo_lsa"
    with pytest.raises(ValueError, match="'ppo_lsa' is trained by PPO"):
        from hexdrake.learning.config import TrainConfig

        TrainConfig(walk=dataclasses.replace(TrainConfig().walk, policy="ppo_lsa"))


def test_a_run_resumes_from_its_last_update_and_refuses_a_second_start(tmp_path):
    config = small("lsa", "flat", timesteps=128)
    run = train_ppo(config, tmp_path / "run")
    first = read_log(run.log_path)
    with pytest.raises(ConfigError, match="already holds a PPO run; add --resume"):
        train_ppo(config, tmp_path / "run")
    train_ppo(dataclasses.replace(config, timesteps=256), tmp_path / "run", resume=True)
    rows = read_log(run.log_path)
    assert [r["timesteps"] for r in rows] == [128.0, 256.0]
    assert rows[0] == first[0]  # the checkpoint's log, kept as it was
    assert "timesteps: 256" in run.config_path.read_text()  # the extended budget is the run's now
    with pytest.raises(ConfigError, match="has done 256 steps; 128 would train nothing"):
        train_ppo(config, tmp_path / "run", resume=True)


def test_a_resume_refuses_a_checkpoint_that_is_not_this_runs(tmp_path):
    import os

    import torch

    config = small("lsa", "flat", timesteps=64)
    run = train_ppo(config, tmp_path / "run")
    good = run.checkpoint_path.read_bytes()
    state = torch.load(run.checkpoint_path, weights_only=True)
    negative = dict(state, num_timesteps=-5)

    def write_state(value):
        run.checkpoint_path.unlink()
        torch.save(value, run.checkpoint_path)

    cases = [
        (lambda: run.checkpoint_path.write_bytes(os.urandom(300)), "not a checkpoint of this run"),
        (lambda: run.checkpoint_path.write_bytes(b""), "not a checkpoint of this run"),
        (lambda: write_state(negative), "num_timesteps is -5; expected a whole number >= 0"),
        (lambda: write_state(dict(state, rows="none")), "rows is not a table"),
        (lambda: write_state([1, 2]), "it lacks the fields"),
        (lambda: (run.checkpoint_path.unlink(), os.mkfifo(run.checkpoint_path)), "not a regular file"),
    ]
    for make, message in cases:
        make()
        with pytest.raises(ConfigError, match=re.escape(message)):
            train_ppo(dataclasses.replace(config, timesteps=128), tmp_path / "run", resume=True)
        run.checkpoint_path.unlink()
        run.checkpoint_path.write_bytes(good)


@pytest.mark.slow
def test_the_numbers_do_not_depend_on_the_worker_count(tmp_path):
    thetas, logs = [], []
    for workers in (1, 2):
        run = train_ppo(small("lsa", "bumps", workers=workers), tmp_path / f"w{workers}")
        thetas.append(load_parameters(run.policy_path)["theta"])
        logs.append([{k: v for k, v in row.items() if k != "wall_seconds"} for row in read_log(run.log_path)])
    np.testing.assert_array_equal(thetas[0], thetas[1])
    assert logs[0] == logs[1]  # the training reward too, summed from the environments' own increments


def test_bad_settings_are_refused_with_the_accepted_values():
    with pytest.raises(ValueError, match=r"walk.policy: PPO trains one of \['lua', 'lsa'\], not 'sa_gp'"):
        dataclasses.replace(PPOConfig(), walk=dataclasses.replace(PPOConfig().walk, policy="sa_gp"))
    with pytest.raises(ValueError, match="gp_decisions: .* must be 'simultaneous'"):
        from hexdrake.control.networks import NetworkConfig

        dataclasses.replace(PPOConfig(), walk=dataclasses.replace(PPOConfig().walk, network=NetworkConfig()))
    with pytest.raises(ValueError, match="batch_size: 4096 is more than an update's"):
        dataclasses.replace(PPOConfig(), batch_size=4096)
