"""Heightmap of a point cloud (Section 2.1.3).

The xy extent of the cloud is divided into square tiles; each tile holds the
height of the highest point inside it (so at a vertical edge a tile straddling
it reports the top: the max-per-tile rule rounds up). Tiles no point fell into
are filled by iterative interpolation: each pass sets every empty tile that
has filled 8-neighbours to their mean, until none is empty.

Sampling is O(1) per query (index arithmetic into a 2-D array) and vectorized.
Queries outside the mapped rectangle are handled by `outside`:
  "clamp" (default) -- the height of the nearest border tile (the map's edge
                       extends outward; the movement generator relies on this);
  "nan"             -- NaN for those queries;
  "raise"           -- ValueError naming how many queries fell outside.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

Outside = Literal["clamp", "nan", "raise"]
_OUTSIDE = ("clamp", "nan", "raise")


class Heightmap:
    """A max-per-tile height grid.

    Attributes:
      origin_xy: (2,) m, world xy of the corner of tile (0, 0).
      tile_size: m, tile edge length.
      heights: (nx, ny) m, tile heights; heights[i, j] covers
        [origin + i*tile, origin + (i+1)*tile) x [.. j ..).
      filled_from_points: (nx, ny) bool, True where a point fell in the tile.
    """

    def __init__(
        self, origin_xy: np.ndarray, tile_size: float, heights: np.ndarray, filled_from_points: np.ndarray | None = None
    ):
        if not tile_size > 0:
            raise ValueError(f"tile_size: must be > 0 m, got {tile_size}")
        heights = np.asarray(heights, dtype=float)
        if heights.ndim != 2 or min(heights.shape) < 1:
            raise ValueError(f"heights: expected a non-empty 2-D array, got shape {heights.shape}")
        if not np.all(np.isfinite(heights)):
            raise ValueError("heights: contains NaN or inf (unfilled tiles?)")
        self.origin_xy = np.asarray(origin_xy, dtype=float).reshape(2)
        self.tile_size = float(tile_size)
        self.heights = heights
        self._flat = heights.ravel()
        self._nx, self._ny = heights.shape
        self.filled_from_points = (
            np.ones_like(heights, dtype=bool) if filled_from_points is None else filled_from_points
        )

    @property
    def shape(self) -> tuple[int, int]:
        return self._nx, self._ny

    @property
    def bounds_xy(self) -> np.ndarray:
        """[[xmin, ymin], [xmax, ymax]] m of the mapped rectangle."""
        return np.array([self.origin_xy, self.origin_xy + self.tile_size * np.array(self.shape)])

    @classmethod
    def from_points(cls, points: np.ndarray, tile_size: float, bounds_xy: np.ndarray | None = None) -> Heightmap:
        """Builds the heightmap of `points` (N, 3) m with square tiles of `tile_size` m.

        `bounds_xy` ([[xmin, ymin], [xmax, ymax]]) fixes the mapped rectangle;
        by default it is the points' xy bounding box. Points outside it are
        ignored.
        """
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"points: expected shape (N, 3) (x, y, z in m), got {points.shape}")
        if len(points) == 0:
            raise ValueError("points: the point cloud is empty; need at least one point")
        if not np.all(np.isfinite(points)):
            raise ValueError("points: contains NaN or inf")
        if not (isinstance(tile_size, (int, float)) and tile_size > 0):
            raise ValueError(f"tile_size: must be > 0 m, got {tile_size}")
        if bounds_xy is None:
            lo = points[:, :2].min(axis=0)
            hi = points[:, :2].max(axis=0)
        else:
            bounds_xy = np.asarray(bounds_xy, dtype=float)
            if bounds_xy.shape != (2, 2) or np.any(bounds_xy[1] <= bounds_xy[0]):
                raise ValueError(f"bounds_xy: expected [[xmin, ymin], [xmax, ymax]] with max > min, got {bounds_xy}")
            lo, hi = bounds_xy
        n = np.maximum(np.ceil((hi - lo) / tile_size - 1e-9).astype(int), 1)
        # Per axis on 1-D columns: the same elementwise arithmetic as on the (N, 2) block, several times faster.
        i = np.floor((points[:, 0] - lo[0]) / tile_size).astype(np.int64)
        j = np.floor((points[:, 1] - lo[1]) / tile_size).astype(np.int64)
        # A point exactly on the far edge belongs to the last tile.
        i[i == n[0]] = n[0] - 1
        j[j == n[1]] = n[1] - 1
        inside = (i >= 0) & (i < n[0]) & (j >= 0) & (j < n[1])
        flat = i[inside] * n[1] + j[inside]
        z = points[inside, 2]
        if len(z) == 0:
            raise ValueError("points: no point lies inside bounds_xy")
        grid = np.full(n[0] * n[1], -np.inf)
        np.maximum.at(grid, flat, z)
        grid = grid.reshape(n[0], n[1])
        filled = np.isfinite(grid)
        return cls(lo, tile_size, _fill_holes(grid, filled), filled)

    def tile_index(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(i, j, inside) tile indices of xy (..., 2), clamped, and whether xy is mapped."""
        f = (np.asarray(xy, dtype=float) - self.origin_xy) / self.tile_size
        i = np.floor(f[..., 0]).astype(np.int64)
        j = np.floor(f[..., 1]).astype(np.int64)
        inside = (i >= 0) & (i < self._nx) & (j >= 0) & (j < self._ny)
        return np.minimum(np.maximum(i, 0), self._nx - 1), np.minimum(np.maximum(j, 0), self._ny - 1), inside

    def sample(self, xy: np.ndarray, outside: Outside = "clamp") -> np.ndarray:
        """Heights (m) at world points xy (..., 2); see the module doc for `outside`."""
        if outside not in _OUTSIDE:
            raise ValueError(f"outside: {outside!r} is not one of {list(_OUTSIDE)}")
        xy = np.asarray(xy, dtype=float)
        if xy.shape[-1:] != (2,):
            raise ValueError(f"xy: expected shape (..., 2), got {xy.shape}")
        i, j, inside = self.tile_index(xy)
        h = self._flat[i * self._ny + j]
        if outside != "clamp" and not np.all(inside):
            if outside == "raise":
                raise ValueError(
                    f"{int(np.size(inside) - np.count_nonzero(inside))} query point(s) lie outside "
                    f"the mapped area {self.bounds_xy.tolist()}"
                )
            h = np.where(inside, h, np.nan)
        return h

    def grid_arrays(self) -> tuple[float, float, float, np.ndarray, np.ndarray]:
        """(origin x, origin y, tile size, [nx, ny], the heights flattened row-major): what a compiled sampler
        needs (hexdrake.control.stages), the same tiles `sample` reads."""
        return (
            float(self.origin_xy[0]),
            float(self.origin_xy[1]),
            float(self.tile_size),
            np.array([self._nx, self._ny], dtype=np.int64),
            self._flat,
        )

    def sample_one(self, x: float, y: float) -> float:
        """Height (m) at one point, clamped to the border: scalar arithmetic only."""
        i = int((x - self.origin_xy[0]) // self.tile_size)
        j = int((y - self.origin_xy[1]) // self.tile_size)
        i = 0 if i < 0 else (self._nx - 1 if i >= self._nx else i)
        j = 0 if j < 0 else (self._ny - 1 if j >= self._ny else j)
        return float(self._flat[i * self._ny + j])


class GridArrays:
    """A heightmap's `grid_arrays()`, unpacked once per heightmap object: a port's cached value stays the same
    object, so the compiled samplers read it without converting it again every tick."""

    def __init__(self) -> None:
        self._heightmap: Heightmap | None = None
        self._grid: tuple[float, float, float, np.ndarray, np.ndarray] | None = None

    def of(self, heightmap: Heightmap) -> tuple[float, float, float, np.ndarray, np.ndarray]:
        if heightmap is not self._heightmap or self._grid is None:
            self._heightmap, self._grid = heightmap, heightmap.grid_arrays()
        return self._grid


def _fill_holes(grid: np.ndarray, filled: np.ndarray) -> np.ndarray:
    """Iteratively sets empty tiles to the mean of their filled 8-neighbours."""
    grid = np.where(filled, grid, 0.0)
    filled = filled.copy()
    while not filled.all():
        values = np.pad(np.where(filled, grid, 0.0), 1)
        counts = np.pad(filled.astype(float), 1)
        total = np.zeros_like(grid)
        number = np.zeros_like(grid)
        nx, ny = grid.shape
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == 0 and dj == 0:
                    continue
                total += values[1 + di : 1 + di + nx, 1 + dj : 1 + dj + ny]
                number += counts[1 + di : 1 + di + nx, 1 + dj : 1 + dj + ny]
        newly = (~filled) & (number > 0)
        grid[newly] = total[newly] / number[newly]
        filled |= newly
    return grid
