"""The six policies of Chapter 3 and their parameter files.

  sa      structured algorithm: movement generator + tripod controller (Section 2.3.2)
  sa_gp   SA with learned gait phases (GP network)
  sa_th   SA with learned torso height (TH network)
  sa_lh   SA with learned leg lifts (LH network)
  lsa     learnable structured algorithm: GP + TH + LH (Section 2.3.1)
  lua     learnable unstructured algorithm: end-to-end network (Section 2.3.3)

A policy's parameter vector theta is its networks' weights concatenated in
the order gp, th, lh, lua (those it has). Parameter files are `.npz` written
without pickle: `theta` (float64), `policy` (str), `config` (the resolved
training config as YAML text), `reward` (float).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

POLICY_NAMES: tuple[str, ...] = ("sa", "sa_gp", "sa_th", "sa_lh", "lsa", "lua")


@dataclass(frozen=True)
class PolicySpec:
    name: str
    networks: tuple[str, ...]  # subset of ("gp", "th", "lh", "lua"), in parameter order

    @property
    def structured(self) -> bool:
        return "lua" not in self.networks


POLICIES: dict[str, PolicySpec] = {
    "sa": PolicySpec("sa", ()),
    "sa_gp": PolicySpec("sa_gp", ("gp",)),
    "sa_th": PolicySpec("sa_th", ("th",)),
    "sa_lh": PolicySpec("sa_lh", ("lh",)),
    "lsa": PolicySpec("lsa", ("gp", "th", "lh")),
    "lua": PolicySpec("lua", ("lua",)),
}


def policy_spec(name: str) -> PolicySpec:
    if name not in POLICIES:
        raise ValueError(f"policy: unknown policy {name!r}; accepted values are {list(POLICY_NAMES)}")
    return POLICIES[name]


def save_parameters(path: str | Path, theta: np.ndarray, policy: str, config_yaml: str = "",
                    reward: float = float("nan")) -> Path:
    """Writes a parameter file atomically (a killed write leaves the old file intact)."""
    path = Path(path)
    theta = np.asarray(theta, dtype=np.float64)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    with open(tmp, "wb") as f:
        np.savez(f, theta=theta, policy=np.array(policy), config=np.array(config_yaml), reward=np.array(reward))
    os.replace(tmp, path)
    return path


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
