"""The held-out comparison after training: the trained parameters and SA on terrain seeds never trained on."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from hexdrake.common.seeds import train_heldout_noise_seed
from hexdrake.learning.config import TrainConfig
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.runners import Runner, Task


def compare_on_heldout(
    config: TrainConfig, candidates: dict[str, np.ndarray], runner_factory: Callable[[WalkConfig], Runner]
) -> dict:
    """Scores of each labelled parameter set of the trained policy, and of `sa`, on the held-out seeds."""
    out = {}
    runs = [(label, config.policy, theta) for label, theta in candidates.items()] + [("sa", "sa", np.zeros(0))]
    for label, policy, parameters in runs:
        with runner_factory(dataclasses.replace(config.walk, policy=policy)) as runner:
            results = runner.map([Task(parameters, s, train_heldout_noise_seed(s)) for s in config.heldout_seeds])
        S = planned_samples(config.walk.seconds, config.walk.generator.period)
        per_seed = [Scores.from_sums(r.sums, S) if r.ok else None for r in results]
        ok = [r.sums for r in results if r.ok]
        total = Scores.from_sums(ok, S) if ok else None
        out[label] = {
            "per_seed_distance": [s.distance if s else None for s in per_seed],
            "scores": dataclasses.asdict(total) if total else None,
            "theta": parameters,
        }
    return out


def format_comparison(config: TrainConfig, comparison: dict) -> str:
    """The comparison as a table: one row per parameter set and `sa`, with the per-seed distances."""
    lines = [
        f"held-out {config.terrain} seeds {config.heldout_seeds}, {config.walk.seconds:g} s episodes:",
        f"  {'policy':22s} {'distance m':>10s} {'D':>10s} {'S_d':>10s} {'P_d':>8s}  per-seed distance m",
    ]
    for label, row in comparison.items():
        policy = label if label == "sa" else f"{config.policy} ({label})"
        s = row["scores"]
        seeds = " ".join(f"{d:.3f}" if d is not None else "fail" for d in row["per_seed_distance"])
        if s is None:
            lines.append(f"  {policy:22s} all episodes failed")
            continue
        lines.append(f"  {policy:22s} {s['distance']:10.3f} {s['D']:10.3g} {s['S_d']:10.4g} {s['P_d']:8.3f}  {seeds}")
    return "\n".join(lines)
