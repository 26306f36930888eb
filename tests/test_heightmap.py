"""Heightmap: max per tile, hole filling, sampling and its edges."""

import numpy as np
import pytest

from hexdrake.world.heightmap import Heightmap


def test_tiles_hold_the_highest_point():
    points = np.array([[0.01, 0.01, 0.3], [0.015, 0.005, 0.5], [0.11, 0.01, -0.2], [0.19, 0.19, 1.0]])
    hm = Heightmap.from_points(points, 0.1, bounds_xy=[[0, 0], [0.2, 0.2]])
    assert hm.shape == (2, 2)
    assert hm.sample(np.array([0.05, 0.05])) == 0.5
    assert hm.sample(np.array([0.15, 0.05])) == -0.2
    assert hm.sample_one(0.15, 0.15) == 1.0
    assert hm.filled_from_points.tolist() == [[True, False], [True, True]]


def test_sparse_cloud_gives_a_heightmap_without_holes():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 2, (300, 2))
    points = np.column_stack([xy, 0.1 * xy[:, 0] + 0.05 * xy[:, 1]])
    hm = Heightmap.from_points(points, 0.02, bounds_xy=[[0, 0], [2, 2]])
    assert (~hm.filled_from_points).sum() > 9000  # mostly empty tiles
    assert np.all(np.isfinite(hm.heights))
    # Filled values interpolate the plane: bounded by the data, close to the plane.
    assert hm.heights.min() >= points[:, 2].min() - 1e-12
    assert hm.heights.max() <= points[:, 2].max() + 1e-12
    q = rng.uniform(0.2, 1.8, (2000, 2))
    assert np.max(np.abs(hm.sample(q) - (0.1 * q[:, 0] + 0.05 * q[:, 1]))) < 0.03


def test_outside_queries_follow_the_documented_rule():
    hm = Heightmap(origin_xy=[0.0, 0.0], tile_size=1.0, heights=np.array([[1.0, 2.0], [3.0, 4.0]]))
    far = np.array([[-5.0, -5.0], [10.0, 0.5], [0.5, 0.5]])
    np.testing.assert_array_equal(hm.sample(far), [1.0, 3.0, 1.0])
    nan = hm.sample(far, outside="nan")
    assert np.isnan(nan[:2]).all() and nan[2] == 1.0
    with pytest.raises(ValueError, match="2 query point"):
        hm.sample(far, outside="raise")
    with pytest.raises(ValueError, match=r"outside: 'wrap' is not one of \['clamp', 'nan', 'raise'\]"):
        hm.sample(far, outside="wrap")


def test_vectorized_and_scalar_sampling_agree():
    rng = np.random.default_rng(3)
    points = rng.uniform(-1, 1, (5000, 3))
    hm = Heightmap.from_points(points, 0.05)
    q = rng.uniform(-1.2, 1.2, (500, 2))
    np.testing.assert_array_equal(hm.sample(q), [hm.sample_one(x, y) for x, y in q])
    assert hm.sample(q.reshape(10, 50, 2)).shape == (10, 50)


@pytest.mark.parametrize(
    "points, tile, message",
    [
        (np.zeros((10, 2)), 0.1, r"points: expected shape \(N, 3\)"),
        (np.zeros((0, 3)), 0.1, "empty"),
        (np.zeros((4, 3)), 0.0, "tile_size: must be > 0"),
        (np.full((4, 3), np.nan), 0.1, "NaN"),
    ],
)
def test_bad_input_is_refused(points, tile, message):
    with pytest.raises(ValueError, match=message):
        Heightmap.from_points(points, tile)
