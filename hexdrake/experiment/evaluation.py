"""The held-out evaluation: the grid run and written into one directory (`python -m hexdrake.evaluate`).

Writes `results.csv` (one row per episode, with the command that reruns it),
`summary.json`, `tables.md` (Tables 3.1-3.6's layout) and the plots of
hexdrake.experiment.report.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from hexdrake.common.files import atomic_write_text
from hexdrake.common.locks import writing_into
from hexdrake.experiment.grid import EvaluationConfig, load_grid_parameters, run_grid
from hexdrake.experiment.report import PLOT_NAMES, write_plots, write_tables
from hexdrake.experiment.results import summarize, summary_json, write_results_csv


def evaluate(config: EvaluationConfig, out: Path, plots: bool = True, progress: bool = True,
             training_logs: Callable[[], dict[str, Path]] | None = None) -> dict:
    """Runs the grid and writes every output into `out` (holding its lock: a second evaluation into the same
    directory is refused); returns the summary."""
    parameters = load_grid_parameters(config)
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
