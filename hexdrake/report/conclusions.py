"""The primary family in the report: the claims declared, their verdicts, the power table, a paragraph each.

Judges hexdrake.report.primary's claims on an evaluation's summary (and the shipped
training logs, for the claim about learning speed) with hexdrake.report.verdicts.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from hexdrake.learning.config import trained_config
from hexdrake.learning.parameters import load_parameters
from hexdrake.learning.shipping import EPISODES_SUFFIX, parse_policy_file_name
from hexdrake.learning.training_episodes import training_d_log
from hexdrake.report.claims import Check
from hexdrake.report.inference import MAX_RUNS_SEARCHED, RUNS_CAP, ratio_of_runs, runs_for_power
from hexdrake.report.primary import (
    LEARNING_METRIC,
    TRAINS_FASTER,
    Claim,
    LearningComparison,
    claim_number,
    primary_claims,
)
from hexdrake.report.thesis import thesis_ratio
from hexdrake.report.verdicts import (
    ALPHA,
    BY_CONSTRUCTION,
    CONTRADICTED,
    COUNTED,
    OPPOSITE,
    REPRODUCED,
    UNDECIDED,
    UNTESTABLE,
    ClaimVerdict,
    Judged,
    better_sign,
    interval_text,
    judge_checks,
    judge_family,
    p_text,
    poolings_of,
    ratio_text,
    tally,
    tally_text,
)


def _logs_of(policies_dir: Path, policy: str, terrain: str, runs: set[int]) -> dict[int, list[dict]]:
    """search seed -> the training D per generation of `policy` on `terrain` (speed 1), for the evaluated runs:
    its log's rows where the run learned from D, else the rows of the episodes shipped beside it
    (hexdrake.learning.training_episodes); a shaped run without them is left out."""
    out = {}
    for path in sorted(policies_dir.glob(f"{policy}_{terrain}_s*.log.csv")):
        name = path.name[: -len(".log.csv")]
        key = parse_policy_file_name(name)
        if key is None or key[:3] != (policy, terrain, 1.0) or key[3] not in runs:
            continue
        params = path.with_name(f"{name}.npz")
        config = trained_config(params, load_parameters(params)["config"]) if params.is_file() else None
        if config is not None and config.reward.shaped:
            episodes = path.with_name(name + EPISODES_SUFFIX)
            if episodes.is_file():
                out[key[3]] = training_d_log(episodes, config)
            continue
        with open(path, newline="") as f:
            out[key[3]] = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return out


def best_at(rows: list[dict], evaluations: float) -> float:
    """A run's best training reward (D) over its first `evaluations` candidates (whole generations)."""
    seen = [r["best_so_far"] for r in rows if r["evaluations"] <= evaluations]
    return seen[-1] if seen else math.nan


def best_from(rows: list[dict], evaluations: float) -> float:
    """A run's best training D once it has seen at least `evaluations` candidates (its first whole generation that
    reaches them)."""
    reached = [r["best_so_far"] for r in rows if r["evaluations"] >= evaluations]
    return reached[0] if reached else math.nan


def learning_sides(
    comparison: LearningComparison, summary: dict, policies_dir: Path | None
) -> tuple[list[float], list[float], float] | None:
    """(a's runs' best training D, b's, the experience compared: the smaller final count of candidates, every
    candidate walking the same training episodes) over the evaluated runs whose training D is known (`_logs_of`:
    a shaped run without its episodes is not); None unless each side has two such runs. Which runs lack it depends
    on the code that trained them, not on how they walked, so leaving them out does not favour either side."""
    if policies_dir is None:
        return None
    logs = {}
    for policy in (comparison.a, comparison.b):
        runs = set(summary.get((policy, comparison.terrain, 1.0), {}).get("runs", {}))
        logs[policy] = {
            run: rows for run, rows in _logs_of(policies_dir, policy, comparison.terrain, runs).items() if rows
        }
        if len(logs[policy]) < 2:
            return None
    equal = min(rows[-1]["evaluations"] for by_run in logs.values() for rows in by_run.values())
    # Generations come in each policy's own population: a, the side the claim has ahead, is read up to that count,
    # b from its first generation that reaches it, so b never has seen fewer candidates than a.
    a = [best_at(rows, equal) for rows in logs[comparison.a].values()]
    b = [best_from(rows, equal) for rows in logs[comparison.b].values()]
    return a, b, equal


def learning_judged(comparison: LearningComparison, summary: dict, policies_dir: Path | None) -> Judged | None:
    """a's best training D against b's at the experience both had, each run one replicate (`learning_sides`)."""
    sides = learning_sides(comparison, summary, policies_dir)
    return None if sides is None else _learning_judged(comparison, sides)


def _learning_judged(comparison: LearningComparison, sides: tuple[list[float], list[float], float]) -> Judged:
    return Judged(_learning_check(comparison), ratio_of_runs(sides[0], sides[1]))


def training_speed_markdown(summary: dict, policies_dir: Path | None) -> str:
    """The comparisons of the training-speed claim: each learned structured policy's best training D over LUA's at
    the experience both had, per terrain, with its 95 % interval over the runs; "" where LUA's training D cannot
    be read (hexdrake.learning.training_episodes)."""
    claim = next(c for c in primary_claims() if c.key == TRAINS_FASTER)
    cells: dict[tuple[str, str], str] = {}
    for comparison in claim.learning:
        sides = learning_sides(comparison, summary, policies_dir)
        if sides is not None:
            judged = _learning_judged(comparison, sides)
            runs = len(summary.get((comparison.b, comparison.terrain, 1.0), {}).get("runs", {}))
            known = f", {len(sides[1])} of {runs} LUA runs" if len(sides[1]) < runs else ""
            cells[comparison.a, comparison.terrain] = f"{interval_text(judged)} ({sides[2]:g}{known})"
    if not cells:
        return ""
    terrains = list(dict.fromkeys(c.terrain for c in claim.learning))
    policies = list(dict.fromkeys(c.a for c in claim.learning))
    lines = [
        f"{claim_number(TRAINS_FASTER)}'s comparisons: each structured policy's best training D over LUA's after "
        "the same number of candidates (in parentheses: the structured run's whole training; LUA is read at its "
        "first generation that reaches it, so it never has seen fewer), mean over the runs "
        "with the 95 % interval of the ratio; LUA's training D is read from its runs' training episodes "
        "(hexdrake.learning.training_episodes), the structured policies' from their logs (their reward is D). "
        "A LUA run shipped without its episodes whose rerun does not reproduce its log is left out (the cell says "
        "how many runs remain).",
        "",
        "| policy / lua | " + " | ".join(terrains) + " |",
        "| --- |" + " --- |" * len(terrains),
    ]
    for policy in policies:
        lines.append(f"| {policy} | " + " | ".join(cells.get((policy, t), "n/a") for t in terrains) + " |")
    return "\n".join(lines) + "\n"


def _learning_check(comparison: LearningComparison) -> Check:
    return Check("learning", "", comparison.a, comparison.b, comparison.terrain, LEARNING_METRIC)


def judge_primary(
    summary: dict, policies_dir: Path | None = None, claims: list[Claim] | None = None
) -> list[ClaimVerdict]:
    """The primary family judged on `summary` (untestable claims and claims whose cells were not all evaluated
    are untestable)."""
    claims = claims if claims is not None else primary_claims()
    poolings = poolings_of(summary)
    members, reasons, lacking = [], [], []
    for claim in claims:
        judged = judge_checks(list(claim.comparisons), summary, poolings)
        present = [j for j in judged if j is not None]
        learned = [learning_judged(lc, summary, policies_dir) for lc in claim.learning]
        present += [j for j in learned if j is not None]
        missing = len(present) < claim.size()
        members.append(present if not missing else [])
        reasons.append(claim.by_construction)
        lacking.append(claim.missing_data if missing else "")
    verdicts = judge_family([c.key for c in claims], members, reasons)
    out = []
    for claim, verdict, lacks in zip(claims, verdicts, lacking):
        why = claim.untestable or lacks
        if why and verdict.verdict != BY_CONSTRUCTION:
            verdict = ClaimVerdict(
                verdict.name, verdict.comparisons, math.nan, math.nan, math.nan, math.nan, UNTESTABLE, why
            )
        out.append(verdict)
    return out


def declaration_markdown(claims: list[Claim] | None = None) -> str:
    """The family as declared in the code, before any result."""
    claims = claims if claims is not None else primary_claims()
    counted = [c for c in claims if c.counted]
    lines = [
        f"{len(claims)} claims, in the thesis's words; {len(counted)} are counted (Holm over those that have a "
        "test), the rest are labelled. Each holds only if every comparison in it does (intersection-union).",
        "",
        "| # | claim | thesis | comparisons |",
        "| --- | --- | --- | --- |",
    ]
    for k, claim in enumerate(claims, 1):
        label = (
            f"by construction: {claim.by_construction}"
            if claim.by_construction
            else f"untestable: {claim.untestable}"
            if claim.untestable
            else str(claim.size())
        )
        lines.append(f"| P{k} | **{claim.key}**: {claim.statement} | {claim.source} | {label} |")
    return "\n".join(lines) + "\n"


def _counted_alpha(verdicts: list[ClaimVerdict]) -> float:
    m = sum(1 for v in verdicts if v.verdict in COUNTED)
    return ALPHA / max(m, 1)


def verdicts_markdown(
    verdicts: list[ClaimVerdict],
    pilot: list[ClaimVerdict] | None = None,
    pilot_design: str = "",
    pilot_note: str = "",
) -> str:
    """The verdict of each claim with its deciding comparison; the pilot's verdicts (its design in words, e.g.
    "3 runs per cell, 5 held-out seeds", and what else differs in its campaign, `pilot_note`) beside them when
    given."""
    counts = tally(verdicts)
    alpha = _counted_alpha(verdicts)
    lines = [
        f"Verdicts: {tally_text(verdicts)}."
        + (
            f" The pilot ({pilot_design}): {tally_text(pilot)}." + (f" {pilot_note}" if pilot_note else "")
            if pilot
            else ""
        ),
        "",
        "p is the claim's intersection-union p (its weakest comparison's one-sided p; for a contradicted claim, "
        f"its reversal's), Holm-adjusted over the "
        f'{sum(counts[k] for k in COUNTED)} claims that have a test; "detects" is the smallest ratio the '
        f"weakest comparison can detect at this n (one-sided at {alpha:.2g}, the first Holm step, 80 % power).",
        "",
        "| # | claim | verdict | deciding comparison: ours [95 %] (thesis) | p Holm | detects |"
        + (" pilot |" if pilot else ""),
        "| --- | --- | --- | --- | --- | --- |" + (" --- |" if pilot else ""),
    ]
    for k, v in enumerate(verdicts):
        weakest = v.deciding()
        if weakest is not None:
            thesis = weakest.check.thesis_ratio()
            what = f"{weakest.check.label()}: {interval_text(weakest)} ({ratio_text(thesis)})"
        else:
            what = v.note or "-"
        detects = ratio_text(v.minimum_detectable(alpha)) if v.verdict in (UNDECIDED, OPPOSITE) else "-"
        row = f"| P{k + 1} | {v.name} | {v.verdict} | {what} | {p_text(v.p_shown())} | {detects} |"
        if pilot:
            row += f" {pilot[k].verdict} |"
        lines.append(row)
    return "\n".join(lines) + "\n"


def _sd(summary: dict, poolings: dict, policy: str, terrain: str, speed: float, metric: str) -> float:
    cell = summary.get((policy, terrain, speed))
    if cell is None or cell["unit"] != "training runs":
        return math.nan
    pooling = poolings.get((policy, metric))
    if pooling is not None and pooling.pooled:
        return math.sqrt(pooling.variance)
    x = np.asarray([v for v in cell["replicates"][metric] if np.isfinite(v)], dtype=float)
    if len(x) < 2 or not (np.all(x > 0) or np.all(x < 0)):
        return math.nan
    return float(np.log(np.abs(x)).std(ddof=1))


def runs_needed(claim: Claim, summary: dict, alpha: float) -> tuple[int | None, str]:
    """(runs per cell for 80 % power on every comparison at the thesis's effect, why not) from `summary`."""
    poolings = poolings_of(summary)
    needs = []
    for check in claim.comparisons:
        ratio = thesis_ratio(
            check.a, check.b, check.terrain_a, check.other_terrain, check.metric, check.speed_a, check.speed_b
        )
        effect = better_sign(check.metric) * math.log(abs(ratio)) if math.isfinite(ratio) and ratio else math.nan
        if not effect > 0:
            return None, f"the thesis's own numbers do not have {check.label()} on the claim's side"
        sd_a = _sd(summary, poolings, check.a, check.terrain_a, check.speed_a, check.metric)
        sd_b = _sd(summary, poolings, check.b, check.other_terrain, check.speed_b, check.metric)
        if not math.isfinite(sd_a) and not math.isfinite(sd_b):
            return None, f"{check.label()}: no run variance (terrain seeds or one controller, not runs)"
        constant = not math.isfinite(sd_b) or not math.isfinite(sd_a)
        n = runs_for_power(
            sd_a if math.isfinite(sd_a) else sd_b,
            sd_b if math.isfinite(sd_b) else 0.0,
            effect,
            alpha,
            b_constant=constant,
        )
        if n is None:
            return None, f"{check.label()}: no number of runs up to {MAX_RUNS_SEARCHED} (thesis effect {ratio:.3g})"
        needs.append(n)
    if claim.learning:
        return None, "the learning comparison has no thesis number to aim at"
    return (max(needs) if needs else None), ("" if needs else "no comparison")


def power_markdown(claims: list[Claim], summary: dict, runs_now: int, spread_from: str = "these runs") -> str:
    """Runs per cell each counted claim needs for 80 % power at the thesis's effect, from `summary`'s run spread
    (`spread_from` says whose runs those are: "these runs", or the pilot's)."""
    counted = [c for c in claims if c.counted]
    alpha = ALPHA / max(len(counted), 1)
    lines = [
        f"Runs per cell for 80 % power on every comparison of a claim at the thesis's own effect (one-sided at "
        f"{alpha:.2g}, the first Holm step over the {len(counted)} counted claims; run spread on the log scale "
        f"from {spread_from}, pooled where the pooling table allows). This campaign trains {runs_now} per cell; "
        f"at most {RUNS_CAP} are trained here.",
        "",
        "| claim | runs per cell | note |",
        "| --- | --- | --- |",
    ]
    for claim in counted:
        n, why = runs_needed(claim, summary, alpha)
        if n is None:
            text, note = "-", why
        else:
            text = str(n)
            note = (
                f"more than the cap of {RUNS_CAP}: this claim stays underpowered here"
                if n > RUNS_CAP
                else "met"
                if n <= runs_now
                else f"needs {n - runs_now} more per cell"
            )
        lines.append(f"| {claim.key} | {text} | {note} |")
    return "\n".join(lines) + "\n"


def pooling_markdown(summary: dict) -> str:
    """Which policies' run variances are pooled across their cells, per metric, and Bartlett's diagnostics."""
    lines = [
        "| policy | metric | cells | run log-SD, smallest to largest | Bartlett p | run variance |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for (policy, metric), pooling in sorted(poolings_of(summary).items()):
        if metric not in ("D", "S_d", "P_d") or not pooling.cells:
            continue
        low, high = pooling.sd_range
        lines.append(
            f"| {policy} | {metric} | {pooling.cells} | {low:.3g}-{high:.3g} | {p_text(pooling.bartlett_p)} | "
            f"{'pooled (df ' + format(pooling.df, 'g') + ')' if pooling.pooled else 'per cell'} |"
        )
    return "\n".join(lines) + "\n"


def _effect_size_sentence(judged: Judged, thesis: float) -> str:
    """Where a claim holds in direction but the thesis's own ratio lies outside the interval: whether the effect
    here is larger or smaller than the thesis's ("" where the interval holds it, or there is no thesis number)."""
    low, high = judged.ratio.interval()
    if not (math.isfinite(thesis) and math.isfinite(low)) or low <= thesis <= high:
        return ""
    ours, theirs = math.log(judged.ratio.ratio), math.log(thesis)
    if ours * theirs <= 0:
        return f" The thesis's own ratio, {ratio_text(thesis)}, lies outside the interval, on the other side of 1."
    # Whichever way the claim points, a larger effect is a ratio further from 1.
    size = "larger" if abs(ours) > abs(theirs) else "smaller"
    return f" The effect is {size} than the thesis's: its {ratio_text(thesis)} lies outside the interval."


def discussion_markdown(verdicts: list[ClaimVerdict], claims: list[Claim] | None = None) -> str:
    """One paragraph per primary claim: holds, contradicted or undecided, with the numbers and what it would take."""
    claims = claims if claims is not None else primary_claims()
    alpha = _counted_alpha(verdicts)
    paragraphs = []
    for k, (claim, v) in enumerate(zip(claims, verdicts), 1):
        weakest = v.weakest()
        head = f"**P{k}. {claim.key}** ({claim.source})."
        if v.verdict == BY_CONSTRUCTION:
            body = f"Not counted: it holds by construction ({v.note})."
        elif v.verdict == UNTESTABLE:
            body = f"Untestable here: {v.note}."
        elif weakest is None:
            body = "Not evaluated."
        else:
            where = f"its weakest comparison, {weakest.check.label()}, is {interval_text(weakest)}"
            thesis = weakest.check.thesis_ratio()
            thesis_text = f" (the thesis's {ratio_text(thesis)})" if math.isfinite(thesis) else ""
            if v.verdict == REPRODUCED:
                every = (
                    "its one comparison is" if len(v.comparisons) == 1 else f"all {len(v.comparisons)} comparisons are"
                )
                body = (
                    f"Holds: {every} on the thesis's side; {where}{thesis_text}, Holm p {p_text(v.p_holm)}."
                    + _effect_size_sentence(weakest, thesis)
                )
            elif v.verdict == CONTRADICTED:
                against = min(v.comparisons, key=lambda j: j.p_against)
                body = (
                    f"Contradicted: {against.check.label()} is {interval_text(against)}, on the other side "
                    f"(reversal p {p_text(v.p_reverse_holm)} after Holm)."
                )
            else:
                opposite = [j for j in v.comparisons if not j.on_claims_side]
                if v.verdict == UNDECIDED:
                    side = "every point estimate is on the thesis's side"
                elif len(v.comparisons) == 1:
                    side = "the point estimate is on the other side"
                else:
                    side = (
                        f"{len(opposite)} of {len(v.comparisons)} point estimates are on the other side "
                        f"(e.g. {opposite[0].check.label()}: {interval_text(opposite[0])})"
                    )
                body = (
                    f"Undecided: {side}; {where}{thesis_text}, Holm p {p_text(v.p_holm)}. At this n the "
                    f"weakest comparison detects a ratio of {ratio_text(v.minimum_detectable(alpha))} with 80 % "
                    "power; the power table gives the runs the thesis's effect would need."
                )
        paragraphs.append(f"{head} {body}")
    return "\n\n".join(paragraphs) + "\n"
