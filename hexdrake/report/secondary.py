"""The secondary family: the statements of the thesis's tables and their text that are not its conclusions.

Each statement is a claim made of comparisons (hexdrake.report.primary.Claim), judged
exactly as the primary family is (hexdrake.report.verdicts: log scale, intersection-union,
Holm) but as a family of its own: a secondary verdict is shown with its interval and never
counted as a conclusion. A comparison the primary family already makes, or an earlier
secondary statement, is left out of a later statement (no comparison is judged twice), and
the statement says how many were.
"""

from __future__ import annotations

from hexdrake.report.claims import SLOW_SPEED, STRUCTURED, Check
from hexdrake.report.primary import Claim, comparison_key, primary_comparisons
from hexdrake.report.verdicts import (
    COUNTED,
    ClaimVerdict,
    Judged,
    interval_text,
    judge_checks,
    judge_family,
    p_text,
    poolings_of,
    ratio_text,
    tally,
    tally_text,
)

OTHERS = {p: tuple(q for q in ("lua",) + STRUCTURED if q != p) for p in ("lua",) + STRUCTURED}


def _c(a: str, b: str, terrain: str, metric: str, speed_a: float = 1.0, speed_b: float = 1.0) -> Check:
    return Check("secondary", "", a, b, terrain, metric, speed_a=speed_a, speed_b=speed_b)


def _statements() -> list[tuple[str, str, list[Check]]]:
    slow = SLOW_SPEED
    return [
        (
            "LUA furthest at speed 0.3",
            "Table 3.1: LUA performed best with respect to the distance reached (LUA has "
            "no movement generator: its one flat cell)",
            [_c("lua", p, "flat", "D", 1.0, slow) for p in STRUCTURED],
        ),
        (
            "LUA lowest P_d at speed 0.3",
            "Table 3.1: ... and power consumption",
            [_c("lua", p, "flat", "P_d", 1.0, slow) for p in STRUCTURED],
        ),
        (
            "LUA the roughest at speed 0.3",
            "Table 3.1: LUA was by a large margin the worst in smoothness",
            [_c(p, "lua", "flat", "S_d", slow, 1.0) for p in STRUCTURED],
        ),
        (
            "SA smoothest at speed 0.3",
            "Table 3.1: the smoothest policy was the SA",
            [_c("sa", p, "flat", "S_d", slow, slow) for p in STRUCTURED if p != "sa"],
        ),
        (
            "LSA best structured at speed 0.3",
            "Table 3.1: from the structured algorithms, the LSA performed the best",
            [_c("lsa", p, "flat", "D", slow, slow) for p in STRUCTURED if p != "lsa"],
        ),
        (
            "SA+GP cheaper than SA on flat",
            "Table 3.2: SA+GP has a lower power per distance than SA",
            [_c("sa_gp", "sa", "flat", "P_d")],
        ),
        (
            "LSA best structured on bumps",
            "Table 3.3: LSA performed the best [of the structured]",
            [_c("lsa", p, "bumps", "D") for p in STRUCTURED if p != "lsa"],
        ),
        (
            "LSA lowest P_d on bumps",
            "Table 3.3: LSA also had the smallest power consumption",
            [_c("lsa", p, "bumps", "P_d") for p in OTHERS["lsa"]],
        ),
        (
            "SA and SA+LH the worst structured on bumps",
            "Table 3.3: SA and SA+LH performed the worst",
            [_c(p, q, "bumps", "D") for q in ("sa", "sa_lh") for p in ("lsa", "sa_gp", "sa_th")],
        ),
        (
            "LUA below LSA on big bumps",
            "Table 3.4: LUA had a hard time training on this terrain",
            [_c("lsa", "lua", "big_bumps", "D")],
        ),
        (
            "LSA furthest and cheapest on rocks",
            "Table 3.5: the best results with regard to distance reached and power consumption had the LSA",
            [_c("lsa", p, "rocks", m) for m in ("D", "P_d") for p in OTHERS["lsa"]],
        ),
        (
            "SA+LH smoothest on rocks",
            "Table 3.5: the smoothest was SA+LH",
            [_c("sa_lh", p, "rocks", "S_d") for p in OTHERS["sa_lh"]],
        ),
    ]


def secondary_claims(terrains: list[str], policies: list[str], has_slow: bool) -> list[Claim]:
    """The statements whose cells were evaluated, each without the comparisons already judged elsewhere."""
    have = set(policies)
    seen = primary_comparisons()
    claims = []
    for key, statement, checks in _statements():
        usable = [
            c
            for c in checks
            if {c.a, c.b} <= have and c.terrain_a in terrains and (has_slow or SLOW_SPEED not in (c.speed_a, c.speed_b))
        ]
        kept = [c for c in usable if comparison_key(c) not in seen]
        seen |= {comparison_key(c) for c in kept}
        if not kept:
            continue
        left_out = len(usable) - len(kept)
        note = f" ({left_out} of its comparisons judged elsewhere left out)" if left_out else ""
        claims.append(Claim(key, statement + note, "", tuple(kept)))
    return claims


def judge_claims(claims: list[Claim], summary: dict) -> list[ClaimVerdict]:
    """`claims` as one Holm family on `summary` (a claim with a cell not evaluated is untestable)."""
    poolings = poolings_of(summary)
    members: list[list[Judged]] = []
    for claim in claims:
        judged = judge_checks(list(claim.comparisons), summary, poolings)
        members.append([j for j in judged if j is not None] if all(j is not None for j in judged) else [])
    return judge_family([c.key for c in claims], members, [c.by_construction for c in claims])


def secondary_markdown(claims: list[Claim], verdicts: list[ClaimVerdict]) -> str:
    """The secondary family's verdicts and every one of its comparisons with its interval."""
    counts = tally(verdicts)
    lines = [
        f"{len(claims)} statements, {sum(len(c.comparisons) for c in claims)} comparisons: {tally_text(verdicts)} "
        f"(Holm over the {sum(counts[k] for k in COUNTED)} statements that have a test, as a family apart from "
        "the primary one; none of these is a conclusion).",
        "",
        "| statement | verdict | p Holm (a contradicted statement's: its reversal's) | comparison | thesis a/b | "
        "ours a/b [95 %] | test (n a, n b) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for claim, verdict in zip(claims, verdicts):
        for k, judged in enumerate(verdict.comparisons or ()):
            head = (
                f"{claim.key}: {claim.statement} | {verdict.verdict} | {p_text(verdict.p_shown())}"
                if k == 0
                else " | | "
            )
            r = judged.ratio
            lines.append(
                f"| {head} | {judged.check.label()} | {ratio_text(judged.check.thesis_ratio())} | "
                f"{interval_text(judged)} | {r.test} ({r.n_a}, {r.n_b}) |"
            )
        if not verdict.comparisons:
            lines.append(f"| {claim.key}: {claim.statement} | {verdict.verdict} | n/a | {verdict.note} | | | |")
    return "\n".join(lines) + "\n"


def comparisons_markdown(verdicts: list[ClaimVerdict]) -> str:
    """Every comparison of the primary claims with its interval, the thesis's ratio and the test."""
    lines = [
        "| claim | comparison | thesis a/b | ours a/b [95 %] | one-sided p for the claim | test (n a, n b) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k, verdict in enumerate(verdicts, 1):
        for judged in verdict.comparisons:
            r = judged.ratio
            lines.append(
                f"| P{k} | {judged.check.label()} | {ratio_text(judged.check.thesis_ratio())} | "
                f"{interval_text(judged)} | {p_text(judged.p_for)} | {r.test} ({r.n_a}, {r.n_b}) |"
            )
    return "\n".join(lines) + "\n"
