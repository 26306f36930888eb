"""Episodes replayed as Meshcat HTML from their results.csv rows: a success and a failure of the structured
algorithm, and the walks of the transfer grids that exist in one engine only (the same file and terrain seed
walked in Drake and in another engine, one of the two going nowhere), each in both engines."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from hexdrake.experiment.episodes import parameters_of_row, walk_of_row
from hexdrake.report.claims import STRUCTURED
from hexdrake.report.transfer import episode_key
from hexdrake.simulation.replay import record_episode


def pick_replays(rows: list[dict]) -> dict[str, dict]:
    """A success and a failure of the structured algorithm: its longest walk on rough ground and its shortest."""
    structured = [r for r in rows if r["group"] == "grid" and r["policy"] in STRUCTURED and not r["error"]]
    rough = [r for r in structured if r["terrain"] != "flat"] or structured
    if not structured:
        return {}
    return {
        "success": max(rough, key=lambda r: r["distance"]),
        "failure": min(structured, key=lambda r: (r["distance"], -r["fell"])),
    }


def replay_file_name(label: str, row: dict) -> str:
    """The HTML replay's file name of a results.csv row's episode, labelled `label` ("success", "failure")."""
    run = f"_s{row['search_seed']}" if row["search_seed"] >= 0 else ""
    return f"{label}_{row['policy']}_{row['terrain']}{run}_seed{row['terrain_seed']}.html"


def record_replays(rows: list[dict], directory: Path) -> dict[str, tuple[dict, Path]]:
    """Meshcat HTML replays of `pick_replays`' episodes (the same settings as their results.csv rows)."""
    out = {}
    directory.mkdir(parents=True, exist_ok=True)
    for label, row in pick_replays(rows).items():
        walk, theta = walk_of_row(row), parameters_of_row(row)
        path = directory / replay_file_name(label, row)
        out[label] = (row, record_episode(walk, theta, path, noise_seed=row["noise_seed"]))
    return out


#: A walk exists in one engine only when it covers at least this far (m) there ...
ONE_ENGINE_WALK = 0.1
#: ... and the same episode in the other engine covers less than this share of it.
ONE_ENGINE_SHARE = 0.25


def pick_one_engine_walks(
    reference: list[dict], engines: Mapping[str, list[dict]], per_engine: int = 2
) -> list[tuple[dict, dict]]:
    """Per other engine, up to `per_engine` episodes whose walk exists in one engine only (`ONE_ENGINE_WALK`,
    `ONE_ENGINE_SHARE`): (the reference engine's row, the other engine's row) of the same episode
    (hexdrake.report.transfer.episode_key), the longest walks first and one per policy."""
    walked = {episode_key(r): r for r in reference if r["group"] == "grid" and not r["error"]}
    pairs = []
    for rows in engines.values():
        found = []
        for row in rows:
            there = walked.get(episode_key(row))
            if row["group"] != "grid" or row["error"] or there is None:
                continue
            longer, shorter = max(there["distance"], row["distance"]), min(there["distance"], row["distance"])
            if longer >= ONE_ENGINE_WALK and shorter < ONE_ENGINE_SHARE * longer:
                found.append((longer, there, row))
        policies = set()
        for _, there, row in sorted(found, key=lambda item: -item[0]):
            if row["policy"] not in policies and len(policies) < per_engine:
                policies.add(row["policy"])
                pairs.append((there, row))
    return pairs


def record_one_engine_walks(
    reference: list[dict], engines: Mapping[str, list[dict]], directory: Path
) -> list[tuple[str, dict, Path]]:
    """Both engines' replays of each of `pick_one_engine_walks`' episodes: (label "one engine only, in E", the
    row, its replay), each replay once."""
    out: dict[Path, tuple[str, dict, Path]] = {}
    directory.mkdir(parents=True, exist_ok=True)
    for pair in pick_one_engine_walks(reference, engines):
        for row in pair:
            path = directory / replay_file_name(f"one_engine_{row['physics']}", row)
            if path not in out:
                replay = record_episode(walk_of_row(row), parameters_of_row(row), path, noise_seed=row["noise_seed"])
                out[path] = (f"one engine only, in {row['physics']}", row, replay)
    return list(out.values())


#: Where the report's commands record the replays of the walks that exist in one engine only.
ONE_ENGINE_REPLAYS = "runs/replays"


def one_engine_walks_markdown(pairs: list[tuple[dict, dict]]) -> str:
    """The walks of `pick_one_engine_walks` as a list in the transfer section, each engine's episode with the
    command that records its replay (into `ONE_ENGINE_REPLAYS`; `--replays` records them all)."""
    if not pairs:
        return (
            f"No walk of these grids exists in one engine only (at least {ONE_ENGINE_WALK:g} m in one engine, "
            f"under {ONE_ENGINE_SHARE:.0%} of that in the other).\n"
        )
    lines = [
        f"Walks that exist in one engine only (at least {ONE_ENGINE_WALK:g} m in one engine, under "
        f"{ONE_ENGINE_SHARE:.0%} of that in the other; the longest first, one per policy and engine), each "
        "engine's episode with the command that records its replay:",
        "",
    ]
    for there, row in pairs:
        run = f", run s{row['search_seed']}" if row["search_seed"] >= 0 else ""
        lines.append(
            f"- {row['policy']} on {row['terrain']}{run}, terrain seed {row['terrain_seed']}: "
            f"{there['physics']} {there['distance']:.3f} m, {row['physics']} {row['distance']:.3f} m"
        )
        for episode in (there, row):
            name = replay_file_name(f"one_engine_{episode['physics']}", episode)
            lines.append(f"  - `{episode['command']} --record {ONE_ENGINE_REPLAYS}/{name}`")
    return "\n".join(lines) + "\n"


def replays_markdown(replays: list[tuple[str, dict, Path]], report: Path) -> str:
    """The replays section: each (label, results row, replay file) with the command that rebuilds it."""
    intro = "Generated by `--replays` (5 MB each, not committed); the command after each rebuilds it."
    if any(label.startswith("one engine only") for label, _, _ in replays):
        intro += (
            f" A walk of the transfer grids that exists in one engine only (at least {ONE_ENGINE_WALK:g} m "
            f"there, under {ONE_ENGINE_SHARE:.0%} of that in the other) is replayed in both."
        )
    lines = ["## Replays", "", intro, ""]
    for label, row, path in replays:
        rel = Path(os.path.relpath(path.resolve(), report.parent.resolve())).as_posix()
        lines.append(
            f"- {label}: [{row['policy']} on {row['terrain']}, seed {row['terrain_seed']}]({rel}) -- "
            f"{row['distance']:.3f} m in {row['seconds']:g} s, {row['termination']} "
            f"(`{row['command']} --record {path.as_posix()}`)"
        )
    return "\n".join(lines) + "\n"
