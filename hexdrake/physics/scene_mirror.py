"""A Drake scene mirroring an engine that has none: the robot and the terrain drawn where another engine puts them.

Bullet and MuJoCo step the robot outside Drake, so their diagrams hold no SceneGraph for Meshcat to draw. The
mirror is a MultibodyPlant that is never simulated -- the robot from `HexapodParams.to_urdf()` and the terrain's
visual mesh -- whose geometry is posed at every publish from the engine-neutral `torso_state` and `joint_state`
(`MultibodyPositionToGeometryPose`). A Bullet or MuJoCo walk then shows live and records as a replay as Drake's
does; what it draws is the other engine's state, nothing is computed again.

`add_scene_mirror` adds it to a builder and returns its handles (`SceneMirror`: the SceneGraph's query output
port, what a MeshcatVisualizer reads, and the mirror plant). Systems added, all named:
"scene_mirror_positions" (`MirrorPositions`), "scene_mirror_pose" (MultibodyPositionToGeometryPose),
"scene_mirror" (the SceneGraph).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from hexdrake.contract.signals import JOINT_STATE, TORSO_STATE, declare_input, eval_vector
from hexdrake.physics.drake_plant import add_terrain_visual, model_local_indices
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.course import Course
from hexdrake.world.terrain import Terrain


class MirrorPositions(LeafSystem):
    """The mirror plant's generalized positions from the engine-neutral states.

    Inputs: torso_state (13) TORSO_STATE, joint_state (36) JOINT_STATE. Output: positions (the plant's q: the
    torso's quaternion w x y z and position in W (m), the 18 joint angles (rad), in the plant's order).
    """

    def __init__(self, plant: MultibodyPlant, model):
        super().__init__()
        index = model_local_indices(plant, model)
        self._size = plant.num_positions()
        self._quat, self._pos, self._joints = (np.array(index[k]) for k in ("torso_quat", "torso_pos", "joints_q"))
        self.torso_state_port = declare_input(self, "torso_state")
        self.joint_state_port = declare_input(self, "joint_state")
        self.DeclareVectorOutputPort("positions", self._size, self._calc)

    def _calc(self, context: Context, output: BasicVector) -> None:
        torso = eval_vector(self.torso_state_port, context)
        q = np.zeros(self._size)
        q[self._quat] = torso[TORSO_STATE.quat_WB]
        q[self._pos] = torso[TORSO_STATE.p_WB]
        q[self._joints] = eval_vector(self.joint_state_port, context)[JOINT_STATE.q]
        output.SetFromVector(q)


@dataclass
class SceneMirror:
    """Handles to a mirror: its SceneGraph's query output port, the plant and the robot's model instance."""

    query_port: OutputPort
    plant: MultibodyPlant
    model: object


def add_scene_mirror(
    builder: DiagramBuilder,
    params: HexapodParams,
    terrain: Terrain | Course,
    torso_state: OutputPort,
    joint_state: OutputPort,
) -> SceneMirror:
    """Adds the mirror fed by `torso_state` and `joint_state` (another engine's outputs)."""
    scene_graph = SceneGraph()
    builder.AddNamedSystem("scene_mirror", scene_graph)
    # Discrete, as the URDF's PD-controlled actuators require; it is never stepped.
    plant = MultibodyPlant(0.02)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (model,) = Parser(plant).AddModelsFromString(params.to_urdf(), "urdf")
    add_terrain_visual(plant, terrain)
    plant.Finalize()
    positions = MirrorPositions(plant, model)
    builder.AddNamedSystem("scene_mirror_positions", positions)
    # The pose system keeps the plant alive (its Python binding holds a reference).
    to_pose = MultibodyPositionToGeometryPose(plant)
    builder.AddNamedSystem("scene_mirror_pose", to_pose)
    builder.Connect(torso_state, positions.torso_state_port)
    builder.Connect(joint_state, positions.joint_state_port)
    builder.Connect(positions.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    return SceneMirror(scene_graph.get_query_output_port(), plant, model)
