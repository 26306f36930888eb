"""The per-cell summary of a grid's episodes: replicates per cell, their unit, their Summary.

Every number of the report is recomputed from a row's episode sums (d, acc_sum, power_sum,
samples; Eq. 2.26-2.29), pooled per terrain seed, then averaged per training run
(hexdrake.report.statistics), never from a stored mean.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from hexdrake.report.statistics import METRICS, Summary, seed_scores
from hexdrake.scoring.evaluator import planned_samples
from hexdrake.simulation.diagram import WalkConfig

#: The search seed of an untrained policy's rows (SA): hexdrake.experiment.grid.NO_TRAINING.
UNTRAINED = -1


def replicate_unit(policy_trained: bool, terrain: str) -> str:
    """What a cell's replicates are (hexdrake.report.statistics): training runs, terrain seeds, or one terrain."""
    if policy_trained:
        return "training runs"
    return "one terrain" if terrain == "flat" else "terrain seeds"


def summarize(rows: list[dict], group: str = "grid") -> dict[tuple[str, str, float], dict]:
    """Per (policy, terrain, speed), computed from the episode rows' sums:

    per_run: search seed -> metric -> terrain seed -> value (SA: the one search seed UNTRAINED);
    runs: search seed -> metric -> the run's mean over its terrain seeds;
    replicates: metric -> the values the cell's Summary and comparisons use (statistics' module docstring);
    unit: what those are; summary: metric -> Summary of the replicates; episodes, failed: episode counts.
    """
    cells: dict[tuple[str, str, float], dict[int, dict[int, list[dict]]]] = {}
    for row in rows:
        if row["group"] == group:
            key = (row["policy"], row["terrain"], row["speed"])
            cells.setdefault(key, {}).setdefault(row["search_seed"], {}).setdefault(row["terrain_seed"], []).append(row)
    out = {}
    for key, by_run in cells.items():
        per_run: dict[int, dict[str, dict[int, float]]] = {}
        failed = episodes = 0
        for run, by_seed in sorted(by_run.items()):
            per_seed: dict[str, dict[int, float]] = {m: {} for m in METRICS}
            for seed, seed_rows in sorted(by_seed.items()):
                episodes += len(seed_rows)
                ok = [e for e in seed_rows if not e["error"]]
                failed += len(seed_rows) - len(ok)
                if not ok:
                    continue
                sums = [np.array([e["d"], e["acc_sum"], e["power_sum"], e["samples"]]) for e in ok]
                planned = planned_samples(ok[0]["seconds"], WalkConfig().generator.period)
                for metric, value in seed_scores(sums, [bool(e["fell"]) for e in ok], planned).items():
                    per_seed[metric][seed] = value
            per_run[run] = per_seed
        runs = {run: {m: _mean(v.values()) for m, v in per_seed.items()} for run, per_seed in per_run.items()}
        trained = any(run != UNTRAINED for run in per_run)
        unit = replicate_unit(trained, key[1])
        if trained:
            replicates = {m: [runs[run][m] for run in sorted(runs)] for m in METRICS}
        elif unit == "one terrain":
            replicates = {m: [runs[UNTRAINED][m]] for m in METRICS}
        else:
            replicates = {m: list(per_run[UNTRAINED][m].values()) for m in METRICS}
        out[key] = {
            "per_run": per_run,
            "runs": runs,
            "replicates": replicates,
            "unit": unit,
            "summary": {m: Summary.of(v) for m, v in replicates.items()},
            "episodes": episodes,
            "failed": failed,
        }
    return out


def _mean(values) -> float:
    x = [v for v in values if np.isfinite(v)]
    return float(np.mean(x)) if x else float("nan")


def summary_json(summary: dict) -> str:
    def plain(s: Summary) -> dict:
        return {k: (None if not np.isfinite(v) else v) for k, v in dataclasses.asdict(s).items()}

    data = [
        {
            "policy": p,
            "terrain": t,
            "speed": v,
            "replicates": cell["unit"],
            "episodes": cell["episodes"],
            "failed": cell["failed"],
            **{m: plain(s) for m, s in cell["summary"].items()},
        }
        for (p, t, v), cell in sorted(summary.items())
    ]
    return json.dumps(data, indent=1) + "\n"
