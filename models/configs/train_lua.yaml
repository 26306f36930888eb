# LUA, the end-to-end network (936 parameters), trained on a shaped reward with a budget for its size.
#   python -m hexdrake.train --config models/configs/train_lua.yaml
# The evaluation (held-out D, S_d, P_d) is unshaped; only the training reward has penalties
# (hexdrake/scoring/reward.py). Population: CMA-ES's default 4 + 3 ln(936) ~ 24.
search_seed: 0
terrain_seeds: [0, 1]
generations: 60
population: 24
sigma: 0.5
reward:
  lateral: 0.5     # per m of sideways drift, per planned step (D is m per step)
  heading: 0.1     # per rad of yaw change
  tilt: 0.1        # per rad of the largest roll/pitch
  power: 0.0
  fall: 0.002      # per fallen episode: about 1.5 x the D of SA's walk
walk:
  policy: lua
  terrain: flat
  seconds: 6.0
