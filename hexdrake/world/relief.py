"""How rough a terrain is where the robot walks: peak to valley and edge heights under the walked corridor.

The corridor is the ground the feet can touch on a forward walk from the start: x from
CORRIDOR_X[0] to CORRIDOR_X[1] m, |y| <= CORRIDOR_HALF_WIDTH m (the legs reach about 0.3 m
from the torso's centre; 10 s of walking covers at most 0.8 m). Heights are the exact
surface's (Terrain.height_at) on a CORRIDOR_STEP grid; an edge is a jump between
neighbouring cells of a cell height field (rocks, stairs) -- a vertical wall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexdrake.world.course import Course
from hexdrake.world.terrain import Terrain, make_terrain

CORRIDOR_X: tuple[float, float] = (-0.3, 1.1)
CORRIDOR_HALF_WIDTH = 0.3
CORRIDOR_STEP = 0.01


@dataclass(frozen=True)
class Relief:
    """peak_to_valley: m, highest minus lowest point of the corridor; slope_p90: the 90th percentile of the
    surface slope (rise over run between grid neighbours, smooth fields); edges: vertical jumps between cells
    (cell fields), their count, median and largest height (m)."""

    peak_to_valley: float
    slope_p90: float
    edges: int
    edge_median: float
    edge_max: float


def corridor_relief(terrain: Terrain, x_range: tuple[float, float] = CORRIDOR_X) -> Relief:
    """The relief of `terrain` under the corridor, x in `x_range` (m; by default the forward walk's)."""
    xs = np.arange(x_range[0], x_range[1] + 1e-9, CORRIDOR_STEP)
    ys = np.arange(-CORRIDOR_HALF_WIDTH, CORRIDOR_HALF_WIDTH + 1e-9, CORRIDOR_STEP)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    heights = terrain.height_at(np.stack([X, Y], axis=-1))
    if terrain.cell_heights is not None:
        # Corridor walls of the stairs are not ground to walk on: the corridor of a stairs terrain is its inside.
        inside = (
            np.abs(Y) <= terrain.params.corridor_width / 2 - 1e-9
            if terrain.params.kind == "stairs"
            else np.ones_like(X, dtype=bool)
        )
        heights = np.where(inside, heights, np.nan)
    peak_to_valley = float(np.nanmax(heights) - np.nanmin(heights))
    if terrain.cell_heights is None:
        rise = np.concatenate([np.abs(np.diff(heights, axis=0)).ravel(), np.abs(np.diff(heights, axis=1)).ravel()])
        return Relief(peak_to_valley, float(np.percentile(rise / CORRIDOR_STEP, 90)), 0, 0.0, 0.0)
    jumps = np.concatenate([np.abs(np.diff(heights, axis=0)).ravel(), np.abs(np.diff(heights, axis=1)).ravel()])
    jumps = jumps[np.isfinite(jumps) & (jumps > 1e-6)]
    if not len(jumps):
        return Relief(peak_to_valley, 0.0, 0, 0.0, 0.0)
    # A wall crossed by several grid lines counts once per crossing: the heights are what matters, not the count.
    return Relief(peak_to_valley, 0.0, int(len(jumps)), float(np.median(jumps)), float(jumps.max()))


def course_relief(course: Course) -> list[tuple[str, Relief]]:
    """Each segment's preset and relief under the corridor over the segment's own x range (a course holds several
    presets: one relief for the whole would mix them)."""
    return [
        (segment.preset, corridor_relief(part, (max(segment.x_start, CORRIDOR_X[0]), segment.x_end)))
        for segment, part in zip(course.segments, course.parts)
    ]


def relief_markdown(presets: list[str], seeds: list[int]) -> str:
    """A table of each preset's corridor relief, mean (min-max) over `seeds`."""
    lines = [
        "| preset | peak to valley m | slope (90th percentile) | edge height m, median (largest) |",
        "| --- | --- | --- | --- |",
    ]
    for name in presets:
        reliefs = [corridor_relief(make_terrain(name, seed)) for seed in seeds]
        p2v = np.array([r.peak_to_valley for r in reliefs])
        slope = np.array([r.slope_p90 for r in reliefs])
        with_edges = [r for r in reliefs if r.edges]
        edges = (
            f"{np.mean([r.edge_median for r in with_edges]):.3f} ({max(r.edge_max for r in with_edges):.3f})"
            if with_edges
            else "none"
        )
        slope_text = f"{slope.mean():.2f}" if slope.max() > 0 else "-"
        lines.append(f"| {name} | {p2v.mean():.3f} ({p2v.min():.3f}-{p2v.max():.3f}) | {slope_text} | {edges} |")
    return "\n".join(lines) + "\n"
