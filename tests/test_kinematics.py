"""Forward/inverse kinematics: round trips, closest-point behaviour, errors."""

import numpy as np
import pytest

from hexdrake.robot.kinematics import analytic_inverse_kinematics, forward_kinematics, inverse_kinematics
from tests.conftest import reachable_configurations


@pytest.mark.parametrize("solver", [inverse_kinematics, analytic_inverse_kinematics])
@pytest.mark.parametrize("robot", ["params", "other_params"])
def test_ik_round_trip_on_reachable_targets(solver, robot, request):
    params = request.getfixturevalue(robot)
    q = reachable_configurations(params, 10_000 // 6 + 1, seed=3)
    targets = forward_kinematics(params, q)
    q_ik = solver(params, targets)
    error = np.linalg.norm(forward_kinematics(params, q_ik) - targets, axis=-1)
    assert error.size >= 10_000
    assert error.max() < 1e-4
    assert np.all(q_ik >= np.array(params.joint_lower) - 1e-12)
    assert np.all(q_ik <= np.array(params.joint_upper) + 1e-12)


def test_analytic_ik_recovers_the_joint_angles_exactly(params):
    q = reachable_configurations(params, 500, seed=4)
    np.testing.assert_allclose(analytic_inverse_kinematics(params, forward_kinematics(params, q)), q, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("solver", [inverse_kinematics, analytic_inverse_kinematics])
def test_unreachable_targets_give_the_closest_reachable_point(solver, params):
    rng = np.random.default_rng(11)
    # Reachable set, densely sampled: the feet of a joint-space grid.
    grid = np.stack(
        np.meshgrid(
            *[np.linspace(lo, hi, 41) for lo, hi in zip(params.joint_lower, params.joint_upper)], indexing="ij"
        ),
        -1,
    ).reshape(-1, 3)
    reachable = forward_kinematics(params, np.broadcast_to(grid[:, None, :], (len(grid), 6, 3)))[:, 0]
    # Targets beyond the leg's reach, in front of leg 0, within the coxa's limits.
    mount = np.array(params.coxa_positions[0])
    yaw = params.coxa_yaws[0] + rng.uniform(-0.6, 0.6, 200)
    elevation = rng.uniform(-0.6, 0.3, 200)
    distance = rng.uniform(0.4, 1.0, 200)
    targets0 = mount + distance[:, None] * np.column_stack(
        [np.cos(yaw) * np.cos(elevation), np.sin(yaw) * np.cos(elevation), np.sin(elevation)]
    )
    feet = np.broadcast_to(forward_kinematics(params, np.zeros((6, 3))), (200, 6, 3)).copy()
    feet[:, 0] = targets0
    q = solver(params, feet)
    assert np.all(np.isfinite(q))
    assert np.all((q >= np.array(params.joint_lower) - 1e-12) & (q <= np.array(params.joint_upper) + 1e-12))
    reached = forward_kinematics(params, q)[:, 0]
    got = np.linalg.norm(reached - targets0, axis=1)
    best = np.min(np.linalg.norm(reachable[None, :, :] - targets0[:, None, :], axis=2), axis=1)
    # The grid's spacing bounds how much better than the solver a grid point can be.
    assert np.all(got <= best + 1e-6)
    assert np.all(got > 0.05)


def test_wrong_shapes_are_refused(params):
    with pytest.raises(ValueError, match=r"feet_B: expected shape \(\.\.\., 6, 3\)"):
        inverse_kinematics(params, np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"q: expected shape"):
        forward_kinematics(params, np.zeros(18))
    with pytest.raises(ValueError, match="NaN"):
        analytic_inverse_kinematics(params, np.full((6, 3), np.nan))
