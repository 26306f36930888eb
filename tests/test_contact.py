"""Contact is hydroelastic against the real (non-convex) terrain surface."""

import numpy as np
import pytest
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    ProximityProperties,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactModel, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hexdrake.physics.collision import terrain_collision as terrain_collision_of
from hexdrake.physics.config import DrakePhysicsConfig
from hexdrake.physics.drake_plant import add_terrain
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.terrain import Terrain, TerrainParams


def drop_foot_into_trench(terrain_collision: str = "pieces", expected_shape: str | None = None) -> None:
    """A compliant foot dropped into a trench must rest on its floor, not on the convex hull's top."""
    params = HexapodParams()
    # A U-shaped trench: floor at z = 0 between walls 0.2 m high; its convex hull's top is at 0.2 m.
    terrain = Terrain(
        TerrainParams(
            kind="stairs",
            step_count=0,
            corridor_width=0.2,
            wall_height=0.2,
            size=[1.0, 1.0],
            position=[0.0, 0.0],
            start_pad_radius=0.0,
        )
    )
    assert terrain.height_at(np.array([0.0, 0.0])) == 0.0 and terrain.mesh.bounds[1, 2] == 0.2
    if expected_shape is not None:
        assert terrain_collision_of(terrain, terrain_collision).shape == expected_shape
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.002))
    scene_graph = builder.AddSystem(SceneGraph())
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
    plant.set_contact_model(ContactModel.kHydroelastic)
    r = params.foot_radius
    foot = plant.AddRigidBody("foot", SpatialInertia(0.3, np.zeros(3), UnitInertia.SolidSphere(r)))
    props = ProximityProperties()
    AddCompliantHydroelasticProperties(params.foot_resolution_hint, params.hydroelastic_modulus, props)
    AddContactMaterial(
        dissipation=params.hunt_crossley_dissipation, friction=CoulombFriction(0.9, 0.9), properties=props
    )
    plant.RegisterCollisionGeometry(foot, RigidTransform(), Sphere(r), "foot", props)
    add_terrain(plant, terrain, DrakePhysicsConfig(terrain_collision=terrain_collision))
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context), foot, RigidTransform([0.0, 0.0, 0.12]))
    simulator.AdvanceTo(1.5)
    plant_context = plant.GetMyContextFromRoot(context)
    z = plant.EvalBodyPoseInWorld(plant_context, foot).translation()[2]
    assert abs(z - r) < 0.004  # on the trench floor (small hydroelastic penetration)
    results = plant.get_contact_results_output_port().Eval(plant_context)
    assert results.num_hydroelastic_contacts() >= 1 and results.num_point_pair_contacts() == 0


def test_a_foot_dropped_into_a_dip_rests_on_the_real_surface_not_the_hull():
    drop_foot_into_trench("mesh", "mesh")


def test_standing_robot_touches_the_terrain_through_hydroelastic_contacts_only():
    walking = build_walking_diagram(WalkConfig(terrain="big_bumps", seed=1, command="nothing"))
    episode = Episode(walking)
    episode.run(1.0)
    plant = walking.physics.plant
    assert plant.get_contact_model() == ContactModel.kHydroelastic  # strict: no point-contact fallback
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(episode.context))
    assert results.num_point_pair_contacts() == 0
    assert results.num_hydroelastic_contacts() >= 6
    force = walking.diagram.GetOutputPort("foot_contact_force").Eval(episode.context)
    weight = walking.config.robot.total_mass * 9.81
    # Standing still on the bumps (the pose is the flat-ground one), at least five feet carry the torso.
    assert np.sum(force > 0.05 * weight) >= 5 and 0.9 * weight < force.sum() < 1.3 * weight


@pytest.mark.parametrize("approximation", ["lagged", "similar", "sap"])
def test_each_discrete_contact_approximation_stands_the_robot_on_its_feet(approximation):
    config = WalkConfig(
        terrain="flat", command="nothing", physics=DrakePhysicsConfig(discrete_contact_approximation=approximation)
    )
    walking = build_walking_diagram(config)
    episode = Episode(walking)
    episode.run(1.0)
    plant = walking.physics.plant
    assert plant.get_discrete_contact_approximation().name == f"k{approximation.capitalize()}"
    force = walking.diagram.GetOutputPort("foot_contact_force").Eval(episode.context)
    weight = config.robot.total_mass * 9.81
    assert 0.9 * weight < force.sum() < 1.1 * weight
    torso_z = walking.diagram.GetOutputPort("torso_state").Eval(episode.context)[2]
    assert abs(torso_z - config.robot.default_torso_height) < 0.02


def test_an_unknown_contact_approximation_is_refused_naming_the_accepted_ones():
    with pytest.raises(ValueError, match=r"'tamsi' is not one of \['lagged', 'similar', 'sap'\]"):
        DrakePhysicsConfig(discrete_contact_approximation="tamsi")  # type: ignore[arg-type]


def test_a_presets_contact_approximation_applies_on_that_preset_only():
    physics = DrakePhysicsConfig(terrain_contact_approximations={"stairs": "similar"})
    approximations = {}
    for terrain in ("stairs", "flat"):
        walking = build_walking_diagram(WalkConfig(terrain=terrain, command="nothing", physics=physics))
        approximations[terrain] = walking.physics.plant.get_discrete_contact_approximation().name
    assert approximations == {"stairs": "kSimilar", "flat": "kLagged"}
    with pytest.raises(ValueError, match=r"terrain_contact_approximations: 'moon' is not one of \['flat'"):
        DrakePhysicsConfig(terrain_contact_approximations={"moon": "similar"})
    with pytest.raises(ValueError, match=r"terrain_contact_approximations.stairs: 'tamsi' is not one of"):
        DrakePhysicsConfig(terrain_contact_approximations={"stairs": "tamsi"})
