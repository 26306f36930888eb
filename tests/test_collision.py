"""The terrain's collision pieces are the same solid as its mesh, seen through Drake's own contact.

Probe feet (compliant spheres like the robot's, each on a vertical prismatic
joint so it cannot roll off a slope) are dropped onto every preset built with
each collision representation; where each comes to rest is compared with the
height field the terrain was generated from and with the other representation.
"""

import numpy as np
import pytest
from pydrake.geometry import AddCompliantHydroelasticProperties, AddContactMaterial, ProximityProperties, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

import hexdrake.physics.collision as collision
from hexdrake.physics.collision import merged_cell_boxes, surface_tiles, terrain_collision
from hexdrake.physics.config import DrakePhysicsConfig
from hexdrake.physics.drake_plant import add_terrain
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.terrain import PRESET_NAMES, Terrain, TerrainParams, make_terrain

FOOT = HexapodParams()
PROBE_MASS = 0.5  # kg: about one stance foot's share of the robot's weight


def probe_points(terrain: Terrain) -> np.ndarray:
    """A 5 x 4 grid over the part of the terrain the robot walks on, 10-20 cm apart."""
    xs = np.linspace(0.25, 1.8, 5) + 0.013
    ys = np.linspace(-0.3, 0.3, 4) + 0.007
    return np.array([(x, y) for x in xs for y in ys])


def expected_rest_height(terrain: Terrain, xy: np.ndarray, r: float) -> np.ndarray:
    """Centre height at which a sphere of radius r over xy first touches the height field (no penetration)."""
    out = []
    for x, y in xy:
        d = np.linspace(-r, r, 61)
        dx, dy = np.meshgrid(d, d)
        inside = dx * dx + dy * dy <= r * r
        heights = terrain.height_at(np.column_stack([x + dx[inside], y + dy[inside]]))
        out.append(float(np.max(heights + np.sqrt(r * r - dx[inside] ** 2 - dy[inside] ** 2))))
    return np.array(out)


def rest_heights(terrain: Terrain, representation: str, xy: np.ndarray) -> np.ndarray:
    """Where compliant probe feet dropped at xy come to rest on the terrain in `representation` (m, centre z)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.005, contact_model="hydroelastic"), builder)
    start = expected_rest_height(terrain, xy, FOOT.foot_radius) + 0.004
    joints = []
    for k, (x, y) in enumerate(xy):
        body = plant.AddRigidBody(
            f"probe_{k}", SpatialInertia(PROBE_MASS, np.zeros(3), UnitInertia.SolidSphere(FOOT.foot_radius))
        )
        props = ProximityProperties()
        AddCompliantHydroelasticProperties(FOOT.foot_resolution_hint, FOOT.hydroelastic_modulus, props)
        AddContactMaterial(dissipation=20.0, friction=CoulombFriction(0.9, 0.9), properties=props)
        plant.RegisterCollisionGeometry(body, RigidTransform(), Sphere(FOOT.foot_radius), f"probe_{k}", props)
        frame = plant.AddFrame(_fixed_frame(plant, f"rail_{k}", x, y))
        joints.append(plant.AddJoint(PrismaticJoint(f"rail_{k}", frame, body.body_frame(), [0.0, 0.0, 1.0])))
    add_terrain(plant, terrain, DrakePhysicsConfig(terrain_collision=representation))
    plant.Finalize()
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    for joint, z in zip(joints, start):
        joint.set_translation(plant_context, z)
    simulator.AdvanceTo(0.6)
    return np.array([joint.get_translation(plant_context) for joint in joints])


def _fixed_frame(plant, name: str, x: float, y: float):
    from pydrake.multibody.tree import FixedOffsetFrame

    return FixedOffsetFrame(name, plant.world_frame(), RigidTransform([x, y, 0.0]))


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESET_NAMES)
def test_probe_feet_rest_on_the_generated_surface_in_both_representations(name):
    terrain = make_terrain(name, seed=3)
    xy = probe_points(terrain)
    expected = expected_rest_height(terrain, xy, FOOT.foot_radius)
    pieces = rest_heights(terrain, "pieces", xy)
    mesh = rest_heights(terrain, "mesh", xy)
    # Hydroelastic feet sink 1-3 mm under this load where the ground under them is smooth; on an edge the
    # faceted compliant sphere sinks further, but never off the edge (a rock step is 30 mm), never above it.
    for got in (pieces, mesh):
        sink = expected - got
        assert np.all(sink > -0.0005) and 0.0005 < np.median(sink) < 0.003 and np.all(sink < 0.012), (name, sink)
    # The two representations are the same solid: the same rest heights up to contact-patch discretisation.
    np.testing.assert_allclose(pieces, mesh, atol=0.0012)


def test_each_preset_uses_the_cheap_exact_pieces():
    shapes = {name: terrain_collision(make_terrain(name, seed=3)).shape for name in PRESET_NAMES}
    assert shapes == {
        "flat": "half_space",
        "bumps": "mesh_tiles",
        "big_bumps": "mesh_tiles",
        "rocks": "mesh_tiles",
        "stairs": "boxes",
    }
    assert terrain_collision(make_terrain("stairs"), "mesh").shape == "mesh"


def test_sloped_flat_ground_is_the_tilted_half_space():
    terrain = Terrain(TerrainParams(kind="flat", slope=10.0, size=[2.0, 2.0], position=[0.5, 0.0]))
    half_space = terrain_collision(terrain)
    xy = np.array([[0.1, 0.2], [0.9, -0.4], [-0.3, 0.0]])
    np.testing.assert_allclose(half_space.height_at(xy), terrain.height_at(xy), atol=1e-9)


@pytest.mark.parametrize("seed", [0, 4])
def test_stair_boxes_cover_every_cell_once_at_its_height(seed):
    terrain = make_terrain("stairs", seed=seed)
    boxes = merged_cell_boxes(terrain.xs, terrain.ys, terrain.cell_heights, terrain.z_base)
    cell_area = (terrain.xs[1] - terrain.xs[0]) * (terrain.ys[1] - terrain.ys[0])
    areas = (boxes[:, 3] - boxes[:, 0]) * (boxes[:, 4] - boxes[:, 1])
    assert areas.sum() == pytest.approx(terrain.cell_heights.size * cell_area)
    centres = np.stack(
        np.meshgrid(0.5 * (terrain.xs[1:] + terrain.xs[:-1]), 0.5 * (terrain.ys[1:] + terrain.ys[:-1]), indexing="ij"),
        axis=-1,
    )
    np.testing.assert_array_equal(terrain_collision(terrain).height_at(centres), terrain.cell_heights)
    assert np.all(boxes[:, 2] == terrain.z_base) and len(boxes) < 20


def test_tiles_hold_every_surface_triangle_exactly_once():
    terrain = make_terrain("big_bumps", seed=2)
    tiles = surface_tiles(terrain.surface.vertices, terrain.surface.faces)
    triangles = np.concatenate([v[f] for v, f in tiles])
    assert len(triangles) == len(terrain.surface.faces)
    key = np.round(np.sort(triangles.reshape(len(triangles), -1), axis=1), 9)
    want = np.round(np.sort(terrain.surface.triangles.reshape(len(triangles), -1), axis=1), 9)
    np.testing.assert_array_equal(np.unique(key, axis=0), np.unique(want, axis=0))
    assert len(tiles) > 50 and max(len(f) for _, f in tiles) < 500


def test_unknown_representation_is_refused_with_the_accepted_values():
    with pytest.raises(ValueError, match=r"'heightfield' is not one of \['pieces', 'mesh'\]"):
        DrakePhysicsConfig(terrain_collision="heightfield")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pieces"):
        terrain_collision(make_terrain("flat"), "heightfield")  # type: ignore[arg-type]


@pytest.mark.parametrize("representation", ["boxes", "mesh_tiles", "mesh"])
def test_the_trench_floor_is_reached_in_every_representation(representation, monkeypatch):
    from tests.test_contact import drop_foot_into_trench

    if representation == "mesh_tiles":
        monkeypatch.setattr(collision, "MAX_TERRAIN_BOXES", 0)
    drop_foot_into_trench("mesh" if representation == "mesh" else "pieces", representation)
