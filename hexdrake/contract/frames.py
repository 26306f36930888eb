"""Frame maths shared by every module: rotations, roll-pitch-yaw, quaternions, angle wrapping.

Conventions: R_WB = Rz(yaw) Ry(pitch) Rx(roll) (URDF's rpy); quaternions are
[w, x, y, z] (Drake's order).

Products of small matrices go through `matmul_in_order`, never numpy's `@`: `@` calls BLAS, whose kernels
OpenBLAS picks per CPU, and the episodes' numbers would then depend on the machine.
"""

from __future__ import annotations

import math

import numpy as np


def matmul_in_order(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A @ B for stacks of matrices (..., n, m) x (..., m, p): each entry the sum over m in index order of
    elementwise products (numpy ufuncs, one rounding each, no BLAS), so the same bits on every CPU."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    if A.ndim < 2 or B.ndim < 2 or A.shape[-1] != B.shape[-2]:
        raise ValueError(f"matmul_in_order: shapes {A.shape} and {B.shape} do not chain (..., n, m) x (..., m, p)")
    out = A[..., :, 0, None] * B[..., None, 0, :]
    for k in range(1, A.shape[-1]):
        out = out + A[..., :, k, None] * B[..., None, k, :]
    return out


def rot_z(yaw: float) -> np.ndarray:
    """Rz(yaw), the rotation about z by `yaw` rad."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(roll: float) -> np.ndarray:
    """Rx(roll), the rotation about x by `roll` rad."""
    c, s = np.cos(roll), np.sin(roll)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rpy_to_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_WB = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll); yaw = 0 at the pitch = +-90 deg singularity."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll = math.atan2(-R[1, 2], R[1, 1])
        yaw = 0.0
    return roll, pitch, yaw


def quaternion_to_rpy(quat_wxyz: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) rad of a unit quaternion [w, x, y, z], the inverse of `rpy_to_rotation`."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quaternion_to_rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    """R_WB of a unit quaternion [w, x, y, z]."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_yaw(quat_wxyz: np.ndarray) -> float:
    """Yaw rad of a unit quaternion [w, x, y, z] (the third angle of `quaternion_to_rpy`)."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def wrap_angle(angle: float) -> float:
    """`angle` wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
