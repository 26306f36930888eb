"""The movement generator's stages (hexdrake.control.stages), each on fixed inputs."""

import math

import numpy as np
import pytest

from hexdrake.contract.frames import rpy_to_rotation
from hexdrake.contract.signals import GENERATOR_STATE, JOINT_STATE, TORSO_STATE
from hexdrake.control.kinematics_kernels import analytic_ik, ccd_ik, feet_from_joints
from hexdrake.control.movement import SWING_LIFT, SWING_PLACE, SWING_TRANSLATE, GeneratorConfig, initial_state
from hexdrake.control.stages import (
    POLYGON,
    MovementStep,
    advance_torso,
    clamp_to_range,
    command_in_world,
    follow_measured_joints,
    foot_targets,
    generator_step,
    move_legs,
    register_to_measured,
    stuck_legs,
    tilt_toward_normal,
)
from hexdrake.robot.kinematics import forward_kinematics
from hexdrake.world.heightmap import Heightmap


def flat_map(height: float) -> Heightmap:
    return Heightmap(np.array([-2.0, -2.0]), 0.05, np.full((80, 80), height))


def grid(heightmap: Heightmap) -> tuple:
    """The heightmap as the stages sample it: origin x, y, tile, nx, ny, the flat heights."""
    ox, oy, tile, shape, flat = heightmap.grid_arrays()
    return ox, oy, tile, int(shape[0]), int(shape[1]), flat


def torso_state(x: float, y: float, yaw: float) -> np.ndarray:
    state = np.zeros(TORSO_STATE.size)
    state[TORSO_STATE.p_WB] = [x, y, 0.12]
    state[TORSO_STATE.quat_WB] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    return state


def plan(
    x: float = 0.0, y: float = 0.0, z: float = 0.12, roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0
) -> np.ndarray:
    """The plan's torso pose as the stages hold it: [x, y, z, roll, pitch, yaw]."""
    return np.array([x, y, z, roll, pitch, yaw])


@pytest.fixture(scope="module")
def bound(params):
    """The robot's and the default config's arrays as the stages read them."""
    return MovementStep(params, GeneratorConfig()).arrays


def test_registration_pulls_the_plan_toward_the_measured_torso_and_moves_the_feet_rigidly(params):
    feet = params.range_centers_B().copy()
    pose = plan()
    register_to_measured(pose, feet, torso_state(0.1, -0.04, 0.2), 0.5)
    assert (pose[0], pose[1], pose[5]) == pytest.approx((0.05, -0.02, 0.1))
    before = params.range_centers_B()
    # Rigid: pairwise foot distances unchanged; the centroid moves with the torso.
    d_before = np.linalg.norm(before[:, None, :2] - before[None, :, :2], axis=2)
    d_after = np.linalg.norm(feet[:, None, :2] - feet[None, :, :2], axis=2)
    np.testing.assert_allclose(d_after, d_before, atol=1e-12)
    np.testing.assert_allclose(feet[:, 2], before[:, 2])
    unchanged = params.range_centers_B().copy()
    pose0 = plan()
    register_to_measured(pose0, unchanged, torso_state(0.1, 0.0, 0.2), 0.0)
    assert (pose0[0], pose0[5]) == (0.0, 0.0)
    np.testing.assert_array_equal(unchanged, params.range_centers_B())


def test_the_command_is_limited_and_expressed_in_the_world():
    d_x, d_y, turn = command_in_world(np.array([2.0, 0.0, 3.0]), math.pi / 2)
    np.testing.assert_allclose([d_x, d_y], [0.0, 1.0], atol=1e-12)  # forward, turned 90 deg left, unit length
    assert turn == 1.0
    d_x, d_y, turn = command_in_world(np.array([0.0, 0.0, -0.4]), 0.3)
    assert (d_x, d_y, turn) == (0.0, 0.0, -0.4)


def test_targets_sit_on_the_range_edge_in_the_moving_direction_at_terrain_height(params, bound):
    centers_B, turn_dirs = bound["centers_B"], bound["turn_dirs_B"]
    r, foot_r = params.range_radius, params.foot_radius
    pose = plan(1.0, 0.5)
    centers, _, moving, targets, ground = foot_targets(
        pose, centers_B, turn_dirs, 1.0, 0.0, 0.0, r, foot_r, *grid(flat_map(0.1))
    )
    np.testing.assert_allclose(centers, centers_B[:, :2] + [1.0, 0.5])
    assert moving.all()
    np.testing.assert_allclose(targets[:, :2] - centers, [[r, 0.0]] * 6)  # Eq. 2.3
    np.testing.assert_allclose(targets[:, 2], 0.1 + foot_r)
    np.testing.assert_allclose(ground, 0.1)
    # Nothing: every target is its range centre (Eq. 2.5 with no motion).
    _, _, moving, still, _ = foot_targets(pose, centers_B, turn_dirs, 0.0, 0.0, 0.0, r, foot_r, *grid(flat_map(0.0)))
    assert not moving.any()
    np.testing.assert_allclose(still[:, :2], centers)
    # Turning left (Eq. 2.4): each target moves along w = (J_coxa - c) x z, perpendicular to the leg's
    # coxa-to-centre line and counter-clockwise about the body.
    _, motion, _, turning, _ = foot_targets(pose, centers_B, turn_dirs, 0.0, 0.0, 1.0, r, foot_r, *grid(flat_map(0.0)))
    unit = (turning[:, :2] - centers) / r
    np.testing.assert_allclose(motion, unit, atol=1e-12)  # a pure turn's motion is the unit w
    coxa_to_centre = centers_B[:, :2] - np.asarray(params.coxa_positions)[:, :2]
    np.testing.assert_allclose((coxa_to_centre * unit).sum(axis=1), 0.0, atol=1e-12)
    radial = centers - (1.0, 0.5)
    assert np.all(radial[:, 0] * unit[:, 1] - radial[:, 1] * unit[:, 0] > 0)
    # On the front-left leg (mounted at 45 deg) w is the 135 deg direction: 7.9 deg off the tangent about
    # the torso centre.
    assert np.degrees(np.arctan2(unit[0, 1], unit[0, 0])) == pytest.approx(135.0)
    tangent = np.degrees(np.arctan2(radial[0, 0], -radial[0, 1]))
    assert abs(tangent - 135.0) == pytest.approx(7.9, abs=0.1)


def test_torso_tilts_toward_the_targets_normal_at_a_limited_rate(params):
    slope = math.radians(10)
    targets = params.range_centers_B().copy()
    targets[:, 2] = math.tan(slope) * targets[:, 0]  # a plane rising along +x
    pose = plan()
    normal = tilt_toward_normal(pose, targets, POLYGON, 1.0)
    np.testing.assert_allclose(normal, [-math.sin(slope), 0.0, math.cos(slope)], atol=1e-12)
    assert pose[4] == pytest.approx(-slope)  # nose up on the uphill (R_WB = Rz Ry Rx)
    assert pose[3] == pytest.approx(0.0, abs=1e-12)
    slow = plan()
    tilt_toward_normal(slow, targets, POLYGON, 0.01)
    assert slow[4] == pytest.approx(-0.01)


def test_a_stance_leg_at_the_rear_edge_of_its_range_is_stuck(params):
    centers = params.range_centers_B()[:, :2].copy()
    r = params.range_radius
    feet = np.column_stack([centers, np.zeros(6)])
    feet[0, 0] -= r  # lf at the rear edge
    feet[1, 0] += r  # lm at the front edge
    feet[2, 0] -= 0.5 * r  # lr inside the range
    feet[3, 0] -= r  # rf at the rear edge but swinging
    motion = np.tile([1.0, 0.0], (6, 1))
    phase = np.array([0, 0, 0, 1, 0, 0], dtype=float)
    stuck = stuck_legs(feet, centers, motion, np.ones(6, dtype=bool), phase, r, 0.002)
    assert stuck.tolist() == [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    still = stuck_legs(feet, centers, np.zeros((6, 2)), np.zeros(6, dtype=bool), phase, r, 0.002)
    assert not still.any()  # a range centre that does not move holds no leg


def test_the_torso_holds_while_a_leg_is_stuck_and_its_height_is_rate_limited():
    config = GeneratorConfig()
    rates = (config.period, config.speed, config.torso_speed, config.turn_rate, config.height_rate)
    pose = plan(z=0.10)
    advance_torso(pose, True, 1.0, 0.0, 0.5, 0.2, *rates)
    assert (pose[0], pose[1], pose[5]) == (0.0, 0.0, 0.0)
    assert pose[2] == pytest.approx(0.10 + config.height_rate * config.period)
    advance_torso(pose, False, 1.0, 0.0, 0.5, pose[2], *rates)
    assert pose[0] == pytest.approx(config.torso_speed * config.period)
    assert pose[5] == pytest.approx(0.5 * config.turn_rate * config.period)


def _swing(params, settings, heightmap, feet, targets, lift, steps, watch=None):
    """`steps` calls of move_legs with leg 0 commanded to swing; returns (phase, subphase, lift_ground)."""
    phase, subphase, lift_ground = np.zeros(6), np.zeros(6), np.zeros(6)
    command = np.array([1.0, 0, 0, 0, 0, 0])
    for _ in range(steps):
        phase = move_legs(
            feet,
            phase,
            subphase,
            lift_ground,
            command,
            lift,
            targets,
            params.default_leg_lift,
            params.foot_radius,
            settings,
            *grid(heightmap),
        )
        if watch is not None:
            watch(feet, subphase)
    return phase, subphase, lift_ground


def test_a_swing_lifts_to_the_eq_2_2_height_translates_and_places(params, bound):
    ground = 0.02
    feet = params.range_centers_B().copy()
    feet[:, 2] = ground + params.foot_radius
    targets = feet.copy()
    targets[0, 0] += 0.05
    lift = np.array([0.01, 0, 0, 0, 0, 0])  # h_i of the swinging leg
    lift_height = ground + params.default_leg_lift + 0.01 + params.foot_radius
    heights, subphases = [], []
    phase, _, lift_ground = _swing(
        params,
        bound["settings"],
        flat_map(ground),
        feet,
        targets,
        lift,
        60,
        lambda f, sub: (heights.append(f[0, 2]), subphases.append(sub[0])),
    )
    assert lift_ground[0] == pytest.approx(ground)  # h_t sampled under the foot at lift-off
    assert subphases[0] == SWING_LIFT
    assert max(heights) == pytest.approx(lift_height)  # rises to Eq. 2.2's height, no higher
    assert SWING_TRANSLATE in subphases and subphases[-1] == SWING_PLACE
    np.testing.assert_allclose(feet[0], targets[0], atol=1e-9)  # placed on its target
    np.testing.assert_allclose(feet[1:], targets[1:])  # stance feet stay where they are
    assert phase.tolist() == [1.0, 0, 0, 0, 0, 0]


def test_feet_outside_their_range_are_pulled_back_to_its_edge(params):
    centers = params.range_centers_B()[:, :2].copy()
    feet = np.column_stack([centers, np.zeros(6)])
    feet[2, :2] += [2 * params.range_radius, 0.0]
    clamp_to_range(feet, centers, params.range_radius)
    np.testing.assert_allclose(feet[2, :2], centers[2] + [params.range_radius, 0.0])
    np.testing.assert_allclose(feet[[0, 1, 3, 4, 5], :2], centers[[0, 1, 3, 4, 5]])


def _feet_W_of(params, pose: np.ndarray, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    R_WB = rpy_to_rotation(pose[3], pose[4], pose[5])
    return (params.range_centers_B() + offset) @ R_WB.T + pose[:3]


def test_joint_targets_put_the_feet_where_asked_from_the_tilted_torso(params, bound):
    pose = plan(0.3, -0.1, 0.13, 0.05, -0.08, 0.4)
    feet_W = _feet_W_of(params, pose)
    q = analytic_ik(pose, feet_W, bound["robot"], bound["ik"]).reshape(6, 3)
    R_WB = rpy_to_rotation(pose[3], pose[4], pose[5])
    np.testing.assert_allclose(forward_kinematics(params, q) @ R_WB.T + pose[:3], feet_W, atol=1e-9)


def test_the_thesis_ccd_ik_gives_the_analytic_solution(params, bound):
    pose = plan(0.0, 0.0, 0.12, 0.02, -0.03, 0.1)
    feet_W = _feet_W_of(params, pose, (0.01, 0.0, 0.0))
    analytic = analytic_ik(pose, feet_W, bound["robot"], bound["ik"])
    ccd = ccd_ik(pose, feet_W, analytic + 0.05, bound["robot"], bound["ik"])
    assert np.max(np.abs(ccd - analytic)) > 0  # its own iterations, not the closed form
    np.testing.assert_allclose(
        forward_kinematics(params, ccd.reshape(6, 3)), forward_kinematics(params, analytic.reshape(6, 3)), atol=1e-4
    )
    # Seeded knee-down (convex), it flips to the concave branch of Eq. 2.16-2.19: the same solution.
    knee_down = analytic.copy()
    knee_down[1::3] -= 1.2
    flipped = ccd_ik(pose, feet_W, knee_down, bound["robot"], bound["ik"])
    np.testing.assert_allclose(flipped, analytic, atol=1e-3)


def test_a_generator_step_from_the_initial_stance_starts_walking(params):
    config = GeneratorConfig()
    x0 = initial_state(params, ground=0.0)
    x1 = generator_step(
        params,
        config,
        x0,
        np.array([1.0, 0.0, 0.0]),
        np.zeros(6),
        0.0,
        np.zeros(6),
        flat_map(0.0),
        torso_state(0.0, 0.0, 0.0),
    )
    L = GENERATOR_STATE
    assert x1.shape == (L.size,)
    assert x1[L.torso_plan][0] == pytest.approx(config.torso_speed * config.period)  # nobody stuck yet
    np.testing.assert_allclose(x1[L.normal], [0.0, 0.0, 1.0])
    targets = x1[L.targets].reshape(6, 3)  # computed from the pose before this step's advance
    np.testing.assert_allclose(targets[:, 0] - params.range_centers_B()[:, 0], params.range_radius)
    np.testing.assert_array_equal(x1[L.phase], 0.0)
    with pytest.raises(ValueError, match="generator.feedback 'joint_fk' needs the measured joint_state"):
        generator_step(
            params,
            GeneratorConfig(feedback="joint_fk"),
            x0,
            np.zeros(3),
            np.zeros(6),
            0.0,
            np.zeros(6),
            flat_map(0.0),
            torso_state(0.0, 0.0, 0.0),
        )


def step_map(height: float, x_step: float) -> Heightmap:
    """Ground at 0 before x_step, at `height` beyond it."""
    tiles = np.zeros((80, 80))
    xs = -2.0 + 0.05 * (np.arange(80) + 0.5)
    tiles[xs > x_step, :] = height
    return Heightmap(np.array([-2.0, -2.0]), 0.05, tiles)


@pytest.mark.parametrize(
    "lift_terrain, clears_the_step", [("lift_off", False), ("under_foot", True), ("path_max", True)]
)
def test_the_lift_height_follows_the_terrain_under_or_ahead_of_the_swinging_foot(params, lift_terrain, clears_the_step):
    settings = MovementStep(params, GeneratorConfig(lift_terrain=lift_terrain)).arrays["settings"]
    foot0 = params.range_centers_B()[0].copy()
    foot0[2] = params.foot_radius
    heightmap = step_map(0.06, foot0[0] + 0.02)  # a 6 cm step 2 cm ahead of the foot
    feet = np.tile(foot0, (6, 1))
    targets = feet.copy()
    targets[0, 0] += 0.05
    targets[0, 2] = 0.06 + params.foot_radius
    heights_over_step = []

    def watch(f, sub):
        if f[0, 0] > foot0[0] + 0.02 and sub[0] == SWING_TRANSLATE:
            heights_over_step.append(f[0, 2])

    _, _, lift_ground = _swing(params, settings, heightmap, feet, targets, np.zeros(6), 40, watch)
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


def test_joint_feedback_takes_the_feet_from_forward_kinematics_of_the_measured_joints(params, bound):
    from hexdrake.contract.frames import quaternion_to_rotation
    from hexdrake.robot.kinematics import analytic_inverse_kinematics

    yaw = 0.3
    torso = torso_state(0.2, -0.1, yaw)
    np.testing.assert_allclose(
        quaternion_to_rotation(torso[TORSO_STATE.quat_WB]), rpy_to_rotation(0, 0, yaw), atol=1e-12
    )
    feet_B = params.range_centers_B() + [0.01, -0.02, 0.0]
    joints = np.zeros(JOINT_STATE.size)
    joints[JOINT_STATE.q] = analytic_inverse_kinematics(params, feet_B).ravel()
    expected_W = feet_B @ rpy_to_rotation(0, 0, yaw).T + [0.2, -0.1, 0.12]
    fk = (bound["mount"], bound["dh"], bound["dh_trig"])
    np.testing.assert_allclose(feet_from_joints(joints, torso, *fk), expected_W, atol=1e-9)
    pose = plan(yaw=2 * np.pi)  # the plan's yaw unwrapped one turn further
    feet = np.zeros((6, 3))
    follow_measured_joints(pose, feet, joints, torso, *fk)
    assert (pose[0], pose[1]) == (0.2, -0.1) and pose[5] == pytest.approx(2 * np.pi + yaw)
    np.testing.assert_allclose(feet, expected_W, atol=1e-9)
