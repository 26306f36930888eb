# The x5 tripod-like GP start (gp_initial_scale 5.0, search scale 2.0) on the 4 ms single-mesh physics: the
# settings the golden training of tests/data/golden_walks_and_training.json was recorded with.
search_scale: {gp: 2.0, th: 0.03, lh: 0.03, lua: 0.05}
walk:
  policy: lsa
  terrain: big_bumps
  seconds: 6.0
  network:
    gp_initial_scale: 5.0
  physics: {engine: drake, time_step: 0.004, terrain_time_steps: {}, terrain_collision: mesh}
  robot: {resolution_hint: 0.02, foot_resolution_hint: 0.02}
