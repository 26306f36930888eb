"""What the heightmap says about the ground under the robot: a few numbers per window, as one compiled kernel.

The window is a grid in the torso's yaw frame, x from -WINDOW_BACK to +WINDOW_AHEAD and y within
+-WINDOW_HALF_WIDTH (m), every WINDOW_SPACING: short along x, the ground the feet stand on and step to (the legs
reach about 0.25 m from the torso's centre), so that the window turns from one segment of a course to the next as
the torso crosses the boundary; wide across, since a segment's relief runs across the whole course and more of it
tells a bump field's amplitude better without delaying the turn. Each sample is the heightmap's tile
(hexdrake.world.heightmap, clamped at its border) under the point.
Neighbour differences dh are taken along the window's x and y between adjacent samples.

A second, wide window of +-WIDE_HALF_LENGTH by +-WIDE_HALF_WIDTH adds the first five features again over more
ground (the smooth presets' amplitude varies from one bump to the next; a wider look averages more of them). The
sizes were chosen on the fitting courses by the switcher's accuracy after its filter and hysteresis (the torso
carried along each course, no physics): widening the windows across (near +-0.2 -> +-0.4 m, wide +-0.3 ->
+-0.8 m) raised the worst preset's share from 74 % to 76 % and big bumps' from 74 % to 87 % (bumps 0.205 m, big
bumps 0.29 m; 20 courses); a longer wide window (+-0.7 m) lowered it.
Where a walk strays off a course's centre line, the samples beyond its border repeat the border's tiles.

Features (FEATURE_NAMES, in this order; the first five are log10(value + FEATURE_FLOOR) of a length in m,
since the presets' roughness differs by orders of magnitude):

  log_std        standard deviation of the window's heights
  log_range      highest minus lowest sample
  log_step_x     mean abs(dh) along x
  log_step_y     mean abs(dh) along y
  log_curvature  mean abs second difference along x and y (small on smooth bumps, large at vertical edges)
  edges          the fraction of neighbour pairs with abs(dh) > EDGE_JUMP (a wall between them)
  edges_along_x  (edges along x - edges along y) / (all edges + 1): near 1 on stairs, near 0 on rocks
  climb          mean signed dh along x over EDGE_JUMP pairs only, per pair (positive up the stairs), m
  level_share    the fraction of neighbour pairs with abs(dh) < LEVEL_JUMP (cell tops are level, bumps are not)

Every sum runs in a fixed order in scalar loops (no BLAS, no FMA): the same bits on every machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit

WINDOW_BACK = 0.25
WINDOW_AHEAD = 0.25
WINDOW_HALF_WIDTH = 0.4
WINDOW_SPACING = 0.03
#: m, a neighbour difference above this is an edge (rocks' 0.05 m steps, stairs' risers; bumps' slopes stay below)
EDGE_JUMP = 0.02
#: m, a neighbour difference below this is level ground
LEVEL_JUMP = 0.002
#: m, added before the logarithms (flat ground's zeros)
FEATURE_FLOOR = 1e-3

WIDE_HALF_LENGTH = 0.5
WIDE_HALF_WIDTH = 0.8
FEATURE_NAMES: tuple[str, ...] = (
    "log_std",
    "log_range",
    "log_step_x",
    "log_step_y",
    "log_curvature",
    "edges",
    "edges_along_x",
    "climb",
    "level_share",
    "wide_log_std",
    "wide_log_range",
    "wide_log_step_x",
    "wide_log_step_y",
    "wide_log_curvature",
)
NUM_FEATURES = len(FEATURE_NAMES)


def window_geometry() -> np.ndarray:
    """The constants the features depend on, in one array (a fitted classifier records them and is refused
    where they changed): [back, ahead, half width, spacing, wide half length, wide half width, edge jump,
    level jump, floor]."""
    return np.array(
        [
            WINDOW_BACK,
            WINDOW_AHEAD,
            WINDOW_HALF_WIDTH,
            WINDOW_SPACING,
            WIDE_HALF_LENGTH,
            WIDE_HALF_WIDTH,
            EDGE_JUMP,
            LEVEL_JUMP,
            FEATURE_FLOOR,
        ]
    )


def window_size() -> tuple[int, int]:
    """(samples along x, samples along y) of the window."""
    along_x = int(round((WINDOW_BACK + WINDOW_AHEAD) / WINDOW_SPACING)) + 1
    along_y = int(round(2 * WINDOW_HALF_WIDTH / WINDOW_SPACING)) + 1
    return along_x, along_y


@njit(cache=True)
def _window_heights(origin_x, origin_y, tile, shape, heights, x, y, yaw, back, spacing, half_width, nu, nv):
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty((nu, nv))
    for a in range(nu):
        u = -back + a * spacing
        for b in range(nv):
            v = -half_width + b * spacing
            px = x + c * u - s * v
            py = y + s * u + c * v
            i = int(np.floor((px - origin_x) / tile))
            j = int(np.floor((py - origin_y) / tile))
            i = 0 if i < 0 else (shape[0] - 1 if i >= shape[0] else i)
            j = 0 if j < 0 else (shape[1] - 1 if j >= shape[1] else j)
            out[a, b] = heights[i * shape[1] + j]
    return out


@njit(cache=True)
def _features(h, edge_jump, level_jump, floor):
    nu, nv = h.shape
    count = nu * nv
    total = 0.0
    low, high = h[0, 0], h[0, 0]
    for a in range(nu):
        for b in range(nv):
            total += h[a, b]
            low = min(low, h[a, b])
            high = max(high, h[a, b])
    mean = total / count
    square = 0.0
    for a in range(nu):
        for b in range(nv):
            square += (h[a, b] - mean) * (h[a, b] - mean)
    step_x = step_y = curvature = climb = 0.0
    edges_x = edges_y = level = 0
    pairs_x = (nu - 1) * nv
    pairs_y = nu * (nv - 1)
    for a in range(nu - 1):
        for b in range(nv):
            dh = h[a + 1, b] - h[a, b]
            step_x += abs(dh)
            if abs(dh) > edge_jump:
                edges_x += 1
                climb += dh
            if abs(dh) < level_jump:
                level += 1
    for a in range(nu):
        for b in range(nv - 1):
            dh = h[a, b + 1] - h[a, b]
            step_y += abs(dh)
            if abs(dh) > edge_jump:
                edges_y += 1
            if abs(dh) < level_jump:
                level += 1
    for a in range(1, nu - 1):
        for b in range(nv):
            curvature += abs(h[a + 1, b] - 2.0 * h[a, b] + h[a - 1, b])
    for a in range(nu):
        for b in range(1, nv - 1):
            curvature += abs(h[a, b + 1] - 2.0 * h[a, b] + h[a, b - 1])
    bends = (nu - 2) * nv + nu * (nv - 2)
    edges = edges_x + edges_y
    out = np.empty(9)
    out[0] = np.log10(np.sqrt(square / count) + floor)
    out[1] = np.log10(high - low + floor)
    out[2] = np.log10(step_x / pairs_x + floor)
    out[3] = np.log10(step_y / pairs_y + floor)
    out[4] = np.log10(curvature / bends + floor)
    out[5] = edges / (pairs_x + pairs_y)
    out[6] = (edges_x - edges_y) / (edges + 1.0)
    out[7] = climb / pairs_x
    out[8] = level / (pairs_x + pairs_y)
    return out


def window_features(
    grid: tuple[float, float, float, np.ndarray, np.ndarray], x: float, y: float, yaw: float
) -> np.ndarray:
    """The features (NUM_FEATURES,) of the window around a torso at (x, y) m with heading `yaw` rad on the
    heightmap `grid` (Heightmap.grid_arrays())."""
    origin_x, origin_y, tile, shape, heights = grid
    nu, nv = window_size()
    h = _window_heights(
        origin_x,
        origin_y,
        tile,
        shape,
        heights,
        float(x),
        float(y),
        float(yaw),
        WINDOW_BACK,
        WINDOW_SPACING,
        WINDOW_HALF_WIDTH,
        nu,
        nv,
    )
    near = _features(h, EDGE_JUMP, LEVEL_JUMP, FEATURE_FLOOR)
    wide_u = int(round(2 * WIDE_HALF_LENGTH / WINDOW_SPACING)) + 1
    wide_v = int(round(2 * WIDE_HALF_WIDTH / WINDOW_SPACING)) + 1
    h = _window_heights(
        origin_x,
        origin_y,
        tile,
        shape,
        heights,
        float(x),
        float(y),
        float(yaw),
        WIDE_HALF_LENGTH,
        WINDOW_SPACING,
        WIDE_HALF_WIDTH,
        wide_u,
        wide_v,
    )
    wide = _features(h, EDGE_JUMP, LEVEL_JUMP, FEATURE_FLOOR)
    return np.concatenate((near, wide[:5]))
