"""The names that every layer and every command line shares, in a module that imports nothing.

The command lines build their parsers (and answer `--help`) from these without importing Drake, numba, trimesh
or nevergrad; the modules that give each name its meaning import it from here.
"""

from __future__ import annotations

#: The terrain presets of Table 2.12 (hexdrake.world.terrain).
PRESET_NAMES: tuple[str, ...] = ("flat", "bumps", "big_bumps", "rocks", "stairs")
#: The mixed terrain: segments of the presets in a row (hexdrake.world.course).
COURSE = "course"
#: Every terrain a walk can be on: the presets and the course.
TERRAIN_NAMES: tuple[str, ...] = (*PRESET_NAMES, COURSE)
#: The walk command's name for a switched walk: one policy's trained files, switched by a terrain estimate.
SWITCH = "switch"
#: The movement generator's feedback modes (hexdrake.control.movement).
FEEDBACK: tuple[str, ...] = ("registration", "joint_fk", "joint_fk_stance")
#: Where a trainer's episodes run (hexdrake.simulation.runners).
BACKENDS: tuple[str, ...] = ("local", "ray")
#: The physics engines (hexdrake.physics.config).
ENGINES: tuple[str, ...] = ("drake", "bullet", "mujoco")
#: How the robot stands at t = 0 (hexdrake.simulation.diagram.WalkConfig.start).
STARTS: tuple[str, ...] = ("level", "on_terrain")
