"""Reinforcement learning: Gymnasium environments over the walking diagram and PPO on them.

  actions       what an agent's action is (LUA's 18 joint targets, or the GP/TH/LH outputs) fed to the diagram
                in place of the policy networks;
  environment   `HexapodEnv`, the `gymnasium.Env`;
  registration  registers the environments under the ids of `ENVIRONMENT_IDS`;
  ppo_config    a PPO run's settings (`PPOConfig`);
  actor         hexdrake's policy networks in torch, so a trained actor is a parameter vector;
  agent_policy  Stable-Baselines3's actor-critic with that actor;
  ppo           PPO runs: a resumable run directory and the `.npz` export.

Gymnasium is the optional extra `rl`, torch and Stable-Baselines3 the extra `ppo`; the campaign's PPO part
(hexdrake.experiment.ppo_runs) imports `ppo_config` and calls `ppo` where it is installed.
"""
