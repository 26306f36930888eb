"""Teleoperation through the path Meshcat's buttons take: a click message changes the command and the walk."""

import msgpack
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.live import build_teleop
from hexdrake.viewing.meshcat import start_meshcat
from hexdrake.viewing.teleop import SCALE_SLIDER, MeshcatTeleop, button_name


def click(meshcat, command: str) -> None:
    # What the browser sends when a button is pressed (or its key is typed).
    meshcat._InjectWebsocketMessage(msgpack.packb({"type": "button", "name": button_name(command)}))


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat()


@pytest.mark.slow
def test_clicks_drive_the_robot_forward_then_turn_it(meshcat):
    diagram, walking, teleop = build_teleop(WalkConfig(terrain="flat"), meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    walking.set_initial_conditions(context, fix_command=False)
    simulator.Initialize()
    torso = diagram.GetSubsystemByName("walking").GetOutputPort("torso_state")
    walk_context = diagram.GetSubsystemByName("walking").GetMyContextFromRoot(context)
    simulator.AdvanceTo(1.0)
    x_still = torso.Eval(walk_context)[0]
    assert teleop.current_command(context) == "nothing" and abs(x_still) < 0.01

    click(meshcat, "forward")
    simulator.AdvanceTo(4.0)
    assert teleop.current_command(context) == "forward"
    np.testing.assert_array_equal(
        teleop.GetOutputPort("command").Eval(teleop.GetMyContextFromRoot(context)), [1.0, 0.0, 0.0]
    )
    x_forward = torso.Eval(walk_context)[0]
    assert x_forward - x_still > 0.15

    yaw_before = quaternion_to_rpy(torso.Eval(walk_context)[3:7])[2]
    click(meshcat, "turn_left")
    simulator.AdvanceTo(7.0)
    assert teleop.current_command(context) == "turn_left"
    assert quaternion_to_rpy(torso.Eval(walk_context)[3:7])[2] - yaw_before > 0.1
    assert torso.Eval(walk_context)[0] - x_forward < 0.05  # turning in place, not walking on
    teleop.remove_controls()


def test_the_slider_scales_the_command_and_keys_are_declared(meshcat):
    teleop = MeshcatTeleop(meshcat)
    simulator = Simulator(teleop)
    context = simulator.get_context()
    click(meshcat, "backward")
    meshcat.SetSliderValue(SCALE_SLIDER, 0.5)
    simulator.AdvanceTo(0.1)  # the next polls read the click and the slider
    np.testing.assert_allclose(teleop.GetOutputPort("command").Eval(context), [-0.5, 0.0, 0.0])
    assert button_name("forward") in meshcat.GetButtonNames() and button_name("turn_right") == "turn right (E)"
    teleop.remove_controls()
    assert button_name("forward") not in meshcat.GetButtonNames()
    with pytest.raises(ValueError, match="'fly' is not one of"):
        MeshcatTeleop(meshcat, initial="fly")
