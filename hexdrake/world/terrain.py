"""Terrains of Sections 2.4.3 and 2.7: exact surfaces for physics, point clouds for perception.

A terrain is a height field over a rectangle (world frame W, z up) built one
of two ways:
  * vertex height field (`flat`, `simplex`): heights at the corners of a
    square grid, triangulated -- smooth surfaces;
  * cell height field (`rocks`, `stairs`): one height per grid cell, flat cell
    tops joined by real vertical walls wherever neighbouring heights differ.
Either is closed by outer side walls and a bottom face, so the solid's
triangle mesh has consistent outward normals (vertex height fields are also
watertight; cell fields have T-junctions where walls of different heights
meet, which contact does not mind). The robot starts at the world origin
facing +x; a flat pad around the origin lets it stand before the terrain
begins (`start_pad_radius`).

The five presets of Table 2.12. The thesis gives no dimensions, only how much of its flat-ground
distance SA keeps on each (61 / 45 / 35 / 15 %, Tables 3.2-3.6), so the presets are calibrated to that
for the default robot (torso about 0.12 m above ground) and checked with bench/calibrate_terrains.py
on terrain seeds 500-539, which no training or evaluation uses: SA keeps 61 / 45 / 39 / 14 % there
(peak to valley is under the walked corridor, hexdrake.world.relief, mean over those seeds):
  flat       plane at z = 0, 6 m x 6 m around the start (room to walk any way).
  bumps      simplex, amplitude 0.205 m, features 0.45 m (peak to valley ~0.23 m).
  big_bumps  simplex, amplitude 0.29 m, features 0.55 m (peak to valley ~0.31 m).
  rocks      simplex of amplitude 0.13 m quantised in 0.05 m steps (vertical edges, every one above
             the 0.035 m default lift), features 0.35 m.
  stairs     6 steps of 0.05 m rise and 0.30 m run, the first 0.33 m ahead, in a 0.9 m wide
             U-shaped corridor whose side walls stand 0.2 m above the top step. A 0.05 m riser is
             higher than the default 0.035 m leg lift: the stairs are climbable only with a raised
             lift. Seeds other than 0 draw rise 0.04-0.06 m, run 0.25-0.35 m, first step
             0.28-0.38 m and corridor 0.8-1.0 m (`seeded_stairs`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import opensimplex
import trimesh

from hexdrake.common.config import load_dataclass
from hexdrake.common.files import atomic_write_text
from hexdrake.common.limits import (
    MAX_STAIRS_RISE,
    MAX_TERRAIN_AREA,
    MAX_TERRAIN_CELLS,
    MAX_TERRAIN_POINTS,
    check_int,
    check_number,
    check_seed,
    check_vector,
)
from hexdrake.contract.names import PRESET_NAMES

TerrainKind = Literal["flat", "simplex", "rocks", "stairs"]


@dataclass
class TerrainParams:
    """Controls of the terrain generator (SI units).

    kind: "flat" | "simplex" | "rocks" | "stairs".
    size: [length along x, width along y] in m.
    position: [x, y] m of the terrain rectangle's centre.
    slope: deg, incline added along +x (positive climbs).
    scale: m, horizontal feature length of the simplex noise.
    height: m, amplitude of the simplex noise.
    seed: noise seed.
    point_density: points per m^2 of surface in the perception point cloud.
    point_noise: m, standard deviation of Gaussian noise added to each point.
    cell_size: m, grid spacing of the mesh (triangle legs are this long).
    rock_step: m, height quantum of `rocks`.
    start_pad_radius: m, radius of the flat pad at the origin (0 disables),
      where the robot stands at the start;
    start_pad_blend: m, the ring beyond it over which the pad blends into the
      terrain (the terrain is at full relief from radius + blend on).
    step_start, step_length, step_height, step_count: stairs (m, m, m, -).
    corridor_width, wall_height: the stairs' U-shaped corridor (m).
    base_depth: m, thickness of the solid below the terrain's lowest point.
    base_height: m, height added everywhere (a course's segments stand at the level the previous left off).
    end_margin, end_blend: m; with end_blend > 0 the relief (simplex and rocks noise) is flat within end_margin
      of both x ends and blends back in over the next end_blend, so that neighbouring segments of a course
      (hexdrake.world.course) meet at base_height with no step.
    holds_start: whether the terrain must cover the robot's start at the origin (a course's later segments do not).
    """

    kind: TerrainKind = "flat"
    size: list[float] = field(default_factory=lambda: [4.0, 1.8])
    position: list[float] = field(default_factory=lambda: [1.2, 0.0])
    slope: float = 0.0
    scale: float = 0.6
    height: float = 0.0
    seed: int = 0
    point_density: float = 4000.0
    point_noise: float = 0.0
    cell_size: float = 0.03
    rock_step: float = 0.03
    start_pad_radius: float = 0.25
    start_pad_blend: float = 0.08
    step_start: float = 0.5
    step_length: float = 0.30
    step_height: float = 0.05
    step_count: int = 6
    corridor_width: float = 0.9
    wall_height: float = 0.2
    base_depth: float = 0.1
    base_height: float = 0.0
    end_margin: float = 0.0
    end_blend: float = 0.0
    holds_start: bool = True

    def __post_init__(self) -> None:
        kinds = ("flat", "simplex", "rocks", "stairs")
        if self.kind not in kinds:
            raise ValueError(f"TerrainParams.kind: {self.kind!r} is not one of {list(kinds)}")
        length, width = check_vector("TerrainParams.size", self.size, 2, 0.05, 100.0)
        check_vector("TerrainParams.position", self.position, 2, -100.0, 100.0)
        for name, high in (
            ("scale", 100.0),
            ("point_density", 1e6),
            ("cell_size", 1.0),
            ("rock_step", 1.0),
            ("step_length", 10.0),
            ("corridor_width", 100.0),
            ("base_depth", 10.0),
        ):
            check_number(f"TerrainParams.{name}", getattr(self, name), 0.0, high, low_open=True)
        for name, high in (
            ("height", 2.0),
            ("point_noise", 0.5),
            ("start_pad_radius", 10.0),
            ("start_pad_blend", 10.0),
            ("step_height", 1.0),
            ("wall_height", 2.0),
            ("end_margin", 10.0),
            ("end_blend", 10.0),
        ):
            check_number(f"TerrainParams.{name}", getattr(self, name), 0.0, high)
        check_number("TerrainParams.slope", self.slope, -45.0, 45.0, low_open=True, high_open=True)
        check_number("TerrainParams.step_start", self.step_start, -100.0, 100.0)
        check_number("TerrainParams.base_height", self.base_height, -100.0, 100.0)
        if not isinstance(self.holds_start, bool):
            raise ValueError(f"TerrainParams.holds_start: expected true or false, got {self.holds_start!r}")
        check_int("TerrainParams.step_count", self.step_count, 0, 1000)
        if self.kind == "stairs" and self.step_count * self.step_height > MAX_STAIRS_RISE:
            raise ValueError(
                f"TerrainParams.step_count: {self.step_count} steps of {self.step_height:g} m rise "
                f"{self.step_count * self.step_height:g} m; at most {MAX_STAIRS_RISE:g} m in all (fewer "
                "or lower steps)"
            )
        check_seed("TerrainParams.seed", self.seed)
        px, py = self.position
        if self.holds_start and not (
            px - length / 2 <= -START_CLEARANCE
            and px + length / 2 >= START_CLEARANCE
            and py - width / 2 <= -START_CLEARANCE
            and py + width / 2 >= START_CLEARANCE
        ):
            raise ValueError(
                f"TerrainParams.size/position: the terrain {self.size} m centred at {self.position} "
                f"does not hold the robot's start (the origin, +-{START_CLEARANCE:g} m); the robot "
                "would stand off the terrain"
            )
        if min(length, width) < 4 * self.cell_size:
            raise ValueError(f"TerrainParams.cell_size: {self.cell_size} m is too coarse for size {self.size}")
        area = length * width
        if area > MAX_TERRAIN_AREA:
            raise ValueError(f"TerrainParams.size: {self.size} covers {area:g} m^2; at most {MAX_TERRAIN_AREA:g} m^2")
        cells = (length / self.cell_size) * (width / self.cell_size)
        if cells > MAX_TERRAIN_CELLS:
            raise ValueError(
                f"TerrainParams.cell_size: {self.cell_size} m gives {cells:.3g} mesh cells on "
                f"{self.size}; at most {MAX_TERRAIN_CELLS:g} (a larger cell_size or a smaller size)"
            )
        points = self.point_density * area
        if points > MAX_TERRAIN_POINTS:
            raise ValueError(
                f"TerrainParams.point_density: {self.point_density:g} points/m^2 gives {points:.3g} "
                f"points on {area:g} m^2; at most {MAX_TERRAIN_POINTS:g}"
            )


#: m around the origin, where the robot stands at the start, that every terrain must cover.
START_CLEARANCE = 0.35


def preset(name: str) -> TerrainParams:
    """The Table 2.12 terrain `name` (see the module docstring for dimensions)."""
    presets = {
        "flat": TerrainParams(kind="flat", size=[6.0, 6.0], position=[0.5, 0.0], cell_size=0.05),
        "bumps": TerrainParams(kind="simplex", height=0.205, scale=0.45),
        "big_bumps": TerrainParams(kind="simplex", height=0.29, scale=0.55),
        "rocks": TerrainParams(kind="rocks", height=0.13, scale=0.35, rock_step=0.05),
        "stairs": TerrainParams(kind="stairs", size=[4.0, 1.4], step_start=0.33),
    }
    if name not in presets:
        raise ValueError(f"terrain: unknown preset {name!r}; accepted values are {list(PRESET_NAMES)}")
    return presets[name]


def terrain_params(
    name: str, seed: int = 0, overrides: dict | None = None, where: str = "terrain_overrides"
) -> TerrainParams:
    """The checked TerrainParams of preset `name` with `seed` and `overrides` (types and ranges, before any mesh)."""
    check_seed("seed", seed)
    params = preset(name)
    data = {f.name: getattr(params, f.name) for f in dataclasses.fields(TerrainParams)}
    if params.kind == "stairs":
        data.update(seeded_stairs(seed))
    data.update(overrides or {})
    data["seed"] = seed
    return load_dataclass(TerrainParams, data, where)


#: Ranges the stairs' dimensions are drawn from for a seed other than 0 (seed 0: the preset's values).
STAIRS_RANGES: dict[str, tuple[float, float]] = {
    "step_height": (0.04, 0.06),
    "step_length": (0.25, 0.35),
    "step_start": (0.28, 0.38),
    "corridor_width": (0.8, 1.0),
}


def seeded_stairs(seed: int) -> dict[str, float]:
    """Riser height, tread depth, first-step distance and corridor width of the stairs of `seed` (m).

    Seed 0 keeps the preset (0.05 m risers, 0.30 m treads, first step 0.33 m ahead, 0.9 m corridor);
    any other seed draws each uniformly from STAIRS_RANGES, so held-out stairs differ in their geometry.
    """
    if seed == 0:
        return {}
    rng = np.random.default_rng([seed, 0x57A1])
    return {name: float(round(rng.uniform(low, high), 4)) for name, (low, high) in STAIRS_RANGES.items()}


def make_terrain(name: str, seed: int = 0, **overrides) -> Terrain:
    """Builds preset `name` with `seed` and any TerrainParams field overridden."""
    return Terrain(terrain_params(name, seed, overrides), name=name)


def _simplex(params: TerrainParams, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Two octaves of OpenSimplex noise on the grid x (nx,) by y (ny,), shape (nx, ny), in [-1, 1]-ish."""
    gen = opensimplex.OpenSimplex(int(params.seed))
    coarse = gen.noise2array(x / params.scale, y / params.scale).T
    fine = gen.noise2array(x / (0.5 * params.scale) + 37.1, y / (0.5 * params.scale) - 11.3).T
    return (coarse + 0.35 * fine) / 1.35


def _pad_weight(params: TerrainParams, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The relief's weight at (X, Y): 0 on the start pad and the end strips, 1 at full relief (smoothstep between)."""
    weight = np.ones_like(X)
    if params.start_pad_radius > 0:
        r = np.hypot(X, Y)
        if params.start_pad_blend <= 0:
            weight = (r > params.start_pad_radius).astype(float)
        else:
            weight = _smoothstep((r - params.start_pad_radius) / params.start_pad_blend)
    if params.end_blend > 0:
        x_low = params.position[0] - params.size[0] / 2
        x_high = params.position[0] + params.size[0] / 2
        to_end = np.minimum(X - x_low, x_high - X)
        weight = weight * _smoothstep((to_end - params.end_margin) / params.end_blend)
    return weight


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


class Terrain:
    """A generated terrain.

    Attributes:
      params: the TerrainParams it was built from; name: preset name.
      mesh: trimesh.Trimesh of the closed solid (outward normals) for physics.
      surface: trimesh.Trimesh of the walkable surface only (tops and walls,
        no outer skirt or bottom), from which the point cloud is sampled.
      points: (N, 3) m perception point cloud, `point_density` per m^2 of
        surface plus `point_noise`, seeded by `seed`.
      bounds_xy: (2, 2) [[xmin, ymin], [xmax, ymax]] m.
    """

    def __init__(self, params: TerrainParams, name: str | None = None):
        self.params = params
        self.name = name or params.kind
        p = params
        self.bounds_xy = np.array(
            [
                [p.position[0] - p.size[0] / 2, p.position[1] - p.size[1] / 2],
                [p.position[0] + p.size[0] / 2, p.position[1] + p.size[1] / 2],
            ]
        )
        nx = max(int(round(p.size[0] / p.cell_size)), 4)
        ny = max(int(round(p.size[1] / p.cell_size)), 4)
        self.xs = np.linspace(self.bounds_xy[0, 0], self.bounds_xy[1, 0], nx + 1)
        self.ys = np.linspace(self.bounds_xy[0, 1], self.bounds_xy[1, 1], ny + 1)
        if p.kind in ("flat", "simplex"):
            self.vertex_heights = self._vertex_heights()
            self.cell_heights = None
            top_v, top_f = _vertex_field_top(self.xs, self.ys, self.vertex_heights)
            border = _vertex_field_border(self.xs, self.ys, self.vertex_heights)
            wall_v, wall_f = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        else:
            self.vertex_heights = None
            self.cell_heights = self._cell_heights()
            top_v, top_f, wall_v, wall_f = _cell_field_top_and_walls(self.xs, self.ys, self.cell_heights)
            border = _cell_field_border(self.xs, self.ys, self.cell_heights)
        z_base = float(min(top_v[:, 2].min(), 0.0) - p.base_depth)
        skirt_v, skirt_f = _skirt(border, z_base, self.xs, self.ys)
        surf_v, surf_f = _concat([(top_v, top_f), (wall_v, wall_f)])
        self.surface = trimesh.Trimesh(surf_v, surf_f, process=True)
        all_v, all_f = _concat([(top_v, top_f), (wall_v, wall_f), (skirt_v, skirt_f)])
        self.mesh = trimesh.Trimesh(all_v, all_f, process=True)
        self.z_base = z_base
        self.points = self.sample_points(p.point_density, p.point_noise, seed=p.seed)

    # -------------------------------------------------------------- heights
    def _slope(self, X: np.ndarray) -> np.ndarray:
        return np.tan(np.radians(self.params.slope)) * X

    def _vertex_heights(self) -> np.ndarray:
        p = self.params
        X, Y = np.meshgrid(self.xs, self.ys, indexing="ij")
        h = np.zeros_like(X)
        if p.kind == "simplex" and p.height > 0:
            h = p.height * _simplex(p, self.xs, self.ys) * _pad_weight(p, X, Y)
        return h + self._slope(X) + p.base_height

    def _cell_heights(self) -> np.ndarray:
        p = self.params
        cx = 0.5 * (self.xs[1:] + self.xs[:-1])
        cy = 0.5 * (self.ys[1:] + self.ys[:-1])
        X, Y = np.meshgrid(cx, cy, indexing="ij")
        if p.kind == "rocks":
            raw = p.height * _simplex(p, cx, cy) * _pad_weight(p, X, Y)
            h = np.round(raw / p.rock_step) * p.rock_step
        else:
            k = np.floor((X - p.step_start) / p.step_length) + 1
            k = np.clip(k, 0, p.step_count)
            h = k * p.step_height
            top = p.step_count * p.step_height
            h = np.where(np.abs(Y) > p.corridor_width / 2, top + p.wall_height, h)
        return h + self._slope(X) + p.base_height

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Exact surface height (m) at points xy (..., 2) inside the terrain."""
        xy = np.asarray(xy, dtype=float)
        fx = np.clip((xy[..., 0] - self.xs[0]) / (self.xs[1] - self.xs[0]), 0, len(self.xs) - 1 - 1e-9)
        fy = np.clip((xy[..., 1] - self.ys[0]) / (self.ys[1] - self.ys[0]), 0, len(self.ys) - 1 - 1e-9)
        i, j = np.floor(fx).astype(int), np.floor(fy).astype(int)
        if self.cell_heights is not None:
            return self.cell_heights[i, j]
        # Matches the triangulation in _vertex_field_top (diagonal from (i,j) to (i+1,j+1)).
        u, v = fx - i, fy - j
        H = self.vertex_heights
        assert H is not None  # a terrain has cell heights or vertex heights
        h00, h10, h01, h11 = H[i, j], H[i + 1, j], H[i, j + 1], H[i + 1, j + 1]
        lower = u >= v
        return np.where(lower, h00 + u * (h10 - h00) + v * (h11 - h10), h00 + v * (h01 - h00) + u * (h11 - h01))

    # ------------------------------------------------------------ perception
    def sample_points(self, density: float, noise: float = 0.0, seed: int = 0) -> np.ndarray:
        """Area-uniform samples of the walkable surface: (N, 3) m, N = density * area."""
        if not density > 0:
            raise ValueError(f"point_density: must be > 0 points per m^2, got {density}")
        if noise < 0:
            raise ValueError(f"point_noise: must be >= 0 m, got {noise}")
        rng = np.random.default_rng(seed)
        tri = self.surface.triangles
        areas = self.surface.area_faces
        count = max(int(round(density * areas.sum())), 1)
        if count > MAX_TERRAIN_POINTS:  # walls and risers count: the surface is larger than the footprint
            raise ValueError(
                f"point_density: {density:g} points/m^2 on this surface of {areas.sum():.3g} m^2 "
                f"(walls included) gives {count:.3g} points; at most {MAX_TERRAIN_POINTS:g} (a lower "
                "point_density, or fewer or lower steps)"
            )
        face = rng.choice(len(tri), size=count, p=areas / areas.sum())
        r1, r2 = rng.random(count), rng.random(count)
        flip = r1 + r2 > 1
        r1, r2 = np.where(flip, 1 - r1, r1), np.where(flip, 1 - r2, r2)
        t = tri[face]
        pts = t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])
        if noise > 0:
            pts = pts + rng.normal(0.0, noise, pts.shape)
        return pts

    # ----------------------------------------------------------------- output
    def obj_text(self) -> str:
        """Wavefront OBJ of the closed solid, one normal per face (flat shading)."""
        return mesh_obj_text(self.mesh, self.name)

    def save_obj(self, path: str | Path) -> Path:
        return atomic_write_text(path, self.obj_text())


def mesh_obj_text(mesh: trimesh.Trimesh, name: str) -> str:
    """Wavefront OBJ of `mesh`, one normal per face (flat shading)."""
    v, f = mesh.vertices, mesh.faces
    n = mesh.face_normals
    one = np.arange(1, len(f) + 1)
    corners = np.column_stack([f[:, 0] + 1, one, f[:, 1] + 1, one, f[:, 2] + 1, one])
    # One %-format over all rows: the text of per-row f"{x:.6f}" lines, several times faster.
    return (
        f"# hexdrake terrain {name}\n"
        + "v %.6f %.6f %.6f\n" * len(v) % tuple(v.ravel().tolist())
        + "vn %.6f %.6f %.6f\n" * len(n) % tuple(n.ravel().tolist())
        + "f %d//%d %d//%d %d//%d\n" * len(f) % tuple(corners.ravel().tolist())
    )


# ---------------------------------------------------------------- mesh parts
def _concat(parts):
    vs, fs, offset = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + offset)
        offset += len(v)
    return np.concatenate(vs), np.concatenate(fs).astype(np.int64)


def _vertex_field_top(xs, ys, H):
    nx, ny = len(xs), len(ys)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    v = np.column_stack([X.ravel(), Y.ravel(), H.ravel()])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.concatenate(
        [np.column_stack([a.ravel(), b.ravel(), c.ravel()]), np.column_stack([a.ravel(), c.ravel(), d.ravel()])]
    )
    return v, f


def _quads(p0, p1, p2, p3):
    """Triangles (two per quad) for quads given by corner arrays (n,3), counter-clockwise seen from outside."""
    n = len(p0)
    v = np.concatenate([p0, p1, p2, p3])
    i = np.arange(n)
    f = np.concatenate([np.column_stack([i, i + n, i + 2 * n]), np.column_stack([i, i + 2 * n, i + 3 * n])])
    return v, f


def _cell_field_top_and_walls(xs, ys, H):
    X0, Y0 = np.meshgrid(xs[:-1], ys[:-1], indexing="ij")
    X1, Y1 = np.meshgrid(xs[1:], ys[1:], indexing="ij")
    h = H.ravel()
    top_v, top_f = _quads(
        np.column_stack([X0.ravel(), Y0.ravel(), h]),
        np.column_stack([X1.ravel(), Y0.ravel(), h]),
        np.column_stack([X1.ravel(), Y1.ravel(), h]),
        np.column_stack([X0.ravel(), Y1.ravel(), h]),
    )
    parts = []
    # Walls between x-neighbours, at x = xs[i+1]; outward normal points to the lower cell.
    ha, hb = H[:-1, :], H[1:, :]
    i, j = np.nonzero(ha != hb)
    if len(i):
        x = xs[i + 1]
        y0, y1 = ys[j], ys[j + 1]
        lo, hi = np.minimum(ha[i, j], hb[i, j]), np.maximum(ha[i, j], hb[i, j])
        faces_plus_x = ha[i, j] > hb[i, j]  # wall faces +x when the -x cell is higher
        ya = np.where(faces_plus_x, y0, y1)
        yb = np.where(faces_plus_x, y1, y0)
        parts.append(
            _quads(
                np.column_stack([x, ya, lo]),
                np.column_stack([x, yb, lo]),
                np.column_stack([x, yb, hi]),
                np.column_stack([x, ya, hi]),
            )
        )
    ha, hb = H[:, :-1], H[:, 1:]
    i, j = np.nonzero(ha != hb)
    if len(i):
        y = ys[j + 1]
        x0, x1 = xs[i], xs[i + 1]
        lo, hi = np.minimum(ha[i, j], hb[i, j]), np.maximum(ha[i, j], hb[i, j])
        faces_plus_y = ha[i, j] > hb[i, j]
        xa = np.where(faces_plus_y, x1, x0)
        xb = np.where(faces_plus_y, x0, x1)
        parts.append(
            _quads(
                np.column_stack([xa, y, lo]),
                np.column_stack([xb, y, lo]),
                np.column_stack([xb, y, hi]),
                np.column_stack([xa, y, hi]),
            )
        )
    if parts:
        wall_v, wall_f = _concat([_split_tall_walls(part, max_height=xs[1] - xs[0]) for part in parts])
    else:
        wall_v, wall_f = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return top_v, top_f, wall_v, wall_f


def _split_tall_walls(mesh, max_height):
    """Cuts each wall quad into horizontal bands no taller than `max_height`, keeping triangles small."""
    v, f = mesh
    n = len(v) // 4
    p0, p1, p2, p3 = v[:n], v[n : 2 * n], v[2 * n : 3 * n], v[3 * n :]
    lo, hi = p0[:, 2], p3[:, 2]
    bands = np.maximum(np.ceil((hi - lo) / max_height - 1e-9).astype(int), 1)
    quad = np.repeat(np.arange(n), bands)
    k = np.arange(len(quad)) - np.repeat(np.cumsum(bands) - bands, bands)
    z0 = lo[quad] + (hi - lo)[quad] * k / bands[quad]
    z1 = lo[quad] + (hi - lo)[quad] * (k + 1) / bands[quad]

    def at(p, z):
        q = p[quad].copy()
        q[:, 2] = z
        return q

    return _quads(at(p0, z0), at(p1, z0), at(p2, z1), at(p3, z1))


def _vertex_field_border(xs, ys, H):
    """Counter-clockwise (seen from +z) boundary polyline as list of (x, y, z_top) rows."""
    rows = []
    for i in range(len(xs) - 1):
        rows.append((xs[i], ys[0], H[i, 0], xs[i + 1], ys[0], H[i + 1, 0]))
    for j in range(len(ys) - 1):
        rows.append((xs[-1], ys[j], H[-1, j], xs[-1], ys[j + 1], H[-1, j + 1]))
    for i in range(len(xs) - 1, 0, -1):
        rows.append((xs[i], ys[-1], H[i, -1], xs[i - 1], ys[-1], H[i - 1, -1]))
    for j in range(len(ys) - 1, 0, -1):
        rows.append((xs[0], ys[j], H[0, j], xs[0], ys[j - 1], H[0, j - 1]))
    return np.array(rows)


def _cell_field_border(xs, ys, H):
    rows = []
    for i in range(len(xs) - 1):
        rows.append((xs[i], ys[0], H[i, 0], xs[i + 1], ys[0], H[i, 0]))
    for j in range(len(ys) - 1):
        rows.append((xs[-1], ys[j], H[-1, j], xs[-1], ys[j + 1], H[-1, j]))
    for i in range(len(xs) - 1, 0, -1):
        rows.append((xs[i], ys[-1], H[i - 1, -1], xs[i - 1], ys[-1], H[i - 1, -1]))
    for j in range(len(ys) - 1, 0, -1):
        rows.append((xs[0], ys[j], H[0, j - 1], xs[0], ys[j - 1], H[0, j - 1]))
    return np.array(rows)


def _skirt(border, z_base, xs, ys):
    """Outer side walls from each border segment down to z_base, and the bottom face."""
    a = border[:, 0:3]
    b = border[:, 3:6]
    a_lo = a.copy()
    a_lo[:, 2] = z_base
    b_lo = b.copy()
    b_lo[:, 2] = z_base
    # Border runs counter-clockwise seen from above, so (a_lo, b_lo, b, a) faces outward.
    side_v, side_f = _quads(a_lo, b_lo, b, a)
    centre = np.array([[0.5 * (xs[0] + xs[-1]), 0.5 * (ys[0] + ys[-1]), z_base]])
    n = len(border)
    bottom_v = np.concatenate([centre, a_lo, b_lo])
    k = np.arange(n)
    bottom_f = np.column_stack([np.zeros(n, dtype=np.int64), 1 + n + k, 1 + k])
    return _concat([(side_v, side_f), (bottom_v, bottom_f)])
