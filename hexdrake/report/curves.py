"""Learning curves of CMA-ES and PPO against simulated seconds of experience (the budget fair to both).

From the shipped logs: a CMA-ES run's `<name>.log.csv` (per generation; its candidates' episodes are
evaluations x terrains x noise repetitions of the training's episode seconds, from the run's stored config) and a
PPO run's `<name>.ppo_log.csv` (per update: hexdrake.rl.ppo.LOG_COLUMNS). Two measures per point:

  exploring  the mean reward of the episodes the optimizer learned from in that step (CMA-ES: the
             generation's mean candidate reward; PPO: the update's finished training episodes) -- the
             training reward, shaped where the cell's reward is (LUA's);
  shipped    the reward of the policy the run would ship then (CMA-ES: the best candidate so far, a noisy
             maximum; PPO: D of the actor's mean action on the training terrains, NaN between evaluations).

`learning_curves.csv` holds one row per point (policy, terrain, search seed, trainer, simulated_seconds,
exploring, shipped); `learning_curves.png` plots the exploring reward, mean over runs with the runs' range.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hexdrake.common.files import atomic_write_bytes, atomic_write_csv, load_parameters, read_bounded
from hexdrake.common.limits import MAX_YAML_BYTES
from hexdrake.control.policies import policy_spec
from hexdrake.experiment.ppo_runs import PPO_LOG_SUFFIX
from hexdrake.learning.config import trained_config
from hexdrake.learning.shipping import parse_policy_file_name

CURVE_COLUMNS: tuple[str, ...] = (
    "policy",
    "terrain",
    "search_seed",
    "trainer",
    "simulated_seconds",
    "exploring",
    "shipped",
)


def _read(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(read_bounded(path, "log", MAX_YAML_BYTES * 50).decode())))


def _float(value: str) -> float:
    try:
        return float(value)
    except ValueError:
        return math.nan


def cma_es_curve(log: Path, parameters: Path) -> list[dict]:
    """The points of one CMA-ES run (its parameter file gives the episodes per candidate)."""
    key = parse_policy_file_name(log.name[: -len(".log.csv")])
    if key is None:
        raise ValueError(f"{log}: not a shipped policy's log name")
    policy, terrain, _, seed = key
    config = trained_config(parameters, load_parameters(parameters)["config"])
    seconds_per_candidate = len(config.terrain_seeds) * config.evals * config.walk.seconds
    return [
        {
            "policy": policy,
            "terrain": terrain,
            "search_seed": seed,
            "trainer": "cma_es",
            "simulated_seconds": _float(row["evaluations"]) * seconds_per_candidate,
            "exploring": _float(row["mean_reward"]),
            "shipped": _float(row["best_so_far"]),
        }
        for row in _read(log)
    ]


def ppo_curve(log: Path) -> list[dict]:
    key = parse_policy_file_name(log.name[: -len(PPO_LOG_SUFFIX)])
    if key is None:
        raise ValueError(f"{log}: not a shipped PPO run's log name")
    policy, terrain, _, seed = key
    return [
        {
            "policy": policy,
            "terrain": terrain,
            "search_seed": seed,
            "trainer": "ppo",
            "simulated_seconds": _float(row["simulated_seconds"]),
            "exploring": _float(row["train_reward"]),
            "shipped": _float(row["eval_D"]),
        }
        for row in _read(log)
    ]


def learning_curves(policies_dir: Path, policies: Iterable[str], terrains: Iterable[str]) -> list[dict]:
    """Every shipped run's points for `policies` on `terrains` (speed 1), CMA-ES's and PPO's."""
    wanted_policies, wanted_terrains = set(policies), set(terrains)
    rows: list[dict] = []
    for log in sorted(policies_dir.glob("*.log.csv")):
        key = parse_policy_file_name(log.name[: -len(".log.csv")])
        npz = log.with_name(log.name[: -len(".log.csv")] + ".npz")
        if key and key[0] in wanted_policies and key[1] in wanted_terrains and key[2] == 1.0 and npz.is_file():
            rows += cma_es_curve(log, npz)
    for log in sorted(policies_dir.glob(f"*{PPO_LOG_SUFFIX}")):
        key = parse_policy_file_name(log.name[: -len(PPO_LOG_SUFFIX)])
        if key and key[0] in wanted_policies and key[1] in wanted_terrains:
            rows += ppo_curve(log)
    return rows


def write_curves_csv(rows: list[dict], path: Path) -> Path:
    return atomic_write_csv(path, CURVE_COLUMNS, rows)


def mean_curve(
    rows: list[dict], policy: str, terrain: str, measure: str = "exploring"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """(simulated seconds, mean, min, max over runs, runs) at the points every run of the cell has."""
    runs: dict[int, dict[float, float]] = {}
    for row in rows:
        if row["policy"] == policy and row["terrain"] == terrain:
            runs.setdefault(row["search_seed"], {})[row["simulated_seconds"]] = row[measure]
    if not runs:
        empty = np.zeros(0)
        return empty, empty, empty, empty, 0
    common = sorted(set.intersection(*(set(points) for points in runs.values())))
    values = np.array([[points[x] for x in common] for points in runs.values()], dtype=float)
    finite = np.isfinite(values).all(axis=0)
    x = np.array(common)[finite]
    values = values[:, finite]
    return x, values.mean(axis=0), values.min(axis=0), values.max(axis=0), len(runs)


def write_curves_plot(rows: list[dict], path: Path) -> Path | None:
    terrains = list(dict.fromkeys(r["terrain"] for r in rows))
    if not terrains:
        return None
    fig = Figure(figsize=(5.0 * len(terrains), 3.6))
    axes = fig.subplots(1, len(terrains), squeeze=False)[0]
    for ax, terrain in zip(axes, terrains):
        for policy in dict.fromkeys(r["policy"] for r in rows if r["terrain"] == terrain):
            x, mean, low, high, n = mean_curve(rows, policy, terrain)
            if not x.size:
                continue
            style = "-" if policy_spec(policy).trainer == "ppo" else "--"
            (line,) = ax.plot(x, mean * 1000.0, style, label=f"{policy} ({n} runs)")
            ax.fill_between(x, low * 1000.0, high * 1000.0, color=line.get_color(), alpha=0.15)
        ax.set_title(terrain)
        ax.set_xscale("log")
        ax.set_xlabel("simulated seconds of experience")
        ax.set_ylabel("training reward x 1000")
        ax.legend(fontsize="small")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return atomic_write_bytes(path, buffer.getvalue())
