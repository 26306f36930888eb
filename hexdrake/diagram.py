"""The walking diagram: one builder from a typed config to a named Drake Diagram.

Structured policies (sa, sa_gp, sa_th, sa_lh, lsa):

    point_cloud -> heightmap ------------------------------+----------------+
    command (exported input) ------------------------------+                |
    gait phases:       controller (tripod) | gp_network --->+--> generator --+--> physics
    torso-height offs: controller (0)      | th_network --->+    ^   | state       |
    leg-lift offsets:  controller (0)      | lh_network --->+    |   v             |
         ^ generator_state, foot contacts, joint/torso state      +-- torso_state <+
                                               evaluator <-- torso_state, joint_torque

LUA: lua_network (observation of Table 2.11) -> physics directly.

Systems are added with `AddNamedSystem`: "physics" (a Diagram, see
hexdrake.plant), "evaluator", "point_cloud", "heightmap", "generator",
"controller", "gp_network", "th_network", "lh_network", "lua_network",
optionally "meshcat_visualizer". The diagram is named "hexdrake_walk" and
exports the input `command` (3) and the outputs `torso_state`, `joint_state`,
`foot_contact_force`, `joint_torque`, `episode_sums`,
`joint_position_target` and, for structured policies, `generator_state`.
Network weights are numeric parameters in the context
(`WalkingDiagram.set_parameters`): one built diagram serves every candidate.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import PassThrough

from hexdrake.contact_stats import ContactStatistics
from hexdrake.evaluator import Evaluator
from hexdrake.hexapod import HexapodParams
from hexdrake.kinematics import analytic_inverse_kinematics
from hexdrake.movement import GeneratorConfig, MovementGenerator
from hexdrake.networks import (
    EndToEndNetwork,
    GaitPhaseNetwork,
    LegLiftNetwork,
    NetworkConfig,
    TorsoHeightNetwork,
    tripod_like_gp_weights,
)
from hexdrake.perception import HeightmapSystem, PointCloudSource
from hexdrake.policies import policy_spec
from hexdrake.plant import PhysicsConfig, make_drake_physics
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
    policy: one of hexdrake.policies.POLICY_NAMES.
    robot, generator, network, physics: the parts' own configs.
    """

    terrain: str = "bumps"
    seed: int = 0
    terrain_overrides: dict[str, Any] = field(default_factory=dict)
    command: str = "forward"
    direction: list[float] | None = None
    seconds: float = 20.0
    max_tilt_deg: float = 45.0
    policy: str = "sa"
    robot: HexapodParams = field(default_factory=HexapodParams)
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        policy_spec(self.policy)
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
    """The built diagram and handles to its systems (generator/controller/heightmap are None for lua)."""

    diagram: Diagram
    config: WalkConfig
    terrain: Terrain
    physics: Any  # DrakePhysics, or hexdrake.bullet.BulletPhysics
    generator: MovementGenerator | None
    controller: TripodController | None
    heightmap: HeightmapSystem | None
    evaluator: Evaluator
    networks: dict[str, Any]
    meshcat: Any = None
    visualizer: Any = None

    @property
    def num_parameters(self) -> int:
        return sum(net.num_parameters for net in self.networks.values())

    def initial_parameters(self) -> np.ndarray:
        """The default parameter vector (each network's declared initial weights)."""
        context = self.diagram.CreateDefaultContext()
        return self.get_parameters(context)

    def get_parameters(self, root_context) -> np.ndarray:
        parts = [net.weights(net.GetMyContextFromRoot(root_context)) for net in self.networks.values()]
        return np.concatenate(parts) if parts else np.zeros(0)

    def set_parameters(self, root_context, theta: np.ndarray) -> None:
        """Writes theta (layout: hexdrake.policies) into the networks' numeric parameters."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.num_parameters,):
            raise ValueError(f"policy {self.config.policy!r} has {self.num_parameters} parameters, "
                             f"got a vector of shape {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ValueError("parameters contain NaN or inf")
        offset = 0
        for net in self.networks.values():
            net.set_weights(net.GetMyMutableContextFromRoot(root_context), theta[offset:offset + net.num_parameters])
            offset += net.num_parameters

    def set_noise_seed(self, root_context, seed: int) -> None:
        for net in self.networks.values():
            net.set_noise_seed(net.GetMyMutableContextFromRoot(root_context), seed)

    def set_initial_conditions(self, root_context) -> None:
        """Standing pose over the terrain at the origin, generator state to match, command fixed."""
        ground = float(self.terrain.height_at(np.zeros(2)))
        self.physics.set_standing_state(root_context, terrain_height=ground)
        if self.generator is not None:
            self.generator.set_initial_state(self.generator.GetMyMutableContextFromRoot(root_context), ground)
        self.diagram.GetInputPort("command").FixValue(root_context, self.config.command_vector())


def build_walking_diagram(config: WalkConfig, meshcat=None, terrain: Terrain | None = None,
                          contact_stats: bool = False) -> WalkingDiagram:
    """Builds the diagram of `config.policy` (see hexdrake.policies) from `config`.

    `contact_stats` adds a "contact_stats" system (hexdrake.contact_stats) and exports its output.
    """
    terrain = terrain or config.make_terrain()
    spec = policy_spec(config.policy)
    net_cfg = config.network
    period = config.generator.period
    builder = DiagramBuilder()
    if config.physics.engine == "drake":
        physics = make_drake_physics(config.robot, terrain, config.physics)
        physics_system = builder.AddNamedSystem("physics", physics.diagram)
    else:
        if meshcat is not None:
            raise ValueError("physics.engine: Meshcat views and replays need 'drake' (Bullet has no SceneGraph)")
        from hexdrake.bullet import BulletPhysics

        p = config.physics
        physics = physics_system = builder.AddNamedSystem("physics", BulletPhysics(
            config.robot, terrain, p.bullet_time_step, p.terrain_friction, p.bullet_position_gain,
            p.bullet_velocity_gain))
    evaluator = builder.AddNamedSystem("evaluator", Evaluator(period))
    builder.Connect(physics_system.GetOutputPort("torso_state"), evaluator.torso_state_port)
    builder.Connect(physics_system.GetOutputPort("joint_torque"), evaluator.joint_torque_port)
    networks: dict[str, Any] = {}
    generator = controller = heightmap = None

    if spec.structured:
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
        noise = net_cfg.observation_noise
        gait_source = torso_source = lift_source = controller
        if "gp" in spec.networks:
            gp = builder.AddNamedSystem("gp_network", GaitPhaseNetwork(
                config.robot, net_cfg.gp_hidden, period, noise,
                initial=tripod_like_gp_weights() if not net_cfg.gp_hidden else None))
            builder.Connect(generator.generator_state_port, gp.generator_state_port)
            builder.Connect(physics_system.GetOutputPort("foot_contact_force"), gp.foot_contact_force_port)
            builder.Connect(physics_system.GetOutputPort("joint_state"), gp.joint_state_port)
            networks["gp"] = gait_source = gp
        if "th" in spec.networks:
            th = builder.AddNamedSystem("th_network", TorsoHeightNetwork(
                config.robot, net_cfg.th_hidden, period, noise, net_cfg.th_range))
            builder.Connect(generator.generator_state_port, th.generator_state_port)
            builder.Connect(physics_system.GetOutputPort("foot_contact_force"), th.foot_contact_force_port)
            builder.Connect(physics_system.GetOutputPort("torso_state"), th.torso_state_port)
            builder.Connect(heightmap.heightmap_port, th.heightmap_port)
            networks["th"] = torso_source = th
        if "lh" in spec.networks:
            lh = builder.AddNamedSystem("lh_network", LegLiftNetwork(
                config.robot, net_cfg.lh_hidden, period, noise, net_cfg.lh_range))
            builder.Connect(generator.generator_state_port, lh.generator_state_port)
            builder.Connect(physics_system.GetOutputPort("foot_contact_force"), lh.foot_contact_force_port)
            builder.Connect(physics_system.GetOutputPort("joint_state"), lh.joint_state_port)
            builder.Connect(heightmap.heightmap_port, lh.heightmap_port)
            networks["lh"] = lift_source = lh
        builder.Connect(gait_source.GetOutputPort("gait_phase"), generator.gait_phase_port)
        builder.Connect(torso_source.GetOutputPort("torso_height_offset"), generator.torso_height_offset_port)
        builder.Connect(lift_source.GetOutputPort("leg_lift_offset"), generator.leg_lift_offset_port)
        builder.ExportInput(generator.command_port, "command")
        builder.ExportOutput(generator.generator_state_port, "generator_state")
        builder.ExportOutput(generator.joint_target_port, "joint_position_target")
    else:
        q_nominal = analytic_inverse_kinematics(config.robot, config.robot.nominal_feet_B())
        lua = builder.AddNamedSystem("lua_network", EndToEndNetwork(
            config.robot, net_cfg.lua_hidden, period, net_cfg.observation_noise, net_cfg.lua_range, q_nominal))
        builder.Connect(physics_system.GetOutputPort("torso_state"), lua.torso_state_port)
        builder.Connect(physics_system.GetOutputPort("joint_state"), lua.joint_state_port)
        builder.Connect(physics_system.GetOutputPort("foot_contact_force"), lua.foot_contact_force_port)
        builder.Connect(lua.GetOutputPort("joint_position_target"), physics_system.GetInputPort("joint_position_target"))
        networks["lua"] = lua
        # LUA walks forward by construction of its reward; the command input is kept for a uniform interface.
        command = builder.AddNamedSystem("command_sink", PassThrough(3))
        builder.ExportInput(command.get_input_port(), "command")
        builder.ExportOutput(lua.GetOutputPort("joint_position_target"), "joint_position_target")

    for name in ("torso_state", "joint_state", "foot_contact_force", "joint_torque"):
        builder.ExportOutput(physics_system.GetOutputPort(name), name)
    builder.ExportOutput(evaluator.GetOutputPort("episode_sums"), "episode_sums")
    if contact_stats:
        stats = builder.AddNamedSystem("contact_stats", ContactStatistics(config.robot, terrain, period))
        builder.Connect(physics_system.GetOutputPort("torso_state"), stats.torso_state_port)
        builder.Connect(physics_system.GetOutputPort("joint_state"), stats.joint_state_port)
        builder.Connect(physics_system.GetOutputPort("foot_contact_force"), stats.foot_contact_force_port)
        builder.ExportOutput(stats.GetOutputPort("contact_stats"), "contact_stats")

    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        visualizer = MeshcatVisualizer.AddToBuilder(builder, physics_system.GetOutputPort("query_object"),
                                                    meshcat, MeshcatVisualizerParams(publish_period=1 / 30))
        visualizer.set_name("meshcat_visualizer")
    diagram = builder.Build()
    diagram.set_name("hexdrake_walk")
    return WalkingDiagram(diagram, config, terrain, physics, generator, controller, heightmap, evaluator, networks,
                          meshcat, visualizer)
