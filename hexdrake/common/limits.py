"""The validation layer every entry point uses: typed, finite, in-range values, and the caps on sizes.

Each check raises ValueError with one message naming the field, the value and
the accepted range, so a CLI turns it into exit 2 before any simulation runs or
any file is created. The caps bound what one run may ask of this machine
(memory, time); each is named in the message that enforces it.
"""

from __future__ import annotations

import math
import os
from typing import Any

#: Seeds (terrain, search, observation noise) are integers in [0, SEED_LIMIT).
SEED_LIMIT = 2**32
#: Parallel workers: each holds its own diagrams (~190 MB), so at most this many.
MAX_WORKERS = 4 * (os.cpu_count() or 1)
#: Longest episode, s of simulated time.
MAX_EPISODE_SECONDS = 600.0
#: Physics steps one episode may take (seconds / step): 600 s at 0.6 ms; the presets take 300-120,000.
MAX_PLANT_STEPS = 1_000_000
#: Height the stairs may climb in all (step_count x step_height, m).
MAX_STAIRS_RISE = 10.0
#: Terrain: area (m^2), mesh cells, and perception points.
MAX_TERRAIN_AREA = 100.0
MAX_TERRAIN_CELLS = 300_000
MAX_TERRAIN_POINTS = 2_000_000
#: Elements of one array in a parameter or checkpoint file (checked from the header, before loading).
MAX_FILE_ELEMENTS = 20_000_000
#: Bytes of one such array once loaded: a compressed member of a small file can declare far more (the largest real
#: one, a long training's checkpoint of candidates, is a few MB).
MAX_FILE_ARRAY_BYTES = 64 * 2**20
#: Largest |value| of a parameter vector read from a file (trained weights are O(1); 1e308 overflows).
MAX_PARAMETER_MAGNITUDE = 1.0e6
#: Search loops.
MAX_GENERATIONS = 100_000
MAX_POPULATION = 10_000
MAX_EVALS = 1_000
MAX_SEEDS = 1_000
#: Hidden-layer width of a policy network.
MAX_HIDDEN_WIDTH = 4096
#: YAML config files: bytes, and values once aliases are expanded (a YAML "billion laughs" expands to billions).
MAX_YAML_BYTES = 1_000_000
MAX_YAML_NODES = 100_000
#: Levels of nested mappings and lists a YAML document may have (configs nest four or five).
MAX_YAML_DEPTH = 64


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_number(
    where: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """A finite real number in [low, high] (or the open ends); returns it as float."""
    lo = "(" if low_open else "["
    hi = ")" if high_open else "]"
    low_text = "-inf" if low is None else f"{low:g}"
    high_text = "inf" if high is None else f"{high:g}"
    accepted = f"a finite number in {lo}{low_text}, {high_text}{hi}"
    if not _is_number(value) or not math.isfinite(value):
        raise ValueError(f"{where}: must be {accepted}, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        raise ValueError(f"{where}: must be {accepted}, got {value!r}")
    if high is not None and (value > high or (high_open and value == high)):
        raise ValueError(f"{where}: must be {accepted}, got {value!r}")
    return float(value)


def check_int(where: str, value: Any, low: int, high: int) -> int:
    """An integer (not a bool) in [low, high]."""
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
        raise ValueError(f"{where}: must be an integer in [{low}, {high}], got {value!r}")
    return value


def check_seed(where: str, value: Any) -> int:
    """A seed: an integer in [0, 2**32)."""
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < SEED_LIMIT:
        raise ValueError(f"{where}: must be an integer in [0, 2**32), got {value!r}")
    return value


def check_seeds(where: str, values: Any, minimum: int = 1) -> list[int]:
    """A list of at least `minimum` and at most MAX_SEEDS seeds."""
    if not isinstance(values, (list, tuple)) or not minimum <= len(values) <= MAX_SEEDS:
        raise ValueError(f"{where}: expected a list of {minimum} to {MAX_SEEDS} seeds, got {values!r}")
    seeds = [check_seed(f"{where}[{k}]", v) for k, v in enumerate(values)]
    check_distinct(where, seeds)
    return seeds


def check_distinct(where: str, values: Any) -> None:
    """Refuses a list that names a value twice: each value is one run, terrain or seed, counted once."""
    repeated = sorted({v for v in values if list(values).count(v) > 1}, key=str)
    if repeated:
        raise ValueError(f"{where}: {', '.join(map(repr, repeated))} given more than once; list each once")


def check_vector(where: str, values: Any, size: int, low: float | None = None, high: float | None = None) -> list:
    """A list of `size` finite numbers, each in [low, high]."""
    if not isinstance(values, (list, tuple)) or len(values) != size:
        raise ValueError(f"{where}: expected a list of {size} numbers, got {values!r}")
    return [check_number(f"{where}[{k}]", v, low, high) for k, v in enumerate(values)]
