"""Where a finished training goes: the shipped directory (models/policies) and the record of how it was trained.

`ship_run` copies a run directory's shipped parameters (best.npz), its log and its selection record (and its
training-best file where the run kept one; its training episodes where its reward is shaped, so not D) into each
destination as <name>.npz, <name>.log.csv, <name>.selection.csv, training_best/<name>.npz and
<name>.episodes.csv, and writes the training's row into the destination's README.md table (the budget,
generations x candidates x episodes, the best training reward, the shipped reward, the wall time and the machine).
Every file is written whole (hexdrake.common.files), so a destination never holds half a file.

A shipped policy's name says what it is: `policy_file_name` (`<policy>_<terrain>[_speed<V>]_s<search seed>.npz`)
and its inverse `parse_policy_file_name`; `training_logs_in` finds the logs beside the files.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

from hexdrake.common.config import load_yaml
from hexdrake.common.files import atomic_write_bytes, atomic_write_text
from hexdrake.control.policies import ALL_POLICY_NAMES, policy_spec
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.parameters import load_parameters
from hexdrake.learning.trainer import SELECTION_FILE, TRAINING_BEST
from hexdrake.world.terrain import PRESET_NAMES

#: A shipped run's training episodes (its episodes.csv), beside its `<name>.npz`; shipped where its reward is shaped.
EPISODES_SUFFIX = ".episodes.csv"


def ship_run(
    run_dir: Path, name: str, policy: str, destinations: list[Path], budget_name: str, seconds: float | None
) -> None:
    """Copies the finished run in `run_dir` to every destination as `name` (module docstring) and records it in
    the destination's README.md; `seconds` is its wall time (None: not trained this time, so a row already there
    stays)."""
    # A shaped reward is not D: the run's episodes carry its training D (hexdrake.learning.training_episodes).
    shaped = load_yaml(TrainConfig, run_dir / "config.yaml").reward.shaped
    for destination in destinations:
        (destination / name).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(destination / f"{name}.npz", (run_dir / "best.npz").read_bytes())
        atomic_write_bytes(destination / f"{name}.log.csv", (run_dir / "log.csv").read_bytes())
        if (run_dir / SELECTION_FILE).is_file():
            atomic_write_bytes(destination / f"{name}.selection.csv", (run_dir / SELECTION_FILE).read_bytes())
        if (run_dir / TRAINING_BEST).is_file():
            (destination / "training_best" / name).parent.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(destination / "training_best" / f"{name}.npz", (run_dir / TRAINING_BEST).read_bytes())
        if shaped and (run_dir / "episodes.csv").is_file():
            atomic_write_bytes(destination / f"{name}{EPISODES_SUFFIX}", (run_dir / "episodes.csv").read_bytes())
        _record_training(destination / "README.md", name, policy, run_dir, budget_name, seconds)


_README_HEAD = """# Trained policies

Written by `python -m hexdrake.experiment` as each training finished: `<name>.npz` (parameters,
policy, the resolved training config; no pickle) and `<name>.log.csv` (one row per generation).
Load one with `python -m hexdrake.walk --policy P --terrain T --params models/policies/<name>.npz`,
or all with `python -m hexdrake.evaluate`. `_s<seed>` is the training's CMA-ES search seed (one file per
training run). Best training reward: the best candidate's D in training; shipped reward: the D of the shipped
candidate, re-scored on validation terrains when the budget re-scores its best candidates (`<name>.selection.csv`
lists them). Wall time is the training's own on the machine named; for a training that was interrupted and
resumed, only the part after the resume. `ppo_<policy>_<terrain>_s<seed>.npz` and `.ppo_log.csv` (one row per
update) are the PPO comparison's (`--part ppo`, `_s<seed>` its PPO seed); docs/results.md's PPO section gives each
one's experience and wall time. A PPO file's `reward` is the D of its actor's mean action on its training terrains
(noise seed 0) as the walk command walks it, with the networks summed in the fixed order of
hexdrake.control.network_kernels; its log's `eval_D` was measured while it trained, with the BLAS-summed forward
passes of the machine that trained it, and can differ from it in the chaotic end-to-end episodes. The CMA-ES
rewards are the training's own, likewise.

| policy file | command | budget | G x J x episodes | best training reward | shipped reward | wall time | machine |
| --- | --- | --- | --- | --- | --- | --- | --- |
"""


def _record_training(
    readme: Path, name: str, policy: str, run_dir: Path, budget_name: str, seconds: float | None
) -> None:
    config = load_yaml(TrainConfig, run_dir / "config.yaml")
    rows = run_dir / "log.csv"
    best = max(float(line.split(",")[5]) for line in rows.read_text().strip().splitlines()[1:])
    shipped = load_parameters(run_dir / "best.npz", policy=policy)["reward"]
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    command = f"python -m hexdrake.experiment --budget {budget_name}"
    wall = f"{seconds / 60:.1f} min" if seconds else "n/a"
    episodes = len(config.terrain_seeds) * config.evals
    line = (
        f"| {name}.npz | `{command}` | {budget_name} | {config.generations} x {config.population} x "
        f"{episodes} ({config.walk.seconds:g} s) | {best:.6g} | {shipped:.6g} | {wall} | {machine} |"
    )
    lines = readme.read_text().splitlines() if readme.is_file() else _README_HEAD.splitlines()
    if seconds is None and any(x.startswith(f"| {name}.npz ") for x in lines):
        return  # skipped this time: the row written when it was trained stays
    lines = [x for x in lines if not x.startswith(f"| {name}.npz ")]
    last_row = max(i for i, x in enumerate(lines) if x.startswith("| "))
    lines.insert(last_row + 1, line)  # inside the table, whatever notes follow it
    atomic_write_text(readme, "\n".join(lines) + "\n")


def policy_file_name(policy: str, terrain: str, speed: float = 1.0, search_seed: int = 0) -> str:
    """`<policy>_<terrain>[_speed<V>]_s<search seed>.npz`: the speed part for a generator speed other than 1.

    LUA has no movement generator, so the speed changes nothing for it and its file has no speed in its name
    (the thesis's LUA rows of Tables 3.1 and 3.2 are the same numbers). The search seed is the CMA-ES seed of
    the training: one file per training run.
    """
    speed_part = "" if speed == 1.0 or not uses_generator(policy) else f"_speed{speed:g}"
    return f"{policy}_{terrain}{speed_part}_s{search_seed}.npz"


def parse_policy_file_name(name: str) -> tuple[str, str, float, int] | None:
    """(policy, terrain, speed, search seed) of a `policy_file_name` (with or without .npz), or None."""
    stem = name[: -len(".npz")] if name.endswith(".npz") else name
    for policy in sorted(ALL_POLICY_NAMES, key=len, reverse=True):
        if not stem.startswith(policy + "_"):
            continue
        rest, _, seed = stem[len(policy) + 1 :].rpartition("_s")
        terrain, _, speed = rest.partition("_speed")
        if terrain in PRESET_NAMES and seed.isdigit():
            try:
                value = float(speed) if speed else 1.0
            except ValueError:
                return None
            return policy, terrain, value, int(seed)
    return None


def uses_generator(policy: str) -> bool:
    return policy_spec(policy).structured


def training_logs_in(directory: Path) -> dict[str, Path]:
    """`<name>.log.csv` files next to parameter files `<name>.npz` in `directory`, by name."""
    if not directory.is_dir():
        return {}
    return {
        p.name[: -len(".log.csv")]: p
        for p in sorted(directory.glob("*.log.csv"))
        if (directory / (p.name[: -len(".log.csv")] + ".npz")).is_file()
    }
