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
        raise ValueError(
            f"{path}: policy {walk.policy!r} needs {expected} parameters, the file has {data['theta'].size}"
        )
    check_trained_for(path, stored, walk, terrain=terrain)
    return PolicyFile(
        path, data["theta"], walk, trained, network, float(data["reward"]), hashlib.sha256(raw).hexdigest()[:16]
    )


@dataclass(frozen=True)
class PolicyBank:
    """The parameter files of a switched walk (hexdrake.control.switcher), read for it.

    files: one PolicyFile per preset of the walk's `switch.presets`, in that order; theta: their parameter
    vectors concatenated in that order (the switched diagram's parameter vector); walk: the walk asked for, in
    the networks the files were trained in."""

    files: tuple[PolicyFile, ...]
    theta: np.ndarray
    walk: WalkConfig


def bank_file(directory: str | Path, policy: str, preset: str, search_seed: int) -> Path:
    """Where the campaign ships `policy` trained on `preset` at `search_seed` (models/policies naming)."""
    return Path(directory) / f"{policy}_{preset}_s{search_seed}.npz"


def read_policy_bank(directory: str | Path, walk: WalkConfig, search_seed: int = 0) -> PolicyBank:
    """Reads, for the switched walk `walk` (its `switch` set), the file of `walk.policy` trained on each preset of
    `walk.switch.presets` at `search_seed` from `directory`: each through `read_policy_file` (refused when
    trained on another terrain than its name says, or for another robot, speed or feedback), and all of them
    trained in the same networks (ValueError naming the file that differs)."""
    if walk.switch is None:
        raise ValueError("read_policy_bank: the walk is not switched (its `switch` is None)")
    files = []
    for preset in walk.switch.presets:
        path = bank_file(directory, walk.policy, preset, search_seed)
        if not path.is_file():
            raise ValueError(
                f"{path}: no such file; a switched {walk.policy!r} walk needs one trained on each of "
                f"{walk.switch.presets} at search seed {search_seed}"
            )
        files.append(read_policy_file(path, walk, terrain=preset))
    odd = next((f for f in files if f.network != files[0].network), None)
    if odd is not None:
        raise ValueError(
            f"{odd.path}: trained in other networks than {files[0].path}; a bank's entries must share their networks"
        )
    return PolicyBank(tuple(files), np.concatenate([f.theta for f in files]), files[0].walk)
