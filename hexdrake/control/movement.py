"""The movement generator's steps (thesis Section 2.1, Algorithms 1 and 2) as pure functions.

`generator_step` is one step of Algorithm 1 in the world frame W, composed of
the stages below in the thesis's order; each stage is a function of arrays
and settings only (no Drake), so it can be tested on fixed inputs:

  1. `register_to_measured`  slip feedback: the plan's planar pose (x, y, yaw)
                             is pulled toward the measured torso by
                             `registration_gain` per step, the commanded feet
                             move rigidly with it (posture is not disturbed);
  2. `command_in_world`      the control input (Table 2.1) in W;
  3. `foot_targets`          targets t_i on the range edge in each range
                             centre's moving direction: d for a planar command
                             (Eq. 2.3), w = (J_coxa - c) x z for a turn (Eq.
                             2.4-2.5), their sum for both; z from the heightmap;
  4. `tilt_toward_normal`    surface normal of the targets (Eq. 2.6-2.7) ->
                             torso pitch and roll, rate limited;
  5. `stuck_legs`            Section 2.1.4: stance, at the edge of the range,
                             moving direction against the foot's offset from
                             the range centre;
  6. `advance_torso`         torso translation and yaw if no leg is stuck,
                             scaled by `speed`; height by Eq. 2.1;
  7. `move_legs`             swing in three sub-phases (lift to the Eq. 2.2
                             height, translate, place), stance feet fixed in W
                             at heightmap height;
  8. `clamp_to_range`        feet kept in their leg range;
  9. `joint_targets`         analytic IK in the planned torso frame.

Thesis deviations, documented: Eq. 2.7 as printed sums (t_i - t)x(t_j - t)
over all pairs, which is zero by antisymmetry; we sum consecutive pairs around
the legs' polygon (Newell's normal), which is the area-weighted normal the
equation intends. A stance command snaps the foot down at the placing speed
rather than instantly, so joint targets stay continuous.

The state vector's layout is `hexdrake.contract.signals.GENERATOR_STATE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hexdrake.contract.frames import (
    matmul_in_order,
    quaternion_to_rotation,
    quaternion_yaw,
    rot_z,
    rpy_to_rotation,
    wrap_angle,
)
from hexdrake.contract.names import FEEDBACK
from hexdrake.contract.signals import GENERATOR_STATE, JOINT_STATE, TORSO_STATE
from hexdrake.robot.hexapod import POLYGON_ORDER, HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics, forward_kinematics, inverse_kinematics
from hexdrake.world.heightmap import Heightmap

SWING_LIFT, SWING_TRANSLATE, SWING_PLACE = 0.0, 1.0, 2.0
LIFT_TERRAIN: tuple[str, ...] = ("lift_off", "under_foot", "path_max")
#: How a step is computed: these numpy stages (the reference), hexdrake.control.compiled's kernel (the same
#: numbers to a few ulp, 45x faster per step), or "auto": the compiled kernel where it covers the config.
KERNELS: tuple[str, ...] = ("auto", "numpy", "compiled")


@dataclass
class GeneratorConfig:
    """Movement generator settings (SI units).

    period: s between generator steps (its update rate).
    speed: the thesis's speed parameter, a multiplier of the nominal rates below.
    torso_speed: m/s torso translation at speed 1.
    turn_rate: rad/s torso yaw rate at speed 1.
    swing_speed: m/s horizontal and placing speed of a swinging foot at speed 1.
    lift_speed: m/s vertical speed of the lift sub-phase at speed 1.
    height_rate: m/s at which the torso height follows Eq. 2.1.
    tilt_rate: rad/s at which torso pitch/roll follow the surface normal.
    place_threshold: m, xy distance to the target below which the swing foot
      stops translating and is placed (Algorithm 2).
    edge_margin: m, a foot this close to its range's edge is "at the edge".
    registration_gain: fraction of the plan-to-measured planar pose error
      removed per step (0 = open loop).
    tile_size: m, heightmap tile size.
    feedback: how the plan follows the robot (the slip feedback):
      "registration" the plan's planar pose is pulled toward the measured
                     torso by `registration_gain` per step, the commanded feet
                     move rigidly with it (the default, chosen by measurement:
                     docs/fidelity.md);
      "joint_fk"     Algorithm 2 line 1: every step the feet are computed from
                     the measured joint angles by forward kinematics in the
                     measured torso pose, and the planar pose is the measured one;
      "joint_fk_stance" the stance feet from forward kinematics of the measured
                     joints (where they really are, slip included), the swing
                     feet as planned, the planar pose registered as above.
    ik: "analytic" (the default: exact, the same branch as the thesis's CCD,
      ~45x cheaper) or "ccd" (Algorithm 3 itself, hexdrake.robot.kinematics).
    kernel: "auto" (the default: the compiled step of hexdrake.control.compiled
      wherever it covers feedback and ik, these numpy stages elsewhere),
      "numpy" (always these stages, the reference) or "compiled" (refused where
      it does not cover the config).
    lift_terrain: which terrain height h_t the Eq. 2.2 lift height uses:
      "lift_off"   sampled under the foot when the swing starts and held (the
                   default; Eq. 2.2 read literally);
      "under_foot" sampled under the moving foot at every step, and the foot
                   rises before it moves on whenever it is below that height
                   (Algorithm 2's per-step "foot height < required" check);
      "path_max"   as "under_foot", with h_t the highest heightmap point on the
                   straight path from the foot to its target.
    """

    period: float = 0.02
    speed: float = 1.0
    torso_speed: float = 0.08
    turn_rate: float = 0.35
    swing_speed: float = 0.45
    lift_speed: float = 0.35
    height_rate: float = 0.08
    tilt_rate: float = 0.5
    place_threshold: float = 0.015
    edge_margin: float = 0.002
    registration_gain: float = 0.1
    tile_size: float = 0.03
    feedback: Literal["registration", "joint_fk", "joint_fk_stance"] = "registration"
    lift_terrain: Literal["lift_off", "under_foot", "path_max"] = "lift_off"
    ik: Literal["analytic", "ccd"] = "analytic"
    kernel: Literal["auto", "numpy", "compiled"] = "auto"

    def __post_init__(self) -> None:
        if not 0 < self.period <= 0.1:
            raise ValueError(f"generator.period: must be in (0, 0.1] s, got {self.period}")
        if not 0 < self.speed <= 5:
            raise ValueError(f"generator.speed: must be in (0, 5], got {self.speed}")
        for name in ("torso_speed", "turn_rate", "swing_speed", "lift_speed", "height_rate", "tilt_rate",
                     "place_threshold", "tile_size"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"generator.{name}: must be a finite number > 0, got {value}")
        if not (math.isfinite(self.edge_margin) and self.edge_margin >= 0):
            raise ValueError(f"generator.edge_margin: must be a finite number >= 0, got {self.edge_margin}")
        if not 0 <= self.registration_gain <= 1:
            raise ValueError(f"generator.registration_gain: must be in [0, 1], got {self.registration_gain}")
        if self.feedback not in FEEDBACK:
            raise ValueError(f"generator.feedback: {self.feedback!r} is not one of {list(FEEDBACK)}")
        if self.ik not in ("analytic", "ccd"):
            raise ValueError(f"generator.ik: {self.ik!r} is not one of ['analytic', 'ccd']")
        if self.kernel not in KERNELS:
            raise ValueError(f"generator.kernel: {self.kernel!r} is not one of {list(KERNELS)}")
        if self.kernel == "compiled" and not self.compiled_kernel_covers():
            raise ValueError(f"generator.kernel: 'compiled' covers feedback 'registration' with ik 'analytic'; "
                             f"got feedback {self.feedback!r}, ik {self.ik!r} (use kernel 'numpy')")
        if self.lift_terrain not in LIFT_TERRAIN:
            raise ValueError(f"generator.lift_terrain: {self.lift_terrain!r} is not one of {list(LIFT_TERRAIN)}")


    def compiled_kernel_covers(self) -> bool:
        """Whether hexdrake.control.compiled computes this config's step (else only these numpy stages do)."""
        return self.feedback == "registration" and self.ik == "analytic"

    def uses_compiled_kernel(self) -> bool:
        """Whether a step runs hexdrake.control.compiled's kernel ("auto": wherever it covers the config)."""
        return self.kernel == "compiled" or (self.kernel == "auto" and self.compiled_kernel_covers())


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
    n = np.array([(a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]).sum(), (a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]).sum(),
                  (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()])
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


def follow_measured_joints(pose: PlanarPose, feet_W: np.ndarray, joint_state: np.ndarray,
                           torso_state: np.ndarray, params: HexapodParams) -> None:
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
    return np.column_stack([x + cy * centers_B[:, 0] - sy * centers_B[:, 1],
                            y + sy * centers_B[:, 0] + cy * centers_B[:, 1]])


def turn_directions_B(params: HexapodParams) -> np.ndarray:
    """(6, 2) unit xy of w = (J_coxa - c) x z_world (Eq. 2.4) in B: where a range centre moves when turning left."""
    J = np.asarray(params.coxa_positions, dtype=float)[:, :2]
    c = params.range_centers_B()[:, :2]
    w = np.column_stack([J[:, 1] - c[:, 1], -(J[:, 0] - c[:, 0])])
    return w / np.maximum(np.hypot(w[:, 0], w[:, 1]), 1e-12)[:, None]


def range_center_motion(turn_dirs_B: np.ndarray, yaw: float, d_W: np.ndarray,
                        turn: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How each range centre moves under the command: (motion (6,2), unit direction (6,2), moving (6,) bool).

    motion = d + turn * w/|w| (Eq. 2.3 and Eq. 2.4-2.5; a planar direction and a turn together add).
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    tangential = np.column_stack([cy * turn_dirs_B[:, 0] - sy * turn_dirs_B[:, 1],
                                  sy * turn_dirs_B[:, 0] + cy * turn_dirs_B[:, 1]])
    motion = d_W[None, :] + turn * tangential
    motion_norm = np.hypot(motion[:, 0], motion[:, 1])
    moving = motion_norm > 1e-9
    unit = np.where(moving[:, None], motion / np.maximum(motion_norm, 1e-9)[:, None], 0.0)
    return motion, unit, moving


def foot_targets(centers_xy: np.ndarray, unit: np.ndarray, radius: float, heightmap: Heightmap,
                 foot_radius: float) -> tuple[np.ndarray, np.ndarray]:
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


def stuck_legs(feet_W: np.ndarray, centers_xy: np.ndarray, motion: np.ndarray, moving: np.ndarray,
               phase: np.ndarray, radius: float, edge_margin: float) -> np.ndarray:
    """Stage 5, Section 2.1.4: (6,) bool, a stance leg at its range's edge whose centre moves away from it."""
    offset = feet_W[:, :2] - centers_xy
    offset_norm = np.hypot(offset[:, 0], offset[:, 1])
    at_edge = offset_norm >= radius - edge_margin
    against = (motion[:, 0] * offset[:, 0] + motion[:, 1] * offset[:, 1]) < 0
    stance = phase < 0.5
    return stance & at_edge & against & moving


def advance_torso(pose: PlanarPose, any_stuck: bool, d_W: np.ndarray, turn: float, height_goal: float,
                  config: GeneratorConfig) -> None:
    """Stage 6, in place: translate and turn unless a leg is stuck; height toward Eq. 2.1's, rate limited."""
    dt = config.period
    if not any_stuck:
        step = config.speed * dt
        pose.x += step * config.torso_speed * d_W[0]
        pose.y += step * config.torso_speed * d_W[1]
        pose.yaw += step * config.turn_rate * turn
    max_dz = config.height_rate * dt
    pose.z += _clamp(height_goal - pose.z, -max_dz, max_dz)


def move_legs(feet_W: np.ndarray, phase: np.ndarray, subphase: np.ndarray, lift_ground: np.ndarray,
              gait_phase: np.ndarray, leg_lift_offset: np.ndarray, targets_W: np.ndarray, heightmap: Heightmap,
              params: HexapodParams, config: GeneratorConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
        lift_ground = np.where(commanded_swing, highest_on_path(heightmap, feet_W[:, :2], targets_W[:, :2]),
                               lift_ground)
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


def joint_targets(params: HexapodParams, feet_W: np.ndarray, pose: PlanarPose, ik: str = "analytic",
                  q_previous: np.ndarray | None = None) -> np.ndarray:
    """Stage 9: (6, 3) joint angles placing the feet at feet_W with the torso at the planned pose.

    ik "ccd" runs the thesis's CCD (Algorithm 3) from the previous targets `q_previous`.
    """
    R_WB = rpy_to_rotation(pose.roll, pose.pitch, pose.yaw)
    feet_B = matmul_in_order(feet_W - (pose.x, pose.y, pose.z), R_WB)
    if ik == "ccd":
        return inverse_kinematics(params, feet_B, q_init=q_previous)
    return analytic_inverse_kinematics(params, feet_B)


# -------------------------------------------------------------- one step
def initial_state(params: HexapodParams, ground: float,
                  xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  feet_B: np.ndarray | None = None) -> np.ndarray:
    """The stance at torso (x, y, yaw), the torso `default_torso_height` above `ground` (GENERATOR_STATE): the
    nominal stance over flat ground, or the feet at `feet_B` (6, 3) m in B (a stance on the terrain,
    `stance_on_terrain`)."""
    L = GENERATOR_STATE
    centers_B = params.range_centers_B() if feet_B is None else np.asarray(feet_B, dtype=float)
    x0 = np.zeros(L.size)
    x, y, yaw = xy_yaw
    z = ground + params.default_torso_height
    x0[L.torso_plan] = [x, y, z, 0.0, 0.0, yaw]
    feet_W = matmul_in_order(centers_B, rot_z(yaw).T) + np.array([x, y, z])
    x0[L.feet] = feet_W.ravel()
    x0[L.targets] = feet_W.ravel()
    x0[L.normal] = [0.0, 0.0, 1.0]
    x0[L.lift_ground] = ground
    x0[L.q_target] = analytic_inverse_kinematics(params, centers_B).ravel()
    return x0


def stance_on_terrain(params: HexapodParams, heights_at_feet: np.ndarray) -> tuple[float, np.ndarray]:
    """A standing stance whose feet rest on the terrain: each foot at its nominal x, y (torso at the origin, yaw 0)
    with the sphere on the ground under it (`heights_at_feet` (6,) m), the torso `default_torso_height` above their
    mean ground (Eq. 2.1). Returns that mean ground (m) and the feet in B (6, 3) m."""
    heights = np.asarray(heights_at_feet, dtype=float)
    mean_ground = float(heights.mean())
    feet_B = params.range_centers_B().copy()
    feet_B[:, 2] = heights - mean_ground - params.default_torso_height + params.foot_radius
    return mean_ground, feet_B


def generator_step(params: HexapodParams, config: GeneratorConfig, x: np.ndarray, command: np.ndarray,
                   gait_phase: np.ndarray, torso_height_offset: float, leg_lift_offset: np.ndarray,
                   heightmap: Heightmap, torso_state: np.ndarray, centers_B: np.ndarray | None = None,
                   turn_dirs_B: np.ndarray | None = None, joint_state: np.ndarray | None = None) -> np.ndarray:
    """One generator step (Algorithm 1): the next GENERATOR_STATE from the state and the inputs.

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
    phase, subphase, lift_ground = move_legs(feet, x[L.phase].copy(), x[L.swing_subphase].copy(),
                                             x[L.lift_ground].copy(), gait_phase, leg_lift_offset, targets,
                                             heightmap, params, config)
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
