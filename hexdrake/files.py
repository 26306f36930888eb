"""Files hexdrake writes and reads: atomic writes, and the policies' parameter files.

Every file is written to a hidden temporary beside its destination, flushed
and fsynced, then renamed over it: a reader (or a run killed mid-write) sees
the old file or the new one, never half of one. The temporary is removed if
writing fails.

Parameter files are `.npz` without pickle: `theta` (float64), `policy` (str),
`config` (the resolved training config as YAML text), `reward` (float).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np


@contextlib.contextmanager
def atomic_writer(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """Opens a temporary beside `path` for writing ("w" text, "wb" bytes); renames it over `path` on success."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_writer: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        with open(tmp, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    with atomic_writer(path, "w") as f:
        f.write(text)
    return Path(path)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    with atomic_writer(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_savez(path: str | Path, **arrays: Any) -> Path:
    """`np.savez` into `path` atomically (no pickled objects: every value must be a plain array)."""
    with atomic_writer(path, "wb") as f:
        np.savez(f, **arrays)
    return Path(path)


def save_parameters(path: str | Path, theta: np.ndarray, policy: str, config_yaml: str = "",
                    reward: float = float("nan")) -> Path:
    """Writes a parameter file atomically (a killed write leaves the old file intact)."""
    return atomic_savez(path, theta=np.asarray(theta, dtype=np.float64), policy=np.array(policy),
                        config=np.array(config_yaml), reward=np.array(reward))


def load_parameters(path: str | Path, policy: str | None = None, expected_size: int | None = None) -> dict:
    """Reads and checks a parameter file: no pickle, finite values, the right policy and length."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            if "theta" not in data or "policy" not in data:
                raise ValueError(f"{path}: not a hexdrake parameter file (needs 'theta' and 'policy')")
            theta = np.asarray(data["theta"], dtype=np.float64)
            stored_policy = str(data["policy"])
            config = str(data["config"]) if "config" in data else ""
            reward = float(data["reward"]) if "reward" in data else float("nan")
    except (OSError, EOFError) as exc:
        raise ValueError(f"{path}: cannot read parameter file ({exc})") from exc
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise ValueError(f"{path}: contains pickled objects, which are refused") from exc
        raise
    if theta.ndim != 1:
        raise ValueError(f"{path}: theta must be a vector, got shape {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise ValueError(f"{path}: theta contains NaN or inf")
    if policy is not None and stored_policy != policy:
        raise ValueError(f"{path}: parameters are for policy {stored_policy!r}, not {policy!r}")
    if expected_size is not None and theta.size != expected_size:
        raise ValueError(f"{path}: policy {stored_policy!r} needs {expected_size} parameters, the file has "
                         f"{theta.size}")
    return {"theta": theta, "policy": stored_policy, "config": config, "reward": reward}
