"""Every quantitative claim of the thesis's Chapter 3 and its conclusions, as checks on an evaluation.

A check compares a metric of cell a (policy, terrain, speed) with that of cell b. Its
kind says what the thesis claims:
  "better"      a is better than b (larger D or S_d, smaller P_d) -- the thesis's tables
                show the direction, and its effect is the ratio of its two numbers;
  "equivalent"  a is about as good as b (within EQUIVALENCE_MARGIN of the ratio 1).
A check whose outcome follows from the method rather than from anything learned or
measured carries the reason (`by_construction`): it is shown, never counted as evidence
and left out of the Holm family (hexdrake.experiment.findings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from hexdrake.experiment.statistics import METRICS
from hexdrake.experiment.thesis import thesis_ratio

#: "About as good": the thesis's 95 % interval of the ratio a / b must lie within 1 +- this.
EQUIVALENCE_MARGIN = 0.2
STRUCTURED = ("lsa", "sa", "sa_gp", "sa_th", "sa_lh")
LEARNED_STRUCTURED = ("lsa", "sa_gp", "sa_th", "sa_lh")
ROUGHNESS_ORDER = ("flat", "bumps", "big_bumps", "rocks", "stairs")
SLOW_SPEED = 0.3

BY_CONSTRUCTION_SPEED = ("the generator's speed scales every planned velocity (Section 2.1.4): at 0.3 the same plan "
                         "covers less ground per second and holds the legs up longer per metre")


@dataclass(frozen=True)
class Check:
    """metric of a (on terrain_a at speed_a) against metric of b (on terrain_b at speed_b)."""

    finding: str
    claim: str  # the thesis's statement, with its table
    a: str
    b: str
    terrain_a: str
    metric: str
    terrain_b: str = ""  # "" : the same terrain as a
    speed_a: float = 1.0
    speed_b: float = 1.0
    kind: Literal["better", "equivalent"] = "better"
    by_construction: str = ""

    @property
    def other_terrain(self) -> str:
        return self.terrain_b or self.terrain_a

    def label(self) -> str:
        where = (self.terrain_a if self.other_terrain == self.terrain_a
                 else f"{self.terrain_a} vs {self.other_terrain}")
        speeds = "" if self.speed_a == self.speed_b == 1.0 else f" (speed {self.speed_a:g} vs {self.speed_b:g})"
        who = self.a if self.a == self.b else f"{self.a} vs {self.b}"
        return f"{self.metric}: {who} on {where}{speeds}"

    def thesis_ratio(self) -> float:
        return thesis_ratio(self.a, self.b, self.terrain_a, self.other_terrain, self.metric, self.speed_a,
                            self.speed_b)

    def thesis_says_better(self) -> bool | None:
        """Whether the thesis's own numbers have a better than b (None: no numbers, or equal)."""
        ratio = self.thesis_ratio()
        if not math.isfinite(ratio) or ratio == 1.0:
            return None
        return ratio_means_better(ratio, self.metric)


def ratio_means_better(ratio: float, metric: str) -> bool:
    """Whether a / b = `ratio` has a better than b: larger D; S_d (negative) closer to 0, i.e. a ratio below 1;
    smaller P_d. Both values of the same sign, as every score of a walking robot is."""
    if metric == "S_d":
        return ratio < 1.0
    return ratio > 1.0 if METRICS[metric] else ratio < 1.0


def thesis_checks(terrains: list[str], policies: list[str], has_slow: bool) -> list[Check]:
    """The checks for what was evaluated (`terrains`, `policies`, and whether flat at speed 0.3 was)."""
    have = set(policies)
    checks: list[Check] = []

    def add(finding: str, claim: str, a: str, b: str, terrain: str, metric: str, **kw) -> None:
        terrain_b = kw.get("terrain_b") or terrain
        if {a, b} <= have and terrain in terrains and terrain_b in terrains:
            checks.append(Check(finding, claim, a, b, terrain, metric, **kw))

    for t in terrains:
        add("LSA vs SA", "LSA reaches further than SA on every terrain (Tables 3.2-3.6)", "lsa", "sa", t, "D")
    for t in terrains:
        for p in STRUCTURED:
            add("structured smoother than LUA", "every structured policy is smoother than LUA on every terrain "
                "(Tables 3.1-3.6)", p, "lua", t, "S_d")
    for t in ("flat", "bumps"):
        for p in STRUCTURED:
            add("LUA furthest on flat and bumps", "LUA reaches the furthest on flat and on bumps (Tables 3.2, 3.3)",
                "lua", p, t, "D")
    for p in STRUCTURED:
        add("LUA fails on rocks", "on rocks LUA's distance drops below every structured policy's (Table 3.5)",
            p, "lua", "rocks", "D")
    add("LUA below LSA on big bumps", "on big bumps LUA reaches less far than LSA (Table 3.4)", "lsa", "lua",
        "big_bumps", "D")
    for p in STRUCTURED:
        add("LUA most power-efficient on flat", "on flat LUA has the lowest power per distance (Table 3.2)",
            "lua", p, "flat", "P_d")
    add("SA+GP vs SA on flat", "on flat SA+GP reaches further than SA (Table 3.2)", "sa_gp", "sa", "flat", "D")
    add("SA+GP vs SA on flat", "... and uses less power per distance (Table 3.2)", "sa_gp", "sa", "flat", "P_d")
    add("SA+GP about as smooth as SA", "SA+GP performs about as well as SA: its smoothness on flat is SA's "
        "(Chapter 4, assumption 2; Table 3.2)", "sa_gp", "sa", "flat", "S_d", kind="equivalent")
    add("SA+TH vs SA on flat", "on flat SA+TH reaches further than SA (Table 3.2)", "sa_th", "sa", "flat", "D")
    add("SA+LH vs SA on flat", "on flat SA+LH reaches further than SA (Table 3.2; Chapter 4, assumption 4)",
        "sa_lh", "sa", "flat", "D")
    for p in ("lsa", "sa", "sa_gp", "sa_th", "lua"):
        add("SA+LH furthest on stairs", "on stairs SA+LH reaches the furthest of all policies (Table 3.6)",
            "sa_lh", p, "stairs", "D")
    for t in terrains:
        if t == "flat":
            continue
        for p in ("sa_gp", "sa_th", "sa_lh"):
            if thesis_ratio(p, "sa", t, t, "D") > 1.0:
                add("learning from the sparse reward", "a structured policy trained on D alone reaches further "
                    "than SA (Conclusions; Tables 3.3-3.6 where the thesis's number is higher)", p, "sa", t, "D")
    for p in ("sa", "lsa"):
        for rougher, milder in zip(ROUGHNESS_ORDER[1:], ROUGHNESS_ORDER[:-1]):
            add("D falls with roughness", "each terrain of Table 2.12 is harder than the one before it: D falls "
                "from flat to stairs (Tables 3.2-3.6)", p, p, milder, "D", terrain_b=rougher)
    if has_slow:
        for p in ("sa", "lsa"):
            add("speed 1.0 vs 0.3 on flat", "at speed 1.0 the structured policies reach further than at 0.3 "
                "(Tables 3.1, 3.2)", p, p, "flat", "D", speed_a=1.0, speed_b=SLOW_SPEED,
                by_construction=BY_CONSTRUCTION_SPEED)
            add("speed 1.0 vs 0.3 on flat", "... use less power per distance (Tables 3.1, 3.2)", p, p, "flat", "P_d",
                speed_a=1.0, speed_b=SLOW_SPEED, by_construction=BY_CONSTRUCTION_SPEED)
            add("speed 1.0 vs 0.3 on flat", "... and are less smooth (Section 3.1, Chapter 4)", p, p, "flat", "S_d",
                speed_a=SLOW_SPEED, speed_b=1.0, by_construction=BY_CONSTRUCTION_SPEED)
    return checks
