"""The movement generator's step (thesis Section 2.1, Algorithms 1 and 2), stage by stage, compiled.

`MovementStep.step` is one step of Algorithm 1 in the world frame W: the stages below in the thesis's order, each
a small numba function over scalars and 6 x 3 arrays (the plan's torso pose `plan` is [x, y, z, roll, pitch, yaw],
m and rad, changed in place by the stages that move it):

  1. `register_to_measured`   slip feedback "registration": the plan's planar pose (x, y, yaw) is pulled toward
                              the measured torso by `registration_gain` per step, the commanded feet move rigidly
                              with it (posture is not disturbed);
     `follow_measured_joints` feedback "joint_fk", Algorithm 2 line 1: the feet from forward kinematics of the
                              measured joints (Eq. 2.8-2.10) in the measured torso pose, the planar pose measured;
     `feet_from_joints`       feedback "joint_fk_stance": the stance feet so, after the registration;
  2. `command_in_world`       the control input (Table 2.1) in W;
  3. `foot_targets`           targets t_i on the range edge in each range centre's moving direction: d for a
                              planar command (Eq. 2.3), w = (J_coxa - c) x z for a turn (Eq. 2.4-2.5), their sum
                              for both; z from the heightmap;
  4. `tilt_toward_normal`     surface normal of the targets (Eq. 2.6-2.7) -> torso pitch and roll, rate limited;
  5. `stuck_legs`             Section 2.1.4: stance, at the edge of the range, moving direction against the foot's
                              offset from the range centre;
  6. `advance_torso`          torso translation and yaw if no leg is stuck, scaled by `speed`; height by Eq. 2.1;
  7. `move_legs`              swing in three sub-phases (lift to the Eq. 2.2 height, translate, place), stance
                              feet fixed in W at heightmap height;
  8. `clamp_to_range`         feet kept in their leg range;
  9. `analytic_ik` / `ccd_ik` joint targets in the planned torso frame: the closed form of the leg's chain, or the
                              thesis's CCD (Algorithm 3, Eq. 2.11-2.21) from the previous targets.

The legs' kinematics (`feet_from_joints`, `analytic_ik`, `ccd_ik`) are hexdrake.control.kinematics_kernels'.

Thesis deviations, documented in docs/fidelity.md: Eq. 2.7 as printed sums (t_i - t)x(t_j - t) over all pairs,
which is zero by antisymmetry; we sum consecutive pairs around the legs' polygon (Newell's normal), the
area-weighted normal the equation intends. A stance command snaps the foot down at the placing speed rather than
instantly, so joint targets stay continuous.

Every sum runs in one fixed order (no BLAS, no fast-math), so a step gives the same bits on every CPU. The numpy
oracle in tests/reference/movement.py writes the same stages in arrays; tests/test_compiled.py hands both the
state and inputs of every tick of real episodes, for every feedback, lift terrain and IK.

numba compiles the stages on first use and caches the machine code beside this file (`cache=True`): the first
process on a machine pays a few seconds once, later ones load it in a fraction of a second. The state vector's
layout is `hexdrake.contract.signals.GENERATOR_STATE`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hexdrake.contract.names import FEEDBACK
from hexdrake.contract.signals import GENERATOR_STATE, JOINT_STATE
from hexdrake.control.kinematics_kernels import analytic_ik, ccd_ik, feet_from_joints, wrap
from hexdrake.control.movement import (
    IK,
    LIFT_TERRAIN,
    SWING_LIFT,
    SWING_PLACE,
    SWING_TRANSLATE,
    GeneratorConfig,
    turn_directions_B,
)
from hexdrake.robot.hexapod import POLYGON_ORDER, HexapodParams
from hexdrake.robot.kinematics import _REACH_MARGIN, _constants
from hexdrake.world.heightmap import GridArrays, Heightmap

_L = GENERATOR_STATE
PLAN, FEET, TARGETS = _L.slice("torso_plan").start, _L.slice("feet").start, _L.slice("targets").start
PHASE, SUBPHASE, STUCK = _L.slice("phase").start, _L.slice("swing_subphase").start, _L.slice("stuck").start
DISTANCE, LIFT_GROUND = _L.slice("distance").start, _L.slice("lift_ground").start
NORMAL, Q_TARGET = _L.slice("normal").start, _L.slice("q_target").start
#: The legs in order around the body (the polygon of Eq. 2.6-2.7), as the stages index it.
POLYGON = np.asarray(POLYGON_ORDER, dtype=np.int64)
_NO_JOINTS = np.zeros(JOINT_STATE.size)


class MovementStep:
    """The step bound to one robot and one generator config: `step(x, inputs...) -> the next GENERATOR_STATE`."""

    def __init__(self, params: HexapodParams, config: GeneratorConfig):
        k = _constants(params)
        dh = params.dh
        self.config = config
        self.needs_joint_state = config.feedback != "registration"
        self._robot = np.array(
            [
                params.range_radius,
                params.foot_radius,
                params.default_torso_height,
                params.default_leg_lift,
                k.a1,
                k.d1,
                k.s1,
                k.a2,
                k.a3,
                _REACH_MARGIN,
            ]
        )
        self._ik = np.vstack(
            [
                k.mount_xyz.T,
                k.cos_yaw,
                k.sin_yaw,
                np.broadcast_to(k.theta, (6, 3)).T,
                np.broadcast_to(k.lower, (6, 3)).T,
                np.broadcast_to(k.upper, (6, 3)).T,
            ]
        )
        # Forward kinematics: each leg's mounting yaw and point, then the DH rows [theta, d, a, alpha] (Eq. 2.9).
        yaws = np.asarray(params.coxa_yaws, dtype=float)
        self._mount = np.column_stack([np.cos(yaws), np.sin(yaws), np.asarray(params.coxa_positions, dtype=float)])
        self._dh = np.ascontiguousarray(dh, dtype=float)
        self._dh_trig = np.column_stack([np.cos(dh[:, 3]), np.sin(dh[:, 3])])
        self._settings = np.array(
            [
                config.period,
                config.speed,
                config.torso_speed,
                config.turn_rate,
                config.swing_speed,
                config.lift_speed,
                config.height_rate,
                config.tilt_rate,
                config.place_threshold,
                config.edge_margin,
                config.registration_gain,
                float(LIFT_TERRAIN.index(config.lift_terrain)),
                float(FEEDBACK.index(config.feedback)),
                float(IK.index(config.ik)),
            ]
        )
        self._centers_B = np.ascontiguousarray(params.range_centers_B(), dtype=float)
        self._turn_dirs_B = np.ascontiguousarray(turn_directions_B(params), dtype=float)
        self._grid = GridArrays()

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The robot and settings as the stages read them: `robot` [range radius, foot radius, h_d torso, h_d leg
        lift, a1, d1, sign sin(alpha1), a2, a3, reach margin] (m), `ik` (14, 6) each leg's mounting point, yaw,
        DH offsets and joint limits, `mount` (6, 5), `dh` (3, 4), `dh_trig` (3, 2) (see `feet_from_joints`),
        `settings` GeneratorConfig's rates and choices, `centers_B` (6, 3) m and `turn_dirs_B` (6, 2)."""
        return {
            "robot": self._robot,
            "ik": self._ik,
            "mount": self._mount,
            "dh": self._dh,
            "dh_trig": self._dh_trig,
            "settings": self._settings,
            "centers_B": self._centers_B,
            "turn_dirs_B": self._turn_dirs_B,
        }

    def step(
        self,
        x: np.ndarray,
        command: np.ndarray,
        gait_phase: np.ndarray,
        torso_height_offset: float,
        leg_lift_offset: np.ndarray,
        heightmap: Heightmap,
        torso_state: np.ndarray,
        joint_state: np.ndarray | None = None,
    ) -> np.ndarray:
        """The next state; `joint_state` (JOINT_STATE, measured) is read by the feedbacks "joint_fk" and
        "joint_fk_stance"."""
        if joint_state is None:
            if self.needs_joint_state:
                raise ValueError(f"generator.feedback {self.config.feedback!r} needs the measured joint_state")
            joint_state = _NO_JOINTS
        ox, oy, tile, shape, flat = self._grid.of(heightmap)
        return _step(
            np.asarray(x, dtype=float),
            np.asarray(command, dtype=float),
            np.asarray(gait_phase, dtype=float),
            float(torso_height_offset),
            np.asarray(leg_lift_offset, dtype=float),
            ox,
            oy,
            tile,
            shape[0],
            shape[1],
            flat,
            np.asarray(torso_state, dtype=float),
            np.asarray(joint_state, dtype=float),
            self._centers_B,
            self._turn_dirs_B,
            self._robot,
            self._ik,
            self._mount,
            self._dh,
            self._dh_trig,
            self._settings,
            POLYGON,
        )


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
    joint_state: np.ndarray | None = None,
) -> np.ndarray:
    """One generator step (Algorithm 1) from the state and the inputs, for a caller without a `MovementStep`."""
    return MovementStep(params, config).step(
        x, command, gait_phase, torso_height_offset, leg_lift_offset, heightmap, torso_state, joint_state
    )


@njit(cache=True)
def _clamp(value, low, high):
    return low if value < low else (high if value > high else value)


@njit(cache=True)
def _sample(x, y, ox, oy, tile, nx, ny, flat):
    """The heightmap's height at (x, y): its tile's, clamped to the grid (`Heightmap.sample`)."""
    i = int(math.floor((x - ox) / tile))
    j = int(math.floor((y - oy) / tile))
    i = 0 if i < 0 else (nx - 1 if i >= nx else i)
    j = 0 if j < 0 else (ny - 1 if j >= ny else j)
    return flat[i * ny + j]


@njit(cache=True)
def _yaw_of(torso_state):
    w, qx, qy, qz = torso_state[3], torso_state[4], torso_state[5], torso_state[6]
    return math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


# ------------------------------------------------------------------------------------------ 1. feedback
@njit(cache=True)
def register_to_measured(plan, feet, torso_state, gain):
    """Stage 1, in place: (x, y, yaw) pulled toward the measured torso by `gain`, the feet rigidly with it."""
    if gain <= 0:
        return
    px, py, yaw = plan[0], plan[1], plan[5]
    dyaw = gain * wrap(_yaw_of(torso_state) - yaw)
    ddx, ddy = gain * (torso_state[0] - px), gain * (torso_state[1] - py)
    c, s = math.cos(dyaw), math.sin(dyaw)
    for i in range(6):
        rel_x, rel_y = feet[i, 0] - px, feet[i, 1] - py
        feet[i, 0] = px + ddx + c * rel_x - s * rel_y
        feet[i, 1] = py + ddy + s * rel_x + c * rel_y
    plan[0], plan[1], plan[5] = px + ddx, py + ddy, yaw + dyaw


@njit(cache=True)
def follow_measured_joints(plan, feet, joint_state, torso_state, mount, dh, dh_trig):
    """Stage 1 with feedback "joint_fk", in place: the feet from the measured joints, the planar pose measured."""
    feet[:, :] = feet_from_joints(joint_state, torso_state, mount, dh, dh_trig)
    plan[0], plan[1] = torso_state[0], torso_state[1]
    plan[5] = plan[5] + wrap(_yaw_of(torso_state) - plan[5])


# ------------------------------------------------------------------------------------ 2.-6. the torso
@njit(cache=True)
def command_in_world(command, yaw):
    """Stage 2: the planar direction (d_x, d_y) in W (abs(d) <= 1) and the turn in [-1, 1] of a Table 2.1 input."""
    dx, dy = command[0], command[1]
    norm = math.hypot(dx, dy)
    if norm > 1.0:
        dx, dy = dx / norm, dy / norm
    turn = _clamp(command[2], -1.0, 1.0)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return cy * dx - sy * dy, sy * dx + cy * dy, turn


@njit(cache=True)
def foot_targets(plan, centers_B, turn_dirs_B, d_x, d_y, turn, radius, foot_r, ox, oy, tile, nx, ny, flat):
    """Stage 3, Eq. 2.3-2.5: each range centre in W (6, 2), its motion d + turn * w/|w| (6, 2), whether it moves
    (6,), the target on the range edge in that direction (the centre when still) (6, 3) and the ground under it
    (6,)."""
    px, py, yaw = plan[0], plan[1], plan[5]
    cy, sy = math.cos(yaw), math.sin(yaw)
    centers = np.empty((6, 2))
    motion = np.empty((6, 2))
    moving = np.empty(6, dtype=np.bool_)
    targets = np.empty((6, 3))
    target_ground = np.empty(6)
    for i in range(6):
        centers[i, 0] = px + cy * centers_B[i, 0] - sy * centers_B[i, 1]
        centers[i, 1] = py + sy * centers_B[i, 0] + cy * centers_B[i, 1]
        tx = cy * turn_dirs_B[i, 0] - sy * turn_dirs_B[i, 1]
        ty = sy * turn_dirs_B[i, 0] + cy * turn_dirs_B[i, 1]
        mx, my = d_x + turn * tx, d_y + turn * ty
        motion[i, 0], motion[i, 1] = mx, my
        m_norm = math.hypot(mx, my)
        moving[i] = m_norm > 1e-9
        ux = mx / max(m_norm, 1e-9) if moving[i] else 0.0
        uy = my / max(m_norm, 1e-9) if moving[i] else 0.0
        targets[i, 0] = centers[i, 0] + radius * ux
        targets[i, 1] = centers[i, 1] + radius * uy
        target_ground[i] = _sample(targets[i, 0], targets[i, 1], ox, oy, tile, nx, ny, flat)
        targets[i, 2] = target_ground[i] + foot_r
    return centers, motion, moving, targets, target_ground


@njit(cache=True)
def tilt_toward_normal(plan, targets, polygon, max_tilt):
    """Stage 4, in place, Eq. 2.6-2.7: pitch and roll step (at most `max_tilt` rad) toward the unit normal of the
    targets' polygon (Newell's: consecutive pairs around the legs), which is returned (z >= 0)."""
    mean = np.zeros(3)
    for i in range(6):
        for a in range(3):
            mean[a] += targets[polygon[i], a]
    mean /= 6.0
    n0, n1, n2 = 0.0, 0.0, 0.0
    for i in range(6):
        a = targets[polygon[i]] - mean
        b = targets[polygon[(i + 1) % 6]] - mean
        n0 += a[1] * b[2] - a[2] * b[1]
        n1 += a[2] * b[0] - a[0] * b[2]
        n2 += a[0] * b[1] - a[1] * b[0]
    n_norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if n_norm < 1e-12:
        n0, n1, n2 = 0.0, 0.0, 1.0
    else:
        n0, n1, n2 = n0 / n_norm, n1 / n_norm, n2 / n_norm
        if n2 < 0:
            n0, n1, n2 = -n0, -n1, -n2
    cy, sy = math.cos(plan[5]), math.sin(plan[5])
    pitch_goal = math.atan2(cy * n0 + sy * n1, n2)
    roll_goal = -math.asin(_clamp(-sy * n0 + cy * n1, -1.0, 1.0))
    plan[4] += _clamp(pitch_goal - plan[4], -max_tilt, max_tilt)
    plan[3] += _clamp(roll_goal - plan[3], -max_tilt, max_tilt)
    return np.array([n0, n1, n2])


@njit(cache=True)
def stuck_legs(feet, centers, motion, moving, phase, radius, edge_margin):
    """Stage 5, Section 2.1.4: (6,) 1 for a stance leg at its range's edge whose centre moves away from it."""
    stuck = np.zeros(6)
    for i in range(6):
        ox_i, oy_i = feet[i, 0] - centers[i, 0], feet[i, 1] - centers[i, 1]
        at_edge = math.hypot(ox_i, oy_i) >= radius - edge_margin
        against = (motion[i, 0] * ox_i + motion[i, 1] * oy_i) < 0
        if phase[i] < 0.5 and at_edge and against and moving[i]:
            stuck[i] = 1.0
    return stuck


@njit(cache=True)
def advance_torso(plan, any_stuck, d_x, d_y, turn, height_goal, period, speed, torso_speed, turn_rate, height_rate):
    """Stage 6, in place: translate and turn unless a leg is stuck; the height toward Eq. 2.1's, rate limited."""
    if not any_stuck:
        step = speed * period
        plan[0] += step * torso_speed * d_x
        plan[1] += step * torso_speed * d_y
        plan[5] += step * turn_rate * turn
    max_dz = height_rate * period
    plan[2] += _clamp(height_goal - plan[2], -max_dz, max_dz)


# ---------------------------------------------------------------------------------------- 7.-8. the legs
@njit(cache=True)
def _highest_on_path(foot, target, count, ox, oy, tile, nx, ny, flat):
    """The highest heightmap value on the straight path foot -> target, at `count` points evenly spaced."""
    highest = -np.inf
    spacing = 1.0 / (count - 1)  # as numpy's linspace: s_k = k * spacing, the last one exactly 1
    for k in range(count):
        s = 1.0 if k == count - 1 else k * spacing
        h = _sample(
            foot[0] + s * (target[0] - foot[0]), foot[1] + s * (target[1] - foot[1]), ox, oy, tile, nx, ny, flat
        )
        highest = max(highest, h)
    return highest


@njit(cache=True)
def move_legs(
    feet,
    phase_before,
    subphase,
    lift_ground,
    gait_phase,
    leg_lift_offset,
    targets,
    leg_lift,
    foot_r,
    settings,
    ox,
    oy,
    tile,
    nx,
    ny,
    flat,
):
    """Stage 7, Algorithm 2: `feet`, `subphase` and `lift_ground` moved in place; returns the new phase (6,).

    A leg commanded to swing starts with the lift sub-phase, rising to the Eq. 2.2 height h_t + h_d + h_i (h_t
    by `lift_terrain`: 0 sampled under the foot at lift-off, 1 under the moving foot every step, 2 the highest point
    on its path, sampled every half tile), then translates toward its target at that height and is placed once
    within `place_threshold`. A stance foot stays where it is in W, at the heightmap's height.
    """
    period, speed, swing_speed, lift_speed = settings[0], settings[1], settings[4], settings[5]
    place_threshold, lift_terrain = settings[8], int(settings[11])
    swing_step = speed * swing_speed * period
    lift_step = speed * lift_speed * period
    per_step = lift_terrain != 0
    phase = np.empty(6)
    ground_under = np.empty(6)
    for i in range(6):
        ground_under[i] = _sample(feet[i, 0], feet[i, 1], ox, oy, tile, nx, ny, flat)
    count = 2
    if lift_terrain == 2:  # the same count of points for all legs, from the longest path
        longest = 0.0
        for i in range(6):
            longest = max(longest, math.hypot(targets[i, 0] - feet[i, 0], targets[i, 1] - feet[i, 1]))
        count = max(int(math.ceil(longest / (0.5 * tile))) + 1, 2)
    for i in range(6):
        commanded = gait_phase[i] > 0.5
        starting = commanded and not (phase_before[i] > 0.5)
        if starting:
            subphase[i] = SWING_LIFT
        if lift_terrain == 0:
            if starting:
                lift_ground[i] = ground_under[i]
        elif lift_terrain == 1:
            if commanded:
                lift_ground[i] = ground_under[i]
        elif commanded:
            lift_ground[i] = _highest_on_path(feet[i], targets[i], count, ox, oy, tile, nx, ny, flat)
        phase[i] = 1.0 if commanded else 0.0
        lift_height = lift_ground[i] + leg_lift + leg_lift_offset[i] + foot_r  # Eq. 2.2
        if commanded:
            if subphase[i] == SWING_LIFT:
                feet[i, 2] = min(feet[i, 2] + lift_step, max(lift_height, feet[i, 2]))
                if feet[i, 2] >= lift_height - 1e-9:
                    subphase[i] = SWING_TRANSLATE
            elif per_step and subphase[i] == SWING_TRANSLATE and feet[i, 2] < lift_height - 1e-9:
                # Algorithm 2: below the required height, rise before moving on.
                feet[i, 2] = min(feet[i, 2] + lift_step, lift_height)
                continue
            if subphase[i] >= SWING_TRANSLATE:
                ddx_i, ddy_i = targets[i, 0] - feet[i, 0], targets[i, 1] - feet[i, 1]
                dist_xy = math.hypot(ddx_i, ddy_i)
                if subphase[i] == SWING_TRANSLATE and dist_xy >= place_threshold:
                    move = min(swing_step, dist_xy)
                    feet[i, 0] += ddx_i * (move / dist_xy)
                    feet[i, 1] += ddy_i * (move / dist_xy)
                    feet[i, 2] += _clamp(lift_height - feet[i, 2], -lift_step, lift_step)
                else:
                    subphase[i] = SWING_PLACE
                    e0, e1, e2 = targets[i, 0] - feet[i, 0], targets[i, 1] - feet[i, 1], targets[i, 2] - feet[i, 2]
                    dist = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
                    if dist > 0:
                        f = min(swing_step, dist) / dist
                        feet[i, 0] += e0 * f
                        feet[i, 1] += e1 * f
                        feet[i, 2] += e2 * f
        else:
            feet[i, 2] += _clamp(ground_under[i] + foot_r - feet[i, 2], -swing_step, swing_step)
    return phase


@njit(cache=True)
def clamp_to_range(feet, centers, radius):
    """Stage 8, in place: a foot farther than `radius` from its range centre (horizontally) is pulled back."""
    for i in range(6):
        ox_i, oy_i = feet[i, 0] - centers[i, 0], feet[i, 1] - centers[i, 1]
        o_norm = math.hypot(ox_i, oy_i)
        if o_norm > radius:
            feet[i, 0] = centers[i, 0] + ox_i * (radius / o_norm)
            feet[i, 1] = centers[i, 1] + oy_i * (radius / o_norm)


# ------------------------------------------------------------------------------------------ one step
@njit(cache=True)
def _step(
    x,
    command,
    gait_phase,
    torso_height_offset,
    leg_lift_offset,
    ox,
    oy,
    tile,
    nx,
    ny,
    flat,
    torso_state,
    joint_state,
    centers_B,
    turn_dirs_B,
    robot,
    ik,
    mount,
    dh,
    dh_trig,
    settings,
    polygon,
):
    radius, foot_r, torso_height, leg_lift = robot[0], robot[1], robot[2], robot[3]
    period, speed, torso_speed, turn_rate = settings[0], settings[1], settings[2], settings[3]
    height_rate, tilt_rate, edge_margin, gain = settings[6], settings[7], settings[9], settings[10]
    feedback, ik_solver = int(settings[12]), int(settings[13])
    new = x.copy()
    plan = x[PLAN : PLAN + 6].copy()
    feet = x[FEET : FEET + 18].copy().reshape(6, 3)
    phase_before = x[PHASE : PHASE + 6]

    if feedback == 1:
        follow_measured_joints(plan, feet, joint_state, torso_state, mount, dh, dh_trig)
    else:
        register_to_measured(plan, feet, torso_state, gain)
        if feedback == 2:
            measured = feet_from_joints(joint_state, torso_state, mount, dh, dh_trig)
            for i in range(6):
                if phase_before[i] < 0.5:
                    feet[i, :] = measured[i, :]
    d_x, d_y, turn = command_in_world(command, plan[5])
    centers, motion, moving, targets, target_ground = foot_targets(
        plan, centers_B, turn_dirs_B, d_x, d_y, turn, radius, foot_r, ox, oy, tile, nx, ny, flat
    )
    normal = tilt_toward_normal(plan, targets, polygon, tilt_rate * period)
    stuck = stuck_legs(feet, centers, motion, moving, phase_before, radius, edge_margin)
    ground_mean = 0.0
    for i in range(6):
        ground_mean += target_ground[i]
    height_goal = ground_mean / 6.0 + torso_height + torso_height_offset  # Eq. 2.1
    advance_torso(
        plan, stuck.sum() > 0, d_x, d_y, turn, height_goal, period, speed, torso_speed, turn_rate, height_rate
    )
    subphase = x[SUBPHASE : SUBPHASE + 6].copy()
    lift_ground = x[LIFT_GROUND : LIFT_GROUND + 6].copy()
    phase = move_legs(
        feet,
        phase_before,
        subphase,
        lift_ground,
        gait_phase,
        leg_lift_offset,
        targets,
        leg_lift,
        foot_r,
        settings,
        ox,
        oy,
        tile,
        nx,
        ny,
        flat,
    )
    clamp_to_range(feet, centers, radius)
    if ik_solver == 0:
        q = analytic_ik(plan, feet, robot, ik)
    else:
        q = ccd_ik(plan, feet, x[Q_TARGET : Q_TARGET + 18], robot, ik)

    for a in range(6):
        new[PLAN + a] = plan[a]
    for i in range(6):
        for a in range(3):
            new[FEET + 3 * i + a] = feet[i, a]
            new[TARGETS + 3 * i + a] = targets[i, a]
        new[PHASE + i] = phase[i]
        new[SUBPHASE + i] = subphase[i]
        new[STUCK + i] = stuck[i]
        e0, e1, e2 = feet[i, 0] - targets[i, 0], feet[i, 1] - targets[i, 1], feet[i, 2] - targets[i, 2]
        new[DISTANCE + i] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        new[LIFT_GROUND + i] = lift_ground[i]
    for a in range(3):
        new[NORMAL + a] = normal[a]
    for j in range(18):
        new[Q_TARGET + j] = q[j]
    return new
