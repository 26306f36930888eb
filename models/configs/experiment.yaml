# Budgets of the Chapter-3 campaign (python -m hexdrake.experiment --budget small|full).
# Population per policy: CMA-ES's default 4 + floor(3 ln n) for n parameters (sa_lh 9, sa_gp and
# sa_th 26, lsa 61, lua 936), so LUA searches with the population its size asks for and gets twice
# the structured policies' generations: 1152 training episodes per terrain against 240-384.
# Training terrain seeds stay below the held-out seeds (1000 and up) the evaluation uses.
# Five CMA-ES search seeds per cell: the training run is the unit of replication. Each run re-scores
# its 5 best candidates on 4 validation terrains (seeds 2-5, neither trained on nor held out) and ships
# the best re-score, so the shipped policy is not merely the luckiest of its noisy training scores.
full:
  seconds: 6.0
  terrain_seeds: [0, 1]
  evals: 1
  search_seeds: [0, 1, 2, 3, 4]
  selection: {candidates: 5, terrain_seeds: [2, 3, 4, 5], evals: 1}
  # SA+GP and LSA trained again with the stance feet read from the measured joints (a sensitivity run of
  # the claims that rest on registration: docs/fidelity.md), after every other training.
  sensitivity: {policies: [sa_gp, lsa], terrains: [flat, rocks], feedback: joint_fk_stance}
  sa_gp: {generations: 12, population: 13}
  sa_th: {generations: 12, population: 13}
  sa_lh: {generations: 12, population: 10}
  lsa: {generations: 12, population: 16}
  lua: {generations: 24, population: 24}
  lua_reward: {lateral: 0.5, heading: 0.1, tilt: 0.1, power: 0.0, fall: 0.002}  # as models/configs/train_lua.yaml
  evaluation: {seeds: 20, evals: 1, seconds: 10.0, speed_sweep: [0.2, 0.4, 0.6, 0.8, 1.0, 1.2]}
  # The PPO comparison (--part ppo): LUA's and LSA's networks trained by PPO on flat and rocks at every search seed,
  # each run with the simulated seconds of CMA-ES's LUA training on the terrain (6912 s; hexdrake.experiment.ppo_runs).
  ppo: {policies: [ppo_lua, ppo_lsa], terrains: [flat, rocks], n_steps: 1024, eval_every: 5}
# Minutes, not hours: for trying the pipeline and for the tests.
small:
  seconds: 2.0
  terrain_seeds: [0]
  evals: 1
  search_seeds: [0]
  selection: {candidates: 2, terrain_seeds: [2], evals: 1}
  sa_gp: {generations: 2, population: 4}
  sa_th: {generations: 2, population: 4}
  sa_lh: {generations: 2, population: 4}
  lsa: {generations: 2, population: 4}
  lua: {generations: 2, population: 4}
  lua_reward: {lateral: 0.5, heading: 0.1, tilt: 0.1, power: 0.0, fall: 0.002}
  evaluation: {seeds: 2, evals: 1, seconds: 3.0, speed_sweep: [0.5, 1.0]}
  ppo: {policies: [ppo_lua, ppo_lsa], terrains: [flat], simulated_seconds: 5.12, n_steps: 64, eval_every: 1}
