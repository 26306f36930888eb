"""A campaign's wall times: `timings.csv`, one row per part (a training's name, or "evaluation")."""

from __future__ import annotations

import math
from pathlib import Path

from hexdrake.common.files import atomic_write_text

HEADER = "part,wall_seconds"


def read_timings(path: Path) -> dict[str, float]:
    """{part: wall seconds} of a timings.csv ({} where there is none); ValueError naming the file and the line."""
    if not path.is_file():
        return {}
    lines = path.read_text().strip().splitlines()
    if not lines or lines[0].strip() != HEADER:
        raise ValueError(f"{path}: not a timings file (its first line must be {HEADER!r})")
    out: dict[str, float] = {}
    for number, line in enumerate(lines[1:], 2):
        name, sep, value = line.rpartition(",")
        try:
            seconds = float(value)
        except ValueError:
            seconds = math.nan
        if not sep or not name or not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"{path}, line {number}: expected 'part,seconds' with seconds >= 0, got {line!r}")
        out[name] = seconds
    return out


def write_timings(path: Path, timings: dict[str, float]) -> None:
    atomic_write_text(path, HEADER + "\n" + "".join(f"{k},{v:.1f}\n" for k, v in timings.items()))
