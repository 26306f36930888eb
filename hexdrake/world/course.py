"""The `course` terrain: one walk over several presets in a row, each segment labelled with its preset.

A course runs along +x from behind the robot's start. Its segments are Table 2.12 presets at
their calibrated roughness (hexdrake.world.terrain.preset), in an order drawn from the seed:
successive random permutations of `presets`, joined so that no preset follows itself, cut to
`segments`. Each segment is a `Terrain` of its own kind over its x range (the same generator,
the same exact surface, the same collision pieces as the preset), its relief flat within
`end_margin` of both ends and blended back in over `end_blend`, so neighbours meet with no
step at a common level. The stairs climb their rise and every later segment stands at the
level they left off: the transitions are smooth where the presets are smooth and stepped
only where the stairs step.

Segment lengths are drawn uniformly from `segment_length` (m); a stairs segment instead fits
as many of its seeded treads (hexdrake.world.terrain.seeded_stairs) as that length holds
between two landings, at least `MIN_COURSE_STEPS`. The first segment starts `behind` m behind
the origin and holds the start pad. `CourseSegment` rows are the ground truth along x:
`Course.label_at(x)` is the preset under a point.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
import trimesh

from hexdrake.common.config import load_dataclass
from hexdrake.common.files import atomic_write_text
from hexdrake.common.limits import check_int, check_number, check_seed, check_vector
from hexdrake.contract.names import COURSE, PRESET_NAMES
from hexdrake.world.terrain import Terrain, TerrainParams, mesh_obj_text, terrain_params

#: The fewest treads a stairs segment of a course climbs.
MIN_COURSE_STEPS = 3
#: m, flat ground before the first tread and after the last on a stairs segment.
STAIRS_LANDING = 0.2
#: The most segments one course holds.
MAX_COURSE_SEGMENTS = 20


@dataclass
class CourseParams:
    """Controls of a course (SI units).

    segments: how many segments; presets: the pool they are drawn from (Table 2.12 names, each at most once);
    order: the segments' presets in order, instead of drawing them (empty: drawn from the seed);
    segment_length: [shortest, longest] m of a segment; width: m across (y);
    behind: m of the first segment behind the start at the origin;
    end_margin, end_blend: m, the flat strip and the blend at each segment's ends (TerrainParams);
    point_density, point_noise: the perception point cloud's, per segment (TerrainParams);
    seed: draws the order, the lengths and each segment's own terrain seed.
    """

    segments: int = 5
    presets: list[str] = field(default_factory=lambda: list(PRESET_NAMES))
    order: list[str] = field(default_factory=list)
    segment_length: list[float] = field(default_factory=lambda: [1.0, 1.4])
    width: float = 1.8
    behind: float = 0.5
    end_margin: float = 0.05
    end_blend: float = 0.15
    point_density: float = 4000.0
    point_noise: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_int("course.segments", self.segments, 1, MAX_COURSE_SEGMENTS)
        for name, names in (("presets", self.presets), ("order", self.order)):
            if not isinstance(names, list) or any(n not in PRESET_NAMES for n in names):
                raise ValueError(f"course.{name}: {names!r} must be a list of {list(PRESET_NAMES)}")
        if not self.presets:
            raise ValueError(f"course.presets: empty; give at least one of {list(PRESET_NAMES)}")
        if len(set(self.presets)) != len(self.presets):
            raise ValueError(f"course.presets: {self.presets} names a preset twice")
        if len(self.order) > MAX_COURSE_SEGMENTS:
            raise ValueError(f"course.order: {len(self.order)} segments; at most {MAX_COURSE_SEGMENTS}")
        if self.order and any(a == b for a, b in zip(self.order, self.order[1:])):
            raise ValueError(f"course.order: {self.order} has a preset following itself (one longer segment)")
        if not self.order and self.segments > 1 and len(self.presets) < 2:
            raise ValueError(f"course.presets: {self.segments} segments need at least two presets to alternate")
        low, high = check_vector("course.segment_length", self.segment_length, 2, 1.0, 10.0)
        if low > high:
            raise ValueError(f"course.segment_length: {self.segment_length} is not [shortest, longest]")
        check_number("course.width", self.width, 1.0, 10.0)
        check_number("course.behind", self.behind, 0.35, 5.0)
        check_number("course.end_margin", self.end_margin, 0.0, 0.5)
        check_number("course.end_blend", self.end_blend, 0.0, 0.5)
        check_number("course.point_density", self.point_density, 0.0, 1e5, low_open=True)
        check_number("course.point_noise", self.point_noise, 0.0, 0.5)
        check_seed("course.seed", self.seed)

    def drawn_order(self) -> list[str]:
        """The segments' presets: `order` if given, else drawn from the seed (see the module docstring)."""
        if self.order:
            return list(self.order)
        rng = np.random.default_rng([self.seed, 0xC0])
        names: list[str] = []
        while len(names) < self.segments:
            batch = [self.presets[k] for k in rng.permutation(len(self.presets))]
            if names and batch[0] == names[-1]:
                batch.append(batch.pop(0))  # the same preset never follows itself
            names.extend(batch)
        return names[: self.segments]


@dataclass(frozen=True)
class CourseSegment:
    """One segment: its preset, its x range (m) and the ground level it starts at (m)."""

    preset: str
    x_start: float
    x_end: float
    base_height: float


def course_params(seed: int = 0, overrides: dict | None = None, where: str = "terrain_overrides") -> CourseParams:
    """The checked CourseParams of `seed` with `overrides` (CourseParams fields)."""
    check_seed("seed", seed)
    data = dict(overrides or {})
    data["seed"] = seed
    return load_dataclass(CourseParams, data, where)


def segment_params(params: CourseParams) -> list[tuple[CourseSegment, TerrainParams]]:
    """Each segment and its terrain's TerrainParams, in order along x: each segment starts where the one before
    ends, exactly (a terrain's own bounds, position +- size / 2, may differ from these in the last bit)."""
    rng = np.random.default_rng([params.seed, 0x5E6])
    x, level, out = -params.behind, 0.0, []
    for index, name in enumerate(params.drawn_order()):
        length = float(rng.uniform(*params.segment_length))
        terrain_seed = int(rng.integers(0, 2**31 - 1))
        drawn = terrain_params(name, terrain_seed, where=f"course segment {index} ({name})")  # the stairs' seeded
        changes: dict = {}
        if name == "stairs":
            treads = max(int((length - 2 * STAIRS_LANDING) // drawn.step_length), MIN_COURSE_STEPS)
            length = 2 * STAIRS_LANDING + treads * drawn.step_length
            changes.update(step_count=treads, step_start=x + STAIRS_LANDING)
        if index == 0:
            length += params.behind  # the first segment's own length starts at the origin
        else:
            changes.update(start_pad_radius=0.0)
        terrain = dataclasses.replace(
            drawn,
            size=[length, params.width],
            position=[x + length / 2, 0.0],
            base_height=level,
            end_margin=params.end_margin,
            end_blend=params.end_blend,
            point_density=params.point_density,
            point_noise=params.point_noise,
            holds_start=index == 0,
            **changes,
        )
        out.append((CourseSegment(name, x, x + length, level), terrain))
        level += terrain.step_count * terrain.step_height if name == "stairs" else 0.0
        x += length
    return out


class Course:
    """A generated course: the segments' terrains side by side, read like one `Terrain`.

    Attributes:
      params: the CourseParams; name: "course"; parts: one Terrain per segment, in x order;
      segments: their CourseSegment rows; presets: the presets it holds, each once, in order of appearance;
      mesh, surface: the parts' closed solids and walkable surfaces, concatenated (for viewing);
      points: (N, 3) m, the parts' point clouds; bounds_xy: (2, 2) [[xmin, ymin], [xmax, ymax]] m.
    """

    def __init__(self, params: CourseParams):
        self.params = params
        self.name = COURSE
        drawn = segment_params(params)
        self.segments = [segment for segment, _ in drawn]
        self.parts = [Terrain(terrain, name=segment.preset) for segment, terrain in drawn]
        self.presets = list(dict.fromkeys(s.preset for s in self.segments))
        self._x_ends = np.array([s.x_end for s in self.segments])
        self._labels = np.array([PRESET_NAMES.index(s.preset) for s in self.segments])
        self.bounds_xy = np.array(
            [[self.segments[0].x_start, -params.width / 2], [self.segments[-1].x_end, params.width / 2]]
        )
        # concatenate is typed as returning any Geometry; of Trimesh parts it is one Trimesh.
        self.mesh = cast(trimesh.Trimesh, trimesh.util.concatenate([t.mesh for t in self.parts]))
        self.surface = cast(trimesh.Trimesh, trimesh.util.concatenate([t.surface for t in self.parts]))
        self.points = np.concatenate([t.points for t in self.parts])
        self.z_base = min(t.z_base for t in self.parts)

    def segment_index(self, x: np.ndarray) -> np.ndarray:
        """The index of the segment under each x (m; clamped to the first and last)."""
        index = np.searchsorted(self._x_ends, np.asarray(x, dtype=float), side="right")
        return np.minimum(index, len(self.segments) - 1)

    def label_at(self, x: np.ndarray) -> np.ndarray:
        """The preset index (into PRESET_NAMES) of the ground at each x (m): the course's ground truth."""
        return self._labels[self.segment_index(x)]

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Exact surface height (m) at points xy (..., 2): the height of the segment under each point."""
        xy = np.asarray(xy, dtype=float)
        index = self.segment_index(xy[..., 0])
        heights = np.zeros(xy.shape[:-1])
        for k, part in enumerate(self.parts):
            here = index == k
            if np.any(here):
                heights[here] = part.height_at(xy[here])
        return heights

    def obj_text(self) -> str:
        """Wavefront OBJ of the parts' solids together, one normal per face."""
        return mesh_obj_text(self.mesh, self.name)

    def save_obj(self, path: str | Path) -> Path:
        return atomic_write_text(path, self.obj_text())


def make_course(seed: int = 0, **overrides) -> Course:
    """The course of `seed` with any CourseParams field overridden."""
    return Course(course_params(seed, overrides))


def terrain_parts(terrain: Terrain | Course) -> list[Terrain]:
    """The terrains a physics engine builds: a course's segments, or the terrain itself."""
    return terrain.parts if isinstance(terrain, Course) else [terrain]


def terrain_presets(terrain: Terrain | Course) -> list[str]:
    """The presets a terrain holds: a course's, or the terrain's own name."""
    return terrain.presets if isinstance(terrain, Course) else [terrain.name]
