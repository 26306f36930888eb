"""The movement generator's stages (hexdrake.control.movement), each on fixed inputs."""

import math

import numpy as np
import pytest

from hexdrake.contract.frames import rpy_to_rotation
from hexdrake.contract.signals import GENERATOR_STATE, TORSO_STATE
from hexdrake.control.movement import (
    SWING_LIFT,
    SWING_PLACE,
    SWING_TRANSLATE,
    GeneratorConfig,
    PlanarPose,
    advance_torso,
    clamp_to_range,
    command_in_world,
    foot_targets,
    generator_step,
    initial_state,
    joint_targets,
    move_legs,
    range_center_motion,
    range_centers_W,
    register_to_measured,
    stuck_legs,
    tilt_toward_normal,
    turn_directions_B,
)
from hexdrake.robot.kinematics import forward_kinematics
from hexdrake.world.heightmap import Heightmap


def flat_map(height: float) -> Heightmap:
    return Heightmap(np.array([-2.0, -2.0]), 0.05, np.full((80, 80), height))


def torso_state(x: float, y: float, yaw: float) -> np.ndarray:
    state = np.zeros(TORSO_STATE.size)
    state[TORSO_STATE.p_WB] = [x, y, 0.12]
    state[TORSO_STATE.quat_WB] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    return state


def test_registration_pulls_the_plan_toward_the_measured_torso_and_moves_the_feet_rigidly(params):
    feet = params.range_centers_B().copy()
    pose = PlanarPose(0.0, 0.0, 0.12, 0.0, 0.0, 0.0)
    register_to_measured(pose, feet, torso_state(0.1, -0.04, 0.2), gain=0.5)
    assert (pose.x, pose.y, pose.yaw) == pytest.approx((0.05, -0.02, 0.1))
    before = params.range_centers_B()
    # Rigid: pairwise foot distances unchanged; the centroid moves with the torso.
    d_before = np.linalg.norm(before[:, None, :2] - before[None, :, :2], axis=2)
    d_after = np.linalg.norm(feet[:, None, :2] - feet[None, :, :2], axis=2)
    np.testing.assert_allclose(d_after, d_before, atol=1e-12)
    np.testing.assert_allclose(feet[:, 2], before[:, 2])
    unchanged = params.range_centers_B().copy()
    pose0 = PlanarPose(0.0, 0.0, 0.12, 0.0, 0.0, 0.0)
    register_to_measured(pose0, unchanged, torso_state(0.1, 0.0, 0.2), gain=0.0)
    assert (pose0.x, pose0.yaw) == (0.0, 0.0)
    np.testing.assert_array_equal(unchanged, params.range_centers_B())


def test_the_command_is_limited_and_expressed_in_the_world():
    d_W, turn = command_in_world(np.array([2.0, 0.0, 3.0]), yaw=math.pi / 2)
    np.testing.assert_allclose(d_W, [0.0, 1.0], atol=1e-12)  # forward, turned 90 deg left, unit length
    assert turn == 1.0
    d_W, turn = command_in_world(np.array([0.0, 0.0, -0.4]), yaw=0.3)
    np.testing.assert_array_equal(d_W, [0.0, 0.0])
    assert turn == -0.4


def test_targets_sit_on_the_range_edge_in_the_moving_direction_at_terrain_height(params):
    centers_B = params.range_centers_B()
    centers = range_centers_W(centers_B, 1.0, 0.5, 0.0)
    np.testing.assert_allclose(centers, centers_B[:, :2] + [1.0, 0.5])
    turn_dirs = turn_directions_B(params)
    _, unit, moving = range_center_motion(turn_dirs, 0.0, np.array([1.0, 0.0]), 0.0)
    assert moving.all()
    targets, ground = foot_targets(centers, unit, params.range_radius, flat_map(0.1), params.foot_radius)
    np.testing.assert_allclose(targets[:, :2] - centers, [[params.range_radius, 0.0]] * 6)  # Eq. 2.3
    np.testing.assert_allclose(targets[:, 2], 0.1 + params.foot_radius)
    np.testing.assert_allclose(ground, 0.1)
    # Nothing: every target is its range centre (Eq. 2.5 with no motion).
    _, unit, moving = range_center_motion(turn_dirs, 0.0, np.zeros(2), 0.0)
    assert not moving.any()
    still, _ = foot_targets(centers, unit, params.range_radius, flat_map(0.0), params.foot_radius)
    np.testing.assert_allclose(still[:, :2], centers)
    # Turning left (Eq. 2.4): each target moves along w = (J_coxa - c) x z, perpendicular to the leg's
    # coxa-to-centre line and counter-clockwise about the body.
    motion, unit, _ = range_center_motion(turn_dirs, 0.0, np.zeros(2), 1.0)
    coxa_to_centre = centers_B[:, :2] - np.asarray(params.coxa_positions)[:, :2]
    np.testing.assert_allclose((coxa_to_centre * unit).sum(axis=1), 0.0, atol=1e-12)
    radial = centers - (1.0, 0.5)
    assert np.all(radial[:, 0] * unit[:, 1] - radial[:, 1] * unit[:, 0] > 0)
    # On the front-left leg (mounted at 45 deg) w is the 135 deg direction: 7.9 deg off the tangent about
    # the torso centre, which an earlier version used.
    assert np.degrees(np.arctan2(unit[0, 1], unit[0, 0])) == pytest.approx(135.0)
    tangent = np.degrees(np.arctan2(radial[0, 0], -radial[0, 1]))
    assert abs(tangent - 135.0) == pytest.approx(7.9, abs=0.1)


def test_torso_tilts_toward_the_targets_normal_at_a_limited_rate(params):
    slope = math.radians(10)
    centers = params.range_centers_B()
    targets = centers.copy()
    targets[:, 2] = math.tan(slope) * targets[:, 0]  # a plane rising along +x
    pose = PlanarPose(0.0, 0.0, 0.12, 0.0, 0.0, 0.0)
    normal = tilt_toward_normal(pose, targets, max_step=1.0)
    np.testing.assert_allclose(normal, [-math.sin(slope), 0.0, math.cos(slope)], atol=1e-12)
    assert pose.pitch == pytest.approx(-slope)  # nose up on the uphill (R_WB = Rz Ry Rx)
    assert pose.roll == pytest.approx(0.0, abs=1e-12)
    slow = PlanarPose(0.0, 0.0, 0.12, 0.0, 0.0, 0.0)
    tilt_toward_normal(slow, targets, max_step=0.01)
    assert slow.pitch == pytest.approx(-0.01)


def test_a_stance_leg_at_the_rear_edge_of_its_range_is_stuck(params):
    centers = params.range_centers_B()[:, :2]
    r = params.range_radius
    feet = np.column_stack([centers, np.zeros(6)])
    feet[0, 0] -= r  # lf at the rear edge
    feet[1, 0] += r  # lm at the front edge
    feet[2, 0] -= 0.5 * r  # lr inside the range
    feet[3, 0] -= r  # rf at the rear edge but swinging
    motion, _, moving = range_center_motion(turn_directions_B(params), 0.0, np.array([1.0, 0.0]), 0.0)
    phase = np.array([0, 0, 0, 1, 0, 0], dtype=float)
    stuck = stuck_legs(feet, centers, motion, moving, phase, r, edge_margin=0.002)
    assert stuck.tolist() == [True, False, False, False, False, False]


def test_the_torso_holds_while_a_leg_is_stuck_and_its_height_is_rate_limited():
    config = GeneratorConfig()
    pose = PlanarPose(0.0, 0.0, 0.10, 0.0, 0.0, 0.0)
    advance_torso(pose, any_stuck=True, d_W=np.array([1.0, 0.0]), turn=0.5, height_goal=0.2, config=config)
    assert (pose.x, pose.y, pose.yaw) == (0.0, 0.0, 0.0)
    assert pose.z == pytest.approx(0.10 + config.height_rate * config.period)
    advance_torso(pose, any_stuck=False, d_W=np.array([1.0, 0.0]), turn=0.5, height_goal=pose.z, config=config)
    assert pose.x == pytest.approx(config.torso_speed * config.period)
    assert pose.yaw == pytest.approx(0.5 * config.turn_rate * config.period)


def test_a_swing_lifts_to_the_eq_2_2_height_translates_and_places(params):
    config = GeneratorConfig()
    ground = 0.02
    heightmap = flat_map(ground)
    feet = params.range_centers_B().copy()
    feet[:, 2] = ground + params.foot_radius
    targets = feet.copy()
    targets[0, 0] += 0.05
    phase = np.zeros(6)
    subphase = np.zeros(6)
    lift_ground = np.zeros(6)
    lift = np.array([0.01, 0, 0, 0, 0, 0])  # h_i of the swinging leg
    command = np.array([1.0, 0, 0, 0, 0, 0])
    lift_height = ground + params.default_leg_lift + 0.01 + params.foot_radius
    heights, subphases = [], []
    for _ in range(60):
        phase, subphase, lift_ground = move_legs(feet, phase, subphase, lift_ground, command, lift, targets,
                                                 heightmap, params, config)
        heights.append(feet[0, 2])
        subphases.append(subphase[0])
    assert lift_ground[0] == pytest.approx(ground)  # h_t sampled under the foot at lift-off
    assert subphases[0] == SWING_LIFT
    assert max(heights) == pytest.approx(lift_height)  # rises to Eq. 2.2's height, no higher
    assert SWING_TRANSLATE in subphases and subphases[-1] == SWING_PLACE
    np.testing.assert_allclose(feet[0], targets[0], atol=1e-9)  # placed on its target
    np.testing.assert_allclose(feet[1:], targets[1:])  # stance feet stay where they are
    assert phase.tolist() == command.tolist()


def test_feet_outside_their_range_are_pulled_back_to_its_edge(params):
    centers = params.range_centers_B()[:, :2]
    feet = np.column_stack([centers, np.zeros(6)])
    feet[2, :2] += [2 * params.range_radius, 0.0]
    clamp_to_range(feet, centers, params.range_radius)
    np.testing.assert_allclose(feet[2, :2], centers[2] + [params.range_radius, 0.0])
    np.testing.assert_allclose(feet[[0, 1, 3, 4, 5], :2], centers[[0, 1, 3, 4, 5]])


def test_joint_targets_put_the_feet_where_asked_from_the_tilted_torso(params):
    pose = PlanarPose(0.3, -0.1, 0.13, 0.05, -0.08, 0.4)
    feet_B = params.range_centers_B()
    R_WB = rpy_to_rotation(pose.roll, pose.pitch, pose.yaw)
    feet_W = feet_B @ R_WB.T + [pose.x, pose.y, pose.z]
    q = joint_targets(params, feet_W, pose)
    np.testing.assert_allclose(forward_kinematics(params, q) @ R_WB.T + [pose.x, pose.y, pose.z], feet_W,
                               atol=1e-9)


def test_a_generator_step_from_the_initial_stance_starts_walking(params):
    config = GeneratorConfig()
    x0 = initial_state(params, ground=0.0)
    x1 = generator_step(params, config, x0, np.array([1.0, 0.0, 0.0]), np.zeros(6), 0.0, np.zeros(6),
                        flat_map(0.0), torso_state(0.0, 0.0, 0.0))
    L = GENERATOR_STATE
    assert x1.shape == (L.size,)
    assert x1[L.torso_plan][0] == pytest.approx(config.torso_speed * config.period)  # nobody stuck yet
    np.testing.assert_allclose(x1[L.normal], [0.0, 0.0, 1.0])
    targets = x1[L.targets].reshape(6, 3)  # computed from the pose before this step's advance
    np.testing.assert_allclose(targets[:, 0] - params.range_centers_B()[:, 0], params.range_radius)
    np.testing.assert_array_equal(x1[L.phase], 0.0)


def step_map(height: float, x_step: float) -> Heightmap:
    """Ground at 0 before x_step, at `height` beyond it."""
    tiles = np.zeros((80, 80))
    xs = -2.0 + 0.05 * (np.arange(80) + 0.5)
    tiles[xs > x_step, :] = height
    return Heightmap(np.array([-2.0, -2.0]), 0.05, tiles)


@pytest.mark.parametrize("lift_terrain, clears_the_step", [("lift_off", False), ("under_foot", True),
                                                           ("path_max", True)])
def test_the_lift_height_follows_the_terrain_under_or_ahead_of_the_swinging_foot(params, lift_terrain,
                                                                                  clears_the_step):
    config = GeneratorConfig(lift_terrain=lift_terrain)
    foot0 = params.range_centers_B()[0].copy()
    foot0[2] = params.foot_radius
    heightmap = step_map(0.06, foot0[0] + 0.02)  # a 6 cm step 2 cm ahead of the foot
    feet = np.tile(foot0, (6, 1))
    targets = feet.copy()
    targets[0, 0] += 0.05
    targets[0, 2] = 0.06 + params.foot_radius
    phase, subphase, lift_ground = np.zeros(6), np.zeros(6), np.zeros(6)
    command = np.array([1.0, 0, 0, 0, 0, 0])
    heights_over_step = []
    for _ in range(40):
        phase, subphase, lift_ground = move_legs(feet, phase, subphase, lift_ground, command, np.zeros(6), targets,
                                                 heightmap, params, config)
        if feet[0, 0] > foot0[0] + 0.02 and subphase[0] == SWING_TRANSLATE:
            heights_over_step.append(feet[0, 2])
    lift = params.default_leg_lift + params.foot_radius
    if clears_the_step:
        # Over the step the foot rises to the default lift above the step (Algorithm 2's per-step check) ...
        assert max(heights_over_step) == pytest.approx(0.06 + lift, abs=1e-9)
        if lift_terrain == "path_max":  # ... and, knowing the path, before it moves over the edge at all
            assert min(heights_over_step) == pytest.approx(0.06 + lift, abs=1e-9)
    else:
        # Eq. 2.2 with h_t frozen at lift-off: the foot translates at the lift-off height, below the step's top
        # plus the default lift.
        assert max(heights_over_step) == pytest.approx(lift, abs=1e-9)
    if lift_terrain == "path_max":
        # The highest point of the whole path is known at lift-off: the foot rises to it before it moves.
        assert lift_ground[0] == pytest.approx(0.06)


def test_joint_feedback_takes_the_feet_from_forward_kinematics_of_the_measured_joints(params):
    from hexdrake.contract.frames import quaternion_to_rotation, rpy_to_rotation
    from hexdrake.contract.signals import JOINT_STATE
    from hexdrake.control.movement import feet_from_joints, follow_measured_joints
    from hexdrake.robot.kinematics import analytic_inverse_kinematics

    yaw = 0.3
    torso = torso_state(0.2, -0.1, yaw)
    np.testing.assert_allclose(quaternion_to_rotation(torso[TORSO_STATE.quat_WB]), rpy_to_rotation(0, 0, yaw),
                               atol=1e-12)
    feet_B = params.range_centers_B() + [0.01, -0.02, 0.0]
    joints = np.zeros(JOINT_STATE.size)
    joints[JOINT_STATE.q] = analytic_inverse_kinematics(params, feet_B).ravel()
    expected_W = feet_B @ rpy_to_rotation(0, 0, yaw).T + [0.2, -0.1, 0.12]
    np.testing.assert_allclose(feet_from_joints(params, joints, torso), expected_W, atol=1e-9)
    pose = PlanarPose(0.0, 0.0, 0.12, 0.0, 0.0, 2 * np.pi)  # the plan's yaw unwrapped one turn further
    feet = np.zeros((6, 3))
    follow_measured_joints(pose, feet, joints, torso, params)
    assert (pose.x, pose.y) == (0.2, -0.1) and pose.yaw == pytest.approx(2 * np.pi + yaw)
    np.testing.assert_allclose(feet, expected_W, atol=1e-9)


def test_the_thesis_ccd_ik_gives_the_analytic_solution(params):
    pose = PlanarPose(0.0, 0.0, 0.12, 0.02, -0.03, 0.1)
    feet_W = params.range_centers_B() @ rpy_to_rotation(0.02, -0.03, 0.1).T + [0.0, 0.0, 0.12] + [0.01, 0.0, 0.0]
    analytic = joint_targets(params, feet_W, pose, "analytic")
    ccd = joint_targets(params, feet_W, pose, "ccd", q_previous=analytic + 0.05)
    np.testing.assert_allclose(forward_kinematics(params, ccd), forward_kinematics(params, analytic), atol=1e-4)
