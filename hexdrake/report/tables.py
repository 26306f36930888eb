"""Tables and plots of an evaluation (hexdrake.experiment.grid) in the layout of the thesis's Chapter 3.

summary.json   per cell, the Summary of every metric over its replicates (hexdrake.report.summary).

tables.md      one table per terrain (and speed) as Tables 3.1-3.6: a row per policy,
               D (x 1000, m per step), S_d, P_d, distance, falls as mean +- std
               [95 % interval] over the replicates (training runs; SA: terrain seeds) and
               the thesis's D beside; the best of each column
               in bold, the worst in italics (the thesis's blue and red).
bars.png       D, S_d and P_d per policy on each terrain, with the 95 % intervals over
               the training runs (SA: over the terrain seeds).
speed.png      SA on flat against the generator's speed (Fig. 2.7).
training.png   the training curves (best reward so far per generation, one line per
               training run) of every policy whose log.csv sits next to its parameters
               (Fig. 2.25).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hexdrake.common.files import atomic_write_bytes, atomic_write_text
from hexdrake.experiment.grid import EvaluationConfig
from hexdrake.learning.shipping import parse_policy_file_name, training_logs_in
from hexdrake.report.statistics import METRICS, Summary
from hexdrake.report.summary import summarize, summary_json
from hexdrake.report.thesis import thesis_value

#: The thesis's terrain letters (Table 2.12) and its table numbers (speed 1.0; flat at 0.3 is Table 3.1).
THESIS_TERRAIN = {"flat": "a", "bumps": "b", "big_bumps": "c", "rocks": "d", "stairs": "e"}
THESIS_TABLE = {"flat": "3.2", "bumps": "3.3", "big_bumps": "3.4", "rocks": "3.5", "stairs": "3.6"}
COLUMNS = (
    ("D", "D x 1000", 1000.0),
    ("S_d", "S_d", 1.0),
    ("P_d", "P_d", 1.0),
    ("distance", "distance m", 1.0),
    ("falls", "falls", 1.0),
)


def table_title(terrain: str, speed: float) -> str:
    number = "3.1" if terrain == "flat" and speed != 1.0 else THESIS_TABLE[terrain]
    return f"Table {number}: terrain ({THESIS_TERRAIN[terrain]}) {terrain}, speed {speed:g}"


def _cell(s: Summary, scale: float) -> str:
    if s.n == 0:
        return "n/a"
    if s.n == 1 or not math.isfinite(s.std):
        return f"{s.mean * scale:.4g}"
    return f"{s.mean * scale:.4g} ± {s.std * scale:.2g} [{s.low * scale:.4g}, {s.high * scale:.4g}]"


def _replicates(cell: dict) -> str:
    n = cell["summary"]["D"].n
    return {"training runs": f"{n} runs", "terrain seeds": f"{n} terrains", "one terrain": "1 terrain"}[cell["unit"]]


def terrain_table(summary: dict, policies: list[str], terrain: str, speed: float) -> str:
    rows = [(p, summary[p, terrain, speed]) for p in policies if (p, terrain, speed) in summary]
    lines = [
        f"### {table_title(terrain, speed)}",
        "",
        "| policy | replicates | " + " | ".join(label for _, label, _ in COLUMNS) + " | thesis D |",
        "| --- | --- |" + " --- |" * len(COLUMNS) + " --- |",
    ]
    marks: dict[tuple[str, str], str] = {}
    for metric, _, _ in COLUMNS:
        means = {p: cell["summary"][metric].mean for p, cell in rows if math.isfinite(cell["summary"][metric].mean)}
        if len(means) >= 2 and len(set(means.values())) > 1:
            larger_better = METRICS[metric]
            best = (max if larger_better else min)(means, key=lambda p: means[p])
            worst = (min if larger_better else max)(means, key=lambda p: means[p])
            marks[best, metric], marks[worst, metric] = "**", "*"
    for policy, cell in rows:
        cells = []
        for metric, _, scale in COLUMNS:
            text = _cell(cell["summary"][metric], scale)
            mark = marks.get((policy, metric), "")
            cells.append(f"{mark}{text}{mark}")
        failed = f" ({cell['failed']} failed)" if cell["failed"] else ""
        thesis = thesis_value(policy, terrain, "D", speed)
        thesis_text = f"{thesis:.2f}" if math.isfinite(thesis) else "n/a"
        lines.append(f"| {policy}{failed} | {_replicates(cell)} | " + " | ".join(cells) + f" | {thesis_text} |")
    return "\n".join(lines) + "\n"


def tables_markdown(summary: dict, config: EvaluationConfig) -> str:
    seeds = config.terrain_seeds()
    runs = ", ".join(str(s) for s in config.search_seeds)
    head = [
        f"Held-out terrain seeds {seeds[0]}-{seeds[-1]} ({config.seeds}) x {config.evals} observation-noise "
        f"seeds, {config.seconds:g} s forward episodes, physics {config.physics}; trained policies at search "
        f"seeds {runs}. Mean ± std [95 % interval] over the replicates: a trained policy's training runs (each "
        "run's mean over the held-out terrains), SA's held-out terrains (on flat ground one terrain, whatever "
        "the seed: no interval); best of each column in **bold**, worst in *italics*. "
        "D is distance per evaluator step (x 1000: mm per step), S_d smoothness per distance (closer to 0 is "
        "smoother), P_d power per distance (N s), falls the fraction of episodes that tipped over; thesis D the "
        "thesis's own number (its units: compare ratios, not values).",
        "",
    ]
    return "\n".join(head) + "\n".join(
        terrain_table(summary, config.policies, t, config.speed) + "\n" for t in config.terrains
    )


def write_tables(summary: dict, config: EvaluationConfig, path: Path) -> None:
    atomic_write_text(path, tables_markdown(summary, config))


# ---------------------------------------------------------------- plots
#: Every plot `write_plots` may write (which of them depends on the grid).
PLOT_NAMES: tuple[str, ...] = ("bars.png", "speed.png", "training.png")


def _figure_bytes(fig: Figure) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    return buffer.getvalue()


def write_plots(
    rows: list[dict], summary: dict, config: EvaluationConfig, out: Path, training_logs: dict[str, Path] | None = None
) -> list[Path]:
    written = []
    metrics = (("D", 1000.0, "D x 1000"), ("S_d", 1.0, "S_d"), ("P_d", 1.0, "P_d"))
    fig = Figure(figsize=(3.2 * len(config.terrains), 7.5))
    axes = fig.subplots(len(metrics), len(config.terrains), squeeze=False)
    for j, terrain in enumerate(config.terrains):
        for i, (metric, scale, label) in enumerate(metrics):
            ax = axes[i][j]
            names, means, errs = [], [], []
            for policy in config.policies:
                cell = summary.get((policy, terrain, config.speed))
                if cell is None:
                    continue
                s = cell["summary"][metric]
                names.append(policy)
                means.append(s.mean * scale)
                errs.append(
                    [
                        (s.mean - s.low) * scale if math.isfinite(s.low) else 0.0,
                        (s.high - s.mean) * scale if math.isfinite(s.high) else 0.0,
                    ]
                )
            ax.bar(range(len(names)), means, yerr=np.array(errs).T if errs else None, capsize=3, color="tab:blue")
            ax.set_xticks(range(len(names)), names, rotation=45, fontsize=8)
            if i == 0:
                ax.set_title(f"({THESIS_TERRAIN[terrain]}) {terrain}", fontsize=10)
            if j == 0:
                ax.set_ylabel(label)
    fig.suptitle(
        f"policies on held-out terrains, speed {config.speed:g} (95 % intervals over training runs; SA: "
        "over terrain seeds)"
    )
    written.append(atomic_write_bytes(out / "bars.png", _figure_bytes(fig)))

    sweep = [r for r in rows if r["group"] == "speed_sweep"]
    if sweep:
        by_speed = summarize(sweep, group="speed_sweep")
        speeds = sorted(v for (_, _, v) in by_speed)
        fig = Figure(figsize=(11, 3.2))
        axes = fig.subplots(1, 3)
        for ax, (metric, scale, label) in zip(axes, metrics):
            s = [by_speed["sa", "flat", v]["summary"][metric] for v in speeds]
            ax.errorbar(
                speeds,
                [x.mean * scale for x in s],
                yerr=[
                    [(x.mean - x.low) * scale if math.isfinite(x.low) else 0 for x in s],
                    [(x.high - x.mean) * scale if math.isfinite(x.high) else 0 for x in s],
                ],
                marker="o",
                capsize=3,
            )
            ax.set_xlabel("generator speed")
            ax.set_ylabel(label)
        fig.suptitle("speed characteristic of SA on flat ground (Fig. 2.7)")
        written.append(atomic_write_bytes(out / "speed.png", _figure_bytes(fig)))

    if training_logs:
        parsed = {name: parse_policy_file_name(name) for name in sorted(training_logs)}
        parsed = {name: key for name, key in parsed.items() if key is not None}
        panels = sorted({(t, v) for _, t, v, _ in parsed.values()}, key=lambda tv: (tv[0] != "flat", tv))
        fig = Figure(figsize=(3.6 * max(len(panels), 1), 3.4))
        axes = fig.subplots(1, max(len(panels), 1), squeeze=False)
        colors = {p: f"C{k}" for k, p in enumerate(("sa_gp", "sa_th", "sa_lh", "lsa", "lua"))}
        for j, (terrain, speed) in enumerate(panels):
            ax = axes[0][j]
            labelled: set[str] = set()
            for name, (policy, t, v, _) in parsed.items():
                if (t, v) != (terrain, speed):
                    continue
                log = read_training_log(training_logs[name])
                ax.plot(
                    log["generation"],
                    log["best_so_far"],
                    color=colors.get(policy, "k"),
                    label=None if policy in labelled else policy,
                )
                labelled.add(policy)
            ax.set_title(terrain if speed == 1.0 else f"{terrain}, speed {speed:g}", fontsize=10)
            ax.set_xlabel("generation")
            if j == 0:
                ax.set_ylabel("best training reward so far")
            ax.legend(fontsize=7)
        fig.suptitle("training curves, one line per training run (Fig. 2.25)")
        written.append(atomic_write_bytes(out / "training.png", _figure_bytes(fig)))
    return written


def read_training_log(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in ("generation", "best_so_far", "mean_reward")}


class EvaluationFiles:
    """What an evaluation directory holds beside results.csv (hexdrake.experiment.evaluation.Describer):
    summary.json, tables.md and, with `plots`, the plots (the training curves from the logs next to the
    evaluated parameter files); a reused directory keeps no plot of an earlier grid."""

    outputs: tuple[str, ...] = ("summary.json", "tables.md", *PLOT_NAMES)

    def __init__(self, plots: bool = True):
        self.plots = plots

    def write(self, rows: list[dict], config: EvaluationConfig, out: Path) -> None:
        summary = summarize(rows)
        atomic_write_text(out / "summary.json", summary_json(summary))
        write_tables(summary, config, out / "tables.md")
        logs = training_logs_in(Path(config.params_dir))
        written = write_plots(rows, summary, config, out, logs) if self.plots else []
        for name in PLOT_NAMES:
            if out / name not in written:
                (out / name).unlink(missing_ok=True)
