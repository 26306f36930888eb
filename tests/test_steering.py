"""Course following: the turn that holds a walk on the line y = 0, alone and in the walking diagram."""

import math

import numpy as np
import pytest

from hexdrake.control.steering import SteeringConfig, steered_command
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode

FORWARD = [1.0, 0.0, 0.0]


def test_the_turn_points_the_walk_back_at_the_line():
    config = SteeringConfig(lookahead=0.5, gain=3.0)
    assert steered_command(FORWARD, 0.0, 0.0, config) == FORWARD  # on the line, heading along it: no turn
    left_of_line = steered_command(FORWARD, 0.1, 0.0, config)[2]
    turned_left = steered_command(FORWARD, 0.0, 0.1, config)[2]
    assert left_of_line == pytest.approx(3.0 * math.atan2(-0.1, 0.5)) and left_of_line < 0
    assert turned_left == pytest.approx(-0.3) and turned_left < 0
    # Left of the line but already heading back at the pursuit angle: nothing to add.
    assert steered_command(FORWARD, 0.1, math.atan2(-0.1, 0.5), config)[2] == pytest.approx(0.0, abs=1e-12)
    assert steered_command(FORWARD, 0.0, 2.0, config)[2] == -1.0  # saturated
    assert steered_command(FORWARD, 0.0, 3.0, config)[2] == -1.0  # across +-pi the shorter way round
    assert steered_command(FORWARD, 0.0, -3.0, config)[2] == 1.0


def test_a_standing_or_backing_robot_is_not_turned():
    config = SteeringConfig()
    assert steered_command([0.0, 0.0, 0.0], 0.3, 0.4, config) == [0.0, 0.0, 0.0]
    assert steered_command([-1.0, 0.0, 0.0], 0.3, 0.4, config) == [-1.0, 0.0, 0.0]
    assert steered_command([0.0, 0.0, 1.0], 0.3, 0.4, config) == [0.0, 0.0, 1.0]  # the operator's own turn
    half = steered_command([0.5, 0.0, 0.0], 0.0, 0.1, config)[2]
    assert half == pytest.approx(0.5 * steered_command(FORWARD, 0.0, 0.1, config)[2])


def test_steering_is_refused_where_there_is_nothing_to_steer():
    with pytest.raises(ValueError, match="steer: policy 'lua' has no movement generator"):
        WalkConfig(policy="lua", steer=SteeringConfig())
    with pytest.raises(ValueError, match="steer.lookahead"):
        SteeringConfig(lookahead=0.0)
    with pytest.raises(ValueError, match="steer.gain"):
        SteeringConfig(gain=0.0)


def _walk(steer: SteeringConfig | None) -> np.ndarray:
    # Forward and to the left at once: without steering the walk leaves the line at half its forward speed.
    walk = WalkConfig(terrain="flat", seconds=20.0, policy="sa", direction=[1.0, 0.5, 0.0], steer=steer)
    walking = build_walking_diagram(walk)
    assert (walking.diagram.HasSubsystemNamed("course_steering")) == (steer is not None)
    assert walking.diagram.get_input_port(0).get_name() == "command"  # the operator's command, as without it
    return Episode(walking).run().trajectory


def test_a_steered_walk_holds_the_line_the_same_command_leaves():
    free, steered = _walk(None), _walk(SteeringConfig())
    assert free[-1, 1] > 1.0 and steered[-1, 1] > 1.0  # both walk forward
    assert free[-1, 2] > 0.5, free[-1]  # the sideways share of the command carries it off the line
    assert abs(steered[-1, 2]) < 0.5 * free[-1, 2], (steered[-1], free[-1])
    assert steered[-1, 3] < -0.2  # by turning right, against the command's leftward share
    assert abs(free[-1, 3]) < 0.05


def test_walk_steers_a_course_unless_told_or_teleoperated(capsys):
    from hexdrake.commands.walk import main, make_parser, resolve_config

    def steer(*flags: str) -> SteeringConfig | None:
        return resolve_config(make_parser().parse_args(list(flags))).steer

    assert steer("--terrain", "course") == SteeringConfig()
    assert steer("--terrain", "course", "--steer", "off") is None
    assert steer("--terrain", "course", "--teleop") is None  # the operator steers
    assert steer("--terrain", "bumps") is None
    assert steer("--terrain", "bumps", "--steer", "on") == SteeringConfig()
    assert main(["--terrain", "course", "--meshcat", "--teleop", "--steer", "on"]) == 2
    assert "--steer: not with --teleop" in capsys.readouterr().err
