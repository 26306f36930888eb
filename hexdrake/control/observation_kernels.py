"""The GP, TH and LH networks' observations (Tables 2.5, 2.7 and 2.9) as compiled kernels.

Assembling is copying, one division, comparisons and the noise's additions, so these kernels give the numbers
of the numpy oracle (tests/reference/systems.py) bit for bit; tests/test_system_kernels.py checks them at
every tick of real episodes. What they save is numpy's per-call overhead on six-row arrays, a few dozen calls
a tick. The networks' forward passes are hexdrake.control.network_kernels'.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hexdrake.contract.layout import Layout
from hexdrake.contract.signals import GENERATOR_STATE, JOINT_STATE, TORSO_STATE

_L = GENERATOR_STATE
PHASE, STUCK, DISTANCE = _L.slice("phase").start, _L.slice("stuck").start, _L.slice("distance").start
NORMAL, FEET = _L.slice("normal").start, _L.slice("feet").start
JOINT_Q = JOINT_STATE.slice("q").start
TORSO_P, TORSO_QUAT = TORSO_STATE.slice("p_WB").start, TORSO_STATE.slice("quat_WB").start


def noisy_indices(layout: Layout) -> np.ndarray:
    """The noisy entries of `layout` as an index array (the kernels' form of `Layout.noisy_columns`)."""
    return np.flatnonzero(layout.noisy_mask()).astype(np.int64)


@njit(cache=True)
def _add_noise_rows(obs, noise, noisy):
    for row in range(obs.shape[0]):
        for k in range(noisy.shape[0]):
            obs[row, noisy[k]] += noise[row, k]


@njit(cache=True)
def gp_observation(x, foot_force, joint_state, radius, contact_force, relative_order, noise, noisy, with_noise):
    """(6, 25) GP observations, `GP_OBSERVATION` per leg: the six-leg blocks in leg-relative order."""
    obs = np.empty((6, 25))
    for leg in range(6):
        for k in range(6):
            other = relative_order[leg, k]
            obs[leg, k] = x[PHASE + other]
            obs[leg, 6 + k] = x[STUCK + other]
            obs[leg, 12 + k] = 1.0 if foot_force[other] > contact_force else 0.0
        obs[leg, 18] = x[DISTANCE + leg] / radius
        for k in range(3):
            obs[leg, 19 + k] = x[NORMAL + k]
            obs[leg, 22 + k] = joint_state[JOINT_Q + 3 * leg + k]
    if with_noise:
        _add_noise_rows(obs, noise, noisy)
    return obs


@njit(cache=True)
def lh_observation(
    x,
    foot_force,
    joint_state,
    origin_x,
    origin_y,
    tile,
    grid_shape,
    heights,
    foot_radius,
    lift_scale,
    contact_force,
    noise,
    noisy,
    with_noise,
):
    """(6, 8) LH observations, `LH_OBSERVATION` per leg; the ground under each foot is read as
    `Heightmap.sample` reads it (the tile floor((p - origin) / tile), clamped to the map)."""
    nx, ny = grid_shape[0], grid_shape[1]
    obs = np.empty((6, 8))
    for leg in range(6):
        for k in range(3):
            obs[leg, k] = x[NORMAL + k]
            obs[leg, 3 + k] = joint_state[JOINT_Q + 3 * leg + k]
        obs[leg, 6] = 1.0 if foot_force[leg] > contact_force else 0.0
        px, py, pz = x[FEET + 3 * leg], x[FEET + 3 * leg + 1], x[FEET + 3 * leg + 2]
        i = int(math.floor((px - origin_x) / tile))
        j = int(math.floor((py - origin_y) / tile))
        i = 0 if i < 0 else (nx - 1 if i >= nx else i)
        j = 0 if j < 0 else (ny - 1 if j >= ny else j)
        obs[leg, 7] = (pz - foot_radius - heights[i * ny + j]) / lift_scale
    if with_noise:
        _add_noise_rows(obs, noise, noisy)
    return obs


@njit(cache=True)
def th_observation(
    x,
    foot_force,
    torso_state,
    origin_x,
    origin_y,
    tile,
    grid_shape,
    heights,
    height_scale,
    contact_force,
    noise,
    noisy,
    with_noise,
):
    """(25,) TH observation, `TH_OBSERVATION`: roll, pitch, yaw as `quaternion_to_rpy` computes them, the ground
    under the torso as `Heightmap.sample_one` reads it (Python's floor division, clamped to the map)."""
    nx, ny = grid_shape[0], grid_shape[1]
    obs = np.empty(25)
    for k in range(6):
        obs[k] = x[PHASE + k]
        obs[6 + k] = x[STUCK + k]
        obs[12 + k] = 1.0 if foot_force[k] > contact_force else 0.0
    for k in range(3):
        obs[18 + k] = x[NORMAL + k]
    w, qx, qy, qz = (
        torso_state[TORSO_QUAT],
        torso_state[TORSO_QUAT + 1],
        torso_state[TORSO_QUAT + 2],
        torso_state[TORSO_QUAT + 3],
    )
    obs[21] = math.atan2(2 * (w * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    obs[22] = math.asin(max(-1.0, min(1.0, 2 * (w * qy - qz * qx))))
    obs[23] = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    px, py, pz = torso_state[TORSO_P], torso_state[TORSO_P + 1], torso_state[TORSO_P + 2]
    i = int((px - origin_x) // tile)
    j = int((py - origin_y) // tile)
    i = 0 if i < 0 else (nx - 1 if i >= nx else i)
    j = 0 if j < 0 else (ny - 1 if j >= ny else j)
    obs[24] = (pz - heights[i * ny + j]) / height_scale
    if with_noise:
        for k in range(noisy.shape[0]):
            obs[noisy[k]] += noise[k]
    return obs
