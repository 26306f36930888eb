"""A comparison of two cells of an evaluation: the unit the thesis's claims are made of.

A check compares a metric of cell a (policy, terrain, speed) with that of cell b: "a is
better than b" (larger D, S_d closer to 0, smaller P_d). The thesis's own effect is the
ratio of its two numbers (hexdrake.report.thesis). The claims built from checks are
hexdrake.report.primary's (the conclusions) and hexdrake.report.secondary' (every
other statement of the tables and their text).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexdrake.report.statistics import METRICS
from hexdrake.report.thesis import thesis_ratio

STRUCTURED = ("lsa", "sa", "sa_gp", "sa_th", "sa_lh")
ROUGHNESS_ORDER = ("flat", "bumps", "big_bumps", "rocks", "stairs")
SLOW_SPEED = 0.3

BY_CONSTRUCTION_SPEED = (
    "the generator's speed scales every planned velocity (Section 2.1.4): at 0.3 the same plan "
    "covers less ground per second and holds the legs up longer per metre"
)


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

    @property
    def other_terrain(self) -> str:
        return self.terrain_b or self.terrain_a

    def label(self) -> str:
        where = self.terrain_a if self.other_terrain == self.terrain_a else f"{self.terrain_a} vs {self.other_terrain}"
        speeds = "" if self.speed_a == self.speed_b == 1.0 else f" (speed {self.speed_a:g} vs {self.speed_b:g})"
        who = self.a if self.a == self.b else f"{self.a} vs {self.b}"
        return f"{self.metric}: {who} on {where}{speeds}"

    def thesis_ratio(self) -> float:
        return thesis_ratio(self.a, self.b, self.terrain_a, self.other_terrain, self.metric, self.speed_a, self.speed_b)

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
