"""A grid's episodes as `results.csv`: one row per episode (RESULT_COLUMNS), written and read back checked.

A row keeps the episode's sums (d, acc_sum, power_sum, samples; Eq. 2.26-2.29), from which the
report recomputes every number (hexdrake.report.summary), never from a stored mean.
"""

from __future__ import annotations

from pathlib import Path

from hexdrake.common.files import atomic_write_csv, read_number_csv

#: The largest results.csv read (a full campaign's grid is about 0.3 MB).
MAX_RESULTS_BYTES = 100_000_000

RESULT_COLUMNS = (
    "group",
    "policy",
    "terrain",
    "speed",
    "terrain_seed",
    "noise_seed",
    "seconds",
    "physics",
    "search_seed",
    "params",
    "params_sha256",
    "D",
    "S_d",
    "P_d",
    "distance",
    "fell",
    "termination",
    "error",
    "d",
    "acc_sum",
    "power_sum",
    "samples",
    "command",
)


def write_results_csv(rows: list[dict], path: Path) -> None:
    atomic_write_csv(path, RESULT_COLUMNS, rows)


def read_results_csv(path: Path) -> list[dict]:
    """The rows of a results.csv, numbers as numbers; ValueError naming the file, the line and the column of
    anything that is not a grid's results (a missing column, no episodes, a value that is not a number)."""
    return read_number_csv(
        path,
        "results",
        "a results.csv of python -m hexdrake.evaluate",
        RESULT_COLUMNS,
        ("speed", "seconds", "D", "S_d", "P_d", "distance", "d", "acc_sum", "power_sum", "samples"),
        ("terrain_seed", "noise_seed", "fell", "search_seed"),
        MAX_RESULTS_BYTES,
        "no episodes (only a header); run python -m hexdrake.evaluate to fill it",
    )
