"""The thesis's claims judged one by one against an evaluation (hexdrake.experiment.claims lists them).

Each check compares cell a with cell b (hexdrake.experiment.statistics.compare: the
replicates are training runs; a trained policy against SA on the same terrains is a
one-sample test of its runs against SA's mean there). The family of every check that is
counted -- all but those that hold by construction -- is corrected with Holm's step-down
method, and each check gets one verdict:

  reproduced     Holm-adjusted p < 0.05 and our effect in the thesis's direction;
  reversed       Holm-adjusted p < 0.05 and our effect the other way;
  inconclusive   otherwise (the interval includes no effect, or too few replicates);
  by construction  the outcome follows from the method (the reason is given); shown, not counted.

An "equivalent" claim (a about as good as b) is reproduced when the 95 % interval of our
ratio a / b lies within 1 +- EQUIVALENCE_MARGIN, reversed when the Holm-adjusted test finds
a difference larger than that margin, inconclusive otherwise. Beside each verdict the
effect sizes are compared: the thesis's ratio a / b next to ours and its 95 % interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hexdrake.experiment.claims import EQUIVALENCE_MARGIN, Check, ratio_means_better
from hexdrake.experiment.statistics import Comparison, compare, holm

VERDICTS: tuple[str, ...] = ("reproduced", "reversed", "inconclusive", "by construction", "not evaluated")
ALPHA = 0.05


@dataclass(frozen=True)
class Judged:
    check: Check
    comparison: Comparison
    adjusted_p: float
    verdict: str

    def thesis_effect_inside(self) -> str:
        """Whether the thesis's ratio lies inside our 95 % interval of the ratio ("yes", "no", "n/a")."""
        thesis, c = self.check.thesis_ratio(), self.comparison
        if not (math.isfinite(thesis) and math.isfinite(c.ratio_low)):
            return "n/a"
        return "yes" if c.ratio_low <= thesis <= c.ratio_high else "no"


def comparison_of(check: Check, summary: dict) -> Comparison | None:
    """The comparison behind `check` (None if a cell was not evaluated)."""
    cell_a = summary.get((check.a, check.terrain_a, check.speed_a))
    cell_b = summary.get((check.b, check.other_terrain, check.speed_b))
    if cell_a is None or cell_b is None:
        return None
    a, b = cell_a["replicates"][check.metric], cell_b["replicates"][check.metric]
    same_terrains = check.terrain_a == check.other_terrain
    # SA against a trained policy on the same terrains: SA's mean over those terrains is the reference value.
    if same_terrains and cell_b["unit"] != "training runs" and cell_a["unit"] == "training runs":
        b = [float(np.nanmean(b))]
    elif same_terrains and cell_a["unit"] != "training runs" and cell_b["unit"] == "training runs":
        a = [float(np.nanmean(a))]
    return compare(a, b)


def judge_all(checks: list[Check], summary: dict) -> list[Judged]:
    """Every check judged, Holm's correction over the counted ones (see the module docstring)."""
    comparisons = [comparison_of(c, summary) for c in checks]
    counted = [i for i, (c, r) in enumerate(zip(checks, comparisons)) if r is not None and not c.by_construction]
    adjusted_counted = holm([comparisons[i].p_value for i in counted])  # type: ignore[union-attr]
    adjusted = {i: p for i, p in zip(counted, adjusted_counted)}
    out = []
    for i, (check, result) in enumerate(zip(checks, comparisons)):
        if result is None:
            out.append(Judged(check, Comparison.none(), math.nan, "not evaluated"))
            continue
        p = adjusted.get(i, math.nan)
        out.append(Judged(check, result, p, _verdict(check, result, p)))
    return out


def _verdict(check: Check, result: Comparison, adjusted_p: float) -> str:
    if check.by_construction:
        return "by construction"
    significant = math.isfinite(adjusted_p) and adjusted_p < ALPHA
    if check.kind == "equivalent":
        within = (math.isfinite(result.ratio_low) and 1 - EQUIVALENCE_MARGIN <= result.ratio_low
                  and result.ratio_high <= 1 + EQUIVALENCE_MARGIN)
        if within:
            return "reproduced"
        outside = math.isfinite(result.ratio) and abs(result.ratio - 1) > EQUIVALENCE_MARGIN
        return "reversed" if significant and outside else "inconclusive"
    if not significant or not math.isfinite(result.ratio):
        return "inconclusive"
    thesis_better = check.thesis_says_better()
    ours_better = ratio_means_better(result.ratio, check.metric)
    expected = True if thesis_better is None else thesis_better
    return "reproduced" if ours_better == expected else "reversed"


def tally(judged: list[Judged]) -> dict[str, int]:
    counts = {v: 0 for v in VERDICTS}
    for j in judged:
        counts[j.verdict] += 1
    return counts


def _ratio(value: float) -> str:
    return f"{value:.3g}" if math.isfinite(value) else "n/a"


def findings_markdown(judged: list[Judged]) -> str:
    """The summary per finding and the table of every comparison."""
    counts = tally(judged)
    counted = sum(counts[v] for v in ("reproduced", "reversed", "inconclusive"))
    lines = [f"{len(judged)} comparisons: {counted} counted -- {counts['reproduced']} reproduced, "
             f"{counts['reversed']} reversed, {counts['inconclusive']} inconclusive -- and "
             f"{counts['by construction']} by construction (shown, not counted)"
             + (f", {counts['not evaluated']} not evaluated" if counts["not evaluated"] else "") + ". "
             f"p-values are Holm-adjusted over the {counted} counted comparisons (family-wise error {ALPHA:g}).", "",
             "| finding (thesis) | claim | verdicts |", "| --- | --- | --- |"]
    by_finding: dict[str, list[Judged]] = {}
    for j in judged:
        by_finding.setdefault(j.check.finding, []).append(j)
    for finding, items in by_finding.items():
        c = tally(items)
        text = ", ".join(f"{n} {v}" for v, n in c.items() if n)
        reason = items[0].check.by_construction
        claim = items[0].check.claim + (f" -- *by construction*: {reason}" if reason else "")
        lines.append(f"| {finding} | {claim} | {text} |")
    lines += ["", "Every comparison: the ratio a / b of the thesis's numbers and of ours (95 % interval), the test "
              "and its replicates (n a, n b), raw and Holm-adjusted p, whether the thesis's ratio lies in our "
              "interval, the verdict.", "",
              "| finding | comparison | thesis a/b | ours a/b [95 %] | test (n a, n b) | p | p Holm | thesis in "
              "interval | verdict |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for j in judged:
        c = j.comparison
        ours = (f"{_ratio(c.ratio)} [{_ratio(c.ratio_low)}, {_ratio(c.ratio_high)}]" if math.isfinite(c.ratio_low)
                else _ratio(c.ratio))
        p = f"{c.p_value:.2g}" if math.isfinite(c.p_value) else "n/a"
        p_holm = f"{j.adjusted_p:.2g}" if math.isfinite(j.adjusted_p) else "n/a"
        verdict = j.verdict
        kind = " (about as good)" if j.check.kind == "equivalent" else ""
        lines.append(f"| {j.check.finding} | {j.check.label()}{kind} | {_ratio(j.check.thesis_ratio())} | {ours} | "
                     f"{c.test} ({c.n_a}, {c.n_b}) | {p} | {p_holm} | {j.thesis_effect_inside()} | {verdict} |")
    return "\n".join(lines) + "\n"
