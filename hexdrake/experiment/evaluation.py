"""The held-out evaluation: the grid run and written into one directory (`python -m hexdrake.evaluate`).

Writes `results.csv` (one row per episode, with the command that reruns it),
`summary.json`, `tables.md` (Tables 3.1-3.6's layout) and the plots of
hexdrake.experiment.report.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from hexdrake.common.config import ConfigError
from hexdrake.common.files import atomic_write_text
from hexdrake.common.locks import writing_into
from hexdrake.experiment.grid import EvaluationConfig, load_grid_parameters, run_grid
from hexdrake.experiment.report import PLOT_NAMES, write_plots, write_tables
from hexdrake.experiment.results import summarize, summary_json, write_results_csv


def evaluate(config: EvaluationConfig, out: Path, plots: bool = True, progress: bool = True,
             training_logs: Callable[[], dict[str, Path]] | None = None) -> dict:
    """Runs the grid and writes every output into `out` (holding its lock: a second evaluation into the same
    directory is refused); returns the summary.

    `out` is new, empty of these outputs, or an earlier evaluation's (it holds results.csv), whose outputs are
    replaced and whose plots this grid does not draw are removed. A directory that holds files of these names
    but no results.csv holds somebody else's: it is refused (ConfigError) before anything runs."""
    parameters = load_grid_parameters(config)
    outputs = ("summary.json", "tables.md", *PLOT_NAMES)
    foreign = [name for name in outputs if (out / name).exists()]
    if foreign and not (out / "results.csv").is_file():
        raise ConfigError(f"--out: {out} holds {', '.join(foreign)} but no results.csv: files no evaluation wrote, "
                          "which it would overwrite; give another --out")
    with writing_into(out):
        rows = run_grid(config, parameters, progress)
        write_results_csv(rows, out / "results.csv")
        summary = summarize(rows)
        atomic_write_text(out / "summary.json", summary_json(summary))
        write_tables(summary, config, out / "tables.md")
        written = write_plots(rows, summary, config, out, training_logs() if training_logs else None) if plots else []
        # A reused directory keeps no plot of an earlier grid next to these results.
        for name in PLOT_NAMES:
            if out / name not in written:
                (out / name).unlink(missing_ok=True)
    return summary
