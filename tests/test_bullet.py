"""Bullet as a second physics backend: same ports, same controller, comparable walking."""

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pybullet")

from hexdrake.contract.signals import PHYSICS_OUTPUTS, SIGNALS  # noqa: E402
from hexdrake.physics.config import BulletPhysicsConfig  # noqa: E402
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram  # noqa: E402
from hexdrake.simulation.episode import Episode  # noqa: E402
from tests.engines import assert_two_diagrams_do_not_interfere, straight_flat_walks  # noqa: E402

BULLET = BulletPhysicsConfig()


@pytest.mark.slow
def test_sa_walks_forward_on_flat_on_both_engines():
    results = straight_flat_walks(("drake", "bullet"), 20.0)
    assert min(results.values()) >= 1.0, results
    # Both follow one movement-generator plan (0.08 m/s at most); the engines differ by foot slip and
    # servo tracking, measured at 10-20 % (docs/physics.md). A 25 % band catches a broken backend.
    assert abs(results["bullet"] - results["drake"]) <= 0.25 * results["drake"], results


def test_two_bullet_diagrams_in_one_process_do_not_interfere():
    a, b = assert_two_diagrams_do_not_interfere(
        WalkConfig(terrain="bumps", seed=1, physics=BULLET),
        WalkConfig(terrain="flat", command="turn_left", physics=BULLET),
    )
    assert b.walking.physics._client != a.walking.physics._client


def test_bullet_block_has_the_engine_neutral_ports_and_resets_cleanly():
    walking = build_walking_diagram(WalkConfig(terrain="bumps", physics=BULLET))
    physics = walking.physics.system
    for name in PHYSICS_OUTPUTS:
        assert (
            physics.GetOutputPort(name).size()
            == SIGNALS[name].size
            == {"torso_state": 13, "joint_state": 36, "foot_contact_force": 6, "joint_torque": 18}[name]
        )
    episode = Episode(walking)
    first, second = episode.run(1.5), episode.run(1.5)
    np.testing.assert_array_equal(first.trajectory, second.trajectory)
    force = walking.diagram.GetOutputPort("foot_contact_force").Eval(episode.context)
    assert force.sum() > 0.8 * walking.config.robot.total_mass * 9.81


@pytest.mark.slow
def test_walk_cli_on_bullet_and_refusals():
    run = subprocess.run(
        [sys.executable, "-m", "hexdrake.walk", "--terrain", "flat", "--physics", "bullet", "--seconds", "2", "--json"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["displacement_xy"][0] > 0.05
    run = subprocess.run([sys.executable, "-m", "hexdrake.walk", "--physics", "ode"], capture_output=True, text=True)
    assert run.returncode == 2 and "['drake', 'bullet', 'mujoco']" in run.stderr, run.stderr


@pytest.mark.slow
def test_compare_cli_writes_table_csv_and_plot(tmp_path):
    out = tmp_path / "cmp"
    engines = ["drake", "bullet"] + (["mujoco"] if importlib.util.find_spec("mujoco") else [])
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "hexdrake.compare",
            "--policies",
            "sa",
            "--terrains",
            "flat",
            "--seeds",
            "1",
            "--seconds",
            "1.5",
            "--transfer-generations",
            "0",
            "--out",
            str(out),
            "--engines",
            *engines,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    import csv

    rows = list(csv.DictReader(open(out / "results.csv")))
    assert [r["engine"] for r in rows] == engines
    for r in rows:
        assert r["seed"] == "1000"  # a held-out terrain seed
        assert float(r["distance"]) > 0.02 and float(r["real_time_factor"]) > 0
        assert 2.0 < float(r["feet_in_contact"]) <= 6.0
        # Each first seed also times the physics alone replaying the walk's joint targets (a figure, not a bound:
        # bench/bench_engines.py measures the ratio side by side).
        assert 0 < float(r["physics_wall_per_second"]) < float("inf") and float(r["wall_per_second"]) > 0
    summary = (out / "summary.md").read_text()
    assert "Each engine against Drake" in summary and "| sa | - | flat | bullet |" in summary
    assert (out / "comparison.png").stat().st_size > 1000
    bad = subprocess.run(
        [sys.executable, "-m", "hexdrake.compare", "--terrains", "moon"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "unknown terrain 'moon'" in bad.stderr
    bad = subprocess.run([sys.executable, "-m", "hexdrake.compare", "--engines", "ode"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--engines: 'ode' is not one of ['drake', 'bullet', 'mujoco']" in bad.stderr


def _foot_depths(walking, context) -> np.ndarray:
    """How deep each foot sphere is below the terrain's surface under its centre (m; negative: above)."""
    from hexdrake.contract.frames import quaternion_to_rpy, rpy_to_rotation
    from hexdrake.robot.kinematics import forward_kinematics

    torso = walking.diagram.GetOutputPort("torso_state").Eval(context)
    q = walking.diagram.GetOutputPort("joint_state").Eval(context)[:18].reshape(6, 3)
    R_WB = rpy_to_rotation(*quaternion_to_rpy(torso[3:7]))
    p_WF = forward_kinematics(walking.config.robot, q) @ R_WB.T + torso[:3]
    return walking.terrain.height_at(p_WF[:, :2]) + walking.config.robot.foot_radius - p_WF[:, 2]


@pytest.mark.slow
def test_a_foot_started_inside_the_relief_stays_buried_in_bullet_and_the_start_on_the_terrain_buries_none():
    """The level start puts feet inside the calibrated bumps; Bullet's surface contact has no inside to push them
    out of (Drake and MuJoCo do within 0.3 s: docs/physics.md). The start on the terrain puts none inside."""
    level = Episode(build_walking_diagram(WalkConfig(terrain="bumps", seed=1000, physics=BULLET, start="level")))
    level.reset(0)
    assert _foot_depths(level.walking, level.context).max() > 0.02  # the level start buries a foot
    level.simulator.AdvanceTo(1.0)
    assert _foot_depths(level.walking, level.context).max() > 0.02  # ... and Bullet keeps it there
    grounded = Episode(
        build_walking_diagram(WalkConfig(terrain="bumps", seed=1000, physics=BULLET, start="on_terrain"))
    )
    grounded.reset(0)
    depth = _foot_depths(grounded.walking, grounded.context)
    np.testing.assert_allclose(depth, -0.003, atol=1e-3)  # every foot just above the ground under it (the drop)
    grounded.simulator.AdvanceTo(1.0)
    assert _foot_depths(grounded.walking, grounded.context).max() < 0.01
