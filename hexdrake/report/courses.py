"""The mixed-course section: the switched policies against each single policy and the oracle (one course walk each).

Read from the rows of hexdrake.experiment.courses. The unit of a comparison is a course: both policies walked it
with files of the same training runs and the same observation noise, each side's D is its mean over those runs
(`paired_d`; the runs on one course share its ground, so they are not independent pairs), and
`paired_ratio_of_means` over the courses removes what a course does to both. Claims, tested one-sided at the
report's ALPHA and worded like every verdict of the report (hexdrake.report.verdicts):

  switch_vs_best_single  the switcher's mean D above the best single policy's (the single file with the highest
                         mean D over every pair), which it should at least match;
  switch_vs_oracle       the switcher's mean D above 0.9 x the oracle's (within 10 % of switching on the truth).

The design's power is stated before the numbers: the smallest ratio the paired test detects at 80 % with these
pairs' spread. Per preset, the time the torso took to cross each segment of it says where a walk is lost, and the
active policy's confusion against the true segment says why; the switcher's extra time a segment over the best
single's is paired by segment (`paired_crossings`), so that a segment left uncrossed when the minute ran out
does not count as a loss, and the oracle's extra time on a preset the switcher loses says whose loss it is (the
bank's entry for that preset, or the estimate). The share of a preset's samples on its own policy has an
interval over the courses (`accuracy_intervals`): the course is the unit there, since every training run walks the
same ground and misreads the same stretches of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from hexdrake.contract.names import PRESET_NAMES
from hexdrake.experiment.courses import MAX_SEGMENTS_RECORDED, read_confusion
from hexdrake.report.inference import LogRatio, paired_ratio_of_means
from hexdrake.report.statistics import Summary
from hexdrake.report.verdicts import ALPHA, CONTRADICTED, OPPOSITE, REPRODUCED, UNDECIDED, UNTESTABLE
from hexdrake.world.terrain_classifier import confusion_markdown

ORACLE_SHARE = 0.9
#: The share of samples on each preset in which the active policy is that preset's that the switcher aims at.
ACCURACY_TARGET = 0.9
#: The plot of one switched walk the courses command draws (and the report links).
COURSE_FIGURE = "course.png"


def courses_command(rows: Sequence[dict], out: str) -> str:
    """The command that walks `rows`' evaluation again into `out`."""
    courses = len({int(r["course"]) for r in rows})
    seeds = " ".join(str(s) for s in sorted({int(r["search_seed"]) for r in rows}))
    seconds = float(rows[0]["seconds"])
    return (
        f"python -m hexdrake.courses --courses {courses} --seconds {seconds:g} --policy {rows[0]['policy']} "
        f"--search-seeds {seeds} --out {out}"
    )


def _by_pair(rows: Sequence[dict], variant: str, preset: str = "") -> dict[tuple[int, int], dict]:
    return {
        (int(r["course"]), int(r["search_seed"])): r
        for r in rows
        if r["variant"] == variant and (not preset or r["preset"] == preset)
    }


def paired_d(rows: Sequence[dict], a: tuple[str, str], b: tuple[str, str]) -> tuple[list[float], list[float]]:
    """Per course, the mean D of variant a and of variant b (each (variant, preset)) over the training runs both
    walked it with, in course order: the course is the unit, since the runs walk the same ground."""
    left, right = _by_pair(rows, *a), _by_pair(rows, *b)
    pairs = sorted(set(left) & set(right))
    courses = sorted({course for course, _ in pairs})
    return (
        [float(np.mean([left[p]["D"] for p in pairs if p[0] == c])) for c in courses],
        [float(np.mean([right[p]["D"] for p in pairs if p[0] == c])) for c in courses],
    )


def best_single(rows: Sequence[dict]) -> str:
    """The preset whose single file has the highest mean D over every pair."""
    means = {
        p: np.mean([float(r["D"]) for r in _by_pair(rows, "single", p).values()])
        for p in PRESET_NAMES
        if _by_pair(rows, "single", p)
    }
    return max(means, key=lambda p: means[p])


def verdict(ratio: LogRatio, threshold: float = 1.0) -> tuple[str, float, float]:
    """(verdict, one-sided p for, p against) of "ratio > threshold"."""
    if not ratio.testable:
        return UNTESTABLE, math.nan, math.nan
    shifted = LogRatio(ratio.estimate - math.log(threshold), ratio.se, ratio.df, ratio.n_a, ratio.n_b, ratio.test)
    p_for, p_against = shifted.p_greater(), shifted.p_less()
    if p_for < ALPHA:
        return REPRODUCED, p_for, p_against
    if p_against < ALPHA:
        return CONTRADICTED, p_for, p_against
    return (UNDECIDED if shifted.estimate > 0 else OPPOSITE), p_for, p_against


def crossing_seconds(rows: Sequence[dict], variant: str, preset: str = "") -> dict[str, list[float]]:
    """Per preset, the seconds each walk of `variant` took to cross each segment of that preset (NaN: not crossed;
    segments the walk never reached are left out)."""
    out: dict[str, list[float]] = {p: [] for p in PRESET_NAMES}
    for r in rows:
        if r["variant"] != variant or (preset and r["preset"] != preset):
            continue
        entered = 0.0
        for k in range(min(int(r["segments"]), MAX_SEGMENTS_RECORDED)):
            crossed = float(r[f"crossing_{k}"])
            out[str(r[f"segment_{k}"])].append(crossed - entered if math.isfinite(crossed) else math.nan)
            if not math.isfinite(crossed):
                break
            entered = crossed
    return out


def paired_crossings(
    rows: Sequence[dict], a: tuple[str, str], b: tuple[str, str]
) -> dict[str, list[tuple[float, float]]]:
    """Per preset, (seconds of a, seconds of b) to cross the same segment of the same course with files of the same
    training run, over the segments both walks crossed (variants as (variant, preset))."""
    left, right = _by_pair(rows, *a), _by_pair(rows, *b)
    out: dict[str, list[tuple[float, float]]] = {p: [] for p in PRESET_NAMES}
    for pair in sorted(set(left) & set(right)):
        entered = [0.0, 0.0]
        for k in range(min(int(left[pair]["segments"]), MAX_SEGMENTS_RECORDED)):
            crossed = [float(left[pair][f"crossing_{k}"]), float(right[pair][f"crossing_{k}"])]
            if not all(math.isfinite(c) for c in crossed):
                break
            out[str(left[pair][f"segment_{k}"])].append((crossed[0] - entered[0], crossed[1] - entered[1]))
            entered = crossed
    return out


def _mean_text(values: Sequence[float]) -> str:
    crossed = [v for v in values if math.isfinite(v)]
    if not values:
        return "-"
    return f"{np.mean(crossed):.1f} s ({len(crossed)}/{len(values)})" if crossed else f"none of {len(values)}"


def courses_markdown(rows: Sequence[dict]) -> str:
    """The section's markdown: the design and its power, the table of walks, the claims, the segments, the
    estimate's confusion."""
    courses = sorted({int(r["course"]) for r in rows})
    runs = sorted({int(r["search_seed"]) for r in rows})
    seconds = sorted({float(r["seconds"]) for r in rows})
    best = best_single(rows)
    switch_best = paired_ratio_of_means(*paired_d(rows, ("switch", ""), ("single", best)))
    switch_oracle = paired_ratio_of_means(*paired_d(rows, ("switch", ""), ("oracle", "")))
    steered = {int(r["steered"]) for r in rows}
    how = (
        ", held on the centre line by the course following (hexdrake.control.steering)"
        if steered == {1}
        else ", not steered (the command as given)"
        if steered == {0}
        else ", some steered and some not"
    )
    lines = [
        f"Held-out courses {courses[0]}-{courses[-1]} ({len(courses)}), one {seconds[0]:g} s walk each per "
        f"training run ({', '.join(str(r) for r in runs)}){how}: {rows[0]['policy']}'s file of each preset "
        "walked over the whole course (single), the bank of them switched on the terrain estimate (switch) and on "
        "the true segment (oracle). Comparisons pair the same course (D averaged over its training runs); before "
        "the numbers, "
        f"the design detects (one-sided, alpha {ALPHA:g}, 80 %) a ratio of "
        f"{switch_best.minimum_detectable(ALPHA):.2f} against the best single and "
        f"{switch_oracle.minimum_detectable(ALPHA):.2f} against the oracle.",
        "",
        "| walk | D x 1000 | S_d | P_d | distance m | falls | off the side | switches |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    variants = [("switch", ""), ("oracle", "")] + [("single", p) for p in PRESET_NAMES]
    for variant, preset in variants:
        walks = list(_by_pair(rows, variant, preset).values())
        if not walks:
            continue
        per_run = [np.mean([float(w["D"]) for w in walks if int(w["search_seed"]) == r]) for r in runs]
        spread = f" ± {np.std(per_run, ddof=1) * 1000:.2f}" if len(per_run) > 1 else ""
        name = f"{variant} ({preset})" if preset else variant
        lines.append(
            f"| {name}{' (best single)' if preset == best else ''} | "
            f"{np.mean([float(w['D']) for w in walks]) * 1000:.2f}{spread} | "
            f"{np.nanmean([float(w['S_d']) for w in walks]):.4g} | "
            f"{np.nanmean([float(w['P_d']) for w in walks]):.4g} | "
            f"{np.mean([float(w['distance']) for w in walks]):.2f} | "
            f"{np.mean([int(w['fell']) for w in walks]):.2f} | "
            f"{np.mean([int(w['off_course']) for w in walks]):.2f} | "
            f"{np.mean([int(w['switches']) for w in walks]):.1f} |"
        )
    lines += [
        "",
        "D's ± is the standard deviation over the training runs' means over the courses; falls and off "
        "the side are shares of the walks (off the side: the torso so near the course's edge that a middle "
        "leg's range centre was past it, over the end of the ground).",
        "",
        "| claim | ratio [95 %] | p | verdict |",
        "| --- | --- | --- | --- |",
    ]
    for name, ratio, threshold in (
        ("switch's D above the best single's", switch_best, 1.0),
        (f"switch's D above {ORACLE_SHARE:g} x the oracle's", switch_oracle, ORACLE_SHARE),
    ):
        kind, p_for, p_against = verdict(ratio, threshold)
        low, high = ratio.interval()
        p = p_against if kind == CONTRADICTED else p_for
        lines.append(f"| {name} | {ratio.ratio:.3f} [{low:.3f}, {high:.3f}] | {p:.3g} | {kind} |")
    lines += [
        "",
        "Seconds to cross a segment of each preset (crossed / reached):",
        "",
        f"| preset | switch | oracle | single ({best}) |",
        "| --- | --- | --- | --- |",
    ]
    times = {v: crossing_seconds(rows, v, p) for v, p in (("switch", ""), ("oracle", ""), ("single", best))}
    for preset in PRESET_NAMES:
        lines.append(f"| {preset} | " + " | ".join(_mean_text(times[v][preset]) for v in times) + " |")
    estimate = sum(
        (read_confusion(r["estimate_confusion"]) for r in rows if r["variant"] == "switch"),
        np.zeros((len(PRESET_NAMES),) * 2, dtype=np.int64),
    )
    active = sum(
        (read_confusion(r["active_confusion"]) for r in rows if r["variant"] == "switch"),
        np.zeros((len(PRESET_NAMES),) * 2, dtype=np.int64),
    )
    lines += [
        "",
        "The estimate against the true segment under the torso, over the switched walks' samples (every "
        "0.1 s, off the start pad), in % of each row; then the active policy after the hysteresis:",
        "",
        confusion_markdown(estimate, "samples"),
        confusion_markdown(active, "samples"),
        accuracy_sentence(active, accuracy_intervals(rows)),
        "",
        slower_sentence(
            paired_crossings(rows, ("switch", ""), ("single", best)),
            best,
            active,
            paired_crossings(rows, ("oracle", ""), ("single", best)),
        ),
    ]
    return "\n".join(lines)


def slower_sentence(
    pairs: dict[str, list[tuple[float, float]]],
    best: str,
    active: np.ndarray,
    oracle_pairs: dict[str, list[tuple[float, float]]] | None = None,
) -> str:
    """Where the switcher loses time to the best single policy: per preset, the mean extra seconds it takes to cross
    the same segments (`paired_crossings`: switch, single) with a 95 % t interval over them; a preset is lost where
    the interval lies above 0, gained where below, with the share of the switcher's samples there on that preset's
    own policy. For a lost preset, the oracle's extra seconds over the same single (`oracle_pairs`, where given)
    say whose loss it is: the oracle runs that preset's own policy on it throughout, so if it loses too, the bank's
    entry is slower there than the best single, not the estimate wrong."""
    differences, lost, gained = [], [], []
    for k, preset in enumerate(PRESET_NAMES):
        extra = Summary.of([mine - theirs for mine, theirs in pairs.get(preset, [])])
        if extra.n < 2:
            continue
        differences.append(f"{preset} {extra.mean:+.1f} [{_bound(extra.low)}, {_bound(extra.high)}] ({extra.n})")
        total = int(active[k].sum())
        own = f", on the {preset} policy in {100 * active[k, k] / total:.0f} % of its samples there" if total else ""
        if extra.low > 0:
            lost.append(f"{preset} ({extra.mean:.1f} s a segment{own}{_whose_loss(preset, best, oracle_pairs)})")
        elif extra.high < 0:
            gained.append(preset)
    if not differences:
        return f"No preset has two segments that both the switcher and the best single ({best}) crossed."
    head = (
        f"Crossing the same segments as the best single ({best}), paired by course, training run and segment, "
        f"the switcher's extra seconds a segment [95 %] (segments both crossed): {'; '.join(differences)}."
    )
    verdict = (
        f" The switcher loses time on {'; '.join(lost)}" if lost else " The switcher loses time on no preset"
    ) + (f" and gains it on {_and(gained)}." if gained else ".")
    return head + verdict


def _bound(value: float) -> str:
    """An interval's bound in signed seconds to 0.1 s; to 0.01 s where 0.1 s would round it to zero, so that a
    bound on the far side of 0 does not read as 0."""
    return f"{value:+.2f}" if 0 < abs(value) < 0.05 else f"{value:+.1f}"


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _whose_loss(preset: str, best: str, oracle_pairs: dict[str, list[tuple[float, float]]] | None) -> str:
    """The clause on whether the oracle loses the same time on `preset` (slower_sentence)."""
    extra = Summary.of([mine - theirs for mine, theirs in (oracle_pairs or {}).get(preset, [])])
    if extra.n < 2:
        return ""
    numbers = f"{extra.mean:+.1f} s [{_bound(extra.low)}, {_bound(extra.high)}]"
    if extra.low > 0:
        return f"; the oracle loses there too, {numbers}: the {preset} policy is slower on it than the {best} policy"
    return f"; the oracle does not, {numbers}: the loss is the estimate's"


def accuracy_intervals(rows: Sequence[dict]) -> dict[str, tuple[float, float, int]]:
    """Per preset, (low, high, courses): the 95 % interval of the share of its samples on its own policy over the
    switched walks' courses. Each course's samples of every training run are pooled (the runs walk the same
    ground); the share is the ratio estimator sum(a_c) / sum(n_c) over the courses c, its standard error the
    cluster (linearised) one, sqrt(m / (m - 1) * sum((a_c - share n_c)^2)) / sum(n_c), with Student's t at m - 1
    degrees of freedom and the bounds clipped to [0, 1]. A preset met on fewer than two courses gets none."""
    by_course: dict[int, np.ndarray] = {}
    for r in rows:
        if r["variant"] == "switch":
            course = int(r["course"])
            by_course[course] = by_course.get(course, 0) + read_confusion(r["active_confusion"])
    out: dict[str, tuple[float, float, int]] = {}
    for k, name in enumerate(PRESET_NAMES):
        own = np.array([float(m[k, k]) for m in by_course.values() if m[k].sum()])
        samples = np.array([float(m[k].sum()) for m in by_course.values() if m[k].sum()])
        courses = len(samples)
        if courses < 2:
            continue
        share = own.sum() / samples.sum()
        se = math.sqrt(courses / (courses - 1) * float(np.sum((own - share * samples) ** 2))) / samples.sum()
        half = float(stats.t.ppf(0.975, courses - 1)) * se
        out[name] = (max(share - half, 0.0), min(share + half, 1.0), courses)
    return out


def accuracy_sentence(active: np.ndarray, intervals: dict[str, tuple[float, float, int]] | None = None) -> str:
    """Which presets the active policy matches in at least ACCURACY_TARGET of their samples, and by how many points
    each other preset falls short, whether its interval over the courses (`accuracy_intervals`, where given) lies
    wholly below the target, and which preset it is taken for most."""
    intervals = intervals or {}

    def bounds(name: str) -> str:
        if name not in intervals:
            return ""
        low, high, _ = intervals[name]
        return f" [{100 * low:.1f}, {100 * high:.1f}]"

    met, short = [], []
    for k, name in enumerate(PRESET_NAMES):
        total = int(active[k].sum())
        if not total:
            continue
        share = active[k, k] / total
        if share >= ACCURACY_TARGET:
            met.append(f"{name} ({100 * share:.0f} %{bounds(name)})")
            continue
        others = [(active[k, j], PRESET_NAMES[j]) for j in range(len(PRESET_NAMES)) if j != k]
        count, taken_for = max(others)
        below = name in intervals and intervals[name][1] < ACCURACY_TARGET
        # One decimal: 89.6 % must not read as "90 %, 0 points short".
        short.append(
            f"{name} {100 * share:.1f} %{bounds(name)}, {100 * (ACCURACY_TARGET - share):.1f} points short"
            f"{', the whole interval below the target' if below else ''} "
            f"({100 * count / total:.0f} % of its samples run the {taken_for} policy)"
        )
    target = f"{100 * ACCURACY_TARGET:.0f} %"
    over = " (95 % intervals over the courses that reach it, each course's walks pooled)" if intervals else ""
    parts = [f"Against the target of {target} of each preset's samples on its own policy{over}:"]
    parts.append(f"met on {', '.join(met)}" if met else "met on none")
    parts.append(f"short on {'; '.join(short)}." if short else "and on every preset.")
    return parts[0] + " " + parts[1] + ("; " if short else " ") + parts[2]


def course_figure(trace: np.ndarray, segments: Sequence[tuple[str, float, float]], path: Path) -> Path:
    """One switched walk along x: the true segments shaded, the estimate and the active policy as steps."""
    figure = Figure(figsize=(8, 3))
    axes = figure.add_subplot()
    for name, start, end in segments:
        axes.axvspan(start, end, color=f"C{PRESET_NAMES.index(name)}", alpha=0.15, lw=0)
        axes.text(0.5 * (start + end), len(PRESET_NAMES) - 0.75, name, ha="center", fontsize=8, clip_on=True)
    axes.step(trace[:, 1], trace[:, 2], where="post", label="estimate", lw=1)
    axes.step(trace[:, 1], trace[:, 3], where="post", label="active policy", lw=2, alpha=0.7)
    axes.set_yticks(range(len(PRESET_NAMES)), PRESET_NAMES)
    axes.set_ylim(-0.5, len(PRESET_NAMES) - 0.5)
    axes.set_xlabel("torso x (m)")
    axes.set_xlim(0.0, max(float(trace[:, 1].max()) + 0.1, 0.5))
    axes.legend(loc="lower right", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    return path
