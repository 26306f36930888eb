"""The walking diagram: one builder from a typed config to a named Drake Diagram.

    point_cloud --> heightmap ----------------------------+
    command (exported input) -----------------------------+--> generator --> physics
    controller (tripod) --gait/torso/lift offsets-------->+       ^  |         |
         ^  generator_state, foot_contact_force                  |  +---------+
         +-------------------------------------------------------+  torso_state

Systems are added with `AddNamedSystem`: "physics" (a Diagram, see
hexdrake.plant), "point_cloud", "heightmap", "generator", "controller", and
optionally "meshcat_visualizer". The diagram is named "hexdrake_walk" and
exports the input `command` (3) and the outputs `torso_state`, `joint_state`,
`foot_contact_force`, `joint_torque`, `generator_state`,
`joint_position_target`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder

from hexdrake.hexapod import HexapodParams
from hexdrake.movement import GeneratorConfig, MovementGenerator
from hexdrake.perception import HeightmapSystem, PointCloudSource
from hexdrake.plant import DrakePhysics, PhysicsConfig, make_drake_physics
from hexdrake.terrain import PRESET_NAMES, Terrain, TerrainParams, make_terrain
from hexdrake.tripod import TripodController

#: Table 2.1 control inputs: [dx, dy, turn].
COMMANDS: dict[str, tuple[float, float, float]] = {
    "nothing": (0.0, 0.0, 0.0),
    "forward": (1.0, 0.0, 0.0),
    "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0),
    "turn_left": (0.0, 0.0, 1.0),
    "turn_right": (0.0, 0.0, -1.0),
}


@dataclass
class WalkConfig:
    """One walking episode's setup.

    terrain: preset name (Table 2.12); seed: its seed;
    terrain_overrides: TerrainParams fields to change (e.g. {"point_noise": 0.005}).
    command: a Table 2.1 name, or `direction` [dx, dy, turn] for an arbitrary one.
    seconds: episode length (s).
    max_tilt_deg: the episode ends when torso pitch or roll exceeds it (deg).
    robot, generator, physics: the parts' own configs.
    """

    terrain: str = "bumps"
    seed: int = 0
    terrain_overrides: dict[str, Any] = field(default_factory=dict)
    command: str = "forward"
    direction: list[float] | None = None
    seconds: float = 20.0
    max_tilt_deg: float = 45.0
    robot: HexapodParams = field(default_factory=HexapodParams)
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        if self.terrain not in PRESET_NAMES:
            raise ValueError(f"terrain: unknown preset {self.terrain!r}; accepted values are {list(PRESET_NAMES)}")
        if self.direction is None and self.command not in COMMANDS:
            raise ValueError(f"command: {self.command!r} is not one of {list(COMMANDS)}")
        if self.direction is not None and len(self.direction) != 3:
            raise ValueError(f"direction: expected [dx, dy, turn], got {self.direction}")
        if not self.seconds > 0:
            raise ValueError(f"seconds: must be > 0, got {self.seconds}")
        if not 0 < self.max_tilt_deg < 90:
            raise ValueError(f"max_tilt_deg: must be in (0, 90), got {self.max_tilt_deg}")
        fields = {f.name for f in dataclasses.fields(TerrainParams)}
        unknown = sorted(set(self.terrain_overrides) - fields)
        if unknown:
            raise ValueError(f"terrain_overrides: unknown field(s) {unknown}; accepted are {sorted(fields)}")

    def command_vector(self) -> np.ndarray:
        return np.asarray(self.direction if self.direction is not None else COMMANDS[self.command], dtype=float)

    def make_terrain(self) -> Terrain:
        return make_terrain(self.terrain, seed=self.seed, **self.terrain_overrides)


@dataclass
class WalkingDiagram:
    """The built diagram and handles to its systems."""

    diagram: Diagram
    config: WalkConfig
    terrain: Terrain
    physics: DrakePhysics
    generator: MovementGenerator
    controller: TripodController
    heightmap: HeightmapSystem
    meshcat: Any = None
    visualizer: Any = None

    def set_initial_conditions(self, root_context) -> None:
        """Standing pose over the terrain at the origin, generator state to match, command fixed."""
        ground = float(self.terrain.height_at(np.zeros(2)))
        self.physics.set_standing_state(root_context, terrain_height=ground)
        self.generator.set_initial_state(self.generator.GetMyMutableContextFromRoot(root_context), ground)
        self.diagram.GetInputPort("command").FixValue(root_context, self.config.command_vector())


def build_walking_diagram(config: WalkConfig, meshcat=None, terrain: Terrain | None = None) -> WalkingDiagram:
    """Builds the structured algorithm (SA) walking diagram from `config`."""
    terrain = terrain or config.make_terrain()
    builder = DiagramBuilder()
    physics = make_drake_physics(config.robot, terrain, config.physics)
    physics_system = builder.AddNamedSystem("physics", physics.diagram)
    cloud = builder.AddNamedSystem("point_cloud", PointCloudSource(terrain.points))
    heightmap = builder.AddNamedSystem("heightmap", HeightmapSystem(config.generator.tile_size,
                                                                    bounds_xy=terrain.bounds_xy))
    generator = builder.AddNamedSystem("generator", MovementGenerator(config.robot, config.generator))
    controller = builder.AddNamedSystem("controller", TripodController())

    builder.Connect(cloud.get_output_port(), heightmap.point_cloud_port)
    builder.Connect(heightmap.heightmap_port, generator.heightmap_port)
    builder.Connect(physics_system.GetOutputPort("torso_state"), generator.torso_state_port)
    builder.Connect(generator.joint_target_port, physics_system.GetInputPort("joint_position_target"))
    builder.Connect(generator.generator_state_port, controller.generator_state_port)
    builder.Connect(physics_system.GetOutputPort("foot_contact_force"), controller.foot_contact_force_port)
    builder.Connect(controller.GetOutputPort("gait_phase"), generator.gait_phase_port)
    builder.Connect(controller.GetOutputPort("torso_height_offset"), generator.torso_height_offset_port)
    builder.Connect(controller.GetOutputPort("leg_lift_offset"), generator.leg_lift_offset_port)

    builder.ExportInput(generator.command_port, "command")
    for name in ("torso_state", "joint_state", "foot_contact_force", "joint_torque"):
        builder.ExportOutput(physics_system.GetOutputPort(name), name)
    builder.ExportOutput(generator.generator_state_port, "generator_state")
    builder.ExportOutput(generator.joint_target_port, "joint_position_target")

    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        visualizer = MeshcatVisualizer.AddToBuilder(builder, physics_system.GetOutputPort("query_object"),
                                                    meshcat, MeshcatVisualizerParams(publish_period=1 / 30))
        visualizer.set_name("meshcat_visualizer")
    diagram = builder.Build()
    diagram.set_name("hexdrake_walk")
    return WalkingDiagram(diagram, config, terrain, physics, generator, controller, heightmap, meshcat, visualizer)
