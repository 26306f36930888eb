"""The legs' kinematics in the movement generator's step, compiled: forward kinematics of the measured joints for
the joint feedbacks (stage 1, Eq. 2.8-2.10) and the inverse kinematics of stage 9, the closed form of each leg's
chain or the thesis's CCD (Algorithm 3, Eq. 2.11-2.21).

The arrays they take are `hexdrake.control.stages.MovementStep`'s: `robot` the robot's scalars (radius, foot
radius, torso height, leg lift, a1, d1, s1, a2, a3, reach margin), `ik` (14, 6) each leg's coxa position and
yaw trig in B, its DH angle offsets and joint limits, `mount` (6, 5) each leg's [cos yaw, sin yaw, x, y, z] in B,
`dh` (3, 4) the DH rows [theta, d, a, alpha] and `dh_trig` (3, 2) [cos alpha, sin alpha]. Every sum runs in one
fixed order (no BLAS, no fast-math), as in the rest of the step; their numpy oracle is tests/reference/movement.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hexdrake.contract.signals import JOINT_STATE

_JOINT_Q = JOINT_STATE.slice("q").start
#: The thesis's CCD (Algorithm 3): its iteration cap and the chain translation (m) below which it has converged.
CCD_ITERATIONS, CCD_TOLERANCE = 20000, 1e-8


@njit(cache=True)
def wrap(angle):
    """`angle` wrapped into [-pi, pi) (hexdrake.contract.frames.wrap_angle, compiled)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def _matmul4(A, B):
    """A @ B of 4 x 4 matrices, each entry summed over k in index order (one rounding per term)."""
    out = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j] + A[i, 3] * B[3, j]
    return out


@njit(cache=True)
def feet_from_joints(joint_state, torso_state, mount, dh, dh_trig):
    """(6, 3) foot points in W: forward kinematics of the measured joints (Eq. 2.8-2.10) in the measured torso
    pose. `mount` (6, 5) is each leg's [cos yaw, sin yaw, x, y, z] in B, `dh` (3, 4) the rows [theta, d, a, alpha],
    `dh_trig` (3, 2) [cos alpha, sin alpha]."""
    w, qx, qy, qz = torso_state[3], torso_state[4], torso_state[5], torso_state[6]
    R = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)],
            [2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)],
            [2 * (qx * qz - w * qy), 2 * (qy * qz + w * qx), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    feet_W = np.empty((6, 3))
    link = np.zeros((4, 4))
    for i in range(6):
        T = np.zeros((4, 4))
        T[0, 0], T[0, 1], T[1, 0], T[1, 1] = mount[i, 0], -mount[i, 1], mount[i, 1], mount[i, 0]
        T[2, 2], T[3, 3] = 1.0, 1.0
        T[0, 3], T[1, 3], T[2, 3] = mount[i, 2], mount[i, 3], mount[i, 4]
        for k in range(3):  # Eq. 2.9, one DH link
            gamma = dh[k, 0] + joint_state[_JOINT_Q + 3 * i + k]
            c, s = math.cos(gamma), math.sin(gamma)
            ca, sa = dh_trig[k, 0], dh_trig[k, 1]
            link[0, 0], link[0, 1], link[0, 2], link[0, 3] = c, -s * ca, s * sa, dh[k, 2] * c
            link[1, 0], link[1, 1], link[1, 2], link[1, 3] = s, c * ca, -c * sa, dh[k, 2] * s
            link[2, 0], link[2, 1], link[2, 2], link[2, 3] = 0.0, sa, ca, dh[k, 1]
            link[3, 0], link[3, 1], link[3, 2], link[3, 3] = 0.0, 0.0, 0.0, 1.0
            T = _matmul4(T, link)
        for j in range(3):
            feet_W[i, j] = T[0, 3] * R[j, 0] + T[1, 3] * R[j, 1] + T[2, 3] * R[j, 2] + torso_state[j]
    return feet_W


@njit(cache=True)
def _femur_plane(plan, foot, leg, robot, ik):
    """Eq. 2.11-2.15: the foot point in the planned torso frame B (R_WB = Rz(yaw) Ry(pitch) Rx(roll)), then the
    coxa angle gamma1 and the target (u, v) in the leg's femur plane."""
    roll, pitch, yaw = plan[3], plan[4], plan[5]
    cr, sr, cp, sp, cyaw, syaw = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    R = np.array(
        [
            [cyaw * cp, cyaw * sp * sr - syaw * cr, cyaw * sp * cr + syaw * sr],
            [syaw * cp, syaw * sp * sr + cyaw * cr, syaw * sp * cr - cyaw * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    wx, wy, wz = foot[0] - plan[0], foot[1] - plan[1], foot[2] - plan[2]
    bx = wx * R[0, 0] + wy * R[1, 0] + wz * R[2, 0]
    by = wx * R[0, 1] + wy * R[1, 1] + wz * R[2, 1]
    bz = wx * R[0, 2] + wy * R[1, 2] + wz * R[2, 2]
    rx, ry, rz = bx - ik[0, leg], by - ik[1, leg], bz - ik[2, leg]
    x0 = ik[3, leg] * rx + ik[4, leg] * ry
    y0 = ik[3, leg] * ry - ik[4, leg] * rx
    a1, d1, s1 = robot[4], robot[5], robot[6]
    return math.atan2(y0, x0), math.hypot(x0, y0) - a1, (rz - d1) * s1


@njit(cache=True)
def _joint_angles(gamma1, gamma2, gamma3, leg, ik, out):
    """DH angles -> joint angles (Eq. 2.8), wrapped to [-pi, pi) and clamped to the limits, into `out` (3,)."""
    gammas = (gamma1, gamma2, gamma3)
    for j in range(3):
        q = wrap(gammas[j] - ik[5 + j, leg])
        out[j] = min(max(q, ik[8 + j, leg]), ik[11 + j, leg])


@njit(cache=True)
def analytic_ik(plan, feet, robot, ik):
    """Stage 9: (18,) joint angles placing the feet, leg-major: the chain's closed form (knee up), a target out of
    reach replaced by the closest point of the reach annulus in the femur plane."""
    a2, a3, margin = robot[7], robot[8], robot[9]
    r_min, r_max = abs(a2 - a3) + margin, a2 + a3 - margin
    q = np.empty(18)
    for i in range(6):
        gamma1, u, v = _femur_plane(plan, feet[i], i, robot, ik)
        dist = math.hypot(u, v)
        scale = min(max(dist, r_min), r_max) / max(dist, 1e-12)
        u, v = u * scale, v * scale
        cos3 = min(max((u * u + v * v - a2 * a2 - a3 * a3) / (2 * a2 * a3), -1.0), 1.0)
        gamma3 = math.acos(cos3)
        gamma2 = math.atan2(v, u) - math.atan2(a3 * math.sin(gamma3), a2 + a3 * math.cos(gamma3))
        _joint_angles(gamma1, gamma2, gamma3, i, ik, q[3 * i : 3 * i + 3])
    return q


@njit(cache=True)
def ccd_ik(plan, feet, q_previous, robot, ik):
    """Stage 9 with ik "ccd": the thesis's CCD (Algorithm 3) in each femur plane, seeded by the previous targets'
    knee. The chain is rebuilt from the target back to the root (tibia, then femur, each pointed at the next joint
    and set to its length) and translated so its femur joint sits on the root, until the translation is below
    CCD_TOLERANCE; a convex (knee-down) result is flipped to the concave one (Eq. 2.16-2.19), the angles by atan2
    (Eq. 2.20-2.21). An unreachable target leaves the chain stretched toward it."""
    a2, a3 = robot[7], robot[8]
    q = np.empty(18)
    for i in range(6):
        gamma1, t0, t1 = _femur_plane(plan, feet[i], i, robot, ik)
        g2 = q_previous[3 * i + 1] + ik[6, i]
        k0, k1 = a2 * math.cos(g2), a2 * math.sin(g2)
        f0, f1 = t0, t1
        for _ in range(CCD_ITERATIONS):
            # Algorithm 3 lines 5-9: from the target back to the root.
            e0, e1 = k0 - t0, k1 - t1
            n = max(math.sqrt(e0 * e0 + e1 * e1), 1e-12)
            k0, k1 = t0 + a3 * e0 / n, t1 + a3 * e1 / n
            n = max(math.sqrt(k0 * k0 + k1 * k1), 1e-12)
            s0, s1 = -(k0 - a2 * k0 / n), -(k1 - a2 * k1 / n)
            # Lines 11-15: the femur joint onto the root (the origin).
            k0, k1 = k0 + s0, k1 + s1
            f0, f1 = t0 + s0, t1 + s1
            if max(abs(s0), abs(s1)) < CCD_TOLERANCE:
                break
        cross = f0 * k1 - f1 * k0
        if cross > 0:  # Eq. 2.16-2.19: the knee reflected across the femur-foot line
            bb = max(f0 * f0 + f1 * f1, 1e-24)
            along = (k0 * f0 + k1 * f1) / bb
            k0, k1 = k0 - 2 * (k0 - along * f0), k1 - 2 * (k1 - along * f1)
        gamma2 = math.atan2(k1, k0)
        gamma3 = math.atan2(f1 - k1, f0 - k0) - gamma2
        _joint_angles(gamma1, gamma2, gamma3, i, ik, q[3 * i : 3 * i + 3])
    return q
