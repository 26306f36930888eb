"""The terrain's collision geometry: the same solid as its mesh, in the pieces contact is cheapest on.

A terrain (hexdrake.world.terrain) is one closed triangle mesh. For hydroelastic
contact the mesh is exact, but Drake's cost per robot-shape/terrain pair
grows with the size of the whole mesh, not only with the faces under the
foot. `terrain_collision(terrain, "pieces")` gives the same solid as pieces
contact is fast on:

  flat (any slope)   the plane z = tan(slope) x: one rigid HalfSpace.
  stairs (and any    a cell height field that merges into at most
  few-level field)   MAX_TERRAIN_BOXES boxes: one box per maximal rectangle
                     of cells of equal height, from the terrain's base
                     (z_base) to its top (`merged_cell_boxes`).
  bumps, rocks       the walkable surface's own triangles, cut into square
                     tiles of TILE_SIZE (each triangle in the tile of its
                     centroid): the same triangles, in small meshes.

Measured on big bumps (six feet, 4 cm hint, bench/bench_engines.py): the
contact query took 0.47 ms per step against the one 16k-triangle mesh and
0.09 ms against 0.3 m tiles. Rocks (about 1050 boxes at 3 cm cells) are
faster as tiles than as boxes (0.085 against 0.133 ms: a foot near a seam
touches several boxes). "mesh" always gives the one closed mesh. Both kinds
describe the same solid (tests/test_collision.py samples heights on each);
the perception point cloud is sampled from the mesh's surface whatever the
physics collides with, so the movement generator sees the same cloud.

Box layout: (n, 6) rows [x_min, y_min, z_min, x_max, y_max, z_max] m in W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hexdrake.world.terrain import Terrain

TerrainCollisionKind = Literal["pieces", "mesh"]
TERRAIN_COLLISION_KINDS: tuple[str, ...] = ("pieces", "mesh")

#: A cell field needing more boxes than this (rocks) is cut into mesh tiles instead.
MAX_TERRAIN_BOXES = 100
#: m, edge of the square tiles a mesh surface is cut into.
TILE_SIZE = 0.3


@dataclass(frozen=True)
class TerrainCollision:
    """What the physics collides with.

    shape: "half_space" | "boxes" | "mesh_tiles" | "mesh" (the terrain's one closed mesh).
    normal_W, point_W: the half space's outward unit normal and a point on its boundary (m).
    boxes: (n, 6) box rows (module docstring), empty unless shape is "boxes".
    tiles: (vertices (k, 3) m in W, faces (m, 3)) per tile of the walkable surface, for "mesh_tiles".
    """

    shape: Literal["half_space", "boxes", "mesh_tiles", "mesh"]
    normal_W: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    point_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    tiles: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Top of the collision solid (m) at points xy (..., 2); NaN where a box union has no box."""
        xy = np.asarray(xy, dtype=float)
        if self.shape == "half_space":
            n, p = self.normal_W, self.point_W
            return p[2] - (n[0] * (xy[..., 0] - p[0]) + n[1] * (xy[..., 1] - p[1])) / n[2]
        if self.shape != "boxes":
            raise ValueError(f"height_at: a {self.shape}'s heights are Terrain.height_at (the same triangles)")
        flat = xy.reshape(-1, 2)
        b = self.boxes
        inside = (
            (flat[:, None, 0] >= b[None, :, 0])
            & (flat[:, None, 0] <= b[None, :, 3])
            & (flat[:, None, 1] >= b[None, :, 1])
            & (flat[:, None, 1] <= b[None, :, 4])
        )
        tops = np.where(inside, b[None, :, 5], -np.inf).max(axis=1)
        return np.where(np.isfinite(tops), tops, np.nan).reshape(xy.shape[:-1])


def terrain_collision(
    terrain: Terrain, kind: TerrainCollisionKind = "pieces", bounded: bool = False
) -> TerrainCollision:
    """The collision geometry of `terrain` in representation `kind` ("pieces" or "mesh").

    `bounded` (a segment of a course, with neighbours) keeps flat ground to the terrain's own rectangle: one
    box from z_base to the ground instead of the unbounded half space (level ground; sloped ground is tiles).
    """
    if kind not in TERRAIN_COLLISION_KINDS:
        raise ValueError(f"terrain_collision: {kind!r} is not one of {list(TERRAIN_COLLISION_KINDS)}")
    if kind == "mesh":
        return TerrainCollision("mesh")
    params = terrain.params
    if params.kind == "flat" and bounded:
        if params.slope == 0:
            (x0, y0), (x1, y1) = terrain.bounds_xy
            return TerrainCollision("boxes", boxes=np.array([[x0, y0, terrain.z_base, x1, y1, params.base_height]]))
        return TerrainCollision("mesh_tiles", tiles=surface_tiles(terrain.surface.vertices, terrain.surface.faces))
    if params.kind == "flat":
        slope = math.tan(math.radians(params.slope))
        normal = np.array([-slope, 0.0, 1.0]) / math.hypot(slope, 1.0)
        return TerrainCollision("half_space", normal_W=normal, point_W=np.array([0.0, 0.0, params.base_height]))
    if terrain.cell_heights is not None:
        boxes = merged_cell_boxes(terrain.xs, terrain.ys, terrain.cell_heights, terrain.z_base)
        if len(boxes) <= MAX_TERRAIN_BOXES:
            return TerrainCollision("boxes", boxes=boxes)
    return TerrainCollision("mesh_tiles", tiles=surface_tiles(terrain.surface.vertices, terrain.surface.faces))


def surface_tiles(
    vertices: np.ndarray, faces: np.ndarray, tile_size: float = TILE_SIZE
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The triangles (vertices (n, 3), faces (m, 3)) cut into square tiles of `tile_size` m by centroid.

    Every triangle lands in exactly one tile, unchanged, so the union of the tiles is the input surface;
    each tile keeps only the vertices its faces use.
    """
    centroids = vertices[faces].mean(axis=1)
    keys = np.floor(centroids[:, :2] / tile_size).astype(np.int64)
    _, tile_of_face = np.unique(keys, axis=0, return_inverse=True)
    tile_of_face = tile_of_face.ravel()
    tiles = []
    for k in range(int(tile_of_face.max()) + 1 if len(faces) else 0):
        tile_faces = faces[tile_of_face == k]
        used, local = np.unique(tile_faces, return_inverse=True)
        tiles.append((vertices[used], local.reshape(-1, 3)))
    return tiles


def merged_cell_boxes(xs: np.ndarray, ys: np.ndarray, heights: np.ndarray, z_base: float) -> np.ndarray:
    """Boxes covering a cell height field exactly, one per greedy maximal rectangle of equal height.

    xs (nx+1,), ys (ny+1,) are the cell edges (m); heights (nx, ny) the cell tops (m). Greedy: from the
    first uncovered cell (x-major order) grow along y while the height holds, then along x while the
    whole strip holds; every cell ends up in exactly one box.
    """
    nx, ny = heights.shape
    covered = np.zeros((nx, ny), dtype=bool)
    rows = []
    for i in range(nx):
        for j in range(ny):
            if covered[i, j]:
                continue
            h = heights[i, j]
            j_end = j + 1
            while j_end < ny and not covered[i, j_end] and heights[i, j_end] == h:
                j_end += 1
            i_end = i + 1
            while i_end < nx and not covered[i_end, j:j_end].any() and bool(np.all(heights[i_end, j:j_end] == h)):
                i_end += 1
            covered[i:i_end, j:j_end] = True
            rows.append((xs[i], ys[j], z_base, xs[i_end], ys[j_end], h))
    return np.array(rows, dtype=float).reshape(-1, 6)
