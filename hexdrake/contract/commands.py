"""The commands of Table 2.1: what the `command` input port's [dx, dy, turn] means for each named command.

The movement generator reads the vector (hexdrake.control.movement: dx, dy in the
torso frame B, turn about its z axis, each in [-1, 1] and scaled by the
generator's step lengths); walks, teleoperation and the command line name them.
"""

from __future__ import annotations

#: Table 2.1 control inputs: [dx, dy, turn].
COMMANDS: dict[str, tuple[float, float, float]] = {
    "nothing": (0.0, 0.0, 0.0),
    "forward": (1.0, 0.0, 0.0),
    "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0),
    "turn_left": (0.0, 0.0, 1.0),
    "turn_right": (0.0, 0.0, -1.0),
}
