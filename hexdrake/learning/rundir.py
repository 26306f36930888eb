"""A training run's directory: its lock, its config, its checkpoint, and what a resume may change.

    config.yaml     the resolved TrainConfig of the run (written once, when it starts)
    log.csv         one row per generation
    best.npz        the best parameters so far (hexdrake.common.files parameter file)
    checkpoint.npz  every asked candidate z (G, J, n), its loss (G, J), the best so far, and the
                    settings that determine the results (`result_yaml`)

Every file is written atomically. While a training owns the directory it holds
an exclusive `flock` on the directory itself (no lock file: the kernel drops
the lock when the process ends, however it ends), so a second trainer is
refused. A resume reads `config.yaml`; flags given with `--resume` must agree
with it, except the settings that cannot change the results (`RESUMABLE_FIELDS`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexdrake.common.config import ConfigError, dump_yaml, to_plain
from hexdrake.common.files import ArraySpec, atomic_savez, read_npz
from hexdrake.common.locks import DirectoryLock

#: TrainConfig fields a resume may change: where episodes run, and how many generations (a run can be extended;
#: the generations already done do not depend on the total).
RESUMABLE_FIELDS: tuple[str, ...] = ("workers", "backend", "ray_address", "generations")

_CHECKPOINT = {
    "z": ArraySpec("f", 3),
    "loss": ArraySpec("f", 2),
    "config": ArraySpec("U", 0),
    "best_reward": ArraySpec("f", 0),
    "best_theta": ArraySpec("f", 1),
    "episodes": ArraySpec("f", 4),
}


def result_yaml(config: Any) -> str:
    """The config as YAML with the RESUMABLE_FIELDS at fixed values: equal text means equal results."""
    return dump_yaml(dataclasses.replace(config, workers=1, backend="local", ray_address=None, generations=1))


def differences(a: Any, b: Any, ignore: tuple[str, ...] = ()) -> list[tuple[str, Any, Any]]:
    """(dotted field, value in a, value in b) for every setting in which two configs differ."""
    out: list[tuple[str, Any, Any]] = []

    def walk(x: Any, y: Any, where: str) -> None:
        if isinstance(x, dict) and isinstance(y, dict):
            for key in sorted(set(x) | set(y)):
                name = f"{where}.{key}" if where else str(key)
                if name not in ignore:
                    walk(x.get(key), y.get(key), name)
        elif x != y:
            out.append((where, x, y))

    walk(to_plain(a), to_plain(b), "")
    return out


@dataclass
class Checkpoint:
    z: np.ndarray  # (G, J, n)
    loss: np.ndarray  # (G, J)
    result_yaml: str
    best_reward: float
    best_theta: np.ndarray  # (n,)
    episodes: np.ndarray  # (G, J, K, 2): [termination code, distance m] of each of a candidate's K episodes


class RunDirectory:
    """The directory of one training run (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock = DirectoryLock(self.path)

    @property
    def checkpoint_path(self) -> Path:
        return self.path / "checkpoint.npz"

    @property
    def config_path(self) -> Path:
        return self.path / "config.yaml"

    # ----------------------------------------------------------------- lock
    def lock(self) -> None:
        """Takes the directory's exclusive lock; DirectoryBusy (a ConfigError) if another process holds it."""
        self._lock.lock()

    def unlock(self) -> None:
        self._lock.unlock()

    def locked(self) -> contextlib.AbstractContextManager[DirectoryLock]:
        """`with run_dir.locked():` holds the lock for the block."""
        return self._lock.held()

    # ----------------------------------------------------------- checkpoint
    def save_checkpoint(self, checkpoint: Checkpoint) -> None:
        atomic_savez(
            self.checkpoint_path,
            z=checkpoint.z,
            loss=checkpoint.loss,
            config=np.array(checkpoint.result_yaml),
            best_reward=np.array(checkpoint.best_reward),
            best_theta=checkpoint.best_theta,
            episodes=checkpoint.episodes,
        )

    def load_checkpoint(self, population: int, num_parameters: int) -> Checkpoint:
        """Reads and checks the checkpoint against the run's population J and parameter count n."""
        path = self.checkpoint_path
        try:
            data = read_npz(path, _CHECKPOINT, "checkpoint")
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        z, loss, best_theta, episodes = data["z"], data["loss"], data["best_theta"], data["episodes"]
        if z.shape[:2] != loss.shape or episodes.shape[:2] != loss.shape or episodes.shape[3:] != (2,):
            raise ConfigError(
                f"{path}: inconsistent checkpoint: {z.shape[0]} x {z.shape[1]} candidates but "
                f"{loss.shape[0]} x {loss.shape[1]} losses"
            )
        if z.shape[1] != population or z.shape[2] != num_parameters:
            raise ConfigError(
                f"{path}: the checkpoint holds generations of {z.shape[1]} candidates with "
                f"{z.shape[2]} parameters; this run has {population} and {num_parameters}"
            )
        if best_theta.shape != (num_parameters,):
            raise ConfigError(f"{path}: best_theta has {best_theta.size} values; the policy has {num_parameters}")
        if not (
            np.all(np.isfinite(z))
            and np.all(np.isfinite(loss))
            and np.all(np.isfinite(best_theta))
            and np.all(np.isfinite(episodes))
        ):
            raise ConfigError(f"{path}: the checkpoint contains NaN or inf")
        if len(z) and not np.isfinite(float(data["best_reward"])):
            raise ConfigError(
                f"{path}: best_reward is {float(data['best_reward'])} after {len(z)} generation(s); "
                "expected a finite number"
            )
        return Checkpoint(
            z.astype(float),
            loss.astype(float),
            str(data["config"]),
            float(data["best_reward"]),
            best_theta.astype(float),
            episodes.astype(float),
        )
