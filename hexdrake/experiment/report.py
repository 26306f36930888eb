"""Tables and plots of an evaluation (hexdrake.experiment.grid) in the layout of the thesis's Chapter 3.

  tables.md      one table per terrain (and speed) as Tables 3.1-3.6: a row per policy,
                 D (x 1000, m per step), S_d, P_d, distance, falls as mean +- std
                 [95 % interval] over the held-out terrain seeds; the best of each column
                 in bold, the worst in italics (the thesis's blue and red).
  bars.png       D, S_d and P_d per policy on each terrain, with the 95 % intervals.
  speed.png      SA on flat against the generator's speed (Fig. 2.7).
  training.png   the training curves (best reward so far and generation mean, per
                 generation) of every policy whose log.csv sits next to its parameters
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
from hexdrake.experiment.results import summarize
from hexdrake.experiment.statistics import METRICS, Summary

#: The thesis's terrain letters (Table 2.12) and its table numbers (speed 1.0; flat at 0.3 is Table 3.1).
THESIS_TERRAIN = {"flat": "a", "bumps": "b", "big_bumps": "c", "rocks": "d", "stairs": "e"}
THESIS_TABLE = {"flat": "3.2", "bumps": "3.3", "big_bumps": "3.4", "rocks": "3.5", "stairs": "3.6"}
COLUMNS = (("D", "D x 1000", 1000.0), ("S_d", "S_d", 1.0), ("P_d", "P_d", 1.0), ("distance", "distance m", 1.0),
           ("falls", "falls", 1.0))


def table_title(terrain: str, speed: float) -> str:
    number = "3.1" if terrain == "flat" and speed != 1.0 else THESIS_TABLE[terrain]
    return f"Table {number}: terrain ({THESIS_TERRAIN[terrain]}) {terrain}, speed {speed:g}"


def _cell(s: Summary, scale: float) -> str:
    if s.n == 0:
        return "n/a"
    if s.n == 1 or not math.isfinite(s.std):
        return f"{s.mean * scale:.4g}"
    return f"{s.mean * scale:.4g} ± {s.std * scale:.2g} [{s.low * scale:.4g}, {s.high * scale:.4g}]"


def terrain_table(summary: dict, policies: list[str], terrain: str, speed: float) -> str:
    rows = [(p, summary[p, terrain, speed]) for p in policies if (p, terrain, speed) in summary]
    lines = [f"### {table_title(terrain, speed)}", "",
             "| policy | " + " | ".join(label for _, label, _ in COLUMNS) + " |",
             "| --- |" + " --- |" * len(COLUMNS)]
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
        lines.append(f"| {policy}{failed} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def tables_markdown(summary: dict, config: EvaluationConfig) -> str:
    seeds = config.terrain_seeds()
    head = [f"Held-out terrain seeds {seeds[0]}-{seeds[-1]} ({config.seeds}) x {config.evals} observation-noise "
            f"seeds, {config.seconds:g} s forward episodes, physics {config.physics}. Mean ± std "
            "[95 % interval] over the terrain seeds; best of each column in **bold**, worst in *italics*. "
            "D is distance per evaluator step (x 1000: mm per step), S_d smoothness per distance (closer to 0 is "
            "smoother), P_d power per distance (N s), falls the fraction of episodes that tipped over.", ""]
    return "\n".join(head) + "\n".join(terrain_table(summary, config.policies, t, config.speed) + "\n"
                                       for t in config.terrains)


def write_tables(summary: dict, config: EvaluationConfig, path: Path) -> None:
    atomic_write_text(path, tables_markdown(summary, config))


# ---------------------------------------------------------------- plots
#: Every plot `write_plots` may write (which of them depends on the grid).
PLOT_NAMES: tuple[str, ...] = ("bars.png", "speed.png", "training.png")


def _figure_bytes(fig: Figure) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    return buffer.getvalue()


def write_plots(rows: list[dict], summary: dict, config: EvaluationConfig, out: Path,
                training_logs: dict[str, Path] | None = None) -> list[Path]:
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
                errs.append([(s.mean - s.low) * scale if math.isfinite(s.low) else 0.0,
                             (s.high - s.mean) * scale if math.isfinite(s.high) else 0.0])
            ax.bar(range(len(names)), means, yerr=np.array(errs).T if errs else None, capsize=3,
                   color="tab:blue")
            ax.set_xticks(range(len(names)), names, rotation=45, fontsize=8)
            if i == 0:
                ax.set_title(f"({THESIS_TERRAIN[terrain]}) {terrain}", fontsize=10)
            if j == 0:
                ax.set_ylabel(label)
    fig.suptitle(f"policies on held-out terrains, speed {config.speed:g} (95 % intervals over terrain seeds)")
    written.append(atomic_write_bytes(out / "bars.png", _figure_bytes(fig)))

    sweep = [r for r in rows if r["group"] == "speed_sweep"]
    if sweep:
        by_speed = summarize(sweep, group="speed_sweep")
        speeds = sorted(v for (_, _, v) in by_speed)
        fig = Figure(figsize=(11, 3.2))
        axes = fig.subplots(1, 3)
        for ax, (metric, scale, label) in zip(axes, metrics):
            s = [by_speed["sa", "flat", v]["summary"][metric] for v in speeds]
            ax.errorbar(speeds, [x.mean * scale for x in s],
                        yerr=[[(x.mean - x.low) * scale if math.isfinite(x.low) else 0 for x in s],
                              [(x.high - x.mean) * scale if math.isfinite(x.high) else 0 for x in s]],
                        marker="o", capsize=3)
            ax.set_xlabel("generator speed")
            ax.set_ylabel(label)
        fig.suptitle("speed characteristic of SA on flat ground (Fig. 2.7)")
        written.append(atomic_write_bytes(out / "speed.png", _figure_bytes(fig)))

    if training_logs:
        names = sorted(training_logs)
        terrains = sorted({n.split("_", 1)[1] if not n.startswith(("sa_", "lsa", "lua")) else _terrain_of(n)
                           for n in names})
        fig = Figure(figsize=(3.6 * len(terrains), 3.4))
        axes = fig.subplots(1, len(terrains), squeeze=False)
        for j, terrain in enumerate(terrains):
            ax = axes[0][j]
            for name in names:
                if _terrain_of(name) != terrain:
                    continue
                log = read_training_log(training_logs[name])
                line, = ax.plot(log["generation"], log["best_so_far"], label=_policy_of(name))
                ax.plot(log["generation"], log["mean_reward"], color=line.get_color(), alpha=0.4, linestyle="--")
            ax.set_title(terrain, fontsize=10)
            ax.set_xlabel("generation")
            if j == 0:
                ax.set_ylabel("reward (solid: best so far, dashed: mean)")
            ax.legend(fontsize=7)
        fig.suptitle("training curves (Fig. 2.25)")
        written.append(atomic_write_bytes(out / "training.png", _figure_bytes(fig)))
    return written


def _policy_of(name: str) -> str:
    for policy in ("sa_gp", "sa_th", "sa_lh", "lsa", "lua"):
        if name.startswith(policy + "_"):
            return policy
    return name.split("_")[0]


def _terrain_of(name: str) -> str:
    rest = name[len(_policy_of(name)) + 1:]
    return rest.replace("_speed", " speed ")


def read_training_log(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in ("generation", "best_so_far", "mean_reward")}


def training_logs_in(directory: Path) -> dict[str, Path]:
    """`<name>.log.csv` files next to parameter files `<name>.npz`."""
    if not directory.is_dir():
        return {}
    return {p.name[: -len(".log.csv")]: p for p in sorted(directory.glob("*.log.csv"))
            if (directory / (p.name[: -len(".log.csv")] + ".npz")).is_file()}
