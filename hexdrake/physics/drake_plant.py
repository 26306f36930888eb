"""The Drake physics block: a discrete MultibodyPlant hexapod on a terrain mesh.

Contact is hydroelastic everywhere and strict (`ContactModel.kHydroelastic`):
the terrain is rigid hydroelastic -- a HalfSpace, a union of Boxes or the
non-convex triangle surface (in tiles or whole), as hexdrake.physics.collision chooses (config
`terrain_collision`; the visual is always the mesh) -- and every robot
collision shape (box torso, cylinder femurs and tibias, sphere
feet) is compliant hydroelastic. The strict model throws rather than silently
falling back to point contact against the terrain's convex hull. Robot
self-collision is filtered out.

Joints are position controlled by the plant's implicit PD actuators
(`drake:controller_gains` in the URDF) within the servos' effort limits.

The block is a Diagram named "physics" whose ports are the engine-neutral
interface every physics backend provides (hexdrake.contract.signals `PHYSICS_INPUTS`,
`PHYSICS_OUTPUTS`; hexdrake.physics.config `PhysicsBlock`):

  input  joint_position_target (18)  rad, leg-major [coxa, femur, tibia] x 6
  output torso_state (13)            [p_WB (3) m, quat_WB (4) w x y z,
                                      v_WB (3) m/s, w_WB (3) rad/s], all in W
  output joint_state (36)            [q (18) rad, v (18) rad/s], leg-major
  output foot_contact_force (6)      N, per foot the sum of its contact patches' force magnitudes
  output joint_torque (18)           N*m, actuation torques (PD, after limits)
  output query_object                SceneGraph query (for visualizers)
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    HalfSpace,
    InMemoryMesh,
    Mesh,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, ContactResults, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import MatrixGain

from hexdrake.contract.signals import JOINT_STATE, TORSO_STATE, declare_output
from hexdrake.physics.collision import terrain_collision
from hexdrake.physics.config import DrakePhysicsConfig
from hexdrake.robot.hexapod import LEG_NAMES, HexapodParams, joint_names
from hexdrake.robot.kinematics import analytic_inverse_kinematics
from hexdrake.world.course import Course, terrain_parts
from hexdrake.world.terrain import Terrain


@dataclass
class DrakePhysics:
    """Handles to the physics block and its insides."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    model: object  # ModelInstanceIndex of the hexapod
    params: HexapodParams

    @property
    def system(self) -> Diagram:
        return self.diagram

    @property
    def has_scene_graph(self) -> bool:
        return True

    def set_standing_state(
        self, root_context: Context, terrain_height: float = 0.0, feet_B: np.ndarray | None = None, drop: float = 0.003
    ) -> None:
        """Puts the robot at rest in a stance `drop` m above its ground: the torso `default_torso_height` above
        `terrain_height`, the feet at `feet_B` (6, 3) m in B (default the nominal stance over flat ground)."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        self.plant.SetPositionsAndVelocities(
            plant_context,
            self.model,
            standing_state(self.plant, self.model, self.params, terrain_height + drop, feet_B),
        )


def standing_state(
    plant: MultibodyPlant, model, params: HexapodParams, ground: float, feet_B: np.ndarray | None = None
) -> np.ndarray:
    """Model state [q; v] (plant order) of the stance with the torso `default_torso_height` above `ground`, the
    feet at `feet_B` (default the nominal stance over flat ground)."""
    q_joints = analytic_inverse_kinematics(params, params.nominal_feet_B() if feet_B is None else feet_B).ravel()
    scratch = plant.CreateDefaultContext()
    for name, angle in zip(joint_names(), q_joints):
        cast(RevoluteJoint, plant.GetJointByName(name, model)).set_angle(scratch, angle)
    plant.SetFreeBodyPose(
        scratch, plant.GetBodyByName("torso", model), RigidTransform([0.0, 0.0, ground + params.default_torso_height])
    )
    return np.concatenate([plant.GetPositions(scratch, model), plant.GetVelocities(scratch, model)])


class ContactForcesPerFoot(LeafSystem):
    """Each foot's contact force from the plant's ContactResults: the sum of its contact patches' force magnitudes.

    With one patch that is the magnitude of the foot's total contact force; a foot touching two patches at once
    (a tread and a riser's edge, two terrain tiles) gets more than that magnitude when their forces point apart.
    The foot-force study in docs/physics.md measures both against the joints' view of the force.

    Input  contact_results (abstract ContactResults).
    Output foot_contact_force (6) N, in LEG_NAMES order.
    """

    def __init__(self, plant: MultibodyPlant, model):
        super().__init__()
        inspector_bodies = [plant.GetBodyByName(f"{leg}_foot", model) for leg in LEG_NAMES]
        self._foot_geometry = {}
        for i, body in enumerate(inspector_bodies):
            for gid in plant.GetCollisionGeometriesForBody(body):
                self._foot_geometry[gid] = i
        self.contact_results_port = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate()
        )
        declare_output(self, "foot_contact_force", self._calc)

    def _calc(self, context, output) -> None:
        results = cast(ContactResults, self.contact_results_port.Eval(context))
        force = np.zeros(6)
        lookup = self._foot_geometry
        for k in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(k)
            surface = info.contact_surface()
            leg = lookup.get(surface.id_M(), lookup.get(surface.id_N()))
            if leg is not None:
                f = info.F_Ac_W().translational()
                force[leg] += math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        for k in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(k)
            pair = info.point_pair()
            leg = lookup.get(pair.id_A, lookup.get(pair.id_B))
            if leg is not None:
                f = info.contact_force()
                force[leg] += math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        output.SetFromVector(force)


def terrain_mesh_shape(terrain: Terrain | Course) -> Mesh:
    return Mesh(InMemoryMesh(mesh_file=MemoryFile(terrain.obj_text(), ".obj", f"terrain_{terrain.name}")))


class _DropHalfSpaceDeformableWarning(logging.Filter):
    """Drake warns that deformable bodies cannot touch a rigid HalfSpace; hexdrake has no deformable bodies."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "half spaces are not currently supported for deformable contact" not in record.getMessage()


def _quiet_half_space_warning() -> None:
    drake_log = logging.getLogger("drake")
    if not any(isinstance(f, _DropHalfSpaceDeformableWarning) for f in drake_log.filters):
        drake_log.addFilter(_DropHalfSpaceDeformableWarning())


def _obj_mesh(vertices: np.ndarray, faces: np.ndarray, name: str) -> Mesh:
    # The vertices' text as Terrain.obj_text's, one %-format over all rows.
    text = "v %.6f %.6f %.6f\n" * len(vertices) % tuple(np.asarray(vertices).ravel().tolist()) + "f %d %d %d\n" * len(
        faces
    ) % tuple((np.asarray(faces) + 1).ravel().tolist())
    return Mesh(InMemoryMesh(mesh_file=MemoryFile(text, ".obj", name)))


def add_terrain(plant: MultibodyPlant, terrain: Terrain | Course, config: DrakePhysicsConfig) -> None:
    """Registers the terrain welded to the world: rigid hydroelastic collision shapes and the visual mesh.

    A course registers each segment's pieces (its own preset's), named "terrain_<segment>..."."""
    props = ProximityProperties()
    AddRigidHydroelasticProperties(props)
    AddContactMaterial(
        dissipation=config.terrain_dissipation,
        friction=CoulombFriction(config.terrain_friction, config.terrain_friction),
        properties=props,
    )
    world = plant.world_body()
    parts = terrain_parts(terrain)
    for index, part in enumerate(parts):
        name = "terrain" if len(parts) == 1 else f"terrain_{index}"
        collision = terrain_collision(part, config.terrain_collision, bounded=len(parts) > 1)
        if collision.shape == "half_space":
            _quiet_half_space_warning()
            plant.RegisterCollisionGeometry(
                world,
                RigidTransform(HalfSpace.MakePose(collision.normal_W, collision.point_W)),
                HalfSpace(),
                name,
                props,
            )
        elif collision.shape == "boxes":
            for k, (x0, y0, z0, x1, y1, z1) in enumerate(collision.boxes):
                plant.RegisterCollisionGeometry(
                    world,
                    RigidTransform([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]),
                    Box(x1 - x0, y1 - y0, z1 - z0),
                    f"{name}_box_{k}",
                    props,
                )
        elif collision.shape == "mesh_tiles":
            for k, (vertices, faces) in enumerate(collision.tiles):
                plant.RegisterCollisionGeometry(
                    world, RigidTransform(), _obj_mesh(vertices, faces, f"{name}_tile_{k}"), f"{name}_tile_{k}", props
                )
        else:
            plant.RegisterCollisionGeometry(world, RigidTransform(), terrain_mesh_shape(part), name, props)
    add_terrain_visual(plant, terrain)


def add_terrain_visual(plant: MultibodyPlant, terrain: Terrain | Course) -> None:
    """The terrain's visual mesh welded to the world (what Meshcat draws)."""
    plant.RegisterVisualGeometry(
        plant.world_body(),
        RigidTransform(),
        terrain_mesh_shape(terrain),
        "terrain_visual",
        np.array([0.55, 0.5, 0.42, 1.0]),
    )


def make_drake_physics(params: HexapodParams, terrain: Terrain, config: DrakePhysicsConfig) -> DrakePhysics:
    """Builds the "physics" Diagram (see the module docstring for its ports)."""
    builder = DiagramBuilder()
    # Strict hydroelastic: "hydroelastic_with_fallback" would silently give a robot shape without
    # hydroelastic properties point contact against the terrain's convex hull.
    plant, scene_graph = AddMultibodyPlant(config.plant_config_for(terrain), builder)
    (model,) = Parser(plant).AddModelsFromString(params.to_urdf(), "urdf")
    add_terrain(plant, terrain, config)
    plant.Finalize()
    robot_geometry = plant.CollectRegisteredGeometries([plant.get_body(b) for b in plant.GetBodyIndices(model)])
    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(robot_geometry))

    # Plant model state [q; v] -> engine-neutral torso and joint states, by constant selection matrices.
    nq, nv = plant.num_positions(model), plant.num_velocities(model)
    index = model_local_indices(plant, model)
    S_torso = np.zeros((TORSO_STATE.size, nq + nv))
    torso_columns = (
        index["torso_pos"]
        + index["torso_quat"]
        + [nq + k for k in index["torso_v"]]
        + [nq + k for k in index["torso_w"]]
    )
    S_torso[np.arange(TORSO_STATE.size), torso_columns] = 1.0
    S_joint = np.zeros((JOINT_STATE.size, nq + nv))
    S_joint[np.arange(JOINT_STATE.q.start, JOINT_STATE.q.stop), index["joints_q"]] = 1.0
    S_joint[np.arange(JOINT_STATE.v.start, JOINT_STATE.v.stop), nq + np.array(index["joints_v"])] = 1.0
    torso_state = builder.AddNamedSystem("torso_state", MatrixGain(S_torso))
    joint_state = builder.AddNamedSystem("joint_state", MatrixGain(S_joint))
    builder.Connect(plant.get_state_output_port(model), torso_state.get_input_port())
    builder.Connect(plant.get_state_output_port(model), joint_state.get_input_port())
    # Desired state [q_d; v_d] with v_d = 0 (actuators are in joint_names() order).
    desired = builder.AddNamedSystem("desired_state", MatrixGain(np.vstack([np.eye(18), np.zeros((18, 18))])))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(model))
    contacts = ContactForcesPerFoot(plant, model)
    builder.AddNamedSystem("foot_contacts", contacts)
    builder.Connect(plant.get_contact_results_output_port(), contacts.contact_results_port)

    builder.ExportInput(desired.get_input_port(), "joint_position_target")
    builder.ExportOutput(torso_state.get_output_port(), "torso_state")
    builder.ExportOutput(joint_state.get_output_port(), "joint_state")
    builder.ExportOutput(contacts.get_output_port(), "foot_contact_force")
    builder.ExportOutput(plant.get_net_actuation_output_port(model), "joint_torque")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    diagram = builder.Build()
    diagram.set_name("physics")
    return DrakePhysics(diagram, plant, scene_graph, model, params)


def model_local_indices(plant: MultibodyPlant, model) -> dict[str, list[int]]:
    """Where the torso pose/twist and each joint sit in the model's own [q; v] vectors."""
    scratch = plant.CreateDefaultContext()
    nq, nv = plant.num_positions(model), plant.num_velocities(model)
    # Tag each generalized position/velocity with a unique value and read the model-local vectors.
    plant.SetPositions(scratch, np.arange(plant.num_positions(), dtype=float))
    plant.SetVelocities(scratch, np.arange(plant.num_velocities(), dtype=float))
    local_q = plant.GetPositions(scratch, model).astype(int).tolist()
    local_v = plant.GetVelocities(scratch, model).astype(int).tolist()
    torso = plant.GetBodyByName("torso", model)
    fq, fv = torso.floating_positions_start(), torso.floating_velocities_start_in_v()
    out = {
        "torso_quat": [local_q.index(fq + k) for k in range(4)],
        "torso_pos": [local_q.index(fq + 4 + k) for k in range(3)],
        "torso_w": [local_v.index(fv + k) for k in range(3)],
        "torso_v": [local_v.index(fv + 3 + k) for k in range(3)],
        "joints_q": [local_q.index(plant.GetJointByName(n, model).position_start()) for n in joint_names()],
        "joints_v": [local_v.index(plant.GetJointByName(n, model).velocity_start()) for n in joint_names()],
    }
    assert len(local_q) == nq and len(local_v) == nv
    return out
