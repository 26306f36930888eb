"""Meshcat draws a Bullet or MuJoCo walk where that engine puts the robot (hexdrake.physics.scene_mirror)."""

import dataclasses
import importlib.util

import numpy as np
import pytest

from hexdrake.contract.frames import quaternion_to_rotation
from hexdrake.contract.signals import JOINT_STATE, TORSO_STATE
from hexdrake.physics.config import physics_config_for
from hexdrake.robot.hexapod import LEG_NAMES
from hexdrake.robot.kinematics import forward_kinematics
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.simulation.replay import record_episode
from hexdrake.viewing.meshcat import recording_meshcat

_MODULE = {"bullet": "pybullet", "mujoco": "mujoco"}


def _skip_without(engine: str) -> None:
    if importlib.util.find_spec(_MODULE[engine]) is None:
        pytest.skip(f"{_MODULE[engine]} is not installed (the extra '{engine}')")


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["bullet", "mujoco"])
def test_the_mirror_draws_the_torso_and_every_foot_where_the_engine_put_them(engine, tmp_path):
    _skip_without(engine)
    walk = WalkConfig(terrain="flat", seconds=1.5)
    walk = dataclasses.replace(walk, physics=physics_config_for(engine, walk.physics))
    with recording_meshcat() as meshcat:
        walking = build_walking_diagram(walk, meshcat=meshcat)
        episode = Episode(walking)
        result = episode.run(1.5)
        context = episode.context
        mirror = walking.diagram.GetSubsystemByName("scene_mirror")
        query = mirror.get_query_output_port().Eval(mirror.GetMyContextFromRoot(context))
        frames = {query.inspector().GetName(f): f for f in query.inspector().GetAllFrameIds()}
        physics = walking.physics.system.GetMyContextFromRoot(context)
        torso = walking.physics.system.GetOutputPort("torso_state").Eval(physics)
        joints = walking.physics.system.GetOutputPort("joint_state").Eval(physics)
    assert result.distance > 0.02  # the robot walked: the poses drawn are not the start's
    X_WB = query.GetPoseInWorld(frames["hexapod::torso"])
    np.testing.assert_allclose(X_WB.translation(), torso[TORSO_STATE.p_WB], atol=1e-12)
    np.testing.assert_allclose(X_WB.rotation().matrix(), quaternion_to_rotation(torso[TORSO_STATE.quat_WB]), atol=1e-9)
    feet_B = forward_kinematics(walk.robot, joints[JOINT_STATE.q].reshape(6, 3))
    feet_W = feet_B @ X_WB.rotation().matrix().T + X_WB.translation()
    for leg, expected in zip(LEG_NAMES, feet_W):
        np.testing.assert_allclose(
            query.GetPoseInWorld(frames[f"hexapod::{leg}_foot"]).translation(), expected, atol=1e-9, err_msg=leg
        )
    # And the walk records as a replay, as Drake's does.
    replay = record_episode(dataclasses.replace(walk, seconds=0.5), np.zeros(0), tmp_path / "walk.html")
    assert replay.stat().st_size > 100_000 and b"<html" in replay.read_bytes()[:2000].lower()
