"""The transfer matrix: the policies trained in Drake, walked in the engines they were not trained in.

From the same held-out grid evaluated once per engine (`python -m hexdrake.evaluate --physics E`, the same
policies, terrains, seeds and training runs), per policy and terrain:

  D in Drake        the cell's mean over its replicates (training runs; SA: the terrain seeds);
  D retained in E   mean D in E / mean D in Drake over the terrain seeds both grids walked, paired replicate by
                    replicate (the same training run's file, or SA's same terrain seed), with the paired
                    delta-method interval
                    (hexdrake.report.inference.paired_ratio_of_means) over those replicates;
  falls             the episodes that ended on the tilt limit, per engine, of the cell's episodes that every
                    engine holding the cell walked (the same file, terrain seed and observation-noise seed),
                    so that the counts share one denominator.

An engine's episodes may come in several grids (the Chapter-3 policies' and PPO's, whose Drake reference is
the PPO evaluation): `merge_grids` joins them, refusing an episode walked twice, and `transfer_grid_names` names
each grid's copy and run directory (`transfer_engine` reads the engine back).
`transfer_markdown` gives the table and, per engine, the structured policies' retained D beside the
end-to-end ones' (LUA and PPO's LUA: no movement generator between the network and the joints) -- the
simulator's form of the thesis's "safe to use on a real platform": does a walk survive physics it never saw?
`transfer_figure` draws the same matrix: one panel per engine, each cell's retained D on a log axis with its
interval.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hexdrake.report.inference import LogRatio, paired_ratio_of_means
from hexdrake.report.summary import UNTRAINED, summarize

#: The reference engine, the one the policies were trained in.
TRAINED_IN = "drake"
#: Policies whose network drives the joints directly, with no movement generator in between.
END_TO_END: tuple[str, ...] = ("lua", "ppo_lua")
#: The transfer matrix's plot, beside the report.
TRANSFER_FIGURE = "transfer.png"


def transfer_grid_names(engine: str, grids: Sequence[Sequence[dict]]) -> list[str]:
    """The name of each of an engine's transfer grids, as its report copy results_<name>.csv and its run directory
    runs/evaluation/<name> say it: transfer_<engine> for the first, then transfer_<engine>_ppo for a grid of PPO's
    policies only, else transfer_<engine>_<k> (k from 2)."""
    names = []
    for k, rows in enumerate(grids):
        if k == 0:
            names.append(f"transfer_{engine}")
        elif rows and all(str(r["policy"]).startswith("ppo_") for r in rows):
            names.append(f"transfer_{engine}_ppo")
        else:
            names.append(f"transfer_{engine}_{k + 1}")
    if len(set(names)) != len(names):
        raise ValueError(f"--transfer {engine}: two grids of PPO's policies; give one directory per kind of policy")
    return names


def transfer_engine(name: str) -> str:
    """The engine a transfer grid's name (`transfer_grid_names`, or its copy's stem results_<name>) is of."""
    return name.removeprefix("results_").removeprefix("transfer_").split("_")[0]


#: What makes two results rows the same episode, whichever engine walked it.
EPISODE_COLUMNS: tuple[str, ...] = ("policy", "terrain", "speed", "search_seed", "terrain_seed", "noise_seed")


def episode_key(row: dict) -> tuple:
    return tuple(row[c] for c in EPISODE_COLUMNS)


def merge_grids(engine: str, grids: Sequence[Sequence[dict]]) -> list[dict]:
    """The episodes of an engine's grids, one list; ValueError where two grids hold the same episode."""
    merged, seen = [], set()
    for rows in grids:
        for row in rows:
            key = (row["group"], *episode_key(row))
            if key in seen:
                raise ValueError(
                    f"--transfer {engine}: the episode {row['policy']} on {row['terrain']} (terrain seed "
                    f"{row['terrain_seed']}, training run {row['search_seed']}) is in two of its grids; give each "
                    "grid of other policies once"
                )
            seen.add(key)
            merged.append(row)
    return merged


def _paired(reference: dict, other: dict) -> tuple[list[float], list[float]]:
    """The D replicates of one cell in two engines, paired: by training run, or (SA) by terrain seed."""
    if any(run != UNTRAINED for run in reference["runs"]):
        runs = [r for r in sorted(reference["runs"]) if r in other["runs"]]
        return [other["runs"][r]["D"] for r in runs], [reference["runs"][r]["D"] for r in runs]
    a, b = other["per_run"].get(UNTRAINED, {}).get("D", {}), reference["per_run"][UNTRAINED]["D"]
    seeds = [s for s in sorted(b) if s in a]
    return [a[s] for s in seeds], [b[s] for s in seeds]


def transfer_table(engines: Mapping[str, Sequence[dict]]) -> list[dict]:
    """One entry per (policy, terrain) of the reference engine's grid: its D, and per other engine the retained D
    (a LogRatio of E over Drake), the pairs it rests on and the falls."""
    summaries = {engine: summarize(list(rows)) for engine, rows in engines.items()}
    # Drake's grid may hold more terrain seeds than another engine's: each comparison uses the seeds both walked.
    references = {}
    for engine, rows in engines.items():
        seeds = {(r["policy"], r["terrain"], r["terrain_seed"]) for r in rows}
        references[engine] = summarize(
            [r for r in engines[TRAINED_IN] if (r["policy"], r["terrain"], r["terrain_seed"]) in seeds]
        )
    episodes: dict[str, dict[tuple, dict[tuple, bool]]] = {engine: {} for engine in engines}
    for engine, rows in engines.items():
        for row in rows:
            if row["group"] == "grid":
                episodes[engine].setdefault((row["policy"], row["terrain"]), {})[episode_key(row)] = bool(row["fell"])
    reference = summaries[TRAINED_IN]
    table = []
    for (policy, terrain, speed), cell in reference.items():
        finite = [v for v in cell["replicates"]["D"] if math.isfinite(v)]
        entry = {
            "policy": policy,
            "terrain": terrain,
            "unit": cell["unit"],
            "D": float(np.mean(finite)) if finite else math.nan,
            "retained": {},
            "pairs": {},
            "of_means": {},
            **_falls({e: walked[(policy, terrain)] for e, walked in episodes.items() if (policy, terrain) in walked}),
        }
        for engine, summary in summaries.items():
            if engine == TRAINED_IN or (policy, terrain, speed) not in summary:
                continue
            a, b = _paired(references[engine][(policy, terrain, speed)], summary[(policy, terrain, speed)])
            entry["retained"][engine] = paired_ratio_of_means(a, b)
            entry["pairs"][engine] = len(a)
            entry.setdefault("of_means", {})[engine] = (
                float(np.mean(a)) / float(np.mean(b)) if len(a) and np.mean(b) != 0 else math.nan
            )
        table.append(entry)
    return table


def _falls(walked: Mapping[str, Mapping[tuple, bool]]) -> dict:
    """{"falls": engine -> falls, "fall_episodes": how many} over the episodes every engine in `walked` (engine ->
    episode -> fell) holds."""
    common = set.intersection(*(set(e) for e in walked.values())) if walked else set()
    return {
        "falls": {engine: sum(fell[k] for k in common) for engine, fell in walked.items()},
        "fall_episodes": len(common),
    }


def _ratio(value: LogRatio, of_means: float) -> str:
    """The retained D with its interval; without one (a single replicate, or means of other signs: a walk that
    went backwards) the plain ratio of the means, said so."""
    low, high = value.interval()
    if math.isfinite(low):
        return f"{value.ratio:.2f} [{low:.2f}, {high:.2f}]"
    if math.isfinite(value.ratio):
        return f"{value.ratio:.2f}"
    return f"{of_means:.2f} (no interval)" if math.isfinite(of_means) else "-"


def _falls_text(entry: dict, engines: list[str]) -> str:
    """ "2 / 29 / 47 of 50": each engine's falls (- where it did not walk the cell) of the common episodes."""
    if not entry["fall_episodes"]:
        return "-"
    counts = " / ".join(str(entry["falls"][e]) if e in entry["falls"] else "-" for e in engines)
    return f"{counts} of {entry['fall_episodes']}"


def transfer_markdown(engines: Mapping[str, Sequence[dict]]) -> str:
    """The transfer table and the structured-against-end-to-end lines (module docstring)."""
    table = transfer_table(engines)
    others = [e for e in engines if e != TRAINED_IN]
    lines = [
        "| policy | terrain | replicates | D in drake | "
        + " | ".join(f"D retained in {e} [95 %]" for e in others)
        + " | falls ("
        + " / ".join(engines)
        + ") of the episodes all walked |",
        "|" + " --- |" * (5 + len(others)),
    ]
    for entry in (e for e in table if e["retained"]):
        pairs = {e: entry["pairs"].get(e, 0) for e in others}
        lines.append(
            f"| {entry['policy']} | {entry['terrain']} | {entry['unit']} ({max(pairs.values(), default=0)})"
            f" | {entry['D']:.3g} | "
            + " | ".join(
                _ratio(entry["retained"][e], entry["of_means"][e]) if e in entry["retained"] else "-" for e in others
            )
            + " | "
            + _falls_text(entry, list(engines))
            + " |"
        )
    lines.append("")
    # A cell no other engine walked has no row: its grids were not given (PPO's, say, before they are walked).
    drake_only: dict[str, list[str]] = {}
    for entry in table:
        if not entry["retained"]:
            drake_only.setdefault(entry["policy"], []).append(entry["terrain"])
    if drake_only:
        cells = "; ".join(f"{policy} on {', '.join(terrains)}" for policy, terrains in drake_only.items())
        lines.append(
            f"- Walked in {TRAINED_IN} only, so not in the table (no {' or '.join(others)} grid holds them): {cells}."
        )
    for engine in others:
        groups = {"structured": [], "end-to-end": []}
        for entry in table:
            if entry["policy"] == "sa" or engine not in entry["retained"]:
                continue
            ratio = entry["retained"][engine].ratio
            ratio = ratio if math.isfinite(ratio) else entry["of_means"][engine]
            if math.isfinite(ratio):
                groups["end-to-end" if entry["policy"] in END_TO_END else "structured"].append(ratio)
        described = [
            f"the {name} policies' cells keep {np.median(v):.2f}x of their Drake D at the median "
            f"({min(v):.2f} to {max(v):.2f} over {len(v)} cells)"
            for name, v in groups.items()
            if v
        ]
        if described:
            lines.append(f"- In {engine}, " + "; ".join(described) + ".")
    return "\n".join(lines) + "\n"


def _retained_point(entry: dict, engine: str) -> tuple[float, float, float]:
    """(ratio, interval low, high) of a cell in `engine`; the plain ratio of the means and no interval where the
    paired one is undefined (NaN where neither is)."""
    value = entry["retained"][engine]
    low, high = value.interval()
    ratio = value.ratio if math.isfinite(value.ratio) else entry["of_means"][engine]
    return ratio, low, high


def transfer_figure(engines: Mapping[str, Sequence[dict]], path: Path) -> Path | None:
    """The transfer matrix at `path`: per other engine a panel, each (policy, terrain) cell's D retained there
    (engine / Drake, log axis) with its 95 % interval, the structured policies and the end-to-end ones in two
    colours, 1 (the walk kept) marked. None (and no file) when no cell has a positive ratio to draw."""
    table = transfer_table(engines)
    others = [e for e in engines if e != TRAINED_IN]
    cells = [entry for entry in table if any(e in entry["retained"] for e in others)]
    drawn = [(entry, e, *_retained_point(entry, e)) for entry in cells for e in others if e in entry["retained"]]
    positive = [ratio for *_, ratio, _, _ in drawn if math.isfinite(ratio) and ratio > 0]
    if not positive:
        return None
    figure = Figure(figsize=(4.0 * len(others) + 1.5, 0.28 * len(cells) + 1.4))
    axes = figure.subplots(1, len(others), sharey=True, squeeze=False)[0]
    labels = [f"{entry['policy']} / {entry['terrain']}" for entry in cells]
    # The points set the axis, at least 0.1x to 10x; an interval wider than that runs off the panel's edge.
    floor, ceiling = min(0.1, min(positive) / 2), max(10.0, max(positive) * 2)
    for panel, engine in zip(axes, others):
        for y, entry in enumerate(cells):
            if engine not in entry["retained"]:
                continue
            ratio, low, high = _retained_point(entry, engine)
            colour = "C3" if entry["policy"] in END_TO_END else "C0"
            if not (math.isfinite(ratio) and ratio > 0):
                panel.plot([floor], [y], marker="<", color=colour)  # walked backwards or not at all
                continue
            if math.isfinite(low) and math.isfinite(high):
                panel.plot([max(low, floor), high], [y, y], color=colour, lw=1.5, alpha=0.6)
            panel.plot([ratio], [y], marker="o", color=colour, ms=4)
        panel.axvline(1.0, color="0.4", lw=0.8, ls="--")
        panel.set_xscale("log")
        panel.set_xlim(floor / 1.2, ceiling)
        panel.set_title(f"D retained in {engine}", fontsize=9)
        panel.set_xlabel(f"{engine} / {TRAINED_IN}")
    axes[0].set_yticks(range(len(cells)), labels, fontsize=7)
    axes[0].set_ylim(len(cells) - 0.5, -0.5)
    axes[-1].plot([], [], "o", color="C0", label="structured")
    axes[-1].plot([], [], "o", color="C3", label="end-to-end")
    axes[-1].legend(loc="lower right", fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    return path
