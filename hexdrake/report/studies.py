"""The report's studies and discussion, computed from the files the campaign writes (no number typed by hand).

retention   each policy's D on a terrain over its D on flat, SA's against the thesis's
            (Tables 3.2-3.6) with the calibration band RETENTION_BAND;
selection   the winner's curse: the best training reward, the held-out D of that
            candidate, the re-scored reward of the shipped candidate and its held-out D
            (hexdrake.learning.config.SelectionConfig), per cell over the training runs;
learning    the training claims of the conclusions from the runs' log.csv: how much of its
            final reward a run has after its first generation (both hold by construction);
attribution what produces the distance (hexdrake.experiment.attribution);
discussion  the paragraphs that read the above, their numbers filled in from them.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from hexdrake.common.files import load_parameters, read_bounded
from hexdrake.common.seeds import CALIBRATION_BASE, CALIBRATION_COUNT
from hexdrake.learning.provenance import read_provenance
from hexdrake.learning.shipping import parse_policy_file_name, policy_file_name
from hexdrake.report.inference import ratio_of_means, ratio_of_runs
from hexdrake.report.primary import FIRST_ITERATIONS, TRAINS_FASTER, claim_number
from hexdrake.report.thesis import thesis_retention
from hexdrake.report.verdicts import ClaimVerdict, tally

#: SA's retention must lie within this many percentage points of the thesis's (the terrain calibration's target).
RETENTION_BAND = 10.0
MAX_CSV_BYTES = 10_000_000
ROUGH = ("bumps", "big_bumps", "rocks", "stairs")


def _mean_D(summary: dict, policy: str, terrain: str, speed: float = 1.0) -> float:
    cell = summary.get((policy, terrain, speed))
    return cell["summary"]["D"].mean if cell is not None else math.nan


def retention(summary: dict, policy: str, terrain: str) -> float:
    """`policy`'s mean D on `terrain` over its mean D on flat (both at speed 1.0)."""
    return _mean_D(summary, policy, terrain) / _mean_D(summary, policy, "flat")


def retention_interval(summary: dict, policy: str, terrain: str) -> tuple[float, float]:
    """The 95 % interval of `policy`'s retention on `terrain`: SA's over its terrain seeds (delta method), a
    trained policy's over its runs (log scale); NaN where there is none."""
    cell, flat = summary.get((policy, terrain, 1.0)), summary.get((policy, "flat", 1.0))
    if cell is None or flat is None:
        return math.nan, math.nan
    a, b = cell["replicates"]["D"], flat["replicates"]["D"]
    ratio = ratio_of_runs(a, b) if cell["unit"] == "training runs" else ratio_of_means(a, b)
    return ratio.interval()


def retention_markdown(summary: dict, policies: list[str], terrains: list[str]) -> str:
    """Each policy's retention with its interval, beside the thesis's for the same policy."""
    rough = [t for t in ROUGH if t in terrains]
    if "flat" not in terrains or not rough:
        return ""
    lines = ["| policy | " + " | ".join(rough) + " |", "| --- |" + " --- |" * len(rough)]
    for policy in policies:
        cells = []
        for t in rough:
            value, (low, high) = retention(summary, policy, t), retention_interval(summary, policy, t)
            text = f"{100 * value:.0f} %" if math.isfinite(value) else "n/a"
            text += f" [{100 * low:.0f}, {100 * high:.0f}]" if math.isfinite(low) else ""
            thesis = thesis_retention(t, policy)
            cells.append(text + (f" (thesis {100 * thesis:.0f} %)" if math.isfinite(thesis) else ""))
        lines.append(f"| {policy} | " + " | ".join(cells) + " |")
    inside = [t for t in rough if sa_retention_within_band(summary, t)]
    lines += [
        "",
        f"SA's retention is within {RETENTION_BAND:g} points of the thesis's on {len(inside)} of "
        f"{len(rough)} rough presets" + (f" ({', '.join(inside)})" if inside else "") + ". The presets were "
        f"calibrated on terrain seeds {CALIBRATION_BASE}-{CALIBRATION_BASE + CALIBRATION_COUNT - 1}, which no "
        "training or evaluation uses; these are the held-out "
        "seeds of the evaluation.",
    ]
    return "\n".join(lines) + "\n"


def sa_retention_within_band(summary: dict, terrain: str) -> bool:
    ours = 100 * retention(summary, "sa", terrain)
    return math.isfinite(ours) and abs(ours - 100 * thesis_retention(terrain)) <= RETENTION_BAND


# ----------------------------------------------------------------------------------- selection
def _read_csv(path: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO(read_bounded(path, "csv", MAX_CSV_BYTES).decode("utf-8", "replace"))))


def selection_rows(policies_dir: Path, summary: dict, training_best: dict | None) -> list[dict]:
    """Per shipped training run: best training reward, shipped (re-scored) reward, their held-out D."""
    out = []
    for path in sorted(policies_dir.glob("*.selection.csv")):
        key = parse_policy_file_name(path.name[: -len(".selection.csv")])
        if key is None:
            continue
        policy, terrain, speed, seed = key
        cell = summary.get((policy, terrain, speed))
        if cell is None or seed not in cell["runs"]:
            continue  # a run the evaluation did not include
        log = _read_csv(path.with_name(path.name.replace(".selection.csv", ".log.csv")))
        shipped = load_parameters(path.with_name(path.name.replace(".selection.csv", ".npz")), policy=policy)
        before = training_best.get((policy, terrain, speed)) if training_best else None
        out.append(
            {
                "policy": policy,
                "terrain": terrain,
                "speed": speed,
                "search_seed": seed,
                "training_reward": max(float(r["best_so_far"]) for r in log),
                "shipped_reward": float(shipped["reward"]),
                "heldout_shipped": cell["runs"][seed]["D"],
                "heldout_training_best": before["runs"].get(seed, {}).get("D", math.nan) if before else math.nan,
            }
        )
    return out


def _mean_of(rows: list[dict], key: str, scale: float = 1.0) -> float:
    """scale x the mean of `key` over the rows where it is finite (NaN if none is)."""
    values = [r[key] for r in rows if math.isfinite(r[key])]
    return scale * float(np.mean(values)) if values else math.nan


def _by_cell(rows: list[dict]) -> dict[tuple, list[dict]]:
    """Rows grouped by (policy, terrain, speed)."""
    cells: dict[tuple, list[dict]] = {}
    for r in rows:
        cells.setdefault((r["policy"], r["terrain"], r["speed"]), []).append(r)
    return cells


def selection_markdown(rows: list[dict]) -> str:
    """The winner's curse per cell (D x 1000, means over training runs); LUA's reward is shaped, not D."""
    if not rows:
        return ""
    cells = _by_cell(rows)
    lines = [
        "| cell | runs | best training reward | its held-out D | shipped reward (re-scored) | its held-out D |"
        " curse: training - held-out | curse: re-score - held-out |",
        "| --- |" + " --- |" * 7,
    ]
    gaps_before, gaps_after = [], []
    for (policy, terrain, speed), rs in sorted(cells.items()):

        def m(key: str, rs: list[dict] = rs) -> float:
            return _mean_of(rs, key, 1000.0)

        before, after = m("training_reward") - m("heldout_training_best"), m("shipped_reward") - m("heldout_shipped")
        if policy != "lua":
            gaps_before.append(before)
            gaps_after.append(after)
        name = f"{policy} {terrain}" + ("" if speed == 1.0 else f" {speed:g}")
        lines.append(
            f"| {name} | {len(rs)} | {m('training_reward'):.3g} | {_num(m('heldout_training_best'))} | "
            f"{m('shipped_reward'):.3g} | {_num(m('heldout_shipped'))} | {_num(before)} | {_num(after)} |"
        )
    gb, ga = _nanmean(gaps_before), _nanmean(gaps_after)
    lines += [
        "",
        f"Over the structured cells the best training reward overstates the held-out D by {_num(gb)} "
        f"(x 1000) on average; the re-scored reward of the shipped candidate by {_num(ga)}.",
    ]
    return "\n".join(lines) + "\n"


def _nanmean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def _num(value: float, spec: str = ".3g") -> str:
    return format(value, spec) if math.isfinite(value) else "n/a"


# ----------------------------------------------------------------------------------- learning
def first_generation_fraction(log_path: Path) -> float:
    """A run's best reward after its first generation over its best after the last."""
    rows = _read_csv(log_path)
    first, last = float(rows[0]["best_so_far"]), float(rows[-1]["best_so_far"])
    return first / last if last > 0 else math.nan


def learning_markdown(policies_dir: Path, summary: dict) -> str:
    """The first-generation fractions of the runs the evaluation (`summary`) includes, at speed 1.0."""
    fractions: dict[tuple[str, str], list[float]] = {}
    for path in sorted(policies_dir.glob("*.log.csv")):
        key = parse_policy_file_name(path.name[: -len(".log.csv")])
        if key is None or key[2] != 1.0 or key[3] not in summary.get(key[:3], {}).get("runs", {}):
            continue
        fractions.setdefault((key[0], key[1]), []).append(first_generation_fraction(path))
    if not fractions:
        return ""
    terrains = list(dict.fromkeys(t for _, t in fractions))
    policies = list(dict.fromkeys(p for p, _ in fractions))
    lines = [
        "Best training reward after the first generation, as a fraction of the run's final best (mean over "
        "runs). The structured policies start from a walking gait -- the movement generator walks whatever "
        'its networks output -- so "LSA learns basic locomotion in the first few iterations" holds by '
        f"construction ({claim_number(FIRST_ITERATIONS)}): these fractions describe the method, they are not "
        "evidence for it. LUA's fractions are of its shaped reward, not of D, so they say nothing of "
        f'"structured trains faster" ({claim_number(TRAINS_FASTER)}), which reads LUA\'s training D from its '
        "runs' training episodes instead (below).",
        "",
        "| policy | " + " | ".join(terrains) + " |",
        "| --- |" + " --- |" * len(terrains),
    ]
    for p in policies:
        cells = [
            f"{100 * float(np.nanmean(fractions[p, t])):.0f} %" if (p, t) in fractions else "n/a" for t in terrains
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------- attribution
def attribution_markdown(rows: list[dict]) -> str:
    """Per cell, means over the re-simulated episodes (m; stances and slip from the contact statistics)."""
    if not rows:
        return ""
    cells = _by_cell(rows)
    lines = [
        "| cell | episodes | torso travel m | plan's own advance m | registration's pull m | lag m | plan cap m |"
        " stances | slip per stance mm | fell |",
        "| --- |" + " --- |" * 9,
    ]
    for (policy, terrain, speed), rs in sorted(cells.items(), key=lambda kv: (kv[0][1], kv[0][2], kv[0][0])):

        def m(key: str, scale: float = 1.0, rs: list[dict] = rs) -> str:
            value = _mean_of(rs, key, scale)
            return f"{value:.3f}" if math.isfinite(value) else "-"

        name = f"{policy} {terrain}" + ("" if speed == 1.0 else f" {speed:g}")
        lines.append(
            f"| {name} | {len(rs)} | {m('torso_travel')} | {m('plan_advance')} | {m('registration_pull')} |"
            f" {m('lag')} | {m('plan_cap')} | {m('stances')} | {m('slip_per_stance', 1000)} | "
            f"{m('fell')} |"
        )
    return "\n".join(lines) + "\n"


def attribution_share(rows: list[dict], policy: str, terrain: str) -> tuple[float, float]:
    """(mean plan advance, mean registration pull + lag) of `policy` on `terrain` (m)."""
    rs = [r for r in rows if r["policy"] == policy and r["terrain"] == terrain and r["speed"] == 1.0]
    if not rs:
        return math.nan, math.nan
    return (
        float(np.mean([r["plan_advance"] for r in rs])),
        float(np.mean([r["registration_pull"] + r["lag"] for r in rs])),
    )


# ----------------------------------------------------------------------------------- provenance
def provenance_markdown(policies_dir: Path, summary: dict) -> str:
    """The evaluated runs grouped by the arithmetic of the code that trained them (hexdrake.learning.provenance:
    how it summed the networks, which BLAS kernel CMA-ES ran on); every run is evaluated by this code."""
    records = read_provenance(policies_dir / "provenance.csv")
    groups: dict[tuple[str, str], list[tuple[str, str]]] = {}
    seen = set()
    for (policy, terrain, speed), cell in sorted(summary.items()):
        for run in sorted(cell.get("runs", {})):
            name = policy_file_name(policy, terrain, speed, run)[: -len(".npz")]
            if run < 0 or name in seen:
                continue  # SA: nothing trained; LUA's one file serves both speeds
            seen.add(name)
            row = records.get(name)
            key = (row["networks"], row["cma_es_blas"]) if row else ("not recorded", "not recorded")
            groups.setdefault(key, []).append((name, row["code"] if row else "not recorded"))
    if not groups:
        return ""
    lines = ["| networks summed by | CMA-ES's BLAS | runs | code | cells (runs) |", "| --- | --- | --- | --- | --- |"]
    for (networks, blas), runs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        cells: dict[str, int] = {}
        for name, _ in runs:
            stem = name.rpartition("_s")[0]
            cells[stem] = cells.get(stem, 0) + 1
        codes = sorted({code for _, code in runs})
        code = ", ".join(codes) if len(codes) <= 3 else f"{len(codes)} commits (provenance.csv names each run's)"
        listed = ", ".join(f"{stem} {n}" for stem, n in cells.items())
        lines.append(f"| {networks} | {blas} | {len(runs)} | {code} | {listed} |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------- sensitivity
def sensitivity_markdown(default: list[ClaimVerdict], sensitivity: list[ClaimVerdict], feedback: str) -> str:
    """The comparisons of the learned structured policies against SA judged under registration (`default`) and
    again with every run trained and evaluated (SA too) under `feedback` (`sensitivity`), each a Holm family."""
    if not sensitivity:
        return ""
    lines = [f"| comparison | registration: a/b, verdict | {feedback}: a/b, verdict |", "| --- | --- | --- |"]
    for d, v in zip(default, sensitivity):
        label = v.comparisons[0].check.label() if v.comparisons else v.name
        left = f"{_num(d.comparisons[0].ratio.ratio)}, {d.verdict}" if d.comparisons else d.verdict
        right = f"{_num(v.comparisons[0].ratio.ratio)}, {v.verdict}" if v.comparisons else v.verdict
        lines.append(f"| {label} | {left} | {right} |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------- discussion
def discussion_markdown(
    primary: list[ClaimVerdict], paragraphs: str, summary: dict, terrains: list[str], attribution: list[dict], runs: int
) -> str:
    """The discussion: the primary claims' verdicts by kind, a paragraph per claim (`paragraphs`), what the
    retention and the attribution say, numbers from them."""
    counts = tally(primary)
    kinds = ", ".join(f"{n} {kind}" for kind, n in counts.items() if n)
    parts = [
        "## Discussion",
        "",
        f"**What the evidence carries.** The thesis's {len(primary)} conclusions, with {runs} training run(s) "
        f"per cell as the replicates: {kinds}. A claim holds only where every comparison in it survives the "
        "family's correction; an undecided claim says what this n can detect.",
        "",
        paragraphs,
    ]
    rough = [t for t in ROUGH if t in terrains]
    if "flat" in terrains and rough:
        ours = ", ".join(f"{100 * retention(summary, 'sa', t):.0f} %" for t in rough)
        thesis = ", ".join(f"{100 * thesis_retention(t):.0f} %" for t in rough)
        parts += [
            f"**How rough the terrains are.** SA keeps {ours} of its flat-ground D on {', '.join(rough)} "
            f"(held-out seeds); the thesis's SA kept {thesis}. The presets were calibrated to these retentions "
            "on seeds no run uses (docs/fidelity.md gives the relief).",
            "",
        ]
    if attribution:
        sentences = []
        for policy in ("sa", "sa_gp", "lsa"):
            plan, follow = attribution_share(attribution, policy, "flat")
            if math.isfinite(plan):
                sentences.append(f"{policy} {plan:.3f} m planned and {follow:+.3f} m from following the measured torso")
        lengths = sorted({float(r["seconds"]) for r in attribution if r["terrain"] == "flat"})
        over = " or ".join(f"{s:g} s" for s in lengths) or "its episodes"
        if sentences:
            parts += [
                f"**What produces the distance.** On flat ground over {over}: "
                + "; ".join(sentences)
                + " (the attribution table). Distance beyond the plan's cap is the torso running ahead of the "
                "plan and registration following it.",
                "",
            ]
    return "\n".join(parts)
