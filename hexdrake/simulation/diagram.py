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

Systems are added with `AddNamedSystem`: "physics" (see hexdrake.physics.config),
"evaluator", "point_cloud", "heightmap", "generator", "controller",
"gp_network", "th_network", "lh_network", "lua_network", optionally
"course_steering" (between the exported command and the generator's, fed torso_state), "contact_stats",
with a switch "terrain_estimator" (or "terrain_oracle") and "policy_switcher", and with Meshcat
"meshcat_visualizer" and "camera_follower" (and for a switched walk "active_policy_marker"; for an engine
without a SceneGraph, Bullet or MuJoCo, the mirror of hexdrake.physics.scene_mirror that the visualizer
draws). Every port is named after a signal of the contract (hexdrake.contract.signals) and
`connect_by_name` wires each input to the system providing the output of the same name; where two systems provide
one signal, the later one feeds it (a network replaces the tripod
controller's default for the signal it provides). The diagram is named
"hexdrake_walk" and exports the input `command` (3) and the outputs
`EXPORTED_OUTPUTS` it has. Network weights are numeric parameters in the
context (`WalkingDiagram.set_parameters`): one built diagram serves every
candidate.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import PassThrough

from hexdrake.common.limits import MAX_EPISODE_SECONDS, MAX_PLANT_STEPS, check_number, check_seed, check_vector
from hexdrake.contract.commands import COMMANDS
from hexdrake.contract.names import COURSE, STARTS, TERRAIN_NAMES
from hexdrake.contract.signals import PHYSICS_OUTPUTS, SIGNALS
from hexdrake.control.generator import MovementGenerator
from hexdrake.control.movement import GeneratorConfig, stance_on_terrain
from hexdrake.control.networks import NETWORK_SYSTEM_NAMES, NetworkConfig, PolicyNetwork, make_network
from hexdrake.control.policies import POLICY_NAMES, policy_spec
from hexdrake.control.steering import CourseSteering, SteeringConfig
from hexdrake.control.switcher import PolicySwitcher, SwitchConfig
from hexdrake.control.tripod import TripodController
from hexdrake.physics.backend import make_physics
from hexdrake.physics.config import DrakePhysicsConfig, PhysicsBlock, PhysicsConfig
from hexdrake.physics.scene_mirror import add_scene_mirror
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.scoring.contact_stats import ContactStatistics
from hexdrake.scoring.evaluator import Evaluator
from hexdrake.viewing.camera import CameraFollower
from hexdrake.viewing.policy_marker import ActivePolicyMarker
from hexdrake.world.course import Course, course_params
from hexdrake.world.perception import HeightmapSystem, PointCloudSource
from hexdrake.world.terrain import Terrain, terrain_params
from hexdrake.world.terrain_classifier import load_classifier
from hexdrake.world.terrain_estimator import TerrainEstimator, TrueTerrain

#: Inputs the diagram exports rather than feeds: contract name -> the diagram's input. The walk's command is the
#: generator's `command`, or with course following (WalkConfig.steer) the steering's `operator_command`.
EXPORTED_INPUTS: dict[str, str] = {"command": "command", "operator_command": "command"}
#: Outputs the diagram exports, in this order, when some system provides them.
EXPORTED_OUTPUTS: tuple[str, ...] = (
    "generator_state",
    "joint_position_target",
    *PHYSICS_OUTPUTS,
    "episode_sums",
    "contact_stats",
    "terrain_estimate",
    "active_policy",
)


@dataclass
class WalkConfig:
    """One walking episode's setup.

    terrain: preset name (Table 2.12) or "course" (hexdrake.world.course); seed: the terrain's seed;
    terrain_overrides: TerrainParams fields to change (e.g. {"point_noise": 0.005}); on a course, CourseParams
      fields (e.g. {"order": ["flat", "rocks"]}).
    command: a Table 2.1 name, or `direction` [dx, dy, turn] for an arbitrary one.
    seconds: episode length (s).
    max_tilt_deg: the episode ends when torso pitch or roll exceeds it (deg).
    start: how the robot stands at t = 0, at rest, torso at the origin facing +x: "on_terrain" (each foot at
      its nominal x, y resting on the terrain under it, the torso default_torso_height above their mean) or
      "level" (the nominal stance over flat ground at the terrain's height at the origin; on the rough
      presets some feet then start inside the relief, which each engine resolves its own way: Drake and
      MuJoCo push them out, Bullet keeps them buried; docs/physics.md). The two are the same state on flat
      ground and on the stairs, whose feet all stand on the flat start.
    policy: one of hexdrake.control.policies.POLICY_NAMES.
    robot, generator, network: the parts' own configs.
    switch: a switched walk (hexdrake.control.switcher.SwitchConfig): the policy's parameter vector is then a bank
      of one vector per preset, fed to the networks by a switcher on a terrain estimate; None walks one vector.
    steer: course following (hexdrake.control.steering.SteeringConfig): a turn added to the command that holds
      the line y = 0 along W's x, for walks long enough that the torso's slip turns them off a course; None walks
      the command as given (the thesis's episodes).
    physics: the engine's config, DrakePhysicsConfig, BulletPhysicsConfig or MujocoPhysicsConfig (tagged by
      `engine`).
    """

    terrain: str = "bumps"
    seed: int = 0
    terrain_overrides: dict[str, Any] = field(default_factory=dict)
    command: str = "forward"
    direction: list[float] | None = None
    seconds: float = 20.0
    max_tilt_deg: float = 45.0
    start: str = "on_terrain"
    policy: str = "sa"
    robot: HexapodParams = field(default_factory=HexapodParams)
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    switch: SwitchConfig | None = None
    steer: SteeringConfig | None = None
    physics: PhysicsConfig = field(default_factory=DrakePhysicsConfig)

    def __post_init__(self) -> None:
        spec = policy_spec(self.policy)
        if self.switch is not None and not spec.networks:
            raise ValueError(
                f"switch: policy {self.policy!r} has no networks, so nothing to switch; use one of "
                f"{[name for name in POLICY_NAMES if policy_spec(name).networks]}"
            )
        if self.switch is not None and self.switch.estimator == "oracle" and self.terrain != COURSE:
            raise ValueError(
                f"switch.estimator: 'oracle' reads a course's segments; terrain {self.terrain!r} is not {COURSE!r}"
            )
        if self.steer is not None and not spec.structured:
            structured = [name for name in POLICY_NAMES if policy_spec(name).structured]
            raise ValueError(
                f"steer: policy {self.policy!r} has no movement generator to steer (its network walks "
                f"forward by its reward); use one of {structured}"
            )
        if self.terrain not in TERRAIN_NAMES:
            raise ValueError(f"terrain: unknown terrain {self.terrain!r}; accepted values are {list(TERRAIN_NAMES)}")
        check_seed("seed", self.seed)
        if self.direction is None and self.command not in COMMANDS:
            raise ValueError(f"command: {self.command!r} is not one of {list(COMMANDS)}")
        if self.direction is not None:
            check_vector("direction", self.direction, 3, -1.0, 1.0)
        check_number("seconds", self.seconds, 0.0, MAX_EPISODE_SECONDS, low_open=True)
        check_number("max_tilt_deg", self.max_tilt_deg, 0.0, 90.0, low_open=True, high_open=True)
        if self.start not in STARTS:
            raise ValueError(f"start: {self.start!r} is not one of {list(STARTS)}")
        if not isinstance(self.terrain_overrides, dict):
            raise ValueError(
                f"terrain_overrides: expected a mapping of TerrainParams fields, got {self.terrain_overrides!r}"
            )
        step = (
            self.physics.time_step_for_presets(self.presets())
            if isinstance(self.physics, DrakePhysicsConfig)
            else self.physics.time_step
        )
        steps = self.seconds / step
        if steps > MAX_PLANT_STEPS:
            raise ValueError(
                f"physics.time_step: {step:g} s over a {self.seconds:g} s episode is {steps:.3g} "
                f"physics steps; at most {MAX_PLANT_STEPS:g} (a larger time_step or fewer seconds)"
            )

    def command_vector(self) -> np.ndarray:
        return np.asarray(self.direction if self.direction is not None else COMMANDS[self.command], dtype=float)

    def presets(self) -> list[str]:
        """The presets the walk's ground holds (a course's segments', or the preset itself), its settings checked
        (types and ranges, before any mesh)."""
        if self.terrain == COURSE:
            return list(dict.fromkeys(course_params(self.seed, self.terrain_overrides).drawn_order()))
        terrain_params(self.terrain, self.seed, self.terrain_overrides)
        return [self.terrain]

    def make_terrain(self) -> Terrain | Course:
        if self.terrain == COURSE:
            return Course(course_params(self.seed, self.terrain_overrides))
        return Terrain(terrain_params(self.terrain, self.seed, self.terrain_overrides), name=self.terrain)


def starts_coincide(config: WalkConfig, seeds: Sequence[int]) -> bool:
    """Whether the "level" and "on_terrain" starts are the same state on `config`'s terrain at every seed of `seeds`:
    the ground under every nominal foot is at the origin's height."""
    centers_xy = config.robot.range_centers_B()[:, :2]
    for seed in seeds:
        terrain = dataclasses.replace(config, seed=seed).make_terrain()
        if not np.all(terrain.height_at(centers_xy) == terrain.height_at(np.zeros(2))):
            return False
    return True


def as_walked(config: WalkConfig, seeds: Sequence[int]) -> WalkConfig:
    """`config` with what its episodes on `seeds` cannot tell apart made equal, so that two configs that walk the
    same episodes compare equal: Drake's per-preset physics reduced to the preset `config.terrain` walks (the
    stairs' step does not change a flat-ground walk), and the start named "on_terrain" where both starts are one
    state on every seed (flat ground, the stairs)."""
    if config.start != "on_terrain" and starts_coincide(config, seeds):
        config = dataclasses.replace(config, start="on_terrain")
    physics = config.physics
    if isinstance(physics, DrakePhysicsConfig):
        presets = config.presets()
        physics = dataclasses.replace(
            physics,
            time_step=physics.time_step_for_presets(presets),
            terrain_time_steps={},
            discrete_contact_approximation=physics.contact_approximation_for_presets(presets),
            terrain_contact_approximations={},
        )
        config = dataclasses.replace(config, physics=physics)
    return config


@dataclass
class WalkingDiagram:
    """The built diagram and handles to its systems (generator/controller/heightmap are None for lua)."""

    diagram: Diagram
    config: WalkConfig
    terrain: Terrain | Course
    physics: PhysicsBlock
    generator: MovementGenerator | None
    controller: TripodController | None
    heightmap: HeightmapSystem | None
    evaluator: Evaluator
    networks: dict[str, PolicyNetwork]
    meshcat: Meshcat | None = None
    visualizer: Any = None
    switcher: PolicySwitcher | None = None

    @property
    def num_parameters(self) -> int:
        """The length of the parameter vector: the networks' weights, times the bank's entries when switched."""
        entry = sum(net.num_parameters for net in self.networks.values())
        return entry * (len(self.switcher.presets) if self.switcher is not None else 1)

    def initial_parameters(self) -> np.ndarray:
        """The default parameter vector (each network's declared initial weights)."""
        context = self.diagram.CreateDefaultContext()
        return self.get_parameters(context)

    def get_parameters(self, root_context: Context) -> np.ndarray:
        if self.switcher is not None:
            return self.switcher.bank(self.switcher.GetMyContextFromRoot(root_context)).copy()
        parts = [net.context_weights(net.GetMyContextFromRoot(root_context)) for net in self.networks.values()]
        return np.concatenate(parts) if parts else np.zeros(0)

    def set_parameters(self, root_context: Context, theta: np.ndarray) -> None:
        """Writes theta (layout: hexdrake.control.policies) into the networks' numeric parameters."""
        theta = np.asarray(theta)
        if theta.dtype.kind not in "fiu":
            raise ValueError(f"parameters: expected real numbers, got dtype {theta.dtype}")
        theta = theta.astype(float)
        if theta.shape != (self.num_parameters,):
            entries = len(self.switcher.presets) if self.switcher is not None else 1
            bank = f" ({entries} switched vectors of {self.num_parameters // entries})" if entries > 1 else ""
            raise ValueError(
                f"policy {self.config.policy!r} has {self.num_parameters} parameters{bank}, "
                f"got a vector of shape {theta.shape}"
            )
        if not np.all(np.isfinite(theta)):
            raise ValueError("parameters contain NaN or inf")
        if self.switcher is not None:
            self.switcher.set_bank(self.switcher.GetMyMutableContextFromRoot(root_context), theta)
            return
        offset = 0
        for net in self.networks.values():
            net.set_weights(net.GetMyMutableContextFromRoot(root_context), theta[offset : offset + net.num_parameters])
            offset += net.num_parameters

    def set_noise_seed(self, root_context: Context, seed: int) -> None:
        check_seed("noise_seed", seed)
        for net in self.networks.values():
            net.set_noise_seed(net.GetMyMutableContextFromRoot(root_context), seed)

    def set_initial_conditions(self, root_context: Context, fix_command: bool = True) -> None:
        """The standing pose of `config.start`, the generator state to match, and (unless the command input
        is connected, `fix_command` False) the config's command fixed. `root_context` may be an enclosing
        diagram's."""
        ground, feet_B = float(self.terrain.height_at(np.zeros(2))), None
        if self.config.start == "on_terrain":
            nominal_B = self.config.robot.range_centers_B()
            ground, feet_B = stance_on_terrain(self.config.robot, self.terrain.height_at(nominal_B[:, :2]))
        self.physics.set_standing_state(root_context, terrain_height=ground, feet_B=feet_B)
        if self.generator is not None:
            self.generator.set_initial_state(
                self.generator.GetMyMutableContextFromRoot(root_context), ground, feet_B=feet_B
            )
        if fix_command:
            self.diagram.GetInputPort("command").FixValue(
                self.diagram.GetMyMutableContextFromRoot(root_context), self.config.command_vector()
            )


def connect_by_name(
    builder: DiagramBuilder, systems: Sequence[System], exported_inputs: Mapping[str, str] = EXPORTED_INPUTS
) -> dict[str, OutputPort]:
    """Connects every input port of `systems` to the output port of the same name; returns the providers.

    Providers are taken in `systems` order and a later one replaces an earlier
    one. Inputs named in `exported_inputs` that nothing provides are exported
    under the name it maps them to (once: the first such port). Any other unfed input is an error.
    """
    providers: dict[str, OutputPort] = {}
    for system in systems:
        for k in range(system.num_output_ports()):
            port = system.get_output_port(k)
            providers[port.get_name()] = port
    exported: set[str] = set()
    for system in systems:
        for k in range(system.num_input_ports()):
            port = system.get_input_port(k)
            name = port.get_name()
            if name not in SIGNALS:
                raise ValueError(
                    f"{system.get_name()}.{name}: not a signal of the contract (hexdrake.contract.signals)"
                )
            if name in providers:
                builder.Connect(providers[name], port)
            elif name in exported_inputs and exported_inputs[name] not in exported:
                builder.ExportInput(port, exported_inputs[name])
                exported.add(exported_inputs[name])
            else:
                raise ValueError(f"{system.get_name()}.{name}: no system provides this signal")
    return providers


def build_walking_diagram(
    config: WalkConfig,
    meshcat: Meshcat | None = None,
    terrain: Terrain | Course | None = None,
    contact_stats: bool = False,
    extra_systems: dict[str, System] | None = None,
) -> WalkingDiagram:
    """Builds the diagram of `config.policy` (see hexdrake.control.policies) from `config`.

    `contact_stats` adds a "contact_stats" system (hexdrake.scoring.contact_stats) and exports its output.
    `extra_systems` (name -> system) are added after the networks and wired by name like the rest: a signal
    one of them provides is fed from it in the networks' place (hexdrake.rl's agent actions; the networks
    stay, unconnected, for their observations), an input it declares reads the signal of that name.
    """
    terrain = terrain or config.make_terrain()
    spec = policy_spec(config.policy)
    period = config.generator.period
    physics = make_physics(config.physics, config.robot, terrain)
    builder = DiagramBuilder()
    systems: list[System] = []

    def add(name: str, system):
        systems.append(builder.AddNamedSystem(name, system))
        return system

    physics_system = add("physics", physics.system)
    evaluator = add("evaluator", Evaluator(period))
    generator = controller = heightmap = switcher = None
    if spec.structured or config.switch is not None:
        add("point_cloud", PointCloudSource(terrain.points))
        heightmap = add("heightmap", HeightmapSystem(config.generator.tile_size, bounds_xy=terrain.bounds_xy))
    if spec.structured:
        generator = add("generator", MovementGenerator(config.robot, config.generator))
        controller = add("controller", TripodController())
        if config.steer is not None:
            add("course_steering", CourseSteering(config.steer))
    networks = {
        kind: add(NETWORK_SYSTEM_NAMES[kind], make_network(kind, config.robot, config.network, period))
        for kind in spec.networks
    }
    if config.switch is not None:
        switcher = add(
            "policy_switcher", _switched(config.switch, networks, terrain, period, add, config.generator.tile_size)
        )
    for name, system in (extra_systems or {}).items():
        add(name, system)
    if contact_stats:
        add("contact_stats", ContactStatistics(config.robot, terrain, period))
    providers = connect_by_name(builder, systems)
    if not spec.structured:
        # LUA walks forward by construction of its reward; the command input is kept for a uniform interface.
        command = builder.AddNamedSystem("command_sink", PassThrough(SIGNALS["command"].size))
        builder.ExportInput(command.get_input_port(), "command")
    for name in EXPORTED_OUTPUTS:
        if name in providers:
            builder.ExportOutput(providers[name], name)

    visualizer = None
    if meshcat is not None:
        # An engine without a SceneGraph (Bullet, MuJoCo) is drawn through a mirror posed from its states.
        query = (
            physics_system.GetOutputPort("query_object")
            if physics.has_scene_graph
            else add_scene_mirror(
                builder,
                config.robot,
                terrain,
                physics_system.GetOutputPort("torso_state"),
                physics_system.GetOutputPort("joint_state"),
            ).query_port
        )
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, query, meshcat, MeshcatVisualizerParams(publish_period=1 / 30)
        )
        visualizer.set_name("meshcat_visualizer")
        camera = builder.AddNamedSystem("camera_follower", CameraFollower(meshcat))
        builder.Connect(physics_system.GetOutputPort("torso_state"), camera.GetInputPort("torso_state"))
        if switcher is not None:
            marker = builder.AddNamedSystem("active_policy_marker", ActivePolicyMarker(meshcat, switcher.presets))
            builder.Connect(physics_system.GetOutputPort("torso_state"), marker.GetInputPort("torso_state"))
            builder.Connect(switcher.GetOutputPort("active_policy"), marker.GetInputPort("active_policy"))
    diagram = builder.Build()
    diagram.set_name("hexdrake_walk")
    return WalkingDiagram(
        diagram,
        config,
        terrain,
        physics,
        generator,
        controller,
        heightmap,
        evaluator,
        networks,
        meshcat,
        visualizer,
        switcher,
    )


def _switched(
    switch: SwitchConfig,
    networks: dict[str, PolicyNetwork],
    terrain: Terrain | Course,
    period: float,
    add: Callable[[str, System], Any],
    tile_size: float,
) -> PolicySwitcher:
    """The switcher of a switched walk, its estimate's source added, and the networks set to read its output."""
    offset = 0
    for net in networks.values():
        net.read_weights_from_input(offset)
        offset += net.num_parameters
    if switch.estimator == "oracle":
        assert isinstance(terrain, Course)  # WalkConfig refuses an oracle off a course
        add("terrain_oracle", TrueTerrain(terrain))
    else:
        classifier = load_classifier(switch.classifier)
        classifier.check_tile_size(tile_size, "this walk's generator.tile_size")
        add("terrain_estimator", TerrainEstimator(classifier))
    return PolicySwitcher(switch, offset, period)
