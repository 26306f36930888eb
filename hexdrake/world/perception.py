"""Perception: from a terrain point cloud to the heightmap the movement generator samples."""

from __future__ import annotations

from typing import cast

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, InputPort, LeafSystem

from hexdrake.contract.signals import declare_input, model_value
from hexdrake.world.heightmap import Heightmap


class HeightmapSystem(LeafSystem):
    """Builds the max-per-tile heightmap (Section 2.1.3) of a point cloud.

    Input  point_cloud (abstract numpy array (N, 3), m, world frame W).
    Output heightmap (abstract `Heightmap`), cached: rebuilt only when the
           point cloud changes (not on parameter resets between episodes).
    `bounds_xy` fixes the mapped rectangle ([[xmin, ymin], [xmax, ymax]] m);
    by default it is the cloud's bounding box.
    """

    def __init__(self, tile_size: float, bounds_xy: np.ndarray | None = None):
        super().__init__()
        if not tile_size > 0:
            raise ValueError(f"tile_size: must be > 0 m, got {tile_size}")
        self.tile_size = tile_size
        self.bounds_xy = None if bounds_xy is None else np.asarray(bounds_xy, dtype=float)
        self.point_cloud_port = declare_input(self, "point_cloud")
        self.heightmap_port = self.DeclareAbstractOutputPort(
            "heightmap",
            lambda: AbstractValue.Make(empty_heightmap()),
            self._calc,
            prerequisites_of_calc={self.point_cloud_port.ticket()},
        )

    def _calc(self, context, output) -> None:
        points = cast(np.ndarray, self.point_cloud_port.Eval(context))
        output.set_value(Heightmap.from_points(points, self.tile_size, bounds_xy=self.bounds_xy))


class PointCloudSource(LeafSystem):
    """A fixed point cloud (for instance the terrain's) as a source.

    Output point_cloud (abstract numpy array (N, 3), m, W). It depends on
    nothing, so its value, and the heightmap built from it, stay cached for
    the whole simulation (Drake's ConstantValueSource output is re-evaluated
    as time advances, which would rebuild the heightmap every step).
    """

    def __init__(self, points: np.ndarray):
        super().__init__()
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"points: expected shape (N, 3), got {points.shape}")
        self._points = points
        self.DeclareAbstractOutputPort(
            "point_cloud", lambda: model_value("point_cloud"), self._calc, prerequisites_of_calc={self.nothing_ticket()}
        )

    def _calc(self, context: Context, output: AbstractValue) -> None:
        output.set_value(self._points)


def empty_heightmap() -> Heightmap:
    """The model value of `heightmap` ports: one flat tile at z = 0."""
    return Heightmap(np.zeros(2), 1.0, np.zeros((1, 1)))


def declare_heightmap_input(system: LeafSystem) -> InputPort:
    """Declares the contract's abstract `heightmap` input port (hexdrake.contract.signals)."""
    return declare_input(system, "heightmap", empty_heightmap)


def eval_heightmap(port: InputPort, context: Context) -> Heightmap:
    """The value of a `heightmap` port."""
    return cast(Heightmap, port.Eval(context))
