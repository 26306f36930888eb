"""The campaign's PPO trainings: the same networks as LUA and LSA, trained by PPO (hexdrake.rl) instead of CMA-ES.

Each job trains `ppo_lua` or `ppo_lsa` on one terrain at one seed in DIR/train/<name>/ (hexdrake.rl.ppo's run
directory: resumable after every update) and ships <name>.npz (the actor as a parameter file) with
<name>.ppo_log.csv (one row per update). The experience budget is simulated seconds; by default each run gets
the simulated seconds of CMA-ES's LUA training on that terrain, the campaign's largest, so every curve of the
comparison spans every other. The environments' reward is the CMA-ES cell's (LUA's shaping for ppo_lua, D for
ppo_lsa), their terrains the cell's training terrains (flat: one terrain, the two environments told apart by
their observation noise, as CMA-ES's flat episodes are).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

from hexdrake.common.config import load_dataclass, parse_yaml
from hexdrake.common.files import atomic_write_bytes, load_parameters
from hexdrake.common.limits import check_int, check_number
from hexdrake.control.policies import PPO_POLICY_NAMES
from hexdrake.learning.config import TrainConfig, as_stored
from hexdrake.learning.shipping import policy_file_name
from hexdrake.rl.ppo_config import PPOConfig
from hexdrake.simulation.diagram import as_walked
from hexdrake.world.terrain import PRESET_NAMES

#: The extension of a shipped PPO run's log (its columns are hexdrake.rl.ppo.LOG_COLUMNS, not CMA-ES's).
PPO_LOG_SUFFIX = ".ppo_log.csv"


@dataclass
class PPOBudget:
    """policies (of ppo_lua, ppo_lsa) on terrains, at every search seed of the budget; none by default.

    simulated_seconds: each run's experience (None: CMA-ES's LUA training on that terrain); n_steps: steps per
    environment per update; eval_every: updates between evaluations of the actor's mean action.
    """

    policies: list[str] = field(default_factory=list)
    terrains: list[str] = field(default_factory=list)
    simulated_seconds: float | None = None
    n_steps: int = 1024
    eval_every: int = 5

    def __post_init__(self) -> None:
        for policy in self.policies:
            if policy not in PPO_POLICY_NAMES:
                raise ValueError(f"ppo.policies: {policy!r} is not one of {list(PPO_POLICY_NAMES)}")
        for terrain in self.terrains:
            if terrain not in PRESET_NAMES:
                raise ValueError(f"ppo.terrains: unknown terrain {terrain!r}; accepted values are {list(PRESET_NAMES)}")
        if self.simulated_seconds is not None:
            check_number("ppo.simulated_seconds", self.simulated_seconds, 0.0, 1e7, low_open=True)
        check_int("ppo.n_steps", self.n_steps, 2, 1_000_000)
        check_int("ppo.eval_every", self.eval_every, 1, 1_000_000)


@dataclass(frozen=True)
class PPOJob:
    policy: str  # ppo_lua or ppo_lsa
    terrain: str
    seed: int

    @property
    def name(self) -> str:
        return policy_file_name(self.policy, self.terrain, 1.0, self.seed)[: -len(".npz")]

    @property
    def action(self) -> str:
        return self.policy.removeprefix("ppo_")


def ppo_plan(budget: PPOBudget, search_seeds: list[int]) -> list[PPOJob]:
    """Every seed's runs before the next seed's, as the CMA-ES plan."""
    return [PPOJob(p, t, s) for s in search_seeds for t in budget.terrains for p in budget.policies]


def training_seconds(config: TrainConfig) -> float:
    """The simulated seconds of experience a CMA-ES training asks for: G x J candidates x their episodes."""
    episodes = len(config.terrain_seeds) * config.evals
    return config.generations * config.population * episodes * config.walk.seconds


def ppo_config(
    job: PPOJob, cma_es: TrainConfig, budget: PPOBudget, workers: int, seconds: float | None = None
) -> PPOConfig:
    """The PPOConfig of `job`, from the CMA-ES training config of the same cell (`cma_es`: terrains, episode
    length, reward, robot, generator) and `seconds` of experience (default: the budget's)."""
    walk = dataclasses.replace(
        cma_es.walk,
        policy=job.action,
        network=dataclasses.replace(cma_es.walk.network, gp_decisions="simultaneous")
        if job.action == "lsa"
        else cma_es.walk.network,
    )
    experience = seconds if seconds is not None else budget.simulated_seconds
    if experience is None:
        raise ValueError("ppo.simulated_seconds: no experience budget given")
    n_envs = 2
    steps = max(budget.n_steps * n_envs, round(experience / walk.generator.period))
    return PPOConfig(
        seed=job.seed,
        terrain_seeds=list(cma_es.terrain_seeds),
        timesteps=steps,
        n_envs=n_envs,
        workers=min(workers, n_envs),
        n_steps=budget.n_steps,
        eval_every=budget.eval_every,
        reward=cma_es.reward,
        walk=walk,
    )


def finished_ppo(run_dir: Path, config: PPOConfig) -> bool:
    log = run_dir / "log.csv"
    rows = len(log.read_text().strip().splitlines()) - 1 if log.is_file() else 0
    return (run_dir / "policy.npz").is_file() and rows >= config.updates


def run_ppo_training(job: PPOJob, config: PPOConfig, out: Path) -> float:
    """Trains (or resumes, or skips) one PPO job in out/train/<name>; returns the wall seconds spent."""
    from hexdrake.rl.ppo import train_ppo

    run_dir = out / "train" / job.name
    if finished_ppo(run_dir, config):
        return 0.0
    t0 = time.perf_counter()
    train_ppo(config, run_dir, resume=(run_dir / "checkpoint.pt").is_file() or (run_dir / "config.yaml").is_file())
    return time.perf_counter() - t0


def publish_ppo(job: PPOJob, out: Path, destinations: list[Path]) -> None:
    run_dir = out / "train" / job.name
    for destination in destinations:
        destination.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(destination / f"{job.name}.npz", (run_dir / "policy.npz").read_bytes())
        atomic_write_bytes(destination / f"{job.name}{PPO_LOG_SUFFIX}", (run_dir / "log.csv").read_bytes())


def shipped_ppo_config(path: Path) -> PPOConfig:
    """The PPOConfig a shipped PPO policy file was trained with (its `trainer_config`; one that records no
    `walk.start` trained from UNRECORDED_START)."""
    trainer_config = load_parameters(path)["trainer_config"]
    if not trainer_config:
        raise ValueError(f"{path}: not a PPO policy file (it records no trainer_config)")
    stored = as_stored(parse_yaml(trainer_config) | {"workers": 1})
    return load_dataclass(PPOConfig, stored, str(path))


def shipped_ppo(job: PPOJob, config: PPOConfig, ship: Path | None) -> bool:
    """Whether `ship` already holds this PPO job's finished policy, trained with this very config (all but the worker
    count, its walk as walked: `as_walked`) for all its updates."""
    if ship is None:
        return False
    npz, log = ship / f"{job.name}.npz", ship / f"{job.name}{PPO_LOG_SUFFIX}"
    if not (npz.is_file() and log.is_file()):
        return False
    try:
        stored = dataclasses.replace(shipped_ppo_config(npz), workers=config.workers)
    except ValueError:
        return False
    seeds = config.terrain_seeds
    stored = dataclasses.replace(stored, walk=as_walked(stored.walk, seeds))
    rows = len(log.read_text().strip().splitlines()) - 1
    return stored == dataclasses.replace(config, walk=as_walked(config.walk, seeds)) and rows >= config.updates
