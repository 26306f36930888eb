"""A grid's episodes as `results.csv` (one row per episode, RESULT_COLUMNS) and their per-cell summary.

Every number of the report is recomputed from a row's episode sums (d, acc_sum,
power_sum, samples; Eq. 2.26-2.29), pooled per terrain seed
(hexdrake.experiment.statistics), never from a stored mean.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path

import numpy as np

from hexdrake.common.files import atomic_write_text, read_bounded
from hexdrake.experiment.statistics import METRICS, Summary, seed_scores
from hexdrake.scoring.evaluator import planned_samples
from hexdrake.simulation.diagram import WalkConfig

#: The largest results.csv read (a full campaign's grid is about 0.3 MB).
MAX_RESULTS_BYTES = 100_000_000

RESULT_COLUMNS = ("group", "policy", "terrain", "speed", "terrain_seed", "noise_seed", "seconds", "physics",
                  "search_seed", "params", "params_sha256", "D", "S_d", "P_d", "distance", "fell", "termination",
                  "error", "d", "acc_sum", "power_sum", "samples", "command")



def write_results_csv(rows: list[dict], path: Path) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(RESULT_COLUMNS))
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_text(path, buffer.getvalue())


def read_results_csv(path: Path) -> list[dict]:
    """The rows of a results.csv, numbers as numbers; ValueError naming the file, the line and the column of
    anything that is not a grid's results (a missing column, no episodes, a value that is not a number)."""
    numeric = {"speed", "seconds", "D", "S_d", "P_d", "distance", "d", "acc_sum", "power_sum", "samples"}
    integer = {"terrain_seed", "noise_seed", "fell", "search_seed"}
    text = read_bounded(path, "results", MAX_RESULTS_BYTES).decode("utf-8", errors="replace")
    reader = csv.DictReader(io.StringIO(text))
    missing = [c for c in RESULT_COLUMNS if c not in (reader.fieldnames or [])]
    if missing:
        raise ValueError(f"{path}: not a results.csv of python -m hexdrake.evaluate (missing column(s) {missing})")
    rows = list(reader)
    if not rows:
        raise ValueError(f"{path}: no episodes (only a header); run python -m hexdrake.evaluate to fill it")
    for line, row in enumerate(rows, 2):
        for k in numeric | integer:
            try:
                row[k] = int(row[k]) if k in integer else float(row[k])
            except (TypeError, ValueError):
                raise ValueError(f"{path}, line {line}: column {k!r} holds {row[k]!r}, not a number") from None
    return rows


def summarize(rows: list[dict], group: str = "grid") -> dict[tuple[str, str, float], dict]:
    """Per (policy, terrain, speed): per-seed metrics and their Summary, computed from the episode rows' sums."""
    cells: dict[tuple[str, str, float], dict[int, list[dict]]] = {}
    for row in rows:
        if row["group"] == group:
            cells.setdefault((row["policy"], row["terrain"], row["speed"]), {}).setdefault(row["terrain_seed"],
                                                                                            []).append(row)
    out = {}
    for key, by_seed in cells.items():
        per_seed: dict[str, dict[int, float]] = {m: {} for m in METRICS}
        failed = 0
        for seed, episodes in sorted(by_seed.items()):
            ok = [e for e in episodes if not e["error"]]
            failed += len(episodes) - len(ok)
            if not ok:
                continue
            sums = [np.array([e["d"], e["acc_sum"], e["power_sum"], e["samples"]]) for e in ok]
            planned = planned_samples(ok[0]["seconds"], WalkConfig().generator.period)
            for metric, value in seed_scores(sums, [bool(e["fell"]) for e in ok], planned).items():
                per_seed[metric][seed] = value
        out[key] = {"per_seed": per_seed, "summary": {m: Summary.of(list(v.values())) for m, v in per_seed.items()},
                    "episodes": sum(len(v) for v in by_seed.values()), "failed": failed}
    return out


def summary_json(summary: dict) -> str:
    def plain(s: Summary) -> dict:
        return {k: (None if not np.isfinite(v) else v) for k, v in dataclasses.asdict(s).items()}

    data = [{"policy": p, "terrain": t, "speed": v, "episodes": cell["episodes"], "failed": cell["failed"],
             **{m: plain(s) for m, s in cell["summary"].items()}} for (p, t, v), cell in sorted(summary.items())]
    return json.dumps(data, indent=1) + "\n"
