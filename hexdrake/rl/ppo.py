"""PPO (Stable-Baselines3) on hexdrake's Gymnasium environments: a resumable run directory and an .npz export.

    config.yaml     the resolved PPOConfig (written once, when the run starts)
    log.csv         one row per update: timesteps, simulated seconds, wall seconds, training episodes finished,
                    their mean CMA-ES reward (the environment's return without reward_scale), the fraction that
                    fell, and -- every eval_every updates -- the D the actor's mean action walks in the diagram
    checkpoint.pt   the policy's and the optimizer's tensors, the step count, the random generators' states and
                    the log's rows: plain tensors and numbers, read back with `torch.load(weights_only=True)`
                    (no pickled objects are ever loaded)
    policy.npz      the actor as a hexdrake parameter file (hexdrake.rl.actor.actor_theta): `theta`, `policy`
                    ("ppo_lua" or "ppo_lsa"), `config` (seed, terrains and the walk it was trained in), `reward`
                    (its last evaluated D),
                    and `trainer` = "ppo" with `trainer_config` (this YAML); `walk --params` and `evaluate`
                    run it in the walking diagram with numpy, no torch

Every file is written atomically after every update; a run killed at any moment resumes from its last update
(the episodes in flight then start again from a reset, so a resumed run is not bit-identical to an
uninterrupted one; an uninterrupted run is, for a seed, with any `workers`). Timesteps are rounded up to whole
updates (n_steps x n_envs).
"""

from __future__ import annotations

import io
import math
import signal
import time
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from hexdrake.common.config import ConfigError, dump_yaml, stored_run_config, to_plain
from hexdrake.common.files import atomic_savez, atomic_write_bytes, atomic_write_csv, atomic_write_text, read_bounded
from hexdrake.common.locks import DirectoryLock
from hexdrake.contract.signals import EPISODE_SUMS
from hexdrake.rl.actor import actor_theta
from hexdrake.rl.agent_policy import HexdrakeActorCritic
from hexdrake.rl.environment import HexapodEnv
from hexdrake.rl.ppo_config import PPOConfig
from hexdrake.scoring.evaluator import planned_samples
from hexdrake.simulation.tasks import EpisodeCache, Task

LOG_COLUMNS: tuple[str, ...] = (
    "update",
    "timesteps",
    "simulated_seconds",
    "wall_seconds",
    "episodes",
    "train_reward",
    "fell_fraction",
    "eval_D",
)


def make_environment(config: PPOConfig, rank: int) -> HexapodEnv:
    """Environment `rank` of a run: the walk on terrain seed terrain_seeds[rank % len]."""
    seeds = config.terrain_seeds
    return HexapodEnv(
        action=config.policy,
        terrain=config.walk.terrain,
        terrain_seed=seeds[rank % len(seeds)],
        seconds=config.walk.seconds,
        reward=config.reward,
        reward_scale=config.reward_scale,
        walk=config.walk,
    )


def _worker_environment(config: PPOConfig, rank: int) -> HexapodEnv:
    # Ctrl-C is the parent's to handle (it closes the workers); a worker that also took it would print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return make_environment(config, rank)


def make_vector_environment(config: PPOConfig) -> VecEnv:
    """The run's n_envs environments, stepped in this process (workers 1) or in one process each."""
    if config.workers == 1 or config.n_envs == 1:
        return DummyVecEnv([partial(make_environment, config, rank) for rank in range(config.n_envs)])
    return SubprocVecEnv(
        [partial(_worker_environment, config, rank) for rank in range(config.n_envs)], start_method="forkserver"
    )


def make_model(config: PPOConfig, env: VecEnv) -> PPO:
    torch.set_num_threads(1)  # one thread: the same numbers on every machine, and the cores left to the physics
    return PPO(
        HexdrakeActorCritic,
        env,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        clip_range=config.clip_range,
        ent_coef=config.ent_coef,
        vf_coef=config.vf_coef,
        max_grad_norm=config.max_grad_norm,
        seed=config.seed,
        device="cpu",
        policy_kwargs={
            "kind": config.policy,
            "network": config.walk.network,
            "critic_hidden": config.critic_hidden,
            "log_std_init": config.log_std_init,
        },
        verbose=0,
    )


def actor_parameters(model: PPO) -> np.ndarray:
    policy = model.policy
    assert isinstance(policy, HexdrakeActorCritic)
    return actor_theta(policy.actor)


def evaluate_theta(config: PPOConfig, theta: np.ndarray, cache: EpisodeCache | None = None) -> float:
    """D of the actor's mean action on the training terrains (noise seed 0), walked in the walking diagram."""
    cache = cache or EpisodeCache(config.walk)
    samples = planned_samples(config.walk.seconds, config.walk.generator.period)
    values = []
    for seed in config.terrain_seeds:
        result = cache.run(Task(theta, seed, 0))
        values.append(float(result.sums[EPISODE_SUMS.index("d")]) / samples if result.ok else 0.0)
    return float(np.mean(values))


# ----------------------------------------------------------------- the run directory
@dataclass
class PPORun:
    path: Path

    @property
    def config_path(self) -> Path:
        return self.path / "config.yaml"

    @property
    def checkpoint_path(self) -> Path:
        return self.path / "checkpoint.pt"

    @property
    def policy_path(self) -> Path:
        return self.path / "policy.npz"

    @property
    def log_path(self) -> Path:
        return self.path / "log.csv"


def stored_ppo_config(path: Path, workers: int | None = None) -> PPOConfig:
    """The PPOConfig of run directory `path` (with `workers` instead of its own if given)."""
    return stored_run_config(PPOConfig, path, workers)


def _rng_state() -> dict[str, Any]:
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002 (SB3 shuffles with numpy's global generator)
    return {
        "torch": torch.get_rng_state(),
        "numpy_keys": torch.from_numpy(np.asarray(keys, dtype=np.int64)),
        "numpy_pos": int(pos),
        "numpy_has_gauss": int(has_gauss),
        "numpy_cached": float(cached),
        "numpy_name": str(name),
    }


def _set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    keys = state["numpy_keys"].numpy().astype(np.uint32)
    mt19937_state = (state["numpy_name"], keys, state["numpy_pos"], state["numpy_has_gauss"], state["numpy_cached"])
    np.random.set_state(mt19937_state)  # noqa: NPY002


def save_checkpoint(run: PPORun, model: PPO, rows: list[dict[str, float]], wall_seconds: float) -> None:
    policy = model.policy
    state = {
        "policy": policy.state_dict(),
        "optimizer": policy.optimizer.state_dict(),
        "num_timesteps": int(model.num_timesteps),
        "wall_seconds": float(wall_seconds),
        "rows": torch.tensor([[row[c] for c in LOG_COLUMNS] for row in rows], dtype=torch.float64),
        "rng": _rng_state(),
    }
    buffer = io.BytesIO()
    torch.save(state, buffer)
    atomic_write_bytes(run.checkpoint_path, buffer.getvalue())


#: The largest checkpoint.pt read (the actor, critic and Adam state of LUA's network are a few MB).
MAX_CHECKPOINT_BYTES = 64 * 2**20


def load_checkpoint(run: PPORun, model: PPO) -> tuple[list[dict[str, float]], float]:
    """Restores the model from the run's checkpoint; returns the log rows and the wall seconds so far. Anything
    but a regular file of this run's checkpoint, with a non-negative step count and a log of LOG_COLUMNS rows, is
    refused with a ConfigError naming the file (never a traceback or a hang on a FIFO)."""
    path = run.checkpoint_path
    try:
        data = read_bounded(path, "checkpoint", MAX_CHECKPOINT_BYTES)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc

    def refuse(reason: str) -> ConfigError:
        return ConfigError(f"{path}: not a checkpoint of this run ({reason})")

    try:
        state = torch.load(io.BytesIO(data), weights_only=True)
    except Exception as exc:  # torch reports a bad archive through many types (pickle, zip, EOF, runtime)
        raise refuse(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from exc
    if not isinstance(state, dict) or not {
        "policy",
        "optimizer",
        "num_timesteps",
        "wall_seconds",
        "rows",
        "rng",
    } <= set(state):
        raise refuse("it lacks the fields policy, optimizer, num_timesteps, wall_seconds, rows, rng")
    steps, wall, rows = state["num_timesteps"], state["wall_seconds"], state["rows"]
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise refuse(f"num_timesteps is {steps!r}; expected a whole number >= 0")
    if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not (math.isfinite(wall) and wall >= 0):
        raise refuse(f"wall_seconds is {wall!r}; expected a finite number >= 0")
    if not isinstance(rows, torch.Tensor) or (rows.numel() and (rows.ndim != 2 or rows.shape[1] != len(LOG_COLUMNS))):
        raise refuse(f"rows is not a table of the log's {len(LOG_COLUMNS)} columns")
    try:
        model.policy.load_state_dict(state["policy"])
        model.policy.optimizer.load_state_dict(state["optimizer"])
        _set_rng_state(state["rng"])
    except (RuntimeError, KeyError, ValueError, TypeError, AttributeError, IndexError) as exc:
        raise refuse(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from exc
    model.num_timesteps = steps
    rows_out = [dict(zip(LOG_COLUMNS, map(float, r), strict=True)) for r in rows.reshape(-1, len(LOG_COLUMNS)).tolist()]
    return rows_out, float(wall)


def exported_policy_name(config: PPOConfig) -> str:
    """The policy an export is (hexdrake.control.policies): "ppo_lua" or "ppo_lsa"."""
    return f"ppo_{config.policy}"


def export_policy(run: PPORun, config: PPOConfig, theta: np.ndarray, reward: float) -> Path:
    # `config` is what every parameter file stores: the training's seed, terrains and walk (hexdrake.learning.config
    # reads it for the robot, generator and networks the weights belong to); `trainer_config` is the whole run's.
    walk = replace(config.walk, seed=config.terrain_seeds[0])
    stored = dump_yaml({"search_seed": config.seed, "terrain_seeds": config.terrain_seeds, "walk": to_plain(walk)})
    return atomic_savez(
        run.policy_path,
        theta=np.asarray(theta, dtype=np.float64),
        policy=np.array(exported_policy_name(config)),
        config=np.array(stored),
        reward=np.array(reward),
        trainer=np.array("ppo"),
        trainer_config=np.array(dump_yaml(config)),
    )


class _UpdateLog(BaseCallback):
    """Counts finished training episodes; after every update, logs, evaluates, checkpoints and exports."""

    def __init__(
        self, run: PPORun, config: PPOConfig, rows: list[dict[str, float]], wall_before: float, progress: Any = None
    ):
        super().__init__()
        self.run, self.config, self.rows, self.progress = run, config, rows, progress
        self.wall_before = wall_before
        self.started = time.perf_counter()
        self.cache = EpisodeCache(config.walk)
        self.returns = np.zeros(config.n_envs)
        self.finished: list[tuple[float, bool]] = []
        self.logged_at = -1

    def _on_training_start(self) -> None:
        self.logged_at = self.model.num_timesteps

    def _on_step(self) -> bool:
        # The environments' own float64 increments: a one-process vector env keeps rewards in float32, a
        # multi-process one in float64, and the training reward would depend on the worker count.
        infos = self.locals["infos"]
        rewards = np.array(
            [
                float(info["reward_unscaled"]) if "reward_unscaled" in info else float(r) / self.config.reward_scale
                for info, r in zip(infos, self.locals["rewards"])
            ]
        )
        self.returns += rewards
        for k in np.flatnonzero(self.locals["dones"]):
            self.finished.append((float(self.returns[k]), bool(self.locals["infos"][k].get("fell", False))))
            self.returns[k] = 0.0
        if self.progress is not None:
            self.progress.update(self.config.n_envs)
        return True

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps > self.logged_at:
            self._log_update()

    def _on_training_end(self) -> None:
        if self.model.num_timesteps > self.logged_at:
            self._log_update()

    def _log_update(self) -> None:
        self.logged_at = self.model.num_timesteps
        update = len(self.rows) + 1
        theta = actor_parameters(self.model)
        evaluate = update % self.config.eval_every == 0 or self.model.num_timesteps >= self.config.timesteps
        eval_D = evaluate_theta(self.config, theta, self.cache) if evaluate else float("nan")
        wall = self.wall_before + time.perf_counter() - self.started
        rewards = [r for r, _ in self.finished]
        row = {
            "update": float(update),
            "timesteps": float(self.model.num_timesteps),
            "simulated_seconds": self.model.num_timesteps * self.config.walk.generator.period,
            "wall_seconds": wall,
            "episodes": float(len(self.finished)),
            "train_reward": float(np.mean(rewards)) if rewards else float("nan"),
            "fell_fraction": float(np.mean([f for _, f in self.finished])) if self.finished else float("nan"),
            "eval_D": eval_D,
        }
        self.finished = []
        self.rows.append(row)
        save_checkpoint(self.run, self.model, self.rows, wall)
        atomic_write_csv(self.run.log_path, LOG_COLUMNS, self.rows)
        last = [r["eval_D"] for r in self.rows if np.isfinite(r["eval_D"])]
        export_policy(self.run, self.config, theta, last[-1] if last else float("nan"))
        if self.progress is not None:
            self.progress.set_postfix(
                update=update, train_D=f"{row['train_reward']:.3g}", eval_D=f"{last[-1]:.3g}" if last else "-"
            )


def train_ppo(config: PPOConfig, out: str | Path, resume: bool = False, progress: Any = None) -> PPORun:
    """Trains (or, with `resume`, continues) the PPO run in `out`; returns it when `config.timesteps` are done.

    `progress` is a tqdm-like bar (update(n), set_postfix(**kw)) or None."""
    run = PPORun(Path(out))
    run.path.mkdir(parents=True, exist_ok=True)
    lock = DirectoryLock(run.path)
    with lock.held():
        if not resume:
            if run.config_path.exists() or run.checkpoint_path.exists():
                raise ConfigError(
                    f"--out: {run.path} already holds a PPO run; add --resume to continue it, or give another directory"
                )
            atomic_write_text(run.config_path, dump_yaml(config))
        env = make_vector_environment(config)
        try:
            model = make_model(config, env)
            rows: list[dict[str, float]] = []
            wall = 0.0
            if resume and run.checkpoint_path.exists():
                rows, wall = load_checkpoint(run, model)
                if config.timesteps < model.num_timesteps:
                    raise ConfigError(
                        f"--timesteps: the run in {run.path} has done {model.num_timesteps} steps; "
                        f"{config.timesteps} would train nothing (give more to extend it)"
                    )
                atomic_write_csv(run.log_path, LOG_COLUMNS, rows)  # the log as the checkpoint has it
            if resume:
                atomic_write_text(run.config_path, dump_yaml(config))  # an extended run records its new budget
            if progress is not None:
                progress.update(model.num_timesteps)
            remaining = config.timesteps - model.num_timesteps
            if remaining > 0:
                callback = _UpdateLog(run, config, rows, wall, progress)
                model.learn(total_timesteps=remaining, callback=callback, reset_num_timesteps=False)
        finally:
            env.close()
    return run
