# The physics of the code before issue 11 (4 ms step, the one terrain mesh, 2 cm resolution hints),
# to reproduce numbers recorded then (tests/test_same_numbers.py).
physics: {engine: drake, time_step: 0.004, terrain_time_steps: {}, terrain_collision: mesh}
robot: {resolution_hint: 0.02, foot_resolution_hint: 0.02}
