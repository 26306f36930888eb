"""Leg kinematics of the hexapod, vectorized over the six legs (Sections 2.1.5-2.1.6).

Frames follow `hexdrake.robot.hexapod`: B torso, C0 a leg's mounting frame, DH frames
1..3 (coxa, femur, tibia), foot point F at frame 3's origin. Joint angles `q`
have shape (..., 6, 3) (legs x [coxa, femur, tibia], rad); foot points have
shape (..., 6, 3) in metres, expressed in B.

Two inverse-kinematics solvers:
  * `inverse_kinematics` -- the thesis's CCD (Algorithm 3) on the leg's 2-D
    femur plane (Eq. 2.11-2.15), convex->concave flip (Eq. 2.16-2.19), joint
    angles by atan2 (Eq. 2.20-2.21).
  * `analytic_inverse_kinematics` -- the exact closed form of the same
    3-joint chain. Same branch (knee up), same closest-point behaviour for
    unreachable targets, ~20x cheaper (see bench/bench_foundation.py); the
    movement generator uses it.
Both clamp the result to the joint limits and never return NaN.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

from hexdrake.contract.frames import matmul_in_order


class LegGeometry(Protocol):
    """What the kinematics reads of a robot (hexdrake.robot.hexapod.HexapodParams satisfies it): the legs'
    mounting points (m, in B) and yaws (rad), the DH parameters of coxa, femur, tibia (rad, m) and the joint
    limits (rad)."""

    @property
    def coxa_positions(self) -> Sequence[Sequence[float]]: ...

    @property
    def coxa_yaws(self) -> Any: ...

    @property
    def dh_theta(self) -> Sequence[float]: ...

    @property
    def dh_d(self) -> Sequence[float]: ...

    @property
    def dh_a(self) -> Sequence[float]: ...

    @property
    def dh_alpha(self) -> Sequence[float]: ...

    @property
    def joint_lower(self) -> Sequence[float]: ...

    @property
    def joint_upper(self) -> Sequence[float]: ...

    @property
    def dh(self) -> Any: ...


#: Keep targets this far inside the reach annulus so acos stays well defined.
_REACH_MARGIN = 1e-9


def _check_feet(feet_B: np.ndarray, name: str = "feet_B") -> np.ndarray:
    feet_B = np.asarray(feet_B, dtype=float)
    if feet_B.shape[-2:] != (6, 3):
        raise ValueError(f"{name}: expected shape (..., 6, 3) (six legs x [x, y, z] in m), got {feet_B.shape}")
    if not np.isfinite(feet_B).all():
        raise ValueError(f"{name}: contains NaN or inf")
    return feet_B


def dh_matrix(gamma: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    """Eq. 2.9: homogeneous transform of one DH link for angles `gamma` (...)."""
    gamma = np.asarray(gamma, dtype=float)
    c, s = np.cos(gamma), np.sin(gamma)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(gamma.shape + (4, 4))
    T[..., 0, 0] = c
    T[..., 0, 1] = -s * ca
    T[..., 0, 2] = s * sa
    T[..., 0, 3] = a * c
    T[..., 1, 0] = s
    T[..., 1, 1] = c * ca
    T[..., 1, 2] = -c * sa
    T[..., 1, 3] = a * s
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


def mount_transforms(params: LegGeometry) -> np.ndarray:
    """(6,4,4) X_BC0 for each leg: translation to the coxa joint, yaw about z."""
    yaws = np.asarray(params.coxa_yaws, dtype=float)
    X = np.zeros((6, 4, 4))
    X[:, 0, 0] = np.cos(yaws)
    X[:, 0, 1] = -np.sin(yaws)
    X[:, 1, 0] = np.sin(yaws)
    X[:, 1, 1] = np.cos(yaws)
    X[:, 2, 2] = 1.0
    X[:, 3, 3] = 1.0
    X[:, :3, 3] = np.asarray(params.coxa_positions, dtype=float)
    return X


def forward_kinematics(params: LegGeometry, q: np.ndarray) -> np.ndarray:
    """Eq. 2.8-2.10: foot points p_BF (..., 6, 3) for joint angles q (..., 6, 3)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-2:] != (6, 3):
        raise ValueError(f"q: expected shape (..., 6, 3) (six legs x [coxa, femur, tibia] rad), got {q.shape}")
    dh = params.dh
    T = np.broadcast_to(mount_transforms(params), q.shape[:-2] + (6, 4, 4))
    for k in range(3):
        T = matmul_in_order(T, dh_matrix(dh[k, 0] + q[..., k], dh[k, 1], dh[k, 2], dh[k, 3]))
    return T[..., :3, 3].copy()


class _LegConstants(NamedTuple):
    mount_xyz: np.ndarray  # (6,3) m
    cos_yaw: np.ndarray  # (6,)
    sin_yaw: np.ndarray  # (6,)
    a1: float
    d1: float
    s1: float  # sign of sin(alpha1)
    a2: float
    a3: float
    theta: np.ndarray  # (3,) rad
    lower: np.ndarray  # (3,) rad
    upper: np.ndarray  # (3,) rad


_CONSTANTS: dict[tuple, _LegConstants] = {}


def _constants(params: LegGeometry) -> _LegConstants:
    """Per-robot constants of the IK, cached by value (IK sits in the control loop)."""
    key = (
        tuple(map(tuple, params.coxa_positions)),
        tuple(params.coxa_yaws),
        tuple(params.dh_theta),
        tuple(params.dh_d),
        tuple(params.dh_a),
        tuple(params.dh_alpha),
        tuple(params.joint_lower),
        tuple(params.joint_upper),
    )
    found = _CONSTANTS.get(key)
    if found is not None:
        return found
    dh = params.dh
    if not (np.isclose(abs(np.sin(dh[0, 3])), 1.0) and np.allclose(dh[1:, 3], 0.0) and np.allclose(dh[1:, 1], 0.0)):
        raise ValueError(
            "inverse kinematics needs a leg with a vertical coxa axis: dh_alpha = [+-90 deg, 0, 0] and "
            f"dh_d[1:] = 0; got dh_alpha={dh[:, 3].tolist()}, dh_d={dh[:, 1].tolist()}"
        )
    yaws = np.asarray(params.coxa_yaws, dtype=float)
    found = _LegConstants(
        np.asarray(params.coxa_positions, dtype=float),
        np.cos(yaws),
        np.sin(yaws),
        float(dh[0, 2]),
        float(dh[0, 1]),
        float(np.sign(np.sin(dh[0, 3]))),
        float(dh[1, 2]),
        float(dh[2, 2]),
        dh[:, 0].copy(),
        np.asarray(params.joint_lower, dtype=float),
        np.asarray(params.joint_upper, dtype=float),
    )
    if len(_CONSTANTS) > 64:
        _CONSTANTS.clear()
    _CONSTANTS[key] = found
    return found


def _to_femur_plane(k: _LegConstants, feet_B: np.ndarray):
    """Eq. 2.11-2.15: coxa angle gamma1 and the target (u, v) in the femur plane."""
    rel = feet_B - k.mount_xyz
    # p_C0 = R_BC0^T (p_B - p_BC0); R_BC0 is a pure yaw.
    x0 = k.cos_yaw * rel[..., 0] + k.sin_yaw * rel[..., 1]
    y0 = k.cos_yaw * rel[..., 1] - k.sin_yaw * rel[..., 0]
    gamma1 = np.arctan2(y0, x0)
    u = np.hypot(x0, y0) - k.a1
    v = (rel[..., 2] - k.d1) * k.s1
    return gamma1, u, v


def _finish(k: _LegConstants, gamma: np.ndarray) -> np.ndarray:
    """DH angles gamma -> joint angles q (Eq. 2.8), wrapped and clamped to the limits."""
    q = gamma - k.theta
    q = (q + np.pi) % (2 * np.pi) - np.pi
    return np.minimum(np.maximum(q, k.lower), k.upper)


def analytic_inverse_kinematics(params: LegGeometry, feet_B: np.ndarray) -> np.ndarray:
    """Closed-form IK (knee-up branch) for foot points (..., 6, 3) in B.

    Targets out of reach are replaced by the closest point of the reach annulus
    in the femur plane, so the result is always finite and within limits.
    """
    feet_B = _check_feet(feet_B)
    k = _constants(params)
    a2, a3 = k.a2, k.a3
    gamma1, u, v = _to_femur_plane(k, feet_B)
    dist = np.hypot(u, v)
    r_min, r_max = abs(a2 - a3) + _REACH_MARGIN, a2 + a3 - _REACH_MARGIN
    scale = np.minimum(np.maximum(dist, r_min), r_max) / np.maximum(dist, 1e-12)
    u, v = u * scale, v * scale
    dist2 = u * u + v * v
    cos3 = np.minimum(np.maximum((dist2 - a2 * a2 - a3 * a3) / (2 * a2 * a3), -1.0), 1.0)
    gamma3 = np.arccos(cos3)
    gamma2 = np.arctan2(v, u) - np.arctan2(a3 * np.sin(gamma3), a2 + a3 * np.cos(gamma3))
    return _finish(k, np.stack([gamma1, gamma2, gamma3], axis=-1))


def inverse_kinematics(
    params: LegGeometry,
    feet_B: np.ndarray,
    q_init: np.ndarray | None = None,
    iterations: int = 20000,
    tolerance: float = 1e-8,
) -> np.ndarray:
    """The thesis's CCD inverse kinematics (Algorithm 3) for foot points (..., 6, 3) in B.

    In the femur plane, the chain is rebuilt from the target back to the root
    (tibia, then femur, each rotated to point at the next joint and set to its
    length) and translated so its last joint sits on the root; this repeats
    until the translation is below `tolerance` (m) or `iterations` run out.
    Unreachable targets leave the chain stretched toward them: the closest
    reachable solution. A convex (knee-down) result is flipped to the concave
    one (Eq. 2.16-2.19). `q_init` (..., 6, 3) seeds the knee; otherwise the
    knee starts straight above the femur joint, which is deterministic.
    """
    feet_B = _check_feet(feet_B)
    constants = _constants(params)
    a2, a3 = constants.a2, constants.a3
    gamma1, u, v = _to_femur_plane(constants, feet_B)
    target = np.stack([u, v], axis=-1)
    if q_init is not None:
        q_init = np.asarray(q_init, dtype=float)
        if q_init.shape != feet_B.shape:
            raise ValueError(f"q_init: expected shape {feet_B.shape}, got {q_init.shape}")
        g2 = q_init[..., 1] + constants.theta[1]
        knee = a2 * np.stack([np.cos(g2), np.sin(g2)], axis=-1)
    else:
        knee = np.broadcast_to(np.array([0.0, -a2]), target.shape).copy()
    flat_target = target.reshape(-1, 2)
    flat_knee = knee.reshape(-1, 2).copy()
    flat_foot = flat_target.copy()
    active = np.arange(len(flat_target))
    for _ in range(iterations):
        t, k = flat_target[active], flat_knee[active]
        # Alg. 3 lines 5-9: from the target back to the root.
        to_knee = k - t
        k = t + a3 * to_knee / np.maximum(np.linalg.norm(to_knee, axis=1, keepdims=True), 1e-12)
        femur_joint = k - a2 * k / np.maximum(np.linalg.norm(k, axis=1, keepdims=True), 1e-12)
        # Lines 11-15: translate the chain so the femur joint sits on the root (the origin).
        shift = -femur_joint
        flat_knee[active] = k + shift
        flat_foot[active] = t + shift
        # Only legs that have not converged keep iterating.
        active = active[np.max(np.abs(shift), axis=1) >= tolerance]
        if len(active) == 0:
            break
    knee = flat_knee.reshape(target.shape)
    target_reached = flat_foot.reshape(target.shape)
    foot = target_reached
    # Eq. 2.16-2.19: reflect the knee across the femur-foot line if it is convex.
    b = foot
    w = knee
    cross = b[..., 0] * w[..., 1] - b[..., 1] * w[..., 0]
    bb = np.maximum(np.sum(b * b, axis=-1, keepdims=True), 1e-24)
    w_rej = w - np.sum(w * b, axis=-1, keepdims=True) / bb * b
    knee = np.where((cross > 0)[..., None], knee - 2 * w_rej, knee)
    # Eq. 2.20-2.21 (the femur plane's v axis points along -z for alpha1=-90 deg).
    gamma2 = np.arctan2(knee[..., 1], knee[..., 0])
    gamma3 = np.arctan2(foot[..., 1] - knee[..., 1], foot[..., 0] - knee[..., 0]) - gamma2
    return _finish(constants, np.stack([gamma1, gamma2, gamma3], axis=-1))


def leg_reach_to_point(params: LegGeometry, feet_B: np.ndarray) -> np.ndarray:
    """(..., 6) m by which each leg misses `feet_B` (0 where it reaches)."""
    q = analytic_inverse_kinematics(params, feet_B)
    return np.linalg.norm(forward_kinematics(params, q) - feet_B, axis=-1)
