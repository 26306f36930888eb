"""The primary family: the thesis's conclusions, each one claim as the thesis states it, declared before any result.

Every claim is a conjunction of comparisons ("a is better than b": larger D, S_d closer to
0, smaller P_d), judged by intersection-union (hexdrake.report.verdicts): it holds when
every comparison in it does. Its sources are Chapter 5 (Conclusion) and the summary
statements of Chapters 3 and 4. A claim that follows from the method is labelled by
construction and not counted; a claim the shipped files cannot test says why.

The comparisons of these claims are the report's conclusions; every other comparison
(hexdrake.report.claims) is secondary: its own family, shown, never counted.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from hexdrake.report.claims import BY_CONSTRUCTION_SPEED, ROUGHNESS_ORDER, SLOW_SPEED, STRUCTURED, Check
from hexdrake.report.thesis import thesis_ratio

TERRAINS = ROUGHNESS_ORDER
BY_CONSTRUCTION_CALIBRATION = (
    "the presets were calibrated so that SA keeps the thesis's share of its flat-ground "
    "D on each terrain (hexdrake.world.terrain), which orders SA's D by roughness"
)
BY_CONSTRUCTION_FIRST_GENERATION = (
    "the movement generator walks whatever its networks output, so every structured "
    "candidate of the first generation already walks"
)
#: The metric of a comparison read from the training logs (the best training D at equal experience).
LEARNING_METRIC = "training D at equal experience"
#: Why the training-speed claim has no test where LUA's runs ship no training episodes.
UNTESTABLE_SHAPED_LOG = (
    "LUA's training logs record its shaped reward, not D, and not every LUA run ships its training episodes "
    "(<name>.episodes.csv; `python -m hexdrake.experiment --part episodes` reruns them), so D at equal experience "
    "cannot be read for LUA"
)
#: The keys of the two claims about training (the report's training section names them).
FIRST_ITERATIONS = "LSA walks from the first iterations"
TRAINS_FASTER = "structured trains faster than LUA"
#: The learned structured policies, each against LUA in the training-speed claim.
LEARNED_STRUCTURED: tuple[str, ...] = ("sa_gp", "sa_th", "sa_lh", "lsa")


@dataclass(frozen=True)
class LearningComparison:
    """From the training logs: a's best training D against b's at equal training experience (episodes), per run."""

    a: str
    b: str
    terrain: str

    def label(self) -> str:
        return f"training D at equal experience: {self.a} vs {self.b} on {self.terrain}"


@dataclass(frozen=True)
class Claim:
    """One conclusion of the thesis: `statement` (its words) from `source`, held when every comparison in
    `comparisons` (and `learning`) has a better than b; `by_construction` / `untestable` say why it is not counted."""

    key: str
    statement: str
    source: str
    comparisons: tuple[Check, ...] = ()
    learning: tuple[LearningComparison, ...] = ()
    by_construction: str = ""
    untestable: str = ""
    #: What the claim lacks when some of its comparisons cannot be judged (its verdict then says so).
    missing_data: str = ""

    @property
    def counted(self) -> bool:
        return not self.by_construction and not self.untestable

    def size(self) -> int:
        return len(self.comparisons) + len(self.learning)


def _better(key: str, a: str, b: str, terrain: str, metric: str, terrain_b: str = "", speed: float = 1.0) -> Check:
    return Check(key, "", a, b, terrain, metric, terrain_b=terrain_b, speed_a=speed, speed_b=speed)


def _rougher_pairs() -> list[tuple[str, str]]:
    return list(zip(TERRAINS[:-1], TERRAINS[1:]))


def primary_claims() -> list[Claim]:
    """The primary family, in the order the report lists it (P1, P2, ...). A comparison an earlier claim already
    makes is judged there only: a later claim leaves it out and names the claim that has it, so that no comparison
    is judged twice and the statement holds when its claim and those named do."""
    return _without_repeats(_claims())


def _without_repeats(claims: list[Claim]) -> list[Claim]:
    owner: dict[tuple, int] = {}
    out = []
    for k, claim in enumerate(claims, 1):
        kept, elsewhere = [], set()
        for check in claim.comparisons:
            key = comparison_key(check)
            if key in owner:
                elsewhere.add(owner[key])
            else:
                owner[key] = k
                kept.append(check)
        statement = claim.statement
        if elsewhere:
            statement += (
                " (its comparisons also in " + ", ".join(f"P{j}" for j in sorted(elsewhere)) + " are judged there)"
            )
        out.append(dataclasses.replace(claim, statement=statement, comparisons=tuple(kept)))
    return out


def _claims() -> list[Claim]:
    claims = [
        Claim(
            "LSA beats SA everywhere",
            "The results show that the proposed LSA performed better than SA on all terrains.",
            "Chapter 5",
            tuple(_better("lsa>sa", "lsa", "sa", t, "D") for t in TERRAINS),
        ),
        Claim(
            "structured smoother than LUA",
            "The structured approaches were much smoother and more natural looking than LUA.",
            "Chapter 5",
            tuple(_better("smooth", p, "lua", t, "S_d") for t in TERRAINS for p in STRUCTURED),
        ),
        Claim(
            "learned variants beat SA",
            "In general, LSA and all its variants were able to perform better than "
            "SA (on rough ground, where the thesis's own numbers have the variant ahead).",
            "Chapter 4",
            tuple(
                _better("variants>sa", p, "sa", t, "D")
                for t in TERRAINS[1:]
                for p in ("sa_gp", "sa_th", "sa_lh")
                if thesis_ratio(p, "sa", t, t, "D") > 1.0
            ),
        ),
        Claim(
            "LUA best on smooth ground",
            "The LUA performed best on smoother terrains (flat and bumps, Tables 3.2 and 3.3).",
            "Chapter 5",
            tuple(_better("lua best", "lua", p, t, "D") for t in ("flat", "bumps") for p in STRUCTURED),
        ),
        Claim(
            "LUA most power-efficient on flat",
            "[LUA] was able to generate very fast and power-efficient locomotion (the lowest P_d on flat, Table 3.2).",
            "Chapter 5",
            tuple(_better("lua P_d", "lua", p, "flat", "P_d") for p in STRUCTURED),
        ),
        Claim(
            "LUA below every structured policy on rocks",
            "On the roughest terrain the LUA performance dropped below all structured approaches.",
            "Chapter 4",
            tuple(_better("rocks", p, "lua", "rocks", "D") for p in STRUCTURED),
        ),
        Claim(
            "SA+LH beats SA on stairs",
            "The SA failed on stairs due to the low default leg lifting height ... and was outperformed by the SA+LH.",
            "Chapter 5",
            (_better("stairs", "sa_lh", "sa", "stairs", "D"),),
        ),
        Claim(
            "SA+LH best on stairs in every score",
            "The results show that SA+LH performed the best in all aspects (D, S_d and P_d on the stairs).",
            "Section 3.5",
            tuple(
                _better("stairs best", "sa_lh", p, "stairs", m)
                for m in ("D", "S_d", "P_d")
                for p in ("lua", "lsa", "sa", "sa_gp", "sa_th")
            ),
        ),
        Claim(
            "LSA below SA+LH on stairs, learning slower",
            "LSA did not perform as well as SA+LH, even though it "
            "has the same ability. This was because a higher number of parameters resulted in slower learning.",
            "Chapter 4",
            (_better("lsa<sa_lh", "sa_lh", "lsa", "stairs", "D"),),
            learning=(LearningComparison("sa_lh", "lsa", "stairs"),),
        ),
        Claim(
            "SA+GP beats SA on flat",
            "SA+GP managed to outperform the SA (at both speeds, Tables 3.1 and 3.2).",
            "Chapter 4",
            tuple(_better("gp>sa", "sa_gp", "sa", "flat", "D", speed=v) for v in (SLOW_SPEED, 1.0)),
        ),
        Claim(
            "SA+GP best structured on flat",
            "In the case of the speed equal to 1.0, it even outperformed all "
            "other structured approaches by a great margin.",
            "Chapter 4",
            tuple(_better("gp best", "sa_gp", p, "flat", "D") for p in ("lsa", "sa", "sa_th", "sa_lh")),
        ),
        Claim(
            "SA+TH beats SA on flat",
            "The third assumption [SA+TH about the same as SA] was also incorrect: "
            "SA+TH learned to mitigate negative factors.",
            "Chapter 4",
            (_better("th>sa", "sa_th", "sa", "flat", "D"),),
        ),
        Claim(
            "SA+LH beats SA on flat",
            "The fourth assumption was verified. SA+LH was able to improve the movement generator.",
            "Chapter 4",
            (_better("lh>sa", "sa_lh", "sa", "flat", "D"),),
        ),
        Claim(
            "rougher is harder for LSA",
            "With increasing roughness, the distance reached decreased, the "
            "smoothness per distance decreased, and the power consumption per distance increased (LSA).",
            "Chapter 4",
            tuple(
                _better("rough lsa", "lsa", "lsa", milder, m, terrain_b=rougher)
                for m in ("D", "S_d", "P_d")
                for milder, rougher in _rougher_pairs()
            ),
        ),
        Claim(
            "rougher is less smooth and costlier for SA",
            "... the smoothness per distance decreased, and the power consumption per distance increased (SA).",
            "Chapter 4",
            tuple(
                _better("rough sa", "sa", "sa", milder, m, terrain_b=rougher)
                for m in ("S_d", "P_d")
                for milder, rougher in _rougher_pairs()
            ),
        ),
        Claim(
            "rougher is shorter for SA",
            "... the distance reached decreased (SA).",
            "Chapter 4",
            tuple(
                _better("rough sa D", "sa", "sa", milder, "D", terrain_b=rougher)
                for milder, rougher in _rougher_pairs()
            ),
            by_construction=BY_CONSTRUCTION_CALIBRATION,
        ),
        Claim(
            "faster generator: further and cheaper, less smooth",
            "The structured algorithms moved faster, which "
            "had a positive effect on the distance reached and the power consumption per distance and a negative "
            "effect on the smoothness.",
            "Section 3.1",
            by_construction=BY_CONSTRUCTION_SPEED,
        ),
        Claim(
            "LSA walks from the first iterations",
            "LSA was able to learn basic locomotion even during the first few iterations.",
            "Chapter 5",
            by_construction=BY_CONSTRUCTION_FIRST_GENERATION,
        ),
        Claim(
            "structured trains faster than LUA",
            "Structured algorithms also trained faster and did not require reward shaping to achieve these results.",
            "Chapter 4",
            learning=tuple(LearningComparison(p, "lua", t) for p in LEARNED_STRUCTURED for t in TERRAINS),
            missing_data=UNTESTABLE_SHAPED_LOG,
        ),
    ]
    by_key = {c.key: c for c in claims}
    return [by_key[key] for key in CLAIM_ORDER]


#: The report's order: Chapter 5's conclusions, then Chapter 4's, then the summaries of Chapter 3's sections; where
#: two claims share a comparison, the earlier judges it.
CLAIM_ORDER: tuple[str, ...] = (
    "LSA beats SA everywhere",
    "structured smoother than LUA",
    "LUA best on smooth ground",
    "LUA most power-efficient on flat",
    "SA+LH beats SA on stairs",
    "LSA walks from the first iterations",
    "learned variants beat SA",
    "LUA below every structured policy on rocks",
    "SA+GP beats SA on flat",
    "SA+GP best structured on flat",
    "SA+TH beats SA on flat",
    "SA+LH beats SA on flat",
    "LSA below SA+LH on stairs, learning slower",
    "rougher is harder for LSA",
    "rougher is less smooth and costlier for SA",
    "rougher is shorter for SA",
    "structured trains faster than LUA",
    "SA+LH best on stairs in every score",
    "faster generator: further and cheaper, less smooth",
)


def claim_number(key: str) -> str:
    """The report's label of the claim `key` ("P6")."""
    return f"P{CLAIM_ORDER.index(key) + 1}"


def primary_comparisons() -> set[tuple]:
    """The comparisons the primary claims are made of, as `comparison_key`s (the secondary family leaves them out)."""
    return {comparison_key(c) for claim in primary_claims() for c in claim.comparisons}


def comparison_key(check: Check) -> tuple:
    """What makes two checks the same comparison, whichever way round and whatever their wording."""
    a = (check.a, check.terrain_a, check.speed_a)
    b = (check.b, check.other_terrain, check.speed_b)
    return (check.metric,) + tuple(sorted((a, b)))
