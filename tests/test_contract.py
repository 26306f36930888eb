"""The port contract, named layouts, wiring by name, configs as one typed path, the package's edges."""

import dataclasses
import inspect
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from hexdrake.commands.hexapod import main as hexapod_main
from hexdrake.common.config import ConfigError, dump_yaml, load_dataclass
from hexdrake.common.files import atomic_write_text
from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import PHYSICS_INPUTS, PHYSICS_OUTPUTS, SIGNALS
from hexdrake.control.networks import (
    GP_OBSERVATION,
    LH_OBSERVATION,
    LUA_OBSERVATION,
    TH_OBSERVATION,
    EndToEndNetwork,
    GaitPhaseNetwork,
    LegLiftNetwork,
    NetworkConfig,
    TorsoHeightNetwork,
)
from hexdrake.learning.config import TrainConfig
from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig, MujocoPhysicsConfig, PhysicsBlock
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram, connect_by_name
from hexdrake.world.perception import declare_heightmap_input


def test_a_layout_names_its_slices_and_refuses_what_it_does_not_have():
    layout = Layout("demo", Field("a", 2, "m"), Field("b", 1, "s", noisy=True), Field("c", 3, noisy=True))
    assert layout.size == 6
    assert (layout.a, layout.b, layout.c) == (slice(0, 2), slice(2, 3), slice(3, 6))
    assert layout.index("b") == 2
    assert layout.noisy_mask().tolist() == [False, False, True, True, True, True]
    assert layout.noisy_columns() == slice(2, 6)
    with pytest.raises(AttributeError, match=r"no field 'd'; fields are \['a', 'b', 'c'\]"):
        _ = layout.d
    with pytest.raises(ValueError, match="appears twice"):
        Layout("bad", Field("a", 1), Field("a", 2))
    gappy = Layout("gappy", Field("x", 2, noisy=True), Field("y", 1), Field("z", 1, noisy=True))
    assert gappy.noisy_columns().tolist() == [0, 1, 3]


@pytest.mark.parametrize(
    "cls, layout",
    [
        (GaitPhaseNetwork, GP_OBSERVATION),
        (TorsoHeightNetwork, TH_OBSERVATION),
        (LegLiftNetwork, LH_OBSERVATION),
        (EndToEndNetwork, LUA_OBSERVATION),
    ],
)
def test_each_network_documents_its_observation_layout(cls, layout):
    assert layout.table() in inspect.cleandoc(cls.__doc__)


@pytest.mark.parametrize("policy", ["lsa", "lua"])
def test_every_port_of_the_built_diagram_follows_the_contract(policy):
    walking = build_walking_diagram(WalkConfig(terrain="bumps", policy=policy))
    diagram = walking.diagram
    for system in diagram.GetSystems():
        if not isinstance(system, LeafSystem) or system.get_name() == "command_sink":
            continue
        for k in range(system.num_input_ports()):
            port = system.get_input_port(k)
            contract = SIGNALS[port.get_name()]  # every input is a contract signal ...
            if contract.size is not None:
                assert port.size() == contract.size, (system.get_name(), port.get_name())
        for k in range(system.num_output_ports()):
            port = system.get_output_port(k)
            if port.get_name() in SIGNALS and SIGNALS[port.get_name()].size is not None:
                assert port.size() == SIGNALS[port.get_name()].size, (system.get_name(), port.get_name())
    for name in PHYSICS_OUTPUTS:
        assert diagram.GetOutputPort(name).size() == SIGNALS[name].size
    # ... and is fed: nothing is left unconnected but the exported command.
    connected = set(diagram.connection_map())
    for system in diagram.GetSystems():
        for k in range(system.num_input_ports()):
            port = system.get_input_port(k)
            exported = port.get_name() in ("command", "u0", "u") and system.get_name() in ("generator", "command_sink")
            inner = system.get_name() in (
                "plant",
                "scene_graph",
                "torso_state",
                "joint_state",
                "desired_state",
                "foot_contacts",
            )  # inside the physics diagram
            assert exported or inner or (system, port.get_index()) in connected, (system.get_name(), port.get_name())


def test_a_network_replaces_the_controllers_default_for_the_signal_it_provides():
    walking = build_walking_diagram(WalkConfig(terrain="bumps", policy="sa_gp"))
    context = walking.diagram.CreateDefaultContext()
    walking.set_initial_conditions(context)
    generator_context = walking.generator.GetMyContextFromRoot(context)
    theta = np.zeros(walking.num_parameters)
    theta[-1] = 1.0  # bias only: every leg swings
    walking.set_parameters(context, theta)
    assert walking.generator.gait_phase_port.Eval(generator_context).tolist() == [1.0] * 6
    theta[-1] = -1.0
    walking.set_parameters(context, theta)
    assert walking.generator.gait_phase_port.Eval(generator_context).tolist() == [0.0] * 6


def test_wiring_by_name_refuses_an_input_nothing_provides():
    class NeedsHeightmap(LeafSystem):
        def __init__(self):
            super().__init__()
            declare_heightmap_input(self)

    class Odd(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorInputPort("mystery", 2)

    builder = DiagramBuilder()
    lonely = builder.AddNamedSystem("lonely", NeedsHeightmap())
    with pytest.raises(ValueError, match="lonely.heightmap: no system provides this signal"):
        connect_by_name(builder, [lonely])
    odd = builder.AddNamedSystem("odd", Odd())
    with pytest.raises(ValueError, match="odd.mystery: not a signal of the contract"):
        connect_by_name(builder, [odd])


def test_observation_noise_lands_exactly_on_the_layouts_noisy_entries():
    def observations(noise: float) -> dict:
        walking = build_walking_diagram(
            WalkConfig(terrain="bumps", policy="lsa", network=NetworkConfig(observation_noise=noise))
        )
        context = walking.diagram.CreateDefaultContext()
        walking.set_initial_conditions(context)
        walking.set_noise_seed(context, 7)
        return {k: net.observation(net.GetMyContextFromRoot(context)) for k, net in walking.networks.items()}

    clean, noisy = observations(0.0), observations(0.05)
    for kind, layout in (("gp", GP_OBSERVATION), ("th", TH_OBSERVATION), ("lh", LH_OBSERVATION)):
        changed = np.atleast_2d(noisy[kind] != clean[kind])
        assert (changed == layout.noisy_mask()).all(), kind


@pytest.mark.parametrize("engine", ["drake", "bullet"])
def test_both_physics_blocks_satisfy_the_protocol_and_the_contract(engine):
    if engine == "bullet":
        pytest.importorskip("pybullet")
    physics = BulletPhysicsConfig() if engine == "bullet" else DrakePhysicsConfig()
    walking = build_walking_diagram(WalkConfig(terrain="bumps", physics=physics))
    block = walking.physics
    assert isinstance(block, PhysicsBlock)
    assert block.has_scene_graph == (engine == "drake")
    for name in PHYSICS_INPUTS:
        assert block.system.GetInputPort(name).size() == SIGNALS[name].size
    for name in PHYSICS_OUTPUTS:
        assert block.system.GetOutputPort(name).size() == SIGNALS[name].size


def test_physics_settings_are_a_union_tagged_by_engine():
    walk = load_dataclass(WalkConfig, {"physics": {"engine": "bullet", "time_step": 0.005}})
    assert walk.physics == BulletPhysicsConfig(time_step=0.005)
    assert load_dataclass(WalkConfig, {"physics": {"time_step": 0.002}}).physics == DrakePhysicsConfig(time_step=0.002)
    walk = load_dataclass(WalkConfig, {"physics": {"engine": "mujoco", "time_step": 0.001, "cone": "elliptic"}})
    assert walk.physics == MujocoPhysicsConfig(time_step=0.001, cone="elliptic")
    with pytest.raises(ConfigError, match=r"physics.engine: 'ode' is not one of \['drake', 'bullet', 'mujoco'\]"):
        load_dataclass(WalkConfig, {"physics": {"engine": "ode"}})
    with pytest.raises(ConfigError, match=r"unknown field\(s\) \['position_gain'\]"):
        load_dataclass(WalkConfig, {"physics": {"engine": "drake", "position_gain": 0.3}})
    assert DrakePhysicsConfig(time_step=0.002).plant_config().time_step == 0.002


def test_a_train_config_round_trips_through_yaml_and_overrides_are_validated():
    import yaml

    config = TrainConfig(
        search_seed=3, walk=WalkConfig(policy="sa_lh", terrain="stairs", seconds=2.0, physics=BulletPhysicsConfig())
    )
    again = load_dataclass(TrainConfig, yaml.safe_load(dump_yaml(config)))
    assert again == config
    with pytest.raises(ValueError, match="population: must be >= 2"):
        dataclasses.replace(config, population=1)
    with pytest.raises(ValueError, match="'sa' has no parameters to train"):
        dataclasses.replace(config, walk=dataclasses.replace(config.walk, policy="sa"))
    with pytest.raises(ValueError, match=r"backend: 'mpi' is not one of \['local', 'ray'\]"):
        dataclasses.replace(config, backend="mpi")


def test_an_atomic_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    from hexdrake.common.files import atomic_writer

    path = tmp_path / "result.txt"
    atomic_write_text(path, "old")
    with pytest.raises(RuntimeError):
        with atomic_writer(path) as f:
            f.write("half of the new")
            raise RuntimeError("killed mid-write")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["result.txt"]


def test_the_package_exposes_its_api_without_importing_drake_up_front():
    code = (
        "import sys, hexdrake; assert 'pydrake' not in sys.modules; "
        "assert callable(hexdrake.build_walking_diagram); assert 'pydrake' in sys.modules; "
        "print(len(hexdrake.__all__))"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert int(run.stdout) > 10


def test_urdf_cli_writes_the_default_robot(tmp_path, capsys):
    out = tmp_path / "robot.urdf"
    run = subprocess.run([sys.executable, "-m", "hexdrake.hexapod", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_text().startswith('<?xml version="1.0"?>') and "lf_foot" in out.read_text()
    with pytest.raises(SystemExit) as refused:  # in process: the same main the command above ran
        hexapod_main(["a", "b"])
    assert refused.value.code == 2 and "unrecognized arguments" in capsys.readouterr().err


def test_simultaneous_gp_decisions_cannot_break_a_symmetric_start():
    from hexdrake.control.networks import GP_OBSERVATION, GaitPhaseNetwork, HexapodParams

    net = GaitPhaseNetwork(HexapodParams(), [], 0.02, 0.0, sequential=False)
    obs = np.zeros((6, GP_OBSERVATION.size))
    obs[:, GP_OBSERVATION.stuck] = 1.0  # every leg stuck, all in stance
    theta = np.zeros(GP_OBSERVATION.size + 1)
    theta[GP_OBSERVATION.stuck.start] = 1.0  # own stuck flag -> swing
    theta[GP_OBSERVATION.phases.start + 1] = -2.0  # unless the next leg swings
    assert net.decide(theta, obs).tolist() == [1.0] * 6  # all lift at once
    net.sequential = True
    assert net.decide(theta, obs).tolist() != [1.0] * 6  # in turn, a neighbour's decision holds some back
