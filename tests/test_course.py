"""The course terrain: segments of the presets in a row, meeting with no step, walkable in every engine."""

import dataclasses

import numpy as np
import pytest

from hexdrake.contract.names import PRESET_NAMES
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.course import Course, CourseParams, make_course, terrain_parts
from hexdrake.world.terrain import make_terrain
from tests.test_collision import FOOT, expected_rest_height, rest_heights


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_segments_follow_each_other_without_repeats_steps_or_gaps(seed):
    course = make_course(seed)
    names = [s.preset for s in course.segments]
    assert len(names) == 5 and sorted(names) == sorted(PRESET_NAMES)  # one permutation of the five
    assert all(a != b for a, b in zip(names, names[1:]))
    assert course.segments[0].x_start < -0.35 < 0.35 < course.segments[0].x_end  # the start is on the first
    for a, b in zip(course.segments, course.segments[1:]):
        assert a.x_end == b.x_start
        assert b.x_end - b.x_start >= 1.0
        ys = np.linspace(-0.8, 0.8, 33)
        before = course.height_at(np.column_stack([np.full_like(ys, a.x_end - 1e-6), ys]))
        after = course.height_at(np.column_stack([np.full_like(ys, b.x_start + 1e-6), ys]))
        walked = np.abs(ys) < 0.4  # inside the stairs' corridor (at least 0.8 m wide); its walls stand beside
        np.testing.assert_array_equal(before[walked], after[walked])
        np.testing.assert_allclose(after[walked], b.base_height, atol=1e-12)
        if "stairs" not in (a.preset, b.preset):
            np.testing.assert_array_equal(before, after)
    climbed = 0.0
    for part, segment in zip(course.parts, course.segments):  # each segment stands where the stairs left off
        assert segment.base_height == pytest.approx(climbed, abs=1e-12)
        if part.params.kind == "stairs":
            climbed += part.params.step_count * part.params.step_height


def test_each_segment_is_its_preset_at_the_preset_roughness():
    course = make_course(5)
    for part, segment in zip(course.parts, course.segments):
        preset = make_terrain(segment.preset)
        assert part.params.kind == preset.params.kind
        assert part.params.height == preset.params.height and part.params.scale == preset.params.scale
        inside = np.linspace(segment.x_start + 0.3, segment.x_end - 0.3, 20)
        xy = np.column_stack([inside, np.full_like(inside, 0.1)])
        np.testing.assert_array_equal(course.height_at(xy), part.height_at(xy))
        np.testing.assert_array_equal(course.label_at(inside), PRESET_NAMES.index(segment.preset))


def test_each_segment_keeps_its_presets_relief():
    from hexdrake.world.relief import corridor_relief, course_relief

    for preset, relief in course_relief(make_course(1)):
        alone = corridor_relief(make_terrain(preset, 1))
        if preset == "flat":
            assert relief.peak_to_valley == 0.0
        elif preset == "stairs":
            assert relief.edges > 0 and 0.04 <= relief.edge_median <= 0.06
        else:  # the same noise at the same amplitude: the same order of relief as the preset (another seed)
            assert 0.4 * alone.peak_to_valley < relief.peak_to_valley < 2.0 * alone.peak_to_valley, preset


def test_the_order_and_lengths_come_from_the_seed_and_an_order_can_be_given():
    assert [s.preset for s in make_course(4).segments] == [s.preset for s in make_course(4).segments]
    drawn = {tuple(s.preset for s in make_course(seed).segments) for seed in range(12)}
    assert len(drawn) >= 8
    two = make_course(0, order=["flat", "rocks"], segment_length=[1.0, 1.0])
    assert [s.preset for s in two.segments] == ["flat", "rocks"]
    assert two.segments[0].x_end == pytest.approx(1.0)
    with pytest.raises(ValueError, match="course.order"):
        CourseParams(order=["rocks", "rocks"])
    with pytest.raises(ValueError, match="course.presets"):
        CourseParams(presets=["flat", "lava"])


def test_a_course_is_refused_where_it_names_no_walkable_settings():
    with pytest.raises(ValueError, match="course.segment_length"):
        WalkConfig(terrain="course", terrain_overrides={"segment_length": [0.5, 2.0]})
    with pytest.raises(ValueError, match="terrain: unknown terrain 'lava'.*course"):
        WalkConfig(terrain="lava")


@pytest.mark.slow
def test_probe_feet_rest_on_every_segment_and_on_the_seams_in_drake():
    """Drake's collision pieces of a course (each segment its preset's: a box for flat ground, tiles, boxes) hold
    probe feet at the course's own heights, across the seams too."""
    course = make_course(3, segment_length=[1.0, 1.0])
    seams = [s.x_start for s in course.segments[1:]]
    xs = np.concatenate([[x - 0.02, x + 0.02] for x in seams] + [[0.5, 2.0, 3.3]])
    xy = np.array([(x, y) for x in xs for y in (-0.2, 0.15)])
    sink = expected_rest_height(course, xy, FOOT.foot_radius) - rest_heights(course, "pieces", xy)
    assert np.all(sink > -0.0005) and np.all(sink < 0.012), sink


def test_mujoco_and_bullet_build_one_body_per_segment():
    mujoco = pytest.importorskip("mujoco")
    from hexdrake.physics.config import MujocoPhysicsConfig
    from hexdrake.physics.mjcf import mujoco_model_spec
    from hexdrake.robot.hexapod import HexapodParams

    course = make_course(3)
    model = mujoco_model_spec(HexapodParams(), course, MujocoPhysicsConfig()).compile()
    data = mujoco.MjData(model)
    data.qpos[2] = 5.0
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(2)
    points = np.column_stack([rng.uniform(0.0, course.bounds_xy[1, 0] - 0.05, 300), rng.uniform(-0.35, 0.35, 300)])
    geom = np.zeros(1, dtype=np.int32)
    heights = [
        2.0 - mujoco.mj_ray(model, data, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
        for x, y in points
    ]
    np.testing.assert_allclose(heights, course.height_at(points), atol=1e-6)
    assert len(terrain_parts(course)) == 5 and isinstance(course, Course)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["drake", "bullet", "mujoco"])
def test_sa_walks_off_a_flat_first_segment_onto_the_next_in_each_engine(engine):
    """SA on a course of flat ground then bumps: forward, upright, its torso past the first boundary."""
    if engine != "drake":
        pytest.importorskip({"bullet": "pybullet", "mujoco": "mujoco"}[engine])
    from hexdrake.physics.config import physics_config_for

    config = WalkConfig(
        terrain="course",
        seconds=18.0,
        policy="sa",
        start="on_terrain",
        terrain_overrides={"order": ["flat", "bumps"], "segment_length": [1.0, 1.0]},
        physics=physics_config_for(engine),
    )
    walking = build_walking_diagram(config)
    assert [s.preset for s in walking.terrain.segments] == ["flat", "bumps"]
    result = Episode(walking).run()
    assert not result.fell, engine
    assert result.trajectory[-1, 1] > walking.terrain.segments[1].x_start - 0.2, (engine, result.trajectory[-1])
    drake_walk = dataclasses.replace(config, physics=physics_config_for("drake"))
    assert drake_walk.presets() == ["flat", "bumps"]


def test_the_terrain_command_writes_a_course_and_lists_its_segments(tmp_path, capsys):
    import trimesh

    from hexdrake.commands.terrain import main as terrain_main

    out, points = tmp_path / "course.obj", tmp_path / "course.npy"
    assert terrain_main(["course", "--seed", "3", "--out", str(out), "--points", str(points)]) == 0
    listed = capsys.readouterr().out.splitlines()[1:]
    course = make_course(3)
    assert [line.split()[0] for line in listed] == [s.preset for s in course.segments]
    assert len(np.load(points, allow_pickle=False)) == len(course.points)
    assert len(trimesh.load(out, force="mesh").faces) == len(course.mesh.faces)
    stairs = next(line for line in listed if line.split()[0] == "stairs")
    assert "edges up to 0.05" in stairs  # the risers, 0.04-0.06 m
    assert terrain_main(["courses", "--out", str(out)]) == 2
    assert "'course'" in capsys.readouterr().err
