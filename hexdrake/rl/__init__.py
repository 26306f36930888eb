"""Reinforcement-learning interfaces: Gymnasium environments over the walking diagram.

`hexdrake.rl.actions` holds the action spaces (an agent's action fed to the diagram in
place of the policy networks), `hexdrake.rl.environment` the `gymnasium.Env`, and
`hexdrake.rl.registration` registers them under the ids of `ENVIRONMENT_IDS`. Gymnasium
is the optional extra `rl`; nothing else in hexdrake imports this package.
"""
