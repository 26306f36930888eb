# The 4 ms single-mesh physics: a 4 ms step and SAP's lagged contact approximation everywhere, the terrain as one
# closed triangle mesh, 2 cm resolution hints -- the physics the golden numbers of
# tests/data/golden_walks_and_training.json were recorded with.
physics: {engine: drake, time_step: 0.004, terrain_time_steps: {}, terrain_contact_approximations: {},
          terrain_collision: mesh}
robot: {resolution_hint: 0.02, foot_resolution_hint: 0.02}
