"""Which preset the ground under the robot is: a multinomial logistic regression on the window's features.

The model is p(c | f) = softmax_c(b_c + sum_k W_ck z_k) with z = (f - mean) / scale, f the features of
hexdrake.world.terrain_features and c one of the five presets (PRESET_NAMES order). It is fitted in the project
(`fit_classifier`: L2-regularised maximum likelihood, full-batch gradient descent with a fixed step count from
zero weights, so a fit is a function of its data) rather than taken from a learning library: fourteen features
and five classes need 75 numbers (and 28 for the standardisation), the features already separate most of the
presets (their roughness, edges and edge directions differ by construction), and a library's predict would run
BLAS in the tick. `probabilities` is a
compiled loop in a fixed order, like the networks' forward passes.

Training windows (`course_windows`) are the heightmaps of whole courses (hexdrake.world.course) under torso poses
drawn along each course, labelled with the preset under the torso's centre: boundaries and blends included, so
that the model learns to turn where the torso crosses. The fitted model is a parameter file
(`save`, `load_classifier`: .npz, no pickle).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from hexdrake.common.files import ArraySpec, atomic_savez, read_npz
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.world.course import Course, course_params
from hexdrake.world.heightmap import Heightmap
from hexdrake.world.terrain_features import FEATURE_NAMES, NUM_FEATURES, window_features, window_geometry

#: Torso poses drawn per metre of course for the training windows.
WINDOWS_PER_METRE = 60
#: m, rad: how far the drawn torso poses stray from the course's centre line and heading.
POSE_SPREAD_Y = 0.15
POSE_SPREAD_YAW = 0.35
#: m, the torso x from which a course's ground is its first segment's: the start pad (flat whatever the preset,
#: hexdrake.world.terrain) lies behind it, and neither the fit nor the accuracy counts windows on it.
START_PAD_CLEAR = 0.35


@njit(cache=True)
def _probabilities(weights, bias, mean, scale, features):
    classes, count = weights.shape
    scores = np.empty(classes)
    for c in range(classes):
        acc = 0.0
        for k in range(count):
            acc += weights[c, k] * ((features[k] - mean[k]) / scale[k])
        scores[c] = acc + bias[c]
    top = scores.max()
    total = 0.0
    for c in range(classes):
        scores[c] = np.exp(scores[c] - top)
        total += scores[c]
    for c in range(classes):
        scores[c] /= total
    return scores


@dataclass(frozen=True)
class TerrainClassifier:
    """classes: the preset names (PRESET_NAMES order); features: FEATURE_NAMES; mean, scale (F,): the
    standardisation; weights (C, F), bias (C,): the model (module docstring); tile_size: m, the heightmap tile
    its windows were read from (the features of a coarser or finer heightmap differ: `check_tile_size`);
    fit: a line on how it was fitted; window: the window geometry it was fitted with (window_geometry())."""

    classes: tuple[str, ...]
    features: tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: np.ndarray
    tile_size: float
    fit: str = ""
    window: np.ndarray = dataclasses.field(default_factory=window_geometry)

    def __post_init__(self) -> None:
        if tuple(self.classes) != PRESET_NAMES:
            raise ValueError(f"terrain classifier: classes {list(self.classes)}; expected {list(PRESET_NAMES)}")
        if tuple(self.features) != FEATURE_NAMES:
            raise ValueError(
                f"terrain classifier: features {list(self.features)}; this code computes {list(FEATURE_NAMES)}"
            )
        shapes = {
            "mean": (NUM_FEATURES,),
            "scale": (NUM_FEATURES,),
            "weights": (len(PRESET_NAMES), NUM_FEATURES),
            "bias": (len(PRESET_NAMES),),
        }
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"terrain classifier: {name} must be {shape} finite numbers, got {value.shape}")
        if np.any(self.scale <= 0):
            raise ValueError("terrain classifier: scale must be > 0")
        if not (np.isfinite(self.tile_size) and self.tile_size > 0):
            raise ValueError(f"terrain classifier: tile_size {self.tile_size} must be > 0 m")
        if self.window.shape != window_geometry().shape or not np.array_equal(self.window, window_geometry()):
            raise ValueError(
                f"terrain classifier: fitted on windows {np.asarray(self.window).tolist()}, this code "
                f"computes {window_geometry().tolist()} (hexdrake.world.terrain_features); fit it again"
            )

    def check_tile_size(self, tile_size: float, where: str) -> None:
        """ValueError unless `tile_size` (m, the heightmap's tile at `where`) is the one this classifier was fitted
        on."""
        if not np.isclose(tile_size, self.tile_size, rtol=0.0, atol=1e-9):
            raise ValueError(
                f"terrain classifier: fitted on a heightmap of {self.tile_size:g} m tiles, {where} is "
                f"{tile_size:g} m; set it to {self.tile_size:g} or fit the classifier again on "
                f"{tile_size:g} m tiles (python -m hexdrake.estimator)"
            )

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        """p(preset | features) (C,) for one window's features (F,)."""
        return _probabilities(self.weights, self.bias, self.mean, self.scale, np.asarray(features, dtype=float))

    def save(self, path: str | Path) -> Path:
        return atomic_savez(
            path,
            classes=np.array(self.classes),
            features=np.array(self.features),
            mean=self.mean,
            scale=self.scale,
            weights=self.weights,
            bias=self.bias,
            tile_size=np.array(self.tile_size),
            fit=np.array(self.fit),
            window=self.window,
        )


_CLASSIFIER_FILE = {
    "classes": ArraySpec("U", 1),
    "features": ArraySpec("U", 1),
    "mean": ArraySpec("f", 1),
    "scale": ArraySpec("f", 1),
    "weights": ArraySpec("f", 2),
    "bias": ArraySpec("f", 1),
    "tile_size": ArraySpec("f", 0),
    "fit": ArraySpec("U", 0, False),
    "window": ArraySpec("f", 1),
}


def load_classifier(path: str | Path) -> TerrainClassifier:
    """Reads a classifier file (ValueError naming the file and the problem)."""
    data = read_npz(path, _CLASSIFIER_FILE, "terrain classifier file")
    try:
        return TerrainClassifier(
            tuple(str(c) for c in data["classes"]),
            tuple(str(f) for f in data["features"]),
            data["mean"].astype(float),
            data["scale"].astype(float),
            data["weights"].astype(float),
            data["bias"].astype(float),
            float(data["tile_size"]),
            str(data["fit"]) if "fit" in data else "",
            data["window"].astype(float),
        )
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


def course_windows(
    seeds: Sequence[int], tile_size: float, overrides: dict | None = None, windows_per_metre: int = WINDOWS_PER_METRE
) -> tuple[np.ndarray, np.ndarray]:
    """(features (n, F), labels (n,) preset indices) of torso poses drawn along the courses of `seeds`: x uniform
    from START_PAD_CLEAR to 0.3 m before the course's end, y and yaw within +-POSE_SPREAD_Y m and
    +-POSE_SPREAD_YAW rad."""
    features, labels = [], []
    for seed in seeds:
        course = Course(course_params(seed, overrides))
        heightmap = Heightmap.from_points(course.points, tile_size, bounds_xy=course.bounds_xy)
        grid = heightmap.grid_arrays()
        x_low, x_high = START_PAD_CLEAR, course.bounds_xy[1, 0] - 0.3
        count = int(windows_per_metre * (x_high - x_low))
        rng = np.random.default_rng([seed, 0xE57])
        xs = rng.uniform(x_low, x_high, count)
        ys = rng.uniform(-POSE_SPREAD_Y, POSE_SPREAD_Y, count)
        yaws = rng.uniform(-POSE_SPREAD_YAW, POSE_SPREAD_YAW, count)
        features.extend(window_features(grid, x, y, yaw) for x, y, yaw in zip(xs, ys, yaws))
        labels.append(course.label_at(xs))
    return np.array(features), np.concatenate(labels)


def fit_classifier(
    features: np.ndarray,
    labels: np.ndarray,
    tile_size: float,
    l2: float = 1e-3,
    steps: int = 3000,
    step_size: float = 0.5,
    note: str = "",
) -> TerrainClassifier:
    """The L2-regularised multinomial logistic regression of `labels` (n,) on `features` (n, F), windows read from a
    heightmap of `tile_size` m tiles (module docstring)."""
    features = np.asarray(features, dtype=float)
    labels = np.asarray(labels, dtype=np.int64)
    classes = len(PRESET_NAMES)
    missing = sorted(set(range(classes)) - set(labels.tolist()))
    if missing:
        raise ValueError(
            f"fit_classifier: no window of {[PRESET_NAMES[k] for k in missing]}; every preset needs "
            "examples (more or longer courses)"
        )
    mean = features.mean(axis=0)
    scale = features.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    z = (features - mean) / scale
    onehot = np.eye(classes)[labels]
    weights = np.zeros((classes, z.shape[1]))
    bias = np.zeros(classes)
    n = len(z)
    for _ in range(steps):
        scores = z @ weights.T + bias
        scores -= scores.max(axis=1, keepdims=True)
        p = np.exp(scores)
        p /= p.sum(axis=1, keepdims=True)
        error = (p - onehot) / n
        weights -= step_size * (error.T @ z + l2 * weights)
        bias -= step_size * error.sum(axis=0)
    return TerrainClassifier(PRESET_NAMES, FEATURE_NAMES, mean, scale, weights, bias, tile_size, note)


def fit_on_courses(seeds: Sequence[int], tile_size: float) -> TerrainClassifier:
    """The classifier fitted on the windows of the courses of `seeds` (`course_windows`, `fit_classifier`)."""
    features, labels = course_windows(seeds, tile_size)
    return fit_classifier(
        features,
        labels,
        tile_size,
        note=f"courses {seeds[0]}-{seeds[-1]} ({len(seeds)}), {len(labels)} windows, tiles {tile_size:g} m",
    )


def confusion(classifier: TerrainClassifier, seeds: Sequence[int], tile_size: float) -> np.ndarray:
    """(C, C) counts over the windows of the courses of `seeds`: row the true preset, column the most probable."""
    features, labels = course_windows(seeds, tile_size)
    matrix = np.zeros((len(PRESET_NAMES), len(PRESET_NAMES)), dtype=np.int64)
    for f, label in zip(features, labels):
        matrix[int(label), int(np.argmax(classifier.probabilities(f)))] += 1
    return matrix


def confusion_markdown(matrix: np.ndarray, counted: str = "windows") -> str:
    """A confusion matrix as a markdown table of row shares (%), with each row's count of `counted`."""
    lines = [
        "| true \\ estimated | " + " | ".join(PRESET_NAMES) + f" | {counted} |",
        "| --- |" + " --- |" * (len(PRESET_NAMES) + 1),
    ]
    for k, name in enumerate(PRESET_NAMES):
        total = int(matrix[k].sum())
        if not total:
            lines.append(f"| {name} | " + " | ".join("-" for _ in PRESET_NAMES) + " | 0 |")
            continue
        shares = [f"**{100 * v / total:.0f}**" if j == k else f"{100 * v / total:.0f}" for j, v in enumerate(matrix[k])]
        lines.append(f"| {name} | " + " | ".join(shares) + f" | {total} |")
    return "\n".join(lines) + "\n"
