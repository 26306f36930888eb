"""The movement generator's step in numpy, stage by stage: the oracle the library's compiled stages
(hexdrake.control.stages) are tested against at every tick of real episodes (tests/test_compiled.py), and the
reference bench/ times them against. Each stage is the thesis's step written in arrays, in the order of
Algorithm 1 (the stages' list and equations: hexdrake.control.movement's docstring).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexdrake.contract.frames import (
    matmul_in_order,
    quaternion_to_rotation,
    quaternion_yaw,
    rpy_to_rotation,
    wrap_angle,
)
from hexdrake.contract.signals import GENERATOR_STATE, JOINT_STATE, TORSO_STATE
from hexdrake.control.movement import SWING_LIFT, SWING_PLACE, SWING_TRANSLATE, GeneratorConfig, turn_directions_B
from hexdrake.robot.hexapod import POLYGON_ORDER, HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics, forward_kinematics, inverse_kinematics
from hexdrake.world.heightmap import Heightmap


@dataclass
class PlanarPose:
    """The plan's torso pose: x, y, z (m) in W, roll, pitch, yaw (rad)."""

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float


def _clamp(value: float, low: float, high: float) -> float:
    return low if value < low else (high if value > high else value)


def newell_normal(points: np.ndarray) -> np.ndarray:
    """Eq. 2.6-2.7 (see module doc): unit normal of the polygon `points` (n,3), z >= 0."""
    a = points - points.mean(axis=0)
    b = np.concatenate([a[1:], a[:1]])
    n = np.array(
        [
            (a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]).sum(),
            (a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]).sum(),
            (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(),
        ]
    )
    norm = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    if norm < 1e-12:
        return np.array([0.0, 0.0, 1.0])
    n = n / norm
    return n if n[2] >= 0 else -n


# ------------------------------------------------------------------ stages
def register_to_measured(pose: PlanarPose, feet_W: np.ndarray, torso_state: np.ndarray, gain: float) -> None:
    """Stage 1, in place: pull (x, y, yaw) toward the measured torso by `gain`, feet rigidly with it."""
    if gain <= 0:
        return
    yaw_measured = quaternion_yaw(torso_state[TORSO_STATE.quat_WB])
    dyaw = gain * wrap_angle(yaw_measured - pose.yaw)
    p_measured = torso_state[TORSO_STATE.p_WB]
    ddx, ddy = gain * (float(p_measured[0]) - pose.x), gain * (float(p_measured[1]) - pose.y)
    c, s = math.cos(dyaw), math.sin(dyaw)
    rel_x, rel_y = feet_W[:, 0] - pose.x, feet_W[:, 1] - pose.y
    feet_W[:, 0] = pose.x + ddx + c * rel_x - s * rel_y
    feet_W[:, 1] = pose.y + ddy + s * rel_x + c * rel_y
    pose.x, pose.y, pose.yaw = pose.x + ddx, pose.y + ddy, pose.yaw + dyaw


def feet_from_joints(params: HexapodParams, joint_state: np.ndarray, torso_state: np.ndarray) -> np.ndarray:
    """(6, 3) foot points in W from the measured joint angles (FK, Eq. 2.8-2.10) and the measured torso pose."""
    feet_B = forward_kinematics(params, joint_state[JOINT_STATE.q].reshape(6, 3))
    R_WB = quaternion_to_rotation(torso_state[TORSO_STATE.quat_WB])
    return matmul_in_order(feet_B, R_WB.T) + torso_state[TORSO_STATE.p_WB]


def follow_measured_joints(
    pose: PlanarPose, feet_W: np.ndarray, joint_state: np.ndarray, torso_state: np.ndarray, params: HexapodParams
) -> None:
    """Stage 1 with feedback "joint_fk", in place: feet from FK of the measured joints, planar pose measured."""
    feet_W[:] = feet_from_joints(params, joint_state, torso_state)
    p_measured = torso_state[TORSO_STATE.p_WB]
    pose.x, pose.y = float(p_measured[0]), float(p_measured[1])
    pose.yaw = pose.yaw + wrap_angle(quaternion_yaw(torso_state[TORSO_STATE.quat_WB]) - pose.yaw)


def command_in_world(command: np.ndarray, yaw: float) -> tuple[np.ndarray, float]:
    """Stage 2: the planar direction d_W (2,) in W (abs(d) <= 1) and the turn in [-1, 1] of a Table 2.1 input."""
    dx, dy = float(command[0]), float(command[1])
    norm = math.hypot(dx, dy)
    if norm > 1.0:
        dx, dy = dx / norm, dy / norm
    turn = _clamp(float(command[2]), -1.0, 1.0)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([cy * dx - sy * dy, sy * dx + cy * dy]), turn


def range_centers_W(centers_B: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """(6, 2) range centres in W; horizontal placement uses yaw only (the range cylinder is vertical)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.column_stack(
        [x + cy * centers_B[:, 0] - sy * centers_B[:, 1], y + sy * centers_B[:, 0] + cy * centers_B[:, 1]]
    )


def range_center_motion(
    turn_dirs_B: np.ndarray, yaw: float, d_W: np.ndarray, turn: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How each range centre moves under the command: (motion (6,2), unit direction (6,2), moving (6,) bool).

    motion = d + turn * w/|w| (Eq. 2.3 and Eq. 2.4-2.5; a planar direction and a turn together add).
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    tangential = np.column_stack(
        [cy * turn_dirs_B[:, 0] - sy * turn_dirs_B[:, 1], sy * turn_dirs_B[:, 0] + cy * turn_dirs_B[:, 1]]
    )
    motion = d_W[None, :] + turn * tangential
    motion_norm = np.hypot(motion[:, 0], motion[:, 1])
    moving = motion_norm > 1e-9
    unit = np.where(moving[:, None], motion / np.maximum(motion_norm, 1e-9)[:, None], 0.0)
    return motion, unit, moving


def foot_targets(
    centers_xy: np.ndarray, unit: np.ndarray, radius: float, heightmap: Heightmap, foot_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Stage 3, Eq. 2.3 / 2.5: targets (6,3) on the range edge in the moving direction (the centre when still).

    Returns (targets_W, ground height under each target).
    """
    targets = np.empty((6, 3))
    targets[:, :2] = centers_xy + radius * unit
    target_ground = heightmap.sample(targets[:, :2])
    targets[:, 2] = target_ground + foot_radius
    return targets, target_ground


def tilt_toward_normal(pose: PlanarPose, targets_W: np.ndarray, max_step: float) -> np.ndarray:
    """Stage 4, in place, Eq. 2.6-2.7: pitch and roll step (at most `max_step` rad) toward the targets' normal.

    Returns the unit normal.
    """
    normal = newell_normal(targets_W[POLYGON_ORDER])
    cy, sy = math.cos(pose.yaw), math.sin(pose.yaw)
    n_yaw = np.array([cy * normal[0] + sy * normal[1], -sy * normal[0] + cy * normal[1], normal[2]])
    pitch_goal = np.arctan2(n_yaw[0], n_yaw[2])
    roll_goal = -math.asin(_clamp(float(n_yaw[1]), -1.0, 1.0))
    pose.pitch += _clamp(float(pitch_goal) - pose.pitch, -max_step, max_step)
    pose.roll += _clamp(roll_goal - pose.roll, -max_step, max_step)
    return normal


def stuck_legs(
    feet_W: np.ndarray,
    centers_xy: np.ndarray,
    motion: np.ndarray,
    moving: np.ndarray,
    phase: np.ndarray,
    radius: float,
    edge_margin: float,
) -> np.ndarray:
    """Stage 5, Section 2.1.4: (6,) bool, a stance leg at its range's edge whose centre moves away from it."""
    offset = feet_W[:, :2] - centers_xy
    offset_norm = np.hypot(offset[:, 0], offset[:, 1])
    at_edge = offset_norm >= radius - edge_margin
    against = (motion[:, 0] * offset[:, 0] + motion[:, 1] * offset[:, 1]) < 0
    stance = phase < 0.5
    return stance & at_edge & against & moving


def advance_torso(
    pose: PlanarPose, any_stuck: bool, d_W: np.ndarray, turn: float, height_goal: float, config: GeneratorConfig
) -> None:
    """Stage 6, in place: translate and turn unless a leg is stuck; height toward Eq. 2.1's, rate limited."""
    dt = config.period
    if not any_stuck:
        step = config.speed * dt
        pose.x += step * config.torso_speed * d_W[0]
        pose.y += step * config.torso_speed * d_W[1]
        pose.yaw += step * config.turn_rate * turn
    max_dz = config.height_rate * dt
    pose.z += _clamp(height_goal - pose.z, -max_dz, max_dz)


def move_legs(
    feet_W: np.ndarray,
    phase: np.ndarray,
    subphase: np.ndarray,
    lift_ground: np.ndarray,
    gait_phase: np.ndarray,
    leg_lift_offset: np.ndarray,
    targets_W: np.ndarray,
    heightmap: Heightmap,
    params: HexapodParams,
    config: GeneratorConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage 7, Algorithm 2: feet_W moved in place; returns the new (phase, subphase, lift_ground).

    A leg commanded to swing starts with the lift sub-phase, rising to the Eq. 2.2
    height h_t + h_d + h_i (h_t sampled under the foot at lift-off), then translates
    toward its target at that height and is placed once within `place_threshold`.
    A stance foot stays where it is in W, at the heightmap's height.
    """
    foot_r = params.foot_radius
    commanded_swing = np.asarray(gait_phase) > 0.5
    starting = commanded_swing & ~(phase > 0.5)
    subphase = np.where(starting, SWING_LIFT, subphase)
    ground_under = heightmap.sample(feet_W[:, :2])
    per_step = config.lift_terrain != "lift_off"
    if config.lift_terrain == "lift_off":
        lift_ground = np.where(starting, ground_under, lift_ground)
    elif config.lift_terrain == "under_foot":
        lift_ground = np.where(commanded_swing, ground_under, lift_ground)
    else:
        lift_ground = np.where(
            commanded_swing, highest_on_path(heightmap, feet_W[:, :2], targets_W[:, :2]), lift_ground
        )
    phase = commanded_swing.astype(float)
    swing_step = config.speed * config.swing_speed * config.period
    lift_step = config.speed * config.lift_speed * config.period
    lift_height = lift_ground + params.default_leg_lift + np.asarray(leg_lift_offset) + foot_r  # Eq. 2.2
    for i in range(6):
        foot = feet_W[i]
        if commanded_swing[i]:
            if subphase[i] == SWING_LIFT:
                foot[2] = min(foot[2] + lift_step, max(lift_height[i], foot[2]))
                if foot[2] >= lift_height[i] - 1e-9:
                    subphase[i] = SWING_TRANSLATE
            elif per_step and subphase[i] == SWING_TRANSLATE and foot[2] < lift_height[i] - 1e-9:
                # Algorithm 2: below the required height, rise before moving on.
                foot[2] = min(foot[2] + lift_step, lift_height[i])
                continue
            if subphase[i] >= SWING_TRANSLATE:
                dxy = targets_W[i, :2] - foot[:2]
                dist_xy = math.hypot(dxy[0], dxy[1])
                if subphase[i] == SWING_TRANSLATE and dist_xy >= config.place_threshold:
                    move = min(swing_step, dist_xy)
                    foot[:2] += dxy * (move / dist_xy)
                    foot[2] += _clamp(lift_height[i] - foot[2], -lift_step, lift_step)
                else:
                    subphase[i] = SWING_PLACE
                    delta = targets_W[i] - foot
                    dist = math.sqrt(delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2])
                    if dist > 0:
                        foot += delta * (min(swing_step, dist) / dist)
        else:
            ground = ground_under[i] + foot_r
            foot[2] += _clamp(ground - foot[2], -swing_step, swing_step)
    return phase, subphase, lift_ground


def highest_on_path(heightmap: Heightmap, start_xy: np.ndarray, end_xy: np.ndarray) -> np.ndarray:
    """(6,) the highest heightmap value on each straight segment start -> end, sampled every half tile."""
    length = np.hypot(*(end_xy - start_xy).T)
    count = int(np.ceil(length.max() / (0.5 * heightmap.tile_size))) + 1
    s = np.linspace(0.0, 1.0, max(count, 2))
    points = start_xy[:, None, :] + s[None, :, None] * (end_xy - start_xy)[:, None, :]
    return heightmap.sample(points.reshape(-1, 2)).reshape(len(start_xy), -1).max(axis=1)


def clamp_to_range(feet_W: np.ndarray, centers_xy: np.ndarray, radius: float) -> None:
    """Stage 8, in place: a foot farther than `radius` from its range centre (horizontally) is pulled back."""
    offset = feet_W[:, :2] - centers_xy
    offset_norm = np.hypot(offset[:, 0], offset[:, 1])
    too_far = offset_norm > radius
    if too_far.any():
        feet_W[too_far, :2] = centers_xy[too_far] + offset[too_far] * (radius / offset_norm[too_far])[:, None]


def joint_targets(
    params: HexapodParams,
    feet_W: np.ndarray,
    pose: PlanarPose,
    ik: str = "analytic",
    q_previous: np.ndarray | None = None,
) -> np.ndarray:
    """Stage 9: (6, 3) joint angles placing the feet at feet_W with the torso at the planned pose.

    ik "ccd" runs the thesis's CCD (Algorithm 3) from the previous targets `q_previous`.
    """
    R_WB = rpy_to_rotation(pose.roll, pose.pitch, pose.yaw)
    feet_B = matmul_in_order(feet_W - (pose.x, pose.y, pose.z), R_WB)
    if ik == "ccd":
        return inverse_kinematics(params, feet_B, q_init=q_previous)
    return analytic_inverse_kinematics(params, feet_B)


def generator_step(
    params: HexapodParams,
    config: GeneratorConfig,
    x: np.ndarray,
    command: np.ndarray,
    gait_phase: np.ndarray,
    torso_height_offset: float,
    leg_lift_offset: np.ndarray,
    heightmap: Heightmap,
    torso_state: np.ndarray,
    centers_B: np.ndarray | None = None,
    turn_dirs_B: np.ndarray | None = None,
    joint_state: np.ndarray | None = None,
) -> np.ndarray:
    """One generator step (Algorithm 1) in numpy: the next GENERATOR_STATE from the state and the inputs.

    `centers_B` and `turn_dirs_B` (range centres and Eq. 2.4 directions in B) are derived from `params`
    when not given; the LeafSystem passes them precomputed. `joint_state` is needed by the "joint_fk" feedbacks.
    """
    L = GENERATOR_STATE
    centers_B = params.range_centers_B() if centers_B is None else centers_B
    turn_dirs_B = turn_directions_B(params) if turn_dirs_B is None else turn_dirs_B
    radius = params.range_radius
    pose = PlanarPose(*x[L.torso_plan].tolist())
    feet = x[L.feet].reshape(6, 3).copy()

    if config.feedback != "registration" and joint_state is None:
        raise ValueError(f"generator.feedback {config.feedback!r} needs the measured joint_state")
    if config.feedback == "joint_fk":
        follow_measured_joints(pose, feet, joint_state, torso_state, params)
    else:
        register_to_measured(pose, feet, torso_state, config.registration_gain)
        if config.feedback == "joint_fk_stance":
            stance = x[L.phase] < 0.5
            feet[stance] = feet_from_joints(params, joint_state, torso_state)[stance]
    d_W, turn = command_in_world(command, pose.yaw)
    centers_xy = range_centers_W(centers_B, pose.x, pose.y, pose.yaw)
    motion, unit, moving = range_center_motion(turn_dirs_B, pose.yaw, d_W, turn)
    targets, target_ground = foot_targets(centers_xy, unit, radius, heightmap, params.foot_radius)
    normal = tilt_toward_normal(pose, targets, config.tilt_rate * config.period)
    stuck = stuck_legs(feet, centers_xy, motion, moving, x[L.phase], radius, config.edge_margin)
    height_goal = float(target_ground.mean()) + params.default_torso_height + torso_height_offset  # Eq. 2.1
    advance_torso(pose, bool(stuck.any()), d_W, turn, height_goal, config)
    phase, subphase, lift_ground = move_legs(
        feet,
        x[L.phase].copy(),
        x[L.swing_subphase].copy(),
        x[L.lift_ground].copy(),
        gait_phase,
        leg_lift_offset,
        targets,
        heightmap,
        params,
        config,
    )
    clamp_to_range(feet, centers_xy, radius)
    q = joint_targets(params, feet, pose, config.ik, x[L.q_target].reshape(6, 3))

    new = x.copy()
    new[L.torso_plan] = [pose.x, pose.y, pose.z, pose.roll, pose.pitch, pose.yaw]
    new[L.feet] = feet.ravel()
    new[L.targets] = targets.ravel()
    new[L.phase] = phase
    new[L.swing_subphase] = subphase
    new[L.stuck] = stuck
    new[L.distance] = np.sqrt(((feet - targets) ** 2).sum(axis=1))
    new[L.lift_ground] = lift_ground
    new[L.normal] = normal
    new[L.q_target] = q.ravel()
    return new
