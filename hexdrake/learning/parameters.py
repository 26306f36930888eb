"""The one reader of a policy's parameter file for walking it: read once, its stored settings applied or refused.

A parameter file (`.npz`: theta, policy, the resolved training config, its reward; hexdrake.common.files) only
means something in the networks it was trained in and for the robot, generator speed and feedback it was
trained with. `read_policy_file` applies the first (the stored network settings replace the walk's) and refuses
the others (`check_trained_for`), so `walk`, `evaluate`, `compare`, the grid and the notebooks walk a file alike.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexdrake.common.files import load_parameters
from hexdrake.control.networks import NetworkConfig, policy_parameter_count
from hexdrake.learning.config import TrainConfig, check_trained_for, trained_config
from hexdrake.simulation.diagram import WalkConfig


@dataclass(frozen=True)
class PolicyFile:
    """A parameter file read for a walk.

    path; theta: the parameters; walk: the walk asked for, in the networks the file was trained in;
    trained: its stored training config (None for a file written without one); network: the stored network
    settings (None without a stored config); reward: the reward the file records; sha256: the first 16 hex digits
    of the file's SHA-256 (an evaluation row's record of which file it walked)."""

    path: Path
    theta: np.ndarray
    walk: WalkConfig
    trained: TrainConfig | None
    network: NetworkConfig | None
    reward: float
    sha256: str


def read_policy_file(path: str | Path, walk: WalkConfig, terrain: str | None = None) -> PolicyFile:
    """Reads `path` for `walk` (its policy must be the file's): the stored networks applied, the parameter count
    checked against them, and the file refused (ValueError naming it and the setting) when it was trained for
    another robot, generator speed or feedback -- or, with `terrain`, on another terrain."""
    path = Path(path)
    raw = path.read_bytes() if path.is_file() else b""
    data = load_parameters(path, policy=walk.policy)
    stored = data["config"]
    trained = trained_config(path, stored) if stored else None
    network = trained.walk.network if trained is not None else None
    if network is not None:
        walk = dataclasses.replace(walk, network=network)
    expected = policy_parameter_count(walk.policy, walk.network)
    if data["theta"].size != expected:
        raise ValueError(f"{path}: policy {walk.policy!r} needs {expected} parameters, the file has "
                         f"{data['theta'].size}")
    check_trained_for(path, stored, walk, terrain=terrain)
    return PolicyFile(path, data["theta"], walk, trained, network, float(data["reward"]),
                      hashlib.sha256(raw).hexdigest()[:16])
