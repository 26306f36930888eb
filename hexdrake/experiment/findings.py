"""The Chapter-3 report: tables, plots and the thesis's findings checked one by one against an evaluation.

(`python -m hexdrake.findings`.)

Every number comes from the episodes in the evaluations' `results.csv`
(hexdrake.experiment.grid). Each finding of the thesis is a directional claim about two
policies (or two speeds) on a terrain; it is tested by pairing the per-seed
values over the held-out terrain seeds both ran on (hexdrake.experiment.statistics.paired:
paired t-test, bootstrap 95 % interval of the mean difference) and judged
"reproduced" (significant, p < 0.05, in the thesis's direction), "reversed"
(significant, the other way) or "not reproduced" (no significant difference).
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexdrake.common.files import atomic_write_text, load_parameters
from hexdrake.experiment.grid import HELDOUT_SEED_BASE, EvaluationConfig
from hexdrake.experiment.report import tables_markdown
from hexdrake.experiment.results import read_results_csv, summarize
from hexdrake.experiment.statistics import METRICS, Paired, paired
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.replay import record_episode

STRUCTURED = ("lsa", "sa", "sa_gp", "sa_th", "sa_lh")


@dataclass(frozen=True)
class Check:
    """One comparison: metric of `a` minus metric of `b` on `terrain` (at speeds `speed_a`, `speed_b`)."""

    finding: str
    claim: str  # the thesis's statement, with its table
    a: str
    b: str
    terrain: str
    metric: str
    speed_a: float = 1.0
    speed_b: float = 1.0

    def label(self) -> str:
        speeds = "" if self.speed_a == self.speed_b == 1.0 else f" ({self.speed_a:g} vs {self.speed_b:g})"
        return f"{self.metric}: {self.a} vs {self.b} on {self.terrain}{speeds}"


def thesis_checks(terrains: list[str], policies: list[str], has_slow: bool) -> list[Check]:
    """The findings of Chapter 3 and 4 as checks ('a better than b' in each), for what was evaluated."""
    checks: list[Check] = []
    have = set(policies)

    def add(finding, claim, a, b, terrain, metric, speed_a=1.0, speed_b=1.0):
        if {a, b} <= have and terrain in terrains:
            checks.append(Check(finding, claim, a, b, terrain, metric, speed_a, speed_b))

    for t in terrains:
        add("LSA vs SA", "LSA reaches further than SA on every terrain (Tables 3.2-3.6)", "lsa", "sa", t, "D")
    for t in terrains:
        for p in STRUCTURED:
            add("structured vs LUA: smoothness", "every structured policy is smoother than LUA on every terrain "
                "(Tables 3.1-3.6)", p, "lua", t, "S_d")
    for t in ("flat", "bumps"):
        for p in STRUCTURED:
            add("LUA's distance on flat and bumps", "LUA reaches the furthest on flat and on bumps "
                "(Tables 3.2, 3.3)", "lua", p, t, "D")
    for p in STRUCTURED:
        add("LUA fails on rocks", "on rocks LUA's distance drops below every structured policy's (Table 3.5)",
            p, "lua", "rocks", "D")
    add("SA+GP vs SA at speed 1.0", "on flat at speed 1.0 SA+GP reaches further than SA (Table 3.2)",
        "sa_gp", "sa", "flat", "D")
    add("SA+GP vs SA at speed 1.0", "... and uses less power per distance (Table 3.2)", "sa_gp", "sa", "flat", "P_d")
    for p in ("lsa", "sa", "sa_gp", "sa_th", "lua"):
        add("SA+LH on stairs", "on stairs SA+LH reaches the furthest of all policies (Table 3.6)",
            "sa_lh", p, "stairs", "D")
    if has_slow and "sa" in have and "flat" in terrains:
        checks.append(Check("speed 1.0 vs 0.3 on flat", "at speed 1.0 the structured policies reach further than "
                            "at 0.3 (Tables 3.1, 3.2)", "sa", "sa", "flat", "D", 1.0, 0.3))
        checks.append(Check("speed 1.0 vs 0.3 on flat", "... use less power per distance", "sa", "sa", "flat",
                            "P_d", 1.0, 0.3))
        checks.append(Check("speed 1.0 vs 0.3 on flat", "... and are less smooth (Section 3.1, Chapter 4)", "sa",
                            "sa", "flat", "S_d", 0.3, 1.0))
    return checks


def judge(check: Check, summary: dict) -> tuple[str, Paired]:
    """The verdict of one check and its paired comparison ('a better than b' is the claim)."""
    cell_a = summary.get((check.a, check.terrain, check.speed_a))
    cell_b = summary.get((check.b, check.terrain, check.speed_b))
    if cell_a is None or cell_b is None:
        return "not evaluated", Paired(math.nan, math.nan, math.nan, math.nan, 0)
    result = paired(cell_a["per_seed"][check.metric], cell_b["per_seed"][check.metric])
    better = result.mean > 0 if METRICS[check.metric] else result.mean < 0
    if not result.significant:
        return "not reproduced", result
    return ("reproduced" if better else "reversed"), result


def findings_markdown(checks: list[Check], summary: dict) -> str:
    lines = ["| finding | comparison | difference (a - b) [bootstrap 95 %] | p (paired t) | seeds | verdict |",
             "| --- | --- | --- | --- | --- | --- |"]
    tally: dict[str, dict[str, int]] = {}
    for check in checks:
        verdict, r = judge(check, summary)
        scale = 1000.0 if check.metric == "D" else 1.0
        diff = "n/a" if not math.isfinite(r.mean) else (
            f"{r.mean * scale:+.4g} [{r.low * scale:+.3g}, {r.high * scale:+.3g}]" if math.isfinite(r.low)
            else f"{r.mean * scale:+.4g}")
        p = f"{r.p_value:.3g}" if math.isfinite(r.p_value) else "n/a"
        lines.append(f"| {check.finding} | {check.label()} | {diff} | {p} | {r.n} | {verdict} |")
        tally.setdefault(check.finding, {}).setdefault(verdict, 0)
        tally[check.finding][verdict] += 1
    head = ["| finding (thesis) | claim | verdicts |", "| --- | --- | --- |"]
    claims = {}
    for check in checks:
        claims.setdefault(check.finding, check.claim)
    for finding, counts in tally.items():
        text = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
        head.append(f"| {finding} | {claims[finding]} | {text} |")
    return "\n".join(head) + "\n\nEvery comparison (D x 1000 for D):\n\n" + "\n".join(lines) + "\n"


def evaluation_config_of(rows: list[dict]) -> EvaluationConfig:
    """The EvaluationConfig a results.csv was made with (its grid rows' policies, terrains, seeds, ...)."""
    grid = [r for r in rows if r["group"] == "grid"]
    seeds = sorted({r["terrain_seed"] for r in grid})
    evals = max(sum(1 for r in grid if (r["policy"], r["terrain"], r["terrain_seed"]) == key)
                for key in {(r["policy"], r["terrain"], r["terrain_seed"]) for r in grid})
    if seeds != list(range(HELDOUT_SEED_BASE, HELDOUT_SEED_BASE + len(seeds))):
        raise ValueError(f"results: terrain seeds {seeds} are not the held-out seeds from {HELDOUT_SEED_BASE}")
    return EvaluationConfig(policies=list(dict.fromkeys(r["policy"] for r in grid)),
                            terrains=list(dict.fromkeys(r["terrain"] for r in grid)), seeds=len(seeds), evals=evals,
                            speed=grid[0]["speed"], seconds=grid[0]["seconds"], physics=grid[0]["physics"],
                            speed_sweep=sorted({r["speed"] for r in rows if r["group"] == "speed_sweep"}))


def evaluate_command(rows: list[dict], out: str) -> str:
    """The `python -m hexdrake.evaluate` command that reruns the evaluation `rows` came from."""
    config = evaluation_config_of(rows)
    params = sorted({str(Path(r["params"]).parent) for r in rows if r["params"]})
    parts = ["python -m hexdrake.evaluate", "--policies", *config.policies, "--terrains", *config.terrains,
             f"--seeds {config.seeds}", f"--evals {config.evals}", f"--speed {config.speed:g}",
             f"--seconds {config.seconds:g}", f"--physics {config.physics}"]
    if len(params) == 1:
        parts.append(f"--params-dir {params[0]}")
    parts += ["--speed-sweep", *(f"{v:g}" for v in config.speed_sweep), "--out", out]
    return " ".join(parts)


def regenerate_markdown(rows: list[dict], slow_rows: list[dict], report: Path, timings_file: Path | None = None,
                        discussion: Path | None = None, figures: Path | None = None,
                        replays: Path | None = None) -> str:
    """The commands that rebuild the report at `report`: the evaluations, then this module with its options."""
    lines = ["## Regenerate", "", "From the shipped policies (the tables must come out identical; "
             "tests/test_results.py checks the committed ones against their episodes):", "", "```",
             evaluate_command(rows, "runs/evaluation/speed1")]
    findings = ["python -m hexdrake.findings --evaluation runs/evaluation/speed1"]
    if slow_rows:
        lines.append(evaluate_command(slow_rows, f"runs/evaluation/speed{slow_rows[0]['speed']:g}"))
        findings.append(f"--slow runs/evaluation/speed{slow_rows[0]['speed']:g}")
    for flag, path in (("--timings", timings_file), ("--figures", figures), ("--replays", replays),
                       ("--discussion", discussion), ("--out", report)):
        if path is not None:
            findings.append(f"{flag} {path.as_posix()}")
    lines += [" ".join(findings), "```", ""]
    return "\n".join(lines)


def tables_from_rows(rows: list[dict]) -> str:
    """tables.md's text, recomputed from the episode rows of one evaluation."""
    return tables_markdown(summarize(rows), evaluation_config_of(rows))


def write_report(out: Path, slow: EvaluationConfig | None, timings: dict[str, float] | None = None) -> Path:
    """results.md from the evaluation directories under `out` (hexdrake.experiment.campaign's layout)."""
    slow_dir = out / "evaluation" / f"speed{slow.speed:g}" if slow is not None else None
    return write_findings(out / "evaluation" / "speed1", slow_dir, out / "results.md", timings,
                          timings_file=out / "timings.csv")


def write_findings(speed1: Path, slow_dir: Path | None, report: Path, timings: dict[str, float] | None = None,
                   discussion: Path | None = None, figures: Path | None = None, replays: Path | None = None,
                   timings_file: Path | None = None) -> Path:
    """The report at `report` from the evaluations in `speed1` (and `slow_dir`); plots copied to `figures`."""
    rows = read_results_csv(speed1 / "results.csv")
    slow_rows = read_results_csv(slow_dir / "results.csv") if slow_dir is not None else []
    summary = summarize(rows + slow_rows)
    policies = list(dict.fromkeys(r["policy"] for r in rows if r["group"] == "grid"))
    terrains = list(dict.fromkeys(r["terrain"] for r in rows if r["group"] == "grid"))
    checks = thesis_checks(terrains, policies, bool(slow_rows))
    figure_dir = figures if figures is not None else speed1
    if figures is not None:
        figures.mkdir(parents=True, exist_ok=True)
        for name in ("bars.png", "speed.png", "training.png"):
            if (speed1 / name).is_file():
                shutil.copyfile(speed1 / name, figures / name)
        # The episodes the report is computed from, next to it (tests/test_results.py recomputes the tables).
        shutil.copyfile(speed1 / "results.csv", figures / "results_speed1.csv")
        if slow_dir is not None:
            shutil.copyfile(slow_dir / "results.csv", figures / f"results_speed{slow_rows[0]['speed']:g}.csv")
    rel = Path(os.path.relpath(figure_dir.resolve(), report.parent.resolve()))
    parts = ["# Chapter 3 reproduced: results", "",
             f"Generated by `python -m hexdrake.findings` from {len(rows) + len(slow_rows)} episodes "
             "(`results.csv` of each evaluation). Regenerate: see the commands at the end.", ""]
    if timings:
        train = sum(v for k, v in timings.items() if k != "evaluation")
        parts += ["## Wall time (this machine, 2 cores)", "",
                  f"Trainings: {train / 60:.1f} min in {sum(1 for k in timings if k != 'evaluation')} parts; "
                  f"evaluation grid: {timings.get('evaluation', float('nan')) / 60:.1f} min.", ""]
    parts += ["## Tables", "", tables_from_rows(rows)]
    if slow_rows:
        parts += [tables_from_rows(slow_rows)]
    parts += ["## Plots", ""]
    for name, caption in (("bars.png", "D, S_d and P_d per policy and terrain"),
                          ("speed.png", "SA's speed characteristic on flat (Fig. 2.7)"),
                          ("training.png", "training curves (Fig. 2.25)")):
        if (figure_dir / name).is_file():
            parts.append(f"![{caption}]({(rel / name).as_posix()})")
            parts.append("")
    parts += ["## The thesis's findings, one by one", "", findings_markdown(checks, summary)]
    if replays is not None:
        parts += [replays_markdown(record_replays(rows, replays), report)]
    if discussion is not None and discussion.is_file():
        parts += [discussion.read_text()]
    parts += [regenerate_markdown(rows, slow_rows, report, timings_file, discussion, figures, replays)]
    atomic_write_text(report, "\n".join(parts).rstrip() + "\n")
    return report


def pick_replays(rows: list[dict]) -> dict[str, dict]:
    """A success and a failure of the structured algorithm: its longest walk on rough ground and its shortest."""
    structured = [r for r in rows if r["group"] == "grid" and r["policy"] in STRUCTURED and not r["error"]]
    rough = [r for r in structured if r["terrain"] != "flat"] or structured
    if not structured:
        return {}
    return {"success": max(rough, key=lambda r: r["distance"]),
            "failure": min(structured, key=lambda r: (r["distance"], -r["fell"]))}


def replay_file_name(label: str, row: dict) -> str:
    """The HTML replay's file name of a results.csv row's episode, labelled `label` ("success", "failure")."""
    return f"{label}_{row['policy']}_{row['terrain']}_seed{row['terrain_seed']}.html"


def walk_of_row(row: dict, seconds: float | None = None) -> WalkConfig:
    """The WalkConfig of a results.csv row's episode (its length `seconds` if given)."""
    walk = WalkConfig(terrain=row["terrain"], seed=row["terrain_seed"], policy=row["policy"],
                      seconds=row["seconds"] if seconds is None else seconds)
    return dataclasses.replace(walk, generator=dataclasses.replace(walk.generator, speed=row["speed"]))


def record_replays(rows: list[dict], directory: Path) -> dict[str, tuple[dict, Path]]:
    """Meshcat HTML replays of `pick_replays`' episodes (the same settings as their results.csv rows)."""
    out = {}
    directory.mkdir(parents=True, exist_ok=True)
    for label, row in pick_replays(rows).items():
        walk = walk_of_row(row)
        theta = load_parameters(row["params"])["theta"] if row["params"] else np.zeros(0)
        path = directory / replay_file_name(label, row)
        out[label] = (row, record_episode(walk, theta, path, noise_seed=row["noise_seed"]))
    return out


def replays_markdown(replays: dict[str, tuple[dict, Path]], report: Path) -> str:
    lines = ["## Replays", "",
             "Generated by `--replays` (5 MB each, not committed); the command after each rebuilds it.", ""]
    for label, (row, path) in replays.items():
        rel = Path(os.path.relpath(path.resolve(), report.parent.resolve())).as_posix()
        lines.append(f"- {label}: [{row['policy']} on {row['terrain']}, seed {row['terrain_seed']}]({rel}) -- "
                     f"{row['distance']:.3f} m in {row['seconds']:g} s, {row['termination']} "
                     f"(`{row['command']} --record {path.as_posix()}`)")
    return "\n".join(lines) + "\n"
