"""MuJoCo as a third physics backend: the same robot and terrain, the same ports, comparable walking."""

import json
import subprocess
import sys

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from hexdrake.contract.names import PRESET_NAMES  # noqa: E402
from hexdrake.contract.signals import JOINT_STATE, PHYSICS_OUTPUTS, SIGNALS, TORSO_STATE  # noqa: E402
from hexdrake.physics.config import MujocoPhysicsConfig  # noqa: E402
from hexdrake.physics.mjcf import mujoco_model_spec, mujoco_model_xml  # noqa: E402
from hexdrake.physics.mujoco_block import MujocoPhysics  # noqa: E402
from hexdrake.physics.stepped import STEPPED_STATE  # noqa: E402
from hexdrake.robot.hexapod import HexapodParams  # noqa: E402
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram  # noqa: E402
from hexdrake.simulation.episode import Episode  # noqa: E402
from hexdrake.world.terrain import make_terrain  # noqa: E402
from tests.engines import assert_two_diagrams_do_not_interfere, straight_flat_walks  # noqa: E402

MUJOCO = MujocoPhysicsConfig()


@pytest.mark.slow
def test_sa_walks_on_flat_within_ten_percent_of_drake():
    distances = straight_flat_walks(("drake", "mujoco"), 10.0)
    assert distances["mujoco"] >= 0.3, distances
    assert abs(distances["mujoco"] - distances["drake"]) <= 0.1 * distances["drake"], distances


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_mujoco_terrain_has_the_terrain_heights(preset):
    """A vertical ray onto the MuJoCo terrain lands on Terrain.height_at everywhere (height field and boxes)."""
    terrain = make_terrain(preset, 7)
    model = mujoco_model_spec(HexapodParams(), terrain, MUJOCO).compile()
    data = mujoco.MjData(model)
    data.qpos[2] = 5.0  # the robot above the rays' start, out of their way
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(1)
    low, high = terrain.bounds_xy
    points = rng.uniform(low + 0.05, high - 0.05, size=(200, 2))
    geom = np.zeros(1, dtype=np.int32)
    heights = [
        2.0 - mujoco.mj_ray(model, data, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
        for x, y in points
    ]
    np.testing.assert_allclose(heights, terrain.height_at(points), atol=1e-6)


def test_mujoco_block_has_the_engine_neutral_ports_and_resets_cleanly():
    walking = build_walking_diagram(WalkConfig(terrain="bumps", physics=MUJOCO))
    physics = walking.physics.system
    for name in PHYSICS_OUTPUTS:
        assert physics.GetOutputPort(name).size() == SIGNALS[name].size
    episode = Episode(walking)
    first, second = episode.run(1.5), episode.run(1.5)
    np.testing.assert_array_equal(first.trajectory, second.trajectory)
    force = walking.diagram.GetOutputPort("foot_contact_force").Eval(episode.context)
    # The feet carry the robot: their contact forces sum to about its weight.
    weight = walking.config.robot.total_mass * 9.81
    assert 0.8 * weight < force.sum() < 1.5 * weight, (force, weight)


def test_two_mujoco_diagrams_in_one_process_do_not_interfere():
    a, b = assert_two_diagrams_do_not_interfere(
        WalkConfig(terrain="rocks", seed=1, physics=MUJOCO),
        WalkConfig(terrain="flat", command="turn_left", physics=MUJOCO),
    )
    assert a.walking.physics.data is not b.walking.physics.data


def _stepped_once(block: MujocoPhysics, torso: np.ndarray, joints: np.ndarray, targets: np.ndarray) -> np.ndarray:
    block._restore(torso, joints)
    out = np.empty(STEPPED_STATE.size)
    block._step(targets, out)
    return out


def test_servos_follow_drakes_pd_law_with_the_effort_clamp():
    params = HexapodParams()
    block = MujocoPhysics(params, make_terrain("flat"), MUJOCO)
    rest = block.standing_state(0.0)
    torso, joints = rest[STEPPED_STATE.torso_state].copy(), rest[STEPPED_STATE.joint_state].copy()
    torso[TORSO_STATE.p_WB] = [0.0, 0.0, 1.0]  # in the air: the servos alone act on the joints
    rng = np.random.default_rng(3)
    joints[JOINT_STATE.v] = rng.uniform(-2.0, 2.0, 18)
    q = joints[JOINT_STATE.q]
    targets = q + rng.uniform(-0.3, 0.3, 18)
    out = _stepped_once(block, torso, joints, targets)
    expected = np.clip(
        params.kp * (targets - q) - params.kd * joints[JOINT_STATE.v], -params.effort_limit, params.effort_limit
    )
    np.testing.assert_allclose(out[STEPPED_STATE.joint_torque], expected, atol=1e-9)
    assert np.any(np.abs(expected) == params.effort_limit)  # the clamp was exercised


def test_torso_angular_velocity_is_reported_in_the_world_frame():
    block = MujocoPhysics(HexapodParams(), make_terrain("flat"), MUJOCO)
    rest = block.standing_state(0.0)
    torso, joints = rest[STEPPED_STATE.torso_state].copy(), rest[STEPPED_STATE.joint_state].copy()
    torso[TORSO_STATE.p_WB] = [0.0, 0.0, 1.0]
    half = np.radians(90.0) / 2
    torso[TORSO_STATE.quat_WB] = [np.cos(half), 0.0, 0.0, np.sin(half)]  # yawed 90 deg: B's x is W's y
    torso[TORSO_STATE.w_WB] = [0.5, 0.0, 0.0]  # a roll rate about W's x, i.e. about -y of B
    out = _stepped_once(block, torso, joints, rest[STEPPED_STATE.joint_state][JOINT_STATE.q])
    w_W = out[STEPPED_STATE.torso_state][TORSO_STATE.w_WB]
    np.testing.assert_allclose(w_W, [0.5, 0.0, 0.0], atol=0.02)


def test_mjcf_text_loads_as_the_same_model():
    terrain = make_terrain("stairs", 2)
    text = mujoco_model_xml(HexapodParams(), terrain, MUJOCO)
    again = mujoco.MjModel.from_xml_string(text)
    model = mujoco_model_spec(HexapodParams(), terrain, MUJOCO).compile()
    assert (again.nq, again.nv, again.nu, again.ngeom) == (model.nq, model.nv, model.nu, model.ngeom)
    assert (model.nq, model.nv, model.nu) == (7 + 18, 6 + 18, 18)  # a free torso, 18 joints, 18 servos
    np.testing.assert_allclose(again.body_mass, model.body_mass)
    assert again.opt.timestep == MUJOCO.time_step


def test_mujoco_config_refuses_bad_settings():
    with pytest.raises(ValueError, match=r"physics.integrator: 'rk4' is not one of \['implicitfast'"):
        MujocoPhysicsConfig(integrator="rk4")
    with pytest.raises(ValueError, match=r"physics.time_step: must be in \(0, 0.02\] s"):
        MujocoPhysicsConfig(time_step=0.05)
    with pytest.raises(ValueError, match="physics.solver_iterations: expected an integer"):
        MujocoPhysicsConfig(solver_iterations=0)


@pytest.mark.slow
def test_walk_cli_on_mujoco():
    run = subprocess.run(
        [sys.executable, "-m", "hexdrake.walk", "--terrain", "flat", "--physics", "mujoco", "--seconds", "2", "--json"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["displacement_xy"][0] > 0.05  # the engine refusal: tests/test_hardening.py
