"""The held-out evaluation: the grid run and written into one directory (`python -m hexdrake.evaluate`).

Writes `results.csv` (one row per episode, with the command that reruns it); a `Describer`
(hexdrake.report.tables.EvaluationFiles: `summary.json`, `tables.md` and the plots) adds what
the episodes say, written under the same lock. `cells/` keeps each finished cell's rows as it
finishes (hexdrake.experiment.grid), so an evaluation killed at any moment, rerun with the same
command, walks only the cells it had not finished, and gives the same results.csv.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from hexdrake.common.config import ConfigError
from hexdrake.common.locks import writing_into
from hexdrake.experiment.grid import EvaluationConfig, load_grid_parameters, run_grid
from hexdrake.experiment.results import write_results_csv

#: The directory of an evaluation's finished cells, inside its output directory.
CELLS = "cells"


class Describer(Protocol):
    """Writes the files that describe an evaluation's episodes next to its results.csv."""

    @property
    def outputs(self) -> tuple[str, ...]:
        """The names of every file it may write (a reused directory's stale ones are removed by it)."""
        ...

    def write(self, rows: list[dict], config: EvaluationConfig, out: Path) -> None:
        ...


def evaluate(config: EvaluationConfig, out: Path, progress: bool = True, describer: Describer | None = None
             ) -> list[dict]:
    """Runs the grid and writes its episodes (and `describer`'s files) into `out`, holding its lock (a second
    evaluation into the same directory is refused); returns the episode rows.

    `out` is new, empty of these outputs, or an earlier evaluation's (it holds results.csv), whose outputs are
    replaced, or an interrupted one's (it holds cells/), which it finishes. A directory that holds files of these
    names but neither results.csv nor cells/ holds somebody else's: it is refused (ConfigError) before anything
    runs."""
    parameters = load_grid_parameters(config)
    outputs = describer.outputs if describer is not None else ()
    foreign = [name for name in outputs if (out / name).exists()]
    if foreign and not (out / "results.csv").is_file() and not (out / CELLS).is_dir():
        raise ConfigError(f"--out: {out} holds {', '.join(foreign)} but no results.csv: files no evaluation wrote, "
                          "which it would overwrite; give another --out")
    with writing_into(out):
        rows = run_grid(config, parameters, progress, cells=out / CELLS)
        write_results_csv(rows, out / "results.csv")
        if describer is not None:
            describer.write(rows, config, out)
    return rows
