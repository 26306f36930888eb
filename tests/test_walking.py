"""Diagram-level tests of the structured algorithm (SA) walking: build, simulate, check what the robot did."""

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from hexdrake.commands.walk import main as walk_main
from hexdrake.simulation.diagram import COMMANDS, WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode


@pytest.fixture(scope="module")
def flat_episode() -> Episode:
    return Episode(build_walking_diagram(WalkConfig(terrain="flat", seconds=20.0)))


@pytest.mark.slow
def test_forward_on_flat(flat_episode):
    r = flat_episode.run(20.0, COMMANDS["forward"])
    dx, dy = r.displacement_xy
    assert not r.fell and r.termination == "time_limit"
    assert dx >= 1.0
    assert abs(dy) <= 0.1 * dx
    assert abs(np.degrees(r.yaw_change)) <= 10


@pytest.mark.slow
@pytest.mark.parametrize("command, axis, sign", [("backward", 0, -1), ("left", 1, 1), ("right", 1, -1)])
def test_other_directions_move_the_right_way(flat_episode, command, axis, sign):
    r = flat_episode.run(20.0, COMMANDS[command])
    moved = np.asarray(r.displacement_xy)
    assert not r.fell
    assert sign * moved[axis] >= 0.5  # comparable to forward's >= 1 m (lateral strides are shorter)
    assert abs(moved[1 - axis]) <= 0.15 * abs(moved[axis])
    assert abs(np.degrees(r.yaw_change)) <= 15


@pytest.mark.slow
@pytest.mark.parametrize("command, sign", [("turn_left", 1), ("turn_right", -1)])
def test_turns_turn_the_right_way(flat_episode, command, sign):
    r = flat_episode.run(20.0, COMMANDS[command])
    assert not r.fell
    assert sign * np.degrees(r.yaw_change) >= 45
    assert np.hypot(*r.displacement_xy) < 0.1


@pytest.mark.slow
def test_nothing_stands_still(flat_episode):
    r = flat_episode.run(20.0, COMMANDS["nothing"])
    assert not r.fell
    assert np.max(np.hypot(r.trajectory[:, 1], r.trajectory[:, 2])) <= 0.02


@pytest.mark.slow
def test_arbitrary_planar_direction(flat_episode):
    r = flat_episode.run(10.0, [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0])
    dx, dy = r.displacement_xy
    assert dx > 0.25 and dy > 0.25
    assert abs(np.degrees(np.arctan2(dy, dx)) - 45) < 15


def test_resets_are_repeatable(flat_episode):
    a = flat_episode.run(1.0, COMMANDS["forward"])
    b = flat_episode.run(1.0, COMMANDS["forward"])
    np.testing.assert_array_equal(a.trajectory, b.trajectory)


@pytest.mark.slow
@pytest.mark.parametrize(
    "terrain, seeds, at_least", [("bumps", (0, 1), 0.3), ("big_bumps", (0, 1), 0.15), ("rocks", (0, 1), 0.15)]
)
def test_rough_terrain_forward_progress(terrain, seeds, at_least):
    # The presets are calibrated to cost SA what the thesis's cost its SA (61 / 45 / 35 % of its 0.6 m on flat in
    # 8 s): the floors are about half of that, far above standing still.
    moved = []
    for seed in seeds:
        r = Episode(build_walking_diagram(WalkConfig(terrain=terrain, seed=seed))).run(8.0)
        assert not r.fell, (terrain, seed, r)
        moved.append(r.displacement_xy[0])
    assert min(moved) > at_least, moved


@pytest.mark.slow
def test_stairs_stop_sa_at_the_first_riser():
    """The default 0.035 m lift is below the 0.05 m riser: SA walks up to the stairs and no further."""
    walking = build_walking_diagram(WalkConfig(terrain="stairs"))
    r = Episode(walking).run(12.0)
    p = walking.terrain.params
    front_reach = walking.config.robot.range_centers_B()[0, 0] + walking.config.robot.range_radius
    assert 0.1 < r.displacement_xy[0] < p.step_start - front_reach + p.step_length
    assert not r.fell


def test_diagram_is_named_and_inspectable():
    walking = build_walking_diagram(WalkConfig(terrain="flat"))
    dot = walking.diagram.GetGraphvizString()
    for name in ("hexdrake_walk", "physics", "point_cloud", "heightmap", "generator", "controller", "plant"):
        assert name in dot
    d = walking.diagram
    assert d.get_name() == "hexdrake_walk"
    assert d.GetInputPort("command").size() == 3
    for name, size in (
        ("torso_state", 13),
        ("joint_state", 36),
        ("foot_contact_force", 6),
        ("joint_torque", 18),
        ("joint_position_target", 18),
    ):
        assert d.GetOutputPort(name).size() == size


def _recorded_paths(html: str) -> bytes:
    blobs = re.findall(r"data:application/octet-(?:stream|binary);base64,([A-Za-z0-9+/=]+)", html)
    return b"".join(base64.b64decode(b) for b in blobs)


@pytest.mark.slow
def test_cli_json_and_record(tmp_path):
    out = tmp_path / "replay.html"
    run = subprocess.run(
        [sys.executable, "-m", "hexdrake.walk", "--terrain", "bumps", "--seconds", "2", "--json", "--record", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    for key in (
        "displacement_xy",
        "yaw_change",
        "fell",
        "termination",
        "sim_seconds",
        "wall_seconds",
        "real_time_factor",
    ):
        assert key in result
    assert result["sim_seconds"] == pytest.approx(2.0)
    assert result["displacement_xy"][0] > 0.05
    assert "Meshcat" not in run.stderr  # a recording's server is nobody's to open: no URL is announced
    data = _recorded_paths(out.read_text())
    assert b"torso" in data and b"terrain" in data and b"lf_foot" in data


def test_meshcat_binds_to_localhost():
    from hexdrake.viewing.meshcat import start_meshcat

    meshcat = start_meshcat()
    assert re.match(r"http://(localhost|127\.0\.0\.1):\d+", meshcat.web_url())


@pytest.mark.parametrize(
    "args, message",
    [
        (["--terrain", "hills"], "accepted values are ['flat', 'bumps', 'big_bumps', 'rocks', 'stairs', 'course']"),
        (["--command", "jump"], "is not one of ['nothing', 'forward'"),
        (["--seconds", "-1"], "seconds: must be a finite number in (0, 600]"),
        (["--speed", "-2"], "generator.speed: must be in (0, 5]"),
        (["--seconds", "abc"], "invalid float value"),
    ],
)
def test_cli_bad_input_exits_2(args, message, capsys):
    # In process: the same `main` the command runs (test_cli_json_and_record runs the command itself).
    try:
        code = walk_main(args)
    except SystemExit as exc:  # argparse's own usage errors exit from inside the parser
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "yaml_text, message",
    [
        ("terrain: [flat\n", "malformed YAML"),
        ("terrian: flat\n", "unknown field(s) ['terrian']"),
        ("generator:\n  speed: fast\n", "generator.speed: expected a number"),
        ("physics:\n  engine: ode\n", "physics.engine: 'ode' is not one of ['drake', 'bullet', 'mujoco']"),
    ],
)
def test_cli_bad_config_exits_2(tmp_path, yaml_text, message, capsys):
    path = tmp_path / "walk.yaml"
    path.write_text(yaml_text)
    assert walk_main(["--config", str(path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_the_start_on_the_terrain_rests_every_foot_on_its_ground_and_the_generator_plans_from_there():
    from hexdrake.contract.frames import quaternion_to_rpy, rpy_to_rotation
    from hexdrake.contract.signals import GENERATOR_STATE
    from hexdrake.robot.kinematics import forward_kinematics

    walking = build_walking_diagram(WalkConfig(terrain="big_bumps", seed=1003, start="on_terrain"))
    episode = Episode(walking)
    episode.reset(0)
    diagram, context, robot = walking.diagram, episode.context, walking.config.robot
    torso = diagram.GetOutputPort("torso_state").Eval(context)
    q = diagram.GetOutputPort("joint_state").Eval(context)[:18].reshape(6, 3)
    p_WF = forward_kinematics(robot, q) @ rpy_to_rotation(*quaternion_to_rpy(torso[3:7])).T + torso[:3]
    ground = walking.terrain.height_at(p_WF[:, :2])
    np.testing.assert_allclose(p_WF[:, 2] - robot.foot_radius - ground, 0.003, atol=1e-6)  # resting, 3 mm drop
    assert np.ptp(ground) > 0.03  # the feet stand at different heights: the start is not a flat stance
    planned = diagram.GetOutputPort("generator_state").Eval(context)[GENERATOR_STATE.feet].reshape(6, 3)
    np.testing.assert_allclose(planned, p_WF - [0.0, 0.0, 0.003], atol=1e-6)
    np.testing.assert_allclose(torso[2] - 0.003, ground.mean() + robot.default_torso_height, atol=1e-9)
    with pytest.raises(ValueError, match=r"start: 'air' is not one of \['level', 'on_terrain'\]"):
        WalkConfig(start="air")
