"""A PPO training run's settings (`PPOConfig`): the environment, the experience budget, PPO's hyperparameters.

PPO's hyperparameters are Stable-Baselines3's defaults for `PPO`, which are the settings of the PPO paper's
continuous-control (MuJoCo) benchmark (Schulman et al. 2017, Table 3: horizon 2048, Adam step 3e-4, 10
epochs, minibatch 64, discount 0.99, GAE 0.95, clipping 0.2), with the horizon split over the two
environments (2 x 1024 steps per update). Two choices are hexdrake's own, so the comparison with CMA-ES is
of optimizers, not of policies:

  - the actor is the policy's own networks (hexdrake.rl.actor; single-layer perceptrons by default, as the
    thesis trains), not Stable-Baselines3's 64-64 tanh MLP; the critic is that MLP (`critic_hidden`);
  - no observation normalisation: the networks' observations are normalised by design (Tables 2.5-2.11),
    so the trained actor is a parameter vector the diagram's networks run unchanged.

The reward is the environment's (hexdrake.rl.environment): the increment of the CMA-ES reward D per step,
times `reward_scale` (a 6 s walk of 0.2 m has D ~ 1e-3; 1000 brings returns to O(1) for the critic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hexdrake.common.limits import MAX_WORKERS, check_int, check_number, check_seed, check_seeds
from hexdrake.common.seeds import TRAINING
from hexdrake.control.networks import NetworkConfig
from hexdrake.scoring.reward import RewardConfig
from hexdrake.simulation.diagram import WalkConfig

#: Policies PPO trains: the action spaces of hexdrake.rl.actions.
PPO_POLICIES: tuple[str, ...] = ("lua", "lsa")
#: At most this many environment steps in one run (1e8 steps of 20 ms: 23 simulated days).
MAX_TIMESTEPS = 100_000_000


def _default_walk() -> WalkConfig:
    # The agent decides every leg's phase from one observation: the GP network's "simultaneous" decisions.
    return WalkConfig(policy="lsa", terrain="flat", seconds=6.0, network=NetworkConfig(gp_decisions="simultaneous"))


@dataclass
class PPOConfig:
    """seed: PPO's seed (torch, numpy, the environments' observation noise).
    terrain_seeds: environment k walks terrain_seeds[k % len] (each reset on its own terrain).
    timesteps: environment steps to train for (all environments together; a step is one 20 ms period).
    n_envs: environments stepped together; workers: processes they step in (1: in this process) -- the
      numbers do not depend on `workers`.
    n_steps, batch_size, n_epochs, learning_rate, gamma, gae_lambda, clip_range, ent_coef, vf_coef,
      max_grad_norm, log_std_init: Stable-Baselines3's PPO arguments of the same names.
    critic_hidden: the value network's hidden widths (tanh).
    reward_scale, reward: the environment's reward factor and shaping (hexdrake.scoring.reward).
    eval_every: every this many updates, the actor's mean action walks the training terrains in the walking
      diagram (noise seed 0) and the log records its D.
    walk: the environment's walk: policy ("lua" or "lsa"), terrain, episode seconds, robot, generator,
      network, physics.
    """

    seed: int = 0
    terrain_seeds: list[int] = field(default_factory=lambda: list(TRAINING))
    timesteps: int = 20480
    n_envs: int = 2
    workers: int = 2
    n_steps: int = 1024
    batch_size: int = 64
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    log_std_init: float = 0.0
    critic_hidden: list[int] = field(default_factory=lambda: [64, 64])
    reward_scale: float = 1000.0
    reward: RewardConfig = field(default_factory=RewardConfig)
    eval_every: int = 1
    walk: WalkConfig = field(default_factory=_default_walk)

    def __post_init__(self) -> None:
        check_seed("seed", self.seed)
        check_seeds("terrain_seeds", self.terrain_seeds)
        check_int("timesteps", self.timesteps, 1, MAX_TIMESTEPS)
        check_int("n_envs", self.n_envs, 1, 64)
        check_int("workers", self.workers, 1, MAX_WORKERS)
        check_int("n_steps", self.n_steps, 2, 1_000_000)
        check_int("batch_size", self.batch_size, 2, 1_000_000)
        if isinstance(self.batch_size, int) and self.batch_size > self.n_steps * self.n_envs:
            raise ValueError(
                f"batch_size: {self.batch_size} is more than an update's n_steps x n_envs = "
                f"{self.n_steps * self.n_envs} samples"
            )
        check_int("n_epochs", self.n_epochs, 1, 1000)
        check_number("learning_rate", self.learning_rate, 0.0, 1.0, low_open=True)
        check_number("gamma", self.gamma, 0.0, 1.0, low_open=True)
        check_number("gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_number("clip_range", self.clip_range, 0.0, 10.0, low_open=True)
        check_number("ent_coef", self.ent_coef, 0.0, 10.0)
        check_number("vf_coef", self.vf_coef, 0.0, 10.0)
        check_number("max_grad_norm", self.max_grad_norm, 0.0, 1e6, low_open=True)
        check_number("log_std_init", self.log_std_init, -10.0, 5.0)
        if not isinstance(self.critic_hidden, list) or not 1 <= len(self.critic_hidden) <= 8:
            raise ValueError(f"critic_hidden: expected a list of 1 to 8 hidden widths, got {self.critic_hidden!r}")
        for k, width in enumerate(self.critic_hidden):
            check_int(f"critic_hidden[{k}]", width, 1, 4096)
        check_number("reward_scale", self.reward_scale, 0.0, 1e12, low_open=True)
        check_int("eval_every", self.eval_every, 1, 1_000_000)
        if self.walk.policy not in PPO_POLICIES:
            raise ValueError(f"walk.policy: PPO trains one of {list(PPO_POLICIES)}, not {self.walk.policy!r}")
        if self.walk.policy == "lsa" and self.walk.network.gp_decisions != "simultaneous":
            raise ValueError(
                "walk.network.gp_decisions: PPO's structured agent decides every leg's phase from one "
                "observation; it must be 'simultaneous' (the trained GP then runs the same way)"
            )

    @property
    def policy(self) -> str:
        return self.walk.policy

    @property
    def updates(self) -> int:
        """PPO updates the run makes (the last one may collect fewer than n_steps per environment)."""
        return math.ceil(self.timesteps / (self.n_steps * self.n_envs))

    @property
    def simulated_seconds(self) -> float:
        return self.timesteps * self.walk.generator.period
