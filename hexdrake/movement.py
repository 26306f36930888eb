"""The movement generator (thesis Section 2.1, Algorithms 1 and 2) as a Drake LeafSystem.

Every `period` seconds it performs one generator step in the world frame W:
  1. foot targets t_i from the control input (Eq. 2.3, Eq. 2.4-2.5; a combined
     planar direction plus turn uses the direction each range centre moves in),
     z from the heightmap;
  2. surface normal from the targets (Eq. 2.6-2.7) -> torso pitch and roll;
  3. stuck legs (Section 2.1.4: stance, at the edge of the range, moving
     direction against the foot's offset from the range centre);
  4. if no leg is stuck: torso translation and yaw from the control input,
     scaled by `speed`;
  5. torso height, Eq. 2.1 (mean target height + h_d + h_i);
  6. legs: swing in three sub-phases (lift to Eq. 2.2 height, translate,
     place), stance feet fixed in W at heightmap height, clamped to the leg
     range; analytic IK to 18 joint targets.

Feedback from the robot (slip): the plan's planar torso pose (x, y, yaw) is
pulled toward the measured one by `registration_gain` per step, and the
commanded feet move rigidly with it, so a robot that slips or is blocked does
not let its plan run away from reality; posture (feet relative to the torso)
is not disturbed by the correction.

Thesis deviations, documented: Eq. 2.7 as printed sums (t_i - t)x(t_j - t)
over all pairs, which is zero by antisymmetry; we sum consecutive pairs around
the legs' polygon (Newell's normal), which is the area-weighted normal the
equation intends. A stance command snaps the foot down at the placing speed
rather than instantly, so joint targets stay continuous.

Ports
  inputs
    command (3)              [dx, dy, turn]: planar direction in the torso's
                             yaw frame (|d| <= 1) and turn in [-1, 1] (+1 left),
                             Table 2.1.
    gait_phase (6)           per leg, > 0.5 = swing, else stance.
    torso_height_offset (1)  m, h_i of Eq. 2.1.
    leg_lift_offset (6)      m, h_i of Eq. 2.2 per leg.
    heightmap                abstract `Heightmap`.
    torso_state (13)         measured, see hexdrake.plant.
  outputs
    joint_position_target (18)  rad, leg-major.
    generator_state (N)         the whole discrete state, layout `StateLayout`.
    gait_phase_state (6), stuck (6), distance_to_target (6) m,
    surface_normal (3), foot_target_W (18) m, foot_W (18) m, torso_plan (6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from hexdrake.heightmap import Heightmap
from hexdrake.hexapod import HexapodParams
from hexdrake.kinematics import analytic_inverse_kinematics

SWING_LIFT, SWING_TRANSLATE, SWING_PLACE = 0.0, 1.0, 2.0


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

    def __post_init__(self) -> None:
        if not 0 < self.period <= 0.1:
            raise ValueError(f"generator.period: must be in (0, 0.1] s, got {self.period}")
        if not 0 < self.speed <= 5:
            raise ValueError(f"generator.speed: must be in (0, 5], got {self.speed}")
        for name in ("torso_speed", "turn_rate", "swing_speed", "lift_speed", "height_rate", "tilt_rate",
                     "place_threshold", "tile_size"):
            if not getattr(self, name) > 0:
                raise ValueError(f"generator.{name}: must be > 0, got {getattr(self, name)}")
        if not 0 <= self.registration_gain <= 1:
            raise ValueError(f"generator.registration_gain: must be in [0, 1], got {self.registration_gain}")


class StateLayout:
    """Slices of the generator's discrete state vector (units in brackets)."""

    torso_plan = slice(0, 6)  # [x, y, z (m), roll, pitch, yaw (rad)] of the planned torso in W
    feet = slice(6, 24)  # commanded foot points in W (m), leg-major xyz
    targets = slice(24, 42)  # foot targets t_i in W (m)
    phase = slice(42, 48)  # 1 swing, 0 stance
    swing_subphase = slice(48, 54)  # 0 lift, 1 translate, 2 place
    stuck = slice(54, 60)  # 1 stuck
    distance = slice(60, 66)  # |foot - target| (m)
    lift_ground = slice(66, 72)  # h_t of Eq. 2.2 sampled when the lift began (m)
    normal = slice(72, 75)  # surface normal (unit)
    q_target = slice(75, 93)  # joint targets (rad)
    size = 93


def _clamp(value: float, low: float, high: float) -> float:
    return low if value < low else (high if value > high else value)


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quaternion_to_rpy(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) rad of a unit quaternion [w, x, y, z], the inverse of `torso_rotation`."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def torso_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_WB = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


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


# Legs ordered around the body polygon (counter-clockwise seen from above): lf, lm, lr, rr, rm, rf.
_POLYGON_ORDER = np.array([0, 1, 2, 5, 4, 3])


class MovementGenerator(LeafSystem):
    """Algorithms 1-2 of the thesis; see the module docstring for ports and layout."""

    def __init__(self, params: HexapodParams, config: GeneratorConfig):
        super().__init__()
        self.params = params
        self.config = config
        self._centers_B = params.range_centers_B()
        self._radius = params.range_radius
        self.command_port = self.DeclareVectorInputPort("command", 3)
        self.gait_phase_port = self.DeclareVectorInputPort("gait_phase", 6)
        self.torso_height_offset_port = self.DeclareVectorInputPort("torso_height_offset", 1)
        self.leg_lift_offset_port = self.DeclareVectorInputPort("leg_lift_offset", 6)
        self.heightmap_port = self.DeclareAbstractInputPort("heightmap", AbstractValue.Make(Heightmap(
            np.zeros(2), 1.0, np.zeros((1, 1)))))
        self.torso_state_port = self.DeclareVectorInputPort("torso_state", 13)
        self._state_index = self.DeclareDiscreteState(self.initial_state(0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._update)
        L = StateLayout
        self.generator_state_port = self.DeclareStateOutputPort("generator_state", self._state_index)
        self.joint_target_port = self._slice_output("joint_position_target", L.q_target)
        self._slice_output("gait_phase_state", L.phase)
        self._slice_output("stuck", L.stuck)
        self._slice_output("distance_to_target", L.distance)
        self._slice_output("surface_normal", L.normal)
        self._slice_output("foot_target_W", L.targets)
        self._slice_output("foot_W", L.feet)
        self._slice_output("torso_plan", L.torso_plan)

    def _slice_output(self, name: str, where: slice):
        size = where.stop - where.start

        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(context.get_discrete_state(self._state_index).value()[where])

        return self.DeclareVectorOutputPort(name, size, calc,
                                            prerequisites_of_calc={self.xd_ticket()})

    # ------------------------------------------------------------- state
    def initial_state(self, ground: float, xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """The nominal stance over flat ground at height `ground`, torso at (x, y, yaw)."""
        L = StateLayout
        p = self.params
        x0 = np.zeros(L.size)
        x, y, yaw = xy_yaw
        z = ground + p.default_torso_height
        x0[L.torso_plan] = [x, y, z, 0.0, 0.0, yaw]
        feet_W = (_rot_z(yaw) @ self._centers_B.T).T + np.array([x, y, z])
        x0[L.feet] = feet_W.ravel()
        x0[L.targets] = feet_W.ravel()
        x0[L.normal] = [0.0, 0.0, 1.0]
        x0[L.lift_ground] = ground
        x0[L.q_target] = analytic_inverse_kinematics(self.params, self._centers_B).ravel()
        return x0

    def set_initial_state(self, context, ground: float, xy_yaw=(0.0, 0.0, 0.0)) -> None:
        context.SetDiscreteState(self._state_index, self.initial_state(ground, xy_yaw))

    # ------------------------------------------------------------ update
    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state_index).value()
        new = self.step(
            x,
            self.command_port.Eval(context),
            self.gait_phase_port.Eval(context),
            float(self.torso_height_offset_port.Eval(context)[0]),
            self.leg_lift_offset_port.Eval(context),
            self.heightmap_port.Eval(context),
            self.torso_state_port.Eval(context),
        )
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)

    def step(self, x: np.ndarray, command: np.ndarray, gait_phase: np.ndarray, torso_height_offset: float,
             leg_lift_offset: np.ndarray, heightmap: Heightmap, torso_state: np.ndarray) -> np.ndarray:
        """One generator step (Algorithm 1); pure function of the state and inputs."""
        L = StateLayout
        cfg = self.config
        p = self.params
        dt = cfg.period
        r = self._radius
        foot_r = p.foot_radius
        x = x.copy()
        px, py, pz, roll, pitch, yaw = x[L.torso_plan].tolist()
        feet = x[L.feet].reshape(6, 3).copy()
        phase = x[L.phase].copy()
        sub = x[L.swing_subphase].copy()
        lift_ground = x[L.lift_ground].copy()

        # Slip feedback: register the plan's planar pose to the measured torso (module doc).
        if cfg.registration_gain > 0:
            qw, qx, qy, qz = torso_state[3:7].tolist()
            yaw_measured = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
            gain = cfg.registration_gain
            dyaw = gain * ((yaw_measured - yaw + math.pi) % (2 * math.pi) - math.pi)
            ddx, ddy = gain * (float(torso_state[0]) - px), gain * (float(torso_state[1]) - py)
            c, s = math.cos(dyaw), math.sin(dyaw)
            rel_x, rel_y = feet[:, 0] - px, feet[:, 1] - py
            feet[:, 0] = px + ddx + c * rel_x - s * rel_y
            feet[:, 1] = py + ddy + s * rel_x + c * rel_y
            px, py, yaw = px + ddx, py + ddy, yaw + dyaw

        # Control input (Table 2.1), in the torso's yaw frame -> W.
        dx, dy = float(command[0]), float(command[1])
        norm = math.hypot(dx, dy)
        if norm > 1.0:
            dx, dy = dx / norm, dy / norm
        turn = _clamp(float(command[2]), -1.0, 1.0)
        cy, sy = math.cos(yaw), math.sin(yaw)
        d_W = np.array([cy * dx - sy * dy, sy * dx + cy * dy])

        # Range centres in W (horizontal placement uses yaw only: the range cylinder is vertical).
        centers_xy = np.column_stack([px + cy * self._centers_B[:, 0] - sy * self._centers_B[:, 1],
                                      py + sy * self._centers_B[:, 0] + cy * self._centers_B[:, 1]])
        # How each range centre moves under the command: translation plus rotation about the torso.
        radial = centers_xy - (px, py)
        radial_norm = np.maximum(np.hypot(radial[:, 0], radial[:, 1]), 1e-9)
        tangential = np.column_stack([-radial[:, 1], radial[:, 0]]) / radial_norm[:, None]
        motion = d_W[None, :] + turn * tangential
        motion_norm = np.hypot(motion[:, 0], motion[:, 1])
        moving = motion_norm > 1e-9
        unit = np.where(moving[:, None], motion / np.maximum(motion_norm, 1e-9)[:, None], 0.0)
        # Eq. 2.3 / 2.5: targets on the range edge in the moving direction (the centre for Nothing).
        targets = np.empty((6, 3))
        targets[:, :2] = centers_xy + r * unit
        target_ground = heightmap.sample(targets[:, :2])
        targets[:, 2] = target_ground + foot_r

        # Eq. 2.6-2.7 -> torso pitch/roll, rate limited.
        normal = newell_normal(targets[_POLYGON_ORDER])
        n_yaw = np.array([cy * normal[0] + sy * normal[1], -sy * normal[0] + cy * normal[1], normal[2]])
        pitch_goal = np.arctan2(n_yaw[0], n_yaw[2])
        roll_goal = -math.asin(_clamp(float(n_yaw[1]), -1.0, 1.0))
        max_tilt = cfg.tilt_rate * dt
        pitch += _clamp(float(pitch_goal) - pitch, -max_tilt, max_tilt)
        roll += _clamp(roll_goal - roll, -max_tilt, max_tilt)

        # Stuck legs (Section 2.1.4).
        offset = feet[:, :2] - centers_xy
        offset_norm = np.hypot(offset[:, 0], offset[:, 1])
        at_edge = offset_norm >= r - cfg.edge_margin
        against = (motion[:, 0] * offset[:, 0] + motion[:, 1] * offset[:, 1]) < 0
        stance = phase < 0.5
        stuck = stance & at_edge & against & moving

        # Torso translation and yaw, only if no leg is stuck.
        if not stuck.any():
            step = cfg.speed * dt
            px += step * cfg.torso_speed * d_W[0]
            py += step * cfg.torso_speed * d_W[1]
            yaw += step * cfg.turn_rate * turn
        # Eq. 2.1, rate limited.
        height_goal = float(target_ground.mean()) + p.default_torso_height + torso_height_offset
        max_dz = cfg.height_rate * dt
        pz += _clamp(height_goal - pz, -max_dz, max_dz)

        # Legs (Algorithm 2).
        commanded_swing = np.asarray(gait_phase) > 0.5
        starting = commanded_swing & ~(phase > 0.5)
        sub = np.where(starting, SWING_LIFT, sub)
        ground_under = heightmap.sample(feet[:, :2])
        lift_ground = np.where(starting, ground_under, lift_ground)
        phase = commanded_swing.astype(float)
        swing_step = cfg.speed * cfg.swing_speed * dt
        lift_step = cfg.speed * cfg.lift_speed * dt
        lift_height = lift_ground + p.default_leg_lift + np.asarray(leg_lift_offset) + foot_r  # Eq. 2.2
        for i in range(6):
            foot = feet[i]
            if commanded_swing[i]:
                if sub[i] == SWING_LIFT:
                    foot[2] = min(foot[2] + lift_step, max(lift_height[i], foot[2]))
                    if foot[2] >= lift_height[i] - 1e-9:
                        sub[i] = SWING_TRANSLATE
                if sub[i] >= SWING_TRANSLATE:
                    dxy = targets[i, :2] - foot[:2]
                    dist_xy = math.hypot(dxy[0], dxy[1])
                    if sub[i] == SWING_TRANSLATE and dist_xy >= cfg.place_threshold:
                        move = min(swing_step, dist_xy)
                        foot[:2] += dxy * (move / dist_xy)
                        foot[2] += _clamp(lift_height[i] - foot[2], -lift_step, lift_step)
                    else:
                        sub[i] = SWING_PLACE
                        delta = targets[i] - foot
                        dist = math.sqrt(delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2])
                        if dist > 0:
                            foot += delta * (min(swing_step, dist) / dist)
            else:
                ground = ground_under[i] + foot_r
                foot[2] += _clamp(ground - foot[2], -swing_step, swing_step)
        # Clamp feet to their leg range (horizontal distance from the range centre).
        offset = feet[:, :2] - centers_xy
        offset_norm = np.hypot(offset[:, 0], offset[:, 1])
        too_far = offset_norm > r
        if too_far.any():
            feet[too_far, :2] = centers_xy[too_far] + offset[too_far] * (r / offset_norm[too_far])[:, None]

        # Inverse kinematics in the planned torso frame.
        R_WB = torso_rotation(roll, pitch, yaw)
        feet_B = (feet - (px, py, pz)) @ R_WB
        q = analytic_inverse_kinematics(p, feet_B)

        x[L.torso_plan] = [px, py, pz, roll, pitch, yaw]
        x[L.feet] = feet.ravel()
        x[L.targets] = targets.ravel()
        x[L.phase] = phase
        x[L.swing_subphase] = sub
        x[L.stuck] = stuck
        x[L.distance] = np.sqrt(((feet - targets) ** 2).sum(axis=1))
        x[L.lift_ground] = lift_ground
        x[L.normal] = normal
        x[L.q_target] = q.ravel()
        return x
