"""A results.csv row's episode, exactly as the evaluation walked it: every command that re-walks one (attribute,
the report's replays, the studies) takes its walk and parameters from here.

The row names its terrain, seed, policy, length, speed and physics; its rerun command names the generator's
feedback; its parameter file holds the networks it was trained in, and the row the file's hash, so a file
replaced since the evaluation is refused rather than walked under the row's name.
"""

from __future__ import annotations

import dataclasses
import shlex

import numpy as np

from hexdrake.learning.parameters import read_policy_file
from hexdrake.physics.config import physics_config_for
from hexdrake.simulation.diagram import WalkConfig


def _feedback_of(command: str) -> str | None:
    words = shlex.split(command) if command else []
    return words[words.index("--feedback") + 1] if "--feedback" in words[:-1] else None


def walk_of_row(row: dict, seconds: float | None = None) -> WalkConfig:
    """The WalkConfig of a results.csv row's episode (its length `seconds` if given): the row's terrain, seed,
    policy, speed and physics, the feedback its command names, and its parameter file's networks."""
    walk = WalkConfig(
        terrain=row["terrain"],
        seed=int(row["terrain_seed"]),
        policy=row["policy"],
        seconds=float(row["seconds"]) if seconds is None else seconds,
    )
    generator = dataclasses.replace(walk.generator, speed=float(row["speed"]))
    feedback = _feedback_of(row.get("command", ""))
    if feedback is not None:
        generator = dataclasses.replace(generator, feedback=feedback)
    changes: dict = {"generator": generator}
    if row.get("physics"):
        changes["physics"] = physics_config_for(row["physics"], walk.physics)
    walk = dataclasses.replace(walk, **changes)
    if row.get("params"):
        walk = read_policy_file(row["params"], walk).walk
    return walk


def parameters_of_row(row: dict) -> np.ndarray:
    """theta of the row's parameter file (empty for SA); ValueError if the file is not the one the evaluation
    walked (its sha256 differs from the row's params_sha256)."""
    if not row.get("params"):
        return np.zeros(0)
    read = read_policy_file(row["params"], walk_of_row(row))
    recorded = row.get("params_sha256", "")
    if recorded and read.sha256 != recorded:
        raise ValueError(
            f"{read.path}: not the file the evaluation walked (sha256 {read.sha256}, the row records "
            f"{recorded}); evaluate again, or restore the file"
        )
    return read.theta
