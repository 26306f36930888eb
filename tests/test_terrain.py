"""Terrains: every preset builds, meshes face outward, heightmap agrees with ray casting."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from hexdrake.commands.terrain import main as terrain_main
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.heightmap import Heightmap
from hexdrake.world.relief import corridor_relief, relief_markdown
from hexdrake.world.terrain import PRESET_NAMES, make_terrain

SEEDS = (0, 1, 17, 12345)


def _inside_solid(terrain, p: np.ndarray) -> np.ndarray:
    (x0, y0), (x1, y1) = terrain.bounds_xy
    inside_xy = (p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)
    return inside_xy & (p[:, 2] > terrain.z_base) & (p[:, 2] < terrain.height_at(p[:, :2]))


@pytest.mark.parametrize("name", PRESET_NAMES)
@pytest.mark.parametrize("seed", SEEDS)
def test_preset_builds_with_outward_normals(name, seed):
    terrain = make_terrain(name, seed=seed, point_density=500)
    mesh = terrain.mesh
    assert mesh.is_winding_consistent
    assert mesh.volume > 0  # consistent winding with positive volume: normals point out
    if terrain.cell_heights is None:
        assert mesh.is_watertight
    # Each face: just outside along its normal is outside the solid, just inside is inside.
    rng = np.random.default_rng(seed)
    faces = rng.choice(len(mesh.faces), 3000, replace=False)
    centre = mesh.triangles_center[faces]
    normal = mesh.face_normals[faces]
    # Skip faces on the rectangle's outer boundary, where "inside" is ambiguous by a hair.
    (x0, y0), (x1, y1) = terrain.bounds_xy
    interior = (
        (centre[:, 0] > x0 + 1e-6)
        & (centre[:, 0] < x1 - 1e-6)
        & (centre[:, 1] > y0 + 1e-6)
        & (centre[:, 1] < y1 - 1e-6)
        & (centre[:, 2] > terrain.z_base + 1e-6)
    )
    eps = 1e-4
    assert not np.any(_inside_solid(terrain, centre[interior] + eps * normal[interior]))
    assert np.all(_inside_solid(terrain, centre[interior] - eps * normal[interior]))
    # Triangles stay small next to the robot (a few foot radii; a cell diagonal across, whatever the slope).
    v = terrain.surface.vertices[terrain.surface.edges_unique]
    across = np.hypot(v[:, 0, 0] - v[:, 1, 0], v[:, 0, 1] - v[:, 1, 1])
    assert across.max() <= 1.5 * np.sqrt(2) * terrain.params.cell_size


def test_presets_have_their_documented_character():
    relief = {
        name: [corridor_relief(make_terrain(name, seed=s, point_density=200)) for s in (2, 3, 4)]
        for name in PRESET_NAMES
    }
    assert all(r.peak_to_valley == 0 for r in relief["flat"])
    # Where the robot walks: bumps taller than the torso stands, big bumps taller still.
    bumps, big = (np.mean([r.peak_to_valley for r in relief[n]]) for n in ("bumps", "big_bumps"))
    assert 0.15 < bumps < big < 0.35
    # Every rock edge and every riser is higher than the default leg lift: SA cannot simply step over them.
    lift = HexapodParams().default_leg_lift
    for name in ("rocks", "stairs"):
        assert all(r.edges > 0 and r.edge_median > lift for r in relief[name]), name
    rocks = make_terrain("rocks", seed=2, point_density=200)
    levels = np.unique(np.round(rocks.cell_heights / rocks.params.rock_step, 6))
    assert np.allclose(levels, np.round(levels)) and len(levels) >= 3
    # The flat pad is no larger than the footprint: the walked ground is the terrain.
    feet = HexapodParams().nominal_feet_B()[:, :2]
    assert rocks.params.start_pad_radius < np.hypot(feet[:, 0], feet[:, 1]).min()
    stairs = make_terrain("stairs", point_density=200)
    p = stairs.params
    x = p.step_start + p.step_length * (np.arange(p.step_count) + 0.5)
    np.testing.assert_allclose(
        stairs.height_at(np.column_stack([x, np.zeros_like(x)])), p.step_height * (np.arange(p.step_count) + 1)
    )
    wall = stairs.height_at(np.array([[1.0, p.corridor_width / 2 + 0.05], [1.0, -p.corridor_width / 2 - 0.05]]))
    assert np.all(wall >= p.step_count * p.step_height + p.wall_height - 1e-12)


def test_same_seed_same_terrain_other_seed_other_terrain():
    a = make_terrain("big_bumps", seed=4, point_density=300)
    b = make_terrain("big_bumps", seed=4, point_density=300)
    c = make_terrain("big_bumps", seed=5, point_density=300)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    assert not np.allclose(a.vertex_heights, c.vertex_heights)


def _ray_heights(terrain, xy: np.ndarray) -> np.ndarray:
    origins = np.column_stack([xy, np.full(len(xy), 10.0)])
    directions = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    locations, index_ray, _ = terrain.surface.ray.intersects_location(origins, directions, multiple_hits=False)
    out = np.full(len(xy), np.nan)
    out[index_ray] = locations[:, 2]
    return out


@pytest.mark.parametrize("name", ["bumps", "big_bumps"])
def test_heightmap_agrees_with_ray_cast_surface_on_smooth_terrain(name):
    terrain = make_terrain(name, seed=7, point_density=20000)
    tile = 0.02
    hm = Heightmap.from_points(terrain.points, tile, bounds_xy=terrain.bounds_xy)
    rng = np.random.default_rng(0)
    xy = rng.uniform(terrain.bounds_xy[0] + 0.05, terrain.bounds_xy[1] - 0.05, (3000, 2))
    truth = _ray_heights(terrain, xy)
    assert np.all(np.isfinite(truth))
    # One tile's worth of slope: the steepest mesh slope times the tile diagonal.
    normals = terrain.surface.face_normals
    max_slope = np.max(np.hypot(normals[:, 0], normals[:, 1]) / normals[:, 2])
    tolerance = max_slope * tile * np.sqrt(2) + 1e-9
    assert np.max(np.abs(hm.sample(xy) - truth)) <= tolerance


def test_heightmap_rounds_up_at_vertical_edges_of_rocks():
    terrain = make_terrain("rocks", seed=3, point_density=20000)
    tile = 0.02
    hm = Heightmap.from_points(terrain.points, tile, bounds_xy=terrain.bounds_xy)
    rng = np.random.default_rng(1)
    xy = rng.uniform(terrain.bounds_xy[0] + 0.05, terrain.bounds_xy[1] - 0.05, (20000, 2))
    truth = _ray_heights(terrain, xy)
    sampled = hm.sample(xy)
    # Highest surface point anywhere in the query's closed tile (walls on its border count).
    i, j, _ = hm.tile_index(xy)
    corners = hm.origin_xy + tile * np.stack(
        [np.column_stack([i + a, j + b]) for a in (-1e-6, 1 + 1e-6) for b in (-1e-6, 1 + 1e-6)], 1
    )
    tile_max = terrain.height_at(corners).max(axis=1)
    at_edge = tile_max > truth + 1e-9
    assert at_edge.sum() > 100  # the test does cross edges
    # More than a tile away from any edge the heightmap is exact (flat cells).
    around = hm.origin_xy + tile * np.stack(
        [np.column_stack([i + a, j + b]) for a in (-1, 0, 1, 2) for b in (-1, 0, 1, 2)], 1
    )
    heights_around = terrain.height_at(around)
    away = (heights_around.max(axis=1) == truth) & (heights_around.min(axis=1) == truth)
    assert away.sum() > 2000
    np.testing.assert_allclose(sampled[away], truth[away], atol=1e-9)
    # At an edge the tile reports the top of the edge, never less than the surface under the query.
    assert np.all(sampled[at_edge] >= truth[at_edge] - 1e-9)
    assert np.mean(sampled[at_edge] > truth[at_edge] + 1e-3) > 0.75
    measured = hm.filled_from_points[i, j]  # the few empty tiles hold interpolated heights
    assert np.all(sampled[measured] <= tile_max[measured] + 1e-9)


def test_terrain_mesh_is_valid_for_drake_rigid_hydroelastic(tmp_path):
    from pydrake.geometry import ReadObjToTriangleSurfaceMesh

    terrain = make_terrain("rocks", seed=1, point_density=100)
    path = terrain.save_obj(tmp_path / "rocks.obj")
    surface = ReadObjToTriangleSurfaceMesh(str(path))
    assert surface.num_triangles() == len(terrain.mesh.faces)
    loaded = trimesh.load(path, force="mesh", process=False)
    np.testing.assert_allclose(loaded.area, terrain.mesh.area, rtol=1e-6)


@pytest.mark.parametrize("name", ["flat", "rocks", "stairs"])
def test_terrain_obj_text_reads_back_as_the_mesh(name):
    terrain = make_terrain(name, seed=3)
    lines = terrain.obj_text().splitlines()
    assert lines[0] == f"# hexdrake terrain {terrain.name}"
    rows = {key: [line.split()[1:] for line in lines if line.split()[0] == key] for key in ("v", "vn", "f")}
    np.testing.assert_allclose(np.array(rows["v"], dtype=float), terrain.mesh.vertices, atol=5e-7, rtol=0)
    np.testing.assert_allclose(np.array(rows["vn"], dtype=float), terrain.mesh.face_normals, atol=5e-7, rtol=0)
    corners = np.array([[c.split("//") for c in row] for row in rows["f"]], dtype=int)
    np.testing.assert_array_equal(corners[:, :, 0] - 1, terrain.mesh.faces)
    np.testing.assert_array_equal(corners[:, :, 1] - 1, np.repeat(np.arange(len(terrain.mesh.faces))[:, None], 3, 1))
    assert len(lines) == 1 + len(terrain.mesh.vertices) + 2 * len(terrain.mesh.faces)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"size": [-1.0, 2.0]}, "TerrainParams.size"),
        ({"point_density": 0.0}, r"TerrainParams.point_density: must be a finite number in \(0, 1e\+06\]"),
        ({"cell_size": 0.0}, "TerrainParams.cell_size"),
        ({"slope": 60.0}, r"TerrainParams.slope: must be a finite number in \(-45, 45\)"),
        ({"step_count": -2}, "TerrainParams.step_count"),
        ({"bogus": 1}, r"unknown field\(s\) \['bogus'\]"),
    ],
)
def test_bad_terrain_input_is_refused(overrides, message):
    with pytest.raises(ValueError, match=message):
        make_terrain("stairs", **overrides)


def test_unknown_preset_names_the_accepted_values():
    with pytest.raises(ValueError, match=r"unknown preset 'hills'.*flat.*bumps.*big_bumps.*rocks.*stairs"):
        make_terrain("hills")


def test_cli_writes_obj_and_points_and_exits_2_on_bad_input(tmp_path, capsys):
    out = tmp_path / "t.obj"
    pts = tmp_path / "t.npy"
    ok = subprocess.run(
        [sys.executable, "-m", "hexdrake.terrain", "bumps", "--seed", "3", "--out", str(out), "--points", str(pts)],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    points = np.load(pts, allow_pickle=False)
    assert points.shape[1] == 3 and len(points) > 1000
    loaded = trimesh.load(out, force="mesh")
    loaded.merge_vertices(merge_norm=True)
    assert loaded.is_watertight and loaded.is_winding_consistent
    # The refusals in process: the same `main` the command above ran.
    assert terrain_main(["hills", "--out", str(out)]) == 2
    assert "accepted values" in capsys.readouterr().err
    assert terrain_main(["flat", "--density", "0", "--out", str(out)]) == 2
    assert "point_density" in capsys.readouterr().err


def test_the_relief_docs_fidelity_states_is_the_terrains_own():
    text = (Path(__file__).resolve().parents[1] / "docs" / "fidelity.md").read_text()
    stated = text.split("<!-- relief -->\n", 1)[1].split("<!-- /relief -->", 1)[0]
    assert stated == relief_markdown(list(PRESET_NAMES), [1000 + k for k in range(5)])
