"""Verdicts: each comparison on the log scale, each claim by intersection-union, Holm over a family.

A comparison "a better than b" (hexdrake.report.claims.Check) is a log ratio of the two
cells (hexdrake.report.inference: runs as the unit, run variance pooled per policy and
metric where Bartlett's test allows) tested one-sided in the claim's direction. A claim is
a conjunction: its p is the largest of its comparisons' one-sided p (intersection-union: no
correction within the claim), and Holm's step-down method runs over the family's claims.

Verdict kinds (VERDICTS):
  reproduced                      the claim's Holm-adjusted p < ALPHA;
  contradicted                    a comparison's interval lies on the other side: the
                                  claim's reversal p (the smallest reverse one-sided p, times
                                  its number of comparisons) Holm-adjusted < ALPHA;
  consistent but undecided        every point estimate on the claim's side, not decided at
                                  this n (the report gives the smallest effect this n detects);
  opposite in point estimate, undecided   some point estimate on the other side, not decided;
  untestable at this n            a comparison has no test: one run, no spread, a constant
                                  difference (every replicate identical), or the files lack it;
  by construction                 the outcome follows from the method; shown, not counted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hexdrake.report.claims import Check
from hexdrake.report.inference import (
    LogRatio,
    Pooling,
    pooled_log_variance,
    ratio_of_means,
    ratio_of_runs,
    ratio_to_constant,
)
from hexdrake.report.statistics import holm

ALPHA = 0.05
REPRODUCED, CONTRADICTED, UNDECIDED, OPPOSITE, UNTESTABLE, BY_CONSTRUCTION = (
    "reproduced",
    "contradicted",
    "consistent but undecided",
    "opposite in point estimate, undecided",
    "untestable at this n",
    "by construction",
)
VERDICTS: tuple[str, ...] = (REPRODUCED, CONTRADICTED, UNDECIDED, OPPOSITE, UNTESTABLE, BY_CONSTRUCTION)
COUNTED: tuple[str, ...] = (REPRODUCED, CONTRADICTED, UNDECIDED, OPPOSITE)


def better_sign(metric: str) -> int:
    """+1 where a larger score is better (D, distance), -1 where a smaller magnitude is (|S_d|, P_d, falls)."""
    return 1 if metric in ("D", "distance") or metric.startswith("training D") else -1


def poolings_of(summary: dict) -> dict[tuple[str, str], Pooling]:
    """(policy, metric) -> the pooling of the policy's trained cells' run variance for that metric."""
    cells: dict[tuple[str, str], list[list[float]]] = {}
    for (policy, _terrain, _speed), cell in summary.items():
        if cell["unit"] != "training runs":
            continue
        for metric, values in cell["replicates"].items():
            cells.setdefault((policy, metric), []).append(values)
    return {key: pooled_log_variance(values) for key, values in cells.items()}


def log_ratio_of(check: Check, summary: dict, poolings: dict[tuple[str, str], Pooling]) -> LogRatio | None:
    """log(a / b) of `check`'s metric (None when a cell was not evaluated); the test chosen by the cells' units."""
    cell_a = summary.get((check.a, check.terrain_a, check.speed_a))
    cell_b = summary.get((check.b, check.other_terrain, check.speed_b))
    if cell_a is None or cell_b is None:
        return None
    a, b = cell_a["replicates"][check.metric], cell_b["replicates"][check.metric]
    trained_a, trained_b = cell_a["unit"] == "training runs", cell_b["unit"] == "training runs"
    pool_a, pool_b = poolings.get((check.a, check.metric)), poolings.get((check.b, check.metric))
    same_terrains = check.terrain_a == check.other_terrain
    if trained_a and trained_b:
        return ratio_of_runs(a, b, pool_a, pool_b)
    if trained_a and same_terrains:
        return ratio_to_constant(a, float(np.nanmean(b)), pool_a)
    if trained_b and same_terrains:
        return ratio_to_constant(b, float(np.nanmean(a)), pool_b, runs_first=False)
    return ratio_of_means(a, b)


@dataclass(frozen=True)
class Judged:
    """One comparison judged in its claim's direction: the log ratio, its one-sided p for the claim (`p_for`) and
    against it (`p_against`), and whether its point estimate sides with the claim."""

    check: Check
    ratio: LogRatio

    @property
    def sign(self) -> int:
        return better_sign(self.check.metric)

    @property
    def p_for(self) -> float:
        return self.ratio.p_greater() if self.sign > 0 else self.ratio.p_less()

    @property
    def p_against(self) -> float:
        return self.ratio.p_less() if self.sign > 0 else self.ratio.p_greater()

    @property
    def on_claims_side(self) -> bool:
        return math.isfinite(self.ratio.estimate) and self.sign * self.ratio.estimate > 0

    def why_untestable(self) -> str:
        r = self.ratio
        if r.deterministic:
            return (
                f"identical in every run: the difference is a constant {100 * (r.ratio - 1):+.2f} % "
                f"({self.check.label()})"
            )
        if not math.isfinite(r.estimate):
            return f"{r.test} ({self.check.label()})"
        return f"{r.test} ({self.check.label()}, n {r.n_a} and {r.n_b})"


@dataclass(frozen=True)
class ClaimVerdict:
    """A claim judged: its comparisons, its intersection-union p and reversal p with their Holm adjustments, the
    verdict and the reason a claim has no test."""

    name: str
    comparisons: tuple[Judged, ...]
    p: float
    p_holm: float
    p_reverse: float
    p_reverse_holm: float
    verdict: str
    note: str = ""

    def p_shown(self) -> float:
        """The Holm-adjusted p that decided the verdict: the reversal's for a contradicted claim, else the claim's."""
        return self.p_reverse_holm if self.verdict == CONTRADICTED else self.p_holm

    def minimum_detectable(self, alpha: float) -> float:
        """The largest, over the comparisons, of the smallest ratio a one-sided test at `alpha` detects (80 %)."""
        values = [j.ratio.minimum_detectable(alpha) for j in self.comparisons]
        return max(values) if values and all(math.isfinite(v) for v in values) else math.nan

    def deciding(self) -> Judged | None:
        """The comparison the verdict rests on: the one most against the claim when it is contradicted, else the
        weakest."""
        if self.verdict == CONTRADICTED:
            finite = [j for j in self.comparisons if math.isfinite(j.p_against)]
            return min(finite, key=lambda j: j.p_against) if finite else None
        return self.weakest()

    def weakest(self) -> Judged | None:
        """The comparison that decides the intersection-union test (the largest one-sided p)."""
        finite = [j for j in self.comparisons if math.isfinite(j.p_for)]
        return max(finite, key=lambda j: j.p_for) if finite else None


def intersection_union(comparisons: list[Judged]) -> tuple[float, float, str]:
    """(claim p, claim reversal p, why untestable) of a conjunction of comparisons."""
    untestable = [j for j in comparisons if not j.ratio.testable]
    if not comparisons:
        return math.nan, math.nan, "no comparison of this claim was evaluated"
    if untestable:
        return math.nan, math.nan, untestable[0].why_untestable()
    p = max(j.p_for for j in comparisons)
    p_reverse = min(1.0, len(comparisons) * min(j.p_against for j in comparisons))
    return p, p_reverse, ""


def judge_family(names: list[str], members: list[list[Judged]], reasons: list[str]) -> list[ClaimVerdict]:
    """Claims `names` made of the judged comparisons `members`; `reasons[i]` non-empty marks claim i by construction.
    Holm runs over the claims that have a test, once for the claims and once for their reversals."""
    tested = [intersection_union(m) if not r else (math.nan, math.nan, "") for m, r in zip(members, reasons)]
    p_holm = holm([p for p, _, _ in tested])
    reverse_holm = holm([q for _, q, _ in tested])
    out = []
    for name, judged, reason, (p, q, why), ph, qh in zip(names, members, reasons, tested, p_holm, reverse_holm):
        if reason:
            verdict, note = BY_CONSTRUCTION, reason
        elif why:
            verdict, note = UNTESTABLE, why
        elif ph < ALPHA:
            verdict, note = REPRODUCED, ""
        elif qh < ALPHA:
            verdict, note = CONTRADICTED, ""
        else:
            verdict = UNDECIDED if all(j.on_claims_side for j in judged) else OPPOSITE
            note = ""
        out.append(ClaimVerdict(name, tuple(judged), p, ph, q, qh, verdict, note))
    return out


def tally(verdicts: list[ClaimVerdict]) -> dict[str, int]:
    counts = {v: 0 for v in VERDICTS}
    for v in verdicts:
        counts[v.verdict] += 1
    return counts


def tally_text(verdicts: list[ClaimVerdict]) -> str:
    counts = tally(verdicts)
    return ", ".join(f"{n} {kind}" for kind, n in counts.items() if n) or "none"


def judge_checks(
    checks: list[Check], summary: dict, poolings: dict[tuple[str, str], Pooling] | None = None
) -> list[Judged | None]:
    """Each check's judged comparison (None for a cell that was not evaluated)."""
    poolings = poolings if poolings is not None else poolings_of(summary)
    out: list[Judged | None] = []
    for check in checks:
        ratio = log_ratio_of(check, summary, poolings)
        out.append(Judged(check, ratio) if ratio is not None else None)
    return out


def ratio_text(value: float) -> str:
    return f"{value:.3g}" if math.isfinite(value) else "n/a"


def p_text(value: float) -> str:
    return f"{value:.2g}" if math.isfinite(value) else "n/a"


def interval_text(judged: Judged, fmt: Callable[[float], str] = ratio_text) -> str:
    low, high = judged.ratio.interval()
    if not math.isfinite(low):
        return fmt(judged.ratio.ratio)
    return f"{fmt(judged.ratio.ratio)} [{fmt(low)}, {fmt(high)}]"
