"""One movement-generator step (Algorithm 1) as a compiled kernel: the stages of hexdrake.control.movement in one
numba function over scalars and small arrays.

The numpy stages of `movement.generator_step` are the reference: readable, unit-tested stage by stage, and the
path every setting takes. This kernel computes the same step for the settings the experiments use -- feedback
"registration", IK "analytic", any `lift_terrain` -- without numpy's per-call overhead on 6 x 3 arrays (~200-250 us
per step on this machine against 4.5 us compiled; bench/bench_engines.py measures the closed loop with both). It
follows the reference's order of operations, so the two agree to rounding: tests/test_compiled.py hands both
the same state and inputs at every tick of episodes on every preset and requires 1e-12 (measured 9e-16). A
setting it does not cover is refused (`GeneratorConfig.compiled_kernel_covers`).

numba compiles it on first use and caches the machine code beside this file (`cache=True`): the first process
on a machine pays about 3.7 s once, later ones load it in a fraction of a second.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hexdrake.contract.signals import GENERATOR_STATE
from hexdrake.control.movement import LIFT_TERRAIN, SWING_LIFT, SWING_PLACE, SWING_TRANSLATE, GeneratorConfig
from hexdrake.robot.hexapod import POLYGON_ORDER, HexapodParams
from hexdrake.robot.kinematics import _REACH_MARGIN, _constants
from hexdrake.world.heightmap import GridArrays, Heightmap

_L = GENERATOR_STATE
PLAN, FEET, TARGETS = _L.slice("torso_plan").start, _L.slice("feet").start, _L.slice("targets").start
PHASE, SUBPHASE, STUCK = _L.slice("phase").start, _L.slice("swing_subphase").start, _L.slice("stuck").start
DISTANCE, LIFT_GROUND = _L.slice("distance").start, _L.slice("lift_ground").start
NORMAL, Q_TARGET = _L.slice("normal").start, _L.slice("q_target").start
_POLYGON = np.asarray(POLYGON_ORDER, dtype=np.int64)


class CompiledStep:
    """The kernel bound to one robot and one generator config: `step(x, inputs...) -> new state`."""

    def __init__(self, params: HexapodParams, config: GeneratorConfig, centers_B: np.ndarray,
                 turn_dirs_B: np.ndarray):
        if not config.compiled_kernel_covers():
            raise ValueError(f"the compiled generator step covers feedback 'registration' with ik 'analytic'; got "
                             f"feedback {config.feedback!r}, ik {config.ik!r} (use kernel 'numpy')")
        k = _constants(params)
        self._robot = np.array([params.range_radius, params.foot_radius, params.default_torso_height,
                                params.default_leg_lift, k.a1, k.d1, k.s1, k.a2, k.a3, _REACH_MARGIN])
        self._ik = np.vstack([k.mount_xyz.T, k.cos_yaw, k.sin_yaw, np.broadcast_to(k.theta, (6, 3)).T,
                              np.broadcast_to(k.lower, (6, 3)).T, np.broadcast_to(k.upper, (6, 3)).T])
        self._settings = np.array([config.period, config.speed, config.torso_speed, config.turn_rate,
                                   config.swing_speed, config.lift_speed, config.height_rate, config.tilt_rate,
                                   config.place_threshold, config.edge_margin, config.registration_gain,
                                   float(LIFT_TERRAIN.index(config.lift_terrain))])
        self._centers_B = np.ascontiguousarray(centers_B, dtype=float)
        self._turn_dirs_B = np.ascontiguousarray(turn_dirs_B, dtype=float)
        self._grid = GridArrays()

    def step(self, x: np.ndarray, command: np.ndarray, gait_phase: np.ndarray, torso_height_offset: float,
             leg_lift_offset: np.ndarray, heightmap: Heightmap, torso_state: np.ndarray) -> np.ndarray:
        grid = self._grid.of(heightmap)
        return _step(np.asarray(x, dtype=float), np.asarray(command, dtype=float),
                     np.asarray(gait_phase, dtype=float), float(torso_height_offset),
                     np.asarray(leg_lift_offset, dtype=float), grid[0], grid[1], grid[2], grid[3], grid[4],
                     np.asarray(torso_state, dtype=float), self._centers_B, self._turn_dirs_B, self._robot,
                     self._ik, self._settings, _POLYGON)


@njit(cache=True)
def _clamp(value, low, high):
    return low if value < low else (high if value > high else value)


@njit(cache=True)
def _sample(x, y, ox, oy, tile, nx, ny, flat):
    i = int(math.floor((x - ox) / tile))
    j = int(math.floor((y - oy) / tile))
    i = 0 if i < 0 else (nx - 1 if i >= nx else i)
    j = 0 if j < 0 else (ny - 1 if j >= ny else j)
    return flat[i * ny + j]


@njit(cache=True)
def _step(x, command, gait_phase, torso_height_offset, leg_lift_offset, ox, oy, tile, shape, flat, torso_state,
          centers_B, turn_dirs_B, robot, ik, settings, polygon):
    radius, foot_r, torso_height, leg_lift = robot[0], robot[1], robot[2], robot[3]
    period, speed, torso_speed, turn_rate = settings[0], settings[1], settings[2], settings[3]
    swing_speed, lift_speed, height_rate, tilt_rate = settings[4], settings[5], settings[6], settings[7]
    place_threshold, edge_margin, gain, lift_terrain = settings[8], settings[9], settings[10], int(settings[11])
    nx, ny = shape[0], shape[1]
    new = x.copy()
    px, py, pz, roll, pitch, yaw = x[PLAN], x[PLAN + 1], x[PLAN + 2], x[PLAN + 3], x[PLAN + 4], x[PLAN + 5]
    feet = x[FEET:FEET + 18].copy().reshape(6, 3)

    # 1. registration to the measured torso (slip feedback)
    if gain > 0:
        w, qx, qy, qz = torso_state[3], torso_state[4], torso_state[5], torso_state[6]
        yaw_measured = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        dyaw = gain * ((yaw_measured - yaw + math.pi) % (2 * math.pi) - math.pi)
        ddx, ddy = gain * (torso_state[0] - px), gain * (torso_state[1] - py)
        c, s = math.cos(dyaw), math.sin(dyaw)
        for i in range(6):
            rel_x, rel_y = feet[i, 0] - px, feet[i, 1] - py
            feet[i, 0] = px + ddx + c * rel_x - s * rel_y
            feet[i, 1] = py + ddy + s * rel_x + c * rel_y
        px, py, yaw = px + ddx, py + ddy, yaw + dyaw

    # 2. the command in W
    dx, dy = command[0], command[1]
    norm = math.hypot(dx, dy)
    if norm > 1.0:
        dx, dy = dx / norm, dy / norm
    turn = _clamp(command[2], -1.0, 1.0)
    cy, sy = math.cos(yaw), math.sin(yaw)
    d_x, d_y = cy * dx - sy * dy, sy * dx + cy * dy

    # 3. range centres, their motion (Eq. 2.3-2.5), foot targets on the range edge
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

    # 4. tilt toward the targets' normal (Eq. 2.6-2.7, Newell's normal around the legs' polygon)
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
    max_tilt = tilt_rate * period
    pitch_goal = math.atan2(cy * n0 + sy * n1, n2)
    roll_goal = -math.asin(_clamp(-sy * n0 + cy * n1, -1.0, 1.0))
    pitch += _clamp(pitch_goal - pitch, -max_tilt, max_tilt)
    roll += _clamp(roll_goal - roll, -max_tilt, max_tilt)

    # 5. stuck legs (Section 2.1.4)
    any_stuck = False
    stuck = np.zeros(6)
    for i in range(6):
        ox_i, oy_i = feet[i, 0] - centers[i, 0], feet[i, 1] - centers[i, 1]
        at_edge = math.hypot(ox_i, oy_i) >= radius - edge_margin
        against = (motion[i, 0] * ox_i + motion[i, 1] * oy_i) < 0
        if x[PHASE + i] < 0.5 and at_edge and against and moving[i]:
            stuck[i] = 1.0
            any_stuck = True

    # 6. the torso (Eq. 2.1)
    ground_mean = 0.0
    for i in range(6):
        ground_mean += target_ground[i]
    height_goal = ground_mean / 6.0 + torso_height + torso_height_offset
    if not any_stuck:
        step = speed * period
        px += step * torso_speed * d_x
        py += step * torso_speed * d_y
        yaw += step * turn_rate * turn
    max_dz = height_rate * period
    pz += _clamp(height_goal - pz, -max_dz, max_dz)

    # 7. the legs (Algorithm 2: lift, translate, place; stance feet at the heightmap's height)
    swing_step = speed * swing_speed * period
    lift_step = speed * lift_speed * period
    per_step = lift_terrain != 0
    phase = np.empty(6)
    subphase = x[SUBPHASE:SUBPHASE + 6].copy()
    lift_ground = x[LIFT_GROUND:LIFT_GROUND + 6].copy()
    ground_under = np.empty(6)
    for i in range(6):
        ground_under[i] = _sample(feet[i, 0], feet[i, 1], ox, oy, tile, nx, ny, flat)
    count = 2
    if lift_terrain == 2:  # path_max: the highest tile on the way, sampled every half tile, same count for all
        longest = 0.0
        for i in range(6):
            longest = max(longest, math.hypot(targets[i, 0] - feet[i, 0], targets[i, 1] - feet[i, 1]))
        count = max(int(math.ceil(longest / (0.5 * tile))) + 1, 2)
    for i in range(6):
        commanded = gait_phase[i] > 0.5
        starting = commanded and not (x[PHASE + i] > 0.5)
        if starting:
            subphase[i] = 0.0
        if lift_terrain == 0:
            if starting:
                lift_ground[i] = ground_under[i]
        elif lift_terrain == 1:
            if commanded:
                lift_ground[i] = ground_under[i]
        elif commanded:
            highest = -np.inf
            spacing = 1.0 / (count - 1)  # as numpy's linspace: s_k = k * spacing, the last one exactly 1
            for k in range(count):
                s = 1.0 if k == count - 1 else k * spacing
                h = _sample(feet[i, 0] + s * (targets[i, 0] - feet[i, 0]),
                            feet[i, 1] + s * (targets[i, 1] - feet[i, 1]), ox, oy, tile, nx, ny, flat)
                highest = max(highest, h)
            lift_ground[i] = highest
        phase[i] = 1.0 if commanded else 0.0
        lift_height = lift_ground[i] + leg_lift + leg_lift_offset[i] + foot_r
        if commanded:
            if subphase[i] == SWING_LIFT:
                feet[i, 2] = min(feet[i, 2] + lift_step, max(lift_height, feet[i, 2]))
                if feet[i, 2] >= lift_height - 1e-9:
                    subphase[i] = SWING_TRANSLATE
            elif per_step and subphase[i] == SWING_TRANSLATE and feet[i, 2] < lift_height - 1e-9:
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

    # 8. feet kept in their range
    for i in range(6):
        ox_i, oy_i = feet[i, 0] - centers[i, 0], feet[i, 1] - centers[i, 1]
        o_norm = math.hypot(ox_i, oy_i)
        if o_norm > radius:
            feet[i, 0] = centers[i, 0] + ox_i * (radius / o_norm)
            feet[i, 1] = centers[i, 1] + oy_i * (radius / o_norm)

    # 9. analytic IK in the planned torso frame (R_WB = Rz(yaw) Ry(pitch) Rx(roll))
    cr, sr, cp, sp, cyaw, syaw = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), \
        math.sin(yaw)
    R = np.array([[cyaw * cp, cyaw * sp * sr - syaw * cr, cyaw * sp * cr + syaw * sr],
                  [syaw * cp, syaw * sp * sr + cyaw * cr, syaw * sp * cr - cyaw * sr],
                  [-sp, cp * sr, cp * cr]])
    a1, d1, s1, a2, a3, margin = robot[4], robot[5], robot[6], robot[7], robot[8], robot[9]
    r_min, r_max = abs(a2 - a3) + margin, a2 + a3 - margin
    for i in range(6):
        wx, wy, wz = feet[i, 0] - px, feet[i, 1] - py, feet[i, 2] - pz
        bx = wx * R[0, 0] + wy * R[1, 0] + wz * R[2, 0]
        by = wx * R[0, 1] + wy * R[1, 1] + wz * R[2, 1]
        bz = wx * R[0, 2] + wy * R[1, 2] + wz * R[2, 2]
        rx, ry, rz = bx - ik[0, i], by - ik[1, i], bz - ik[2, i]
        x0 = ik[3, i] * rx + ik[4, i] * ry
        y0 = ik[3, i] * ry - ik[4, i] * rx
        gamma1 = math.atan2(y0, x0)
        u = math.hypot(x0, y0) - a1
        v = (rz - d1) * s1
        dist = math.hypot(u, v)
        scale = min(max(dist, r_min), r_max) / max(dist, 1e-12)
        u, v = u * scale, v * scale
        cos3 = min(max((u * u + v * v - a2 * a2 - a3 * a3) / (2 * a2 * a3), -1.0), 1.0)
        gamma3 = math.acos(cos3)
        gamma2 = math.atan2(v, u) - math.atan2(a3 * math.sin(gamma3), a2 + a3 * math.cos(gamma3))
        gammas = (gamma1, gamma2, gamma3)
        for j in range(3):
            q = gammas[j] - ik[5 + j, i]
            q = (q + math.pi) % (2 * math.pi) - math.pi
            new[Q_TARGET + 3 * i + j] = min(max(q, ik[8 + j, i]), ik[11 + j, i])

    new[PLAN], new[PLAN + 1], new[PLAN + 2] = px, py, pz
    new[PLAN + 3], new[PLAN + 4], new[PLAN + 5] = roll, pitch, yaw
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
    new[NORMAL], new[NORMAL + 1], new[NORMAL + 2] = n0, n1, n2
    return new
