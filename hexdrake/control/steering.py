"""Course following: the control input that keeps a long walk on a course's centre line, as an operator steers.

The movement generator walks in the measured torso's yaw frame (Table 2.1: "all control inputs are relative to
the hexapod frame"; its registration pulls the plan's yaw to the measured one), so a yaw that slip gives the torso
is never taken back: it turns the walk. Over a 6 s training episode that is a few degrees; over a minute's walk of
a course it is not. In 30 forward walks of 60 s by the LSA bank, switched on the true segment (fitting courses
200-214, training runs 0 and 1), the largest yaw of a walk had a median of 0.42 rad, 9 walks came so near a side of
the 1.8 m wide course that a middle leg's range centre (0.28 m out) was past it, and all 6 falls were among those
9 -- at the side, not on the relief. The thesis's interface has the remedy: its inputs include the turns, "in
reality the direction can be R^2 if more precise control is needed". This system adds the turn that holds the line
y = 0 along W's x (courses run along +x from the origin, hexdrake.world.course). Steered, the same 30 walks stayed
within 0.13 m of the line and 0.31 rad of +x, none fell, and they walked 4.14 m on average against 3.63 m:

    psi_goal = atan2(-y, lookahead)              the heading toward the line `lookahead` m ahead (pure pursuit)
    turn     = clamp(turn_op + dx_op * gain * wrap(psi_goal - yaw), -1, 1)

dx_op, the operator's forward share, scales the correction, so a standing robot (Table 2.1 "Nothing") does not
turn on the spot and a backward or sideways command passes unchanged. With the generator's turn rate 0.35 rad/s
and torso speed 0.08 m/s (at speed 1) and the defaults below, the heading settles in about 1 s and the lateral
offset in about lookahead / speed = 6 s: the lateral loop is the slow one, so the two do not fight.

  input  operator_command (3)  [dx, dy, turn] of Table 2.1: the walk's command, the diagram's exported `command`
  input  torso_state (13)      TORSO_STATE: p_WB [x, y, z] m and quat_WB [w, x, y, z] read
  output command (3)           [dx, dy, turn] fed to the movement generator, turn in [-1, 1] (+1 left)

The output is a direct function of both inputs (no state): the generator samples it at its own ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydrake.systems.framework import BasicVector, Context, LeafSystem

from hexdrake.common.limits import check_number
from hexdrake.contract.frames import quaternion_yaw, wrap_angle
from hexdrake.contract.signals import TORSO_STATE, declare_input, declare_output, eval_vector


@dataclass
class SteeringConfig:
    """Course following (hexdrake.control.steering). lookahead: m ahead on the centre line the heading aims at;
    gain: turn per rad of heading error (the turn saturates at 1 beyond 1 / gain rad)."""

    lookahead: float = 0.5
    gain: float = 3.0

    def __post_init__(self) -> None:
        check_number("steer.lookahead", self.lookahead, 0.05, 10.0)
        check_number("steer.gain", self.gain, 0.0, 100.0, low_open=True)


def steered_command(operator_command, y: float, yaw: float, config: SteeringConfig) -> list[float]:
    """The command (module docstring) for a torso `y` m off the centre line with heading `yaw` rad."""
    dx, dy, turn = (float(v) for v in operator_command)
    heading_error = wrap_angle(math.atan2(-y, config.lookahead) - yaw)
    forward = min(max(dx, 0.0), 1.0)
    turn = min(max(turn + forward * config.gain * heading_error, -1.0), 1.0)
    return [dx, dy, turn]


class CourseSteering(LeafSystem):
    """Adds the turn that holds the course's centre line to the operator's command (module docstring for ports)."""

    def __init__(self, config: SteeringConfig):
        super().__init__()
        self.config = config
        self.operator_command_port = declare_input(self, "operator_command")
        self.torso_state_port = declare_input(self, "torso_state")
        self.command_port = declare_output(self, "command", self._output)

    def _output(self, context: Context, output: BasicVector) -> None:
        torso = eval_vector(self.torso_state_port, context)
        p_WB = torso[TORSO_STATE.p_WB]
        yaw = quaternion_yaw(torso[TORSO_STATE.quat_WB])
        command = steered_command(eval_vector(self.operator_command_port, context), p_WB[1], yaw, self.config)
        output.SetFromVector(command)
