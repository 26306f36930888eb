"""The Chapter-3 grid: every policy on every terrain, on held-out seeds (thesis Section 3.1).

For each policy x terrain it runs K held-out terrain seeds (EVALUATION_BASE + k,
never trained on) x E observation-noise seeds, forward, and scores D, S_d, P_d
(Section 2.6), distance and falls per episode. The parameters of a learned policy
come from `DIR/<policy>_<terrain>[_speed<V>].npz` (hexdrake.learning.shipping.policy_file_name); every file
is read and checked -- policy, length, robot, speed -- before any episode runs
(`load_grid_parameters`). SA needs no file. The speed sweep runs SA on flat at each
speed (Fig. 2.7). Episodes run in parallel; the numbers depend only on the
settings, never on the worker count. Rows are hexdrake.experiment.results's
RESULT_COLUMNS; hexdrake.experiment.evaluation writes them and their tables.

A cell (one training run of one policy x terrain, or one speed of the sweep) is the unit of resumption: with a
`cells` directory, each finished cell's rows are written at once to `<cell key>.json`, named by a digest of
everything its episodes depend on (the walk's whole configuration, the parameter file's path and SHA-256, the
terrain and noise seeds), and a rerun reads them back instead of walking them again. The rows are the same bits
either way (JSON keeps every float exactly); a changed setting or a retrained file has another key.
Beside that directory, `wall_times.json` keeps each cell's wall time and which cells the last run's grid holds,
so that the grid's wall time survives its resumes (`grid_wall_seconds`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hexdrake.common.config import ConfigError, to_plain
from hexdrake.common.files import atomic_write_json, read_json
from hexdrake.common.limits import (
    MAX_EVALS,
    MAX_WORKERS,
    check_distinct,
    check_int,
    check_number,
    check_seeds,
)
from hexdrake.common.seeds import EVALUATION_BASE, evaluation_noise_seed
from hexdrake.control.movement import FEEDBACK
from hexdrake.control.networks import NetworkConfig
from hexdrake.control.policies import ALL_POLICY_NAMES, POLICY_NAMES, policy_spec
from hexdrake.learning.parameters import read_policy_file
from hexdrake.learning.shipping import policy_file_name
from hexdrake.physics.config import ENGINES, physics_config_for
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.runners import make_runner
from hexdrake.simulation.tasks import Task, TaskResult
from hexdrake.world.terrain import PRESET_NAMES

DEFAULT_PARAMS_DIR = Path("models/policies")
DEFAULT_SPEED_SWEEP: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
MAX_HELDOUT_SEEDS = 100
#: The search seed recorded for a policy without parameters (SA): one run, nothing trained.
NO_TRAINING = -1


#: Diagrams an evaluation worker builds before a fresh process replaces it. bench/bench_evaluate_memory.py (sa and
#: lsa on bumps, rocks and stairs x 16 seeds, 4 s, 2 workers): the largest process peaks at 579 MB with 3, in 335 s,
#: and at 1096 MB with 12, in 291 s.
EVALUATION_DIAGRAMS_PER_WORKER = 3


@dataclass
class EvaluationConfig:
    """The grid: policies x terrains x `seeds` held-out terrains x `evals` noise seeds, `seconds` each, for the
    training runs of `search_seeds`, under the movement generator's `feedback`."""

    policies: list[str] = field(default_factory=lambda: list(POLICY_NAMES))
    terrains: list[str] = field(default_factory=lambda: list(PRESET_NAMES))
    seeds: int = 5
    evals: int = 2
    speed: float = 1.0
    seconds: float = 10.0
    params_dir: str = str(DEFAULT_PARAMS_DIR)
    physics: str = "drake"
    workers: int = 2
    speed_sweep: list[float] = field(default_factory=lambda: list(DEFAULT_SPEED_SWEEP))
    search_seeds: list[int] = field(default_factory=lambda: [0])
    feedback: str = "registration"
    diagrams_per_worker: int = EVALUATION_DIAGRAMS_PER_WORKER

    def __post_init__(self) -> None:
        for name, one, accepted in (("policies", "policy", ALL_POLICY_NAMES), ("terrains", "terrain", PRESET_NAMES)):
            values = getattr(self, name)
            if not values:
                raise ValueError(f"--{name}: give at least one of {list(accepted)}")
            for value in values:
                if value not in accepted:
                    raise ValueError(f"--{name}: unknown {one} {value!r}; accepted values are {list(accepted)}")
            check_distinct(f"--{name}", values)
        check_int("--seeds", self.seeds, 1, MAX_HELDOUT_SEEDS)
        check_int("--evals", self.evals, 1, MAX_EVALS)
        check_int("--workers", self.workers, 1, MAX_WORKERS)
        check_int("--diagrams-per-worker", self.diagrams_per_worker, 1, 1000)
        check_number("--speed", self.speed, 0.0, 5.0, low_open=True)
        check_number("--seconds", self.seconds, 0.0, 600.0, low_open=True)
        for v in self.speed_sweep:
            check_number("--speed-sweep", v, 0.0, 5.0, low_open=True)
        check_distinct("--speed-sweep", self.speed_sweep)
        if self.physics not in ENGINES:
            raise ValueError(f"--physics: {self.physics!r} is not one of {list(ENGINES)}")
        check_seeds("--search-seeds", self.search_seeds)
        if self.feedback not in FEEDBACK:
            raise ValueError(f"--feedback: {self.feedback!r} is not one of {list(FEEDBACK)}")
        if not self.search_seeds or len(set(self.search_seeds)) != len(self.search_seeds):
            raise ValueError(
                f"--search-seeds: give one or more distinct training search seeds, got {self.search_seeds}"
            )

    def runs(self, policy: str) -> list[int]:
        """The training runs of `policy` the grid evaluates: its search seeds, or NO_TRAINING for SA."""
        return list(self.search_seeds) if policy_spec(policy).networks else [NO_TRAINING]

    def terrain_seeds(self) -> list[int]:
        return [EVALUATION_BASE + k for k in range(self.seeds)]

    def walk(self, policy: str, terrain: str, speed: float | None = None) -> WalkConfig:
        base = WalkConfig(terrain=terrain, policy=policy, seconds=self.seconds)
        return dataclasses.replace(
            base,
            physics=physics_config_for(self.physics),
            generator=dataclasses.replace(
                base.generator, feedback=self.feedback, speed=self.speed if speed is None else speed
            ),
        )


@dataclass(frozen=True)
class PolicyParameters:
    theta: np.ndarray
    path: str  # "" for SA
    sha256: str
    search_seed: int = NO_TRAINING
    network: NetworkConfig | None = None  # the networks the file was trained in (None: the grid's default)


def load_grid_parameters(config: EvaluationConfig) -> dict[tuple[str, str, int], PolicyParameters]:
    """Every parameter file the grid needs, per (policy, terrain, search seed), read and checked (raises
    ValueError naming the file and problem)."""
    out: dict[tuple[str, str, int], PolicyParameters] = {}
    for policy in config.policies:
        for terrain in config.terrains:
            for seed in config.runs(policy):
                if seed == NO_TRAINING:
                    out[policy, terrain, seed] = PolicyParameters(np.zeros(0), "", "")
                else:
                    out[policy, terrain, seed] = _checked_parameters(config, policy, terrain, seed)
    return out


def _checked_parameters(config: EvaluationConfig, policy: str, terrain: str, seed: int) -> PolicyParameters:
    path = Path(config.params_dir) / policy_file_name(policy, terrain, config.speed, seed)
    if not path.is_file():
        raise ValueError(
            f"--params-dir: {path} is missing: policy {policy!r} on {terrain!r} at speed "
            f"{config.speed:g}, search seed {seed}, needs it (train it with python -m hexdrake.experiment "
            f"or python -m hexdrake.train, or leave {policy!r} out of --policies)"
        )
    read = read_policy_file(path, config.walk(policy, terrain), terrain=terrain)
    trained_seed = read.trained.search_seed if read.trained is not None else seed
    if trained_seed != seed:
        raise ValueError(f"{path}: trained with search seed {trained_seed}, not {seed} as its name says")
    network = read.network
    return PolicyParameters(
        read.theta,
        str(path),
        read.sha256,
        seed,
        network if network is not None and network != NetworkConfig() else None,
    )


def rerun_command(walk: WalkConfig, params: PolicyParameters, terrain_seed: int, noise: int) -> str:
    parts = [
        "python -m hexdrake.walk",
        f"--policy {walk.policy}",
        f"--terrain {walk.terrain}",
        f"--seed {terrain_seed}",
        f"--speed {walk.generator.speed:g}",
        f"--seconds {walk.seconds:g}",
        f"--physics {walk.physics.engine}",
        f"--noise-seed {noise}",
    ]
    if walk.generator.feedback != WalkConfig().generator.feedback:
        parts.append(f"--feedback {walk.generator.feedback}")
    if params.path:
        parts.append(f"--params {shlex.quote(str(params.path))}")
    return " ".join(parts)


def cell_key(group: str, walk: WalkConfig, params: PolicyParameters, tasks: list[Task]) -> str:
    """The file stem of a cell's rows: readable names, then a digest of everything its episodes depend on."""
    identity = {
        "group": group,
        "walk": to_plain(walk),
        "params": params.path,
        "params_sha256": params.sha256,
        "search_seed": params.search_seed,
        "episodes": [[task.terrain_seed, task.noise_seed] for task in tasks],
    }
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]
    return f"{group}_{walk.policy}_{walk.terrain}_v{walk.generator.speed:g}_s{params.search_seed}_{digest}"


#: The largest cell file read back (a cell of 100 seeds x 10 evals is about 1 MB).
MAX_CELL_BYTES = 20_000_000


def read_cell(path: Path, tasks: list[Task]) -> list[dict]:
    """A finished cell's rows (ValueError naming the file where it holds no row per episode; which episodes they
    are, its name's digest says)."""
    rows = read_json(path, "evaluation cell", MAX_CELL_BYTES)
    if not isinstance(rows, list) or len(rows) != len(tasks) or not all(isinstance(r, dict) for r in rows):
        raise ConfigError(f"{path}: holds no {len(tasks)} episode rows; remove it to walk that cell again")
    return rows


def run_grid(
    config: EvaluationConfig,
    parameters: dict[tuple[str, str, int], PolicyParameters],
    progress: bool = True,
    cells: Path | None = None,
) -> list[dict]:
    """Every episode of the grid (each training run of each cell, and the speed sweep), one row each
    (RESULT_COLUMNS); with `cells`, finished cells are read from there and each new one is written there as it
    finishes (module docstring)."""
    groups: list[tuple[str, WalkConfig, PolicyParameters]] = []
    for policy in config.policies:
        for terrain in config.terrains:
            for seed in config.runs(policy):
                params = parameters[policy, terrain, seed]
                walk = config.walk(policy, terrain)
                if params.network is not None:
                    walk = dataclasses.replace(walk, network=params.network)
                groups.append(("grid", walk, params))
    if config.speed_sweep and "flat" in config.terrains:
        for speed in config.speed_sweep:
            groups.append(("speed_sweep", config.walk("sa", "flat", speed), PolicyParameters(np.zeros(0), "", "")))
    seeds = config.terrain_seeds()
    cell_tasks = [
        [Task(params.theta, s, evaluation_noise_seed(s, e), walk) for s in seeds for e in range(config.evals)]
        for _, walk, params in groups
    ]
    cell_paths = [
        cells / f"{cell_key(group, walk, params, tasks)}.json" if cells is not None else None
        for (group, walk, params), tasks in zip(groups, cell_tasks)
    ]
    finished = [
        read_cell(path, tasks) if path is not None and path.is_file() else None
        for path, tasks in zip(cell_paths, cell_tasks)
    ]
    todo = [k for k, rows in enumerate(finished) if rows is None]
    ledger: dict = {"seconds": {}, "grid": []}
    if cells is not None:
        cells.mkdir(parents=True, exist_ok=True)
        ledger = _read_wall_times(cells.parent)
        ledger["grid"] = [path.stem for path in cell_paths if path is not None]
        atomic_write_json(cells.parent / WALL_TIMES, ledger)
    total = len(groups) * len(seeds) * config.evals
    with tqdm(total=total, disable=not progress, unit="episode", dynamic_ncols=True, file=sys.stderr) as bar:
        bar.update(total - sum(len(cell_tasks[k]) for k in todo))
        if todo:
            with make_runner(
                groups[todo[0]][1],
                config.workers,
                diagrams=len(todo) * len(seeds),
                diagrams_per_worker=config.diagrams_per_worker,
            ) as runner:
                since = time.perf_counter()  # the first cell's time holds the workers' start
                for k in todo:
                    group, walk, params = groups[k]
                    tasks = cell_tasks[k]
                    rows = [_row(group, walk, params, t, result) for t, result in zip(tasks, runner.map(tasks))]
                    path = cell_paths[k]
                    if path is not None:
                        atomic_write_json(path, rows)
                        now = time.perf_counter()
                        ledger["seconds"][path.stem] = now - since
                        since = now
                        atomic_write_json(path.parent.parent / WALL_TIMES, ledger)  # beside cells/
                    finished[k] = rows
                    bar.update(len(tasks))
    return [row for rows in finished if rows is not None for row in rows]


#: Beside a grid's cells directory: each cell's wall time (s) by its file's stem, and the last run's cells.
WALL_TIMES = "wall_times.json"
#: The largest wall-time ledger read (a cell's entry is under 60 bytes).
MAX_WALL_TIMES_BYTES = 10_000_000


def _read_wall_times(directory: Path) -> dict:
    path = directory / WALL_TIMES
    if not path.is_file():
        return {"seconds": {}, "grid": []}
    ledger = read_json(path, "wall-time ledger", MAX_WALL_TIMES_BYTES)
    if not isinstance(ledger, dict) or not isinstance(ledger.get("seconds"), dict):
        raise ValueError(f"{path}: not a wall-time ledger (a JSON object with 'seconds' and 'grid')")
    return {"seconds": dict(ledger["seconds"]), "grid": list(ledger.get("grid", []))}


def grid_wall_seconds(directory: Path) -> float | None:
    """The wall time (s) the last grid whose cells are in `directory`/cells took over all its resumes: the sum of
    its cells' times; None where one of its cells has none (walked by code that kept no times) or none ran."""
    ledger = _read_wall_times(directory)
    times = [ledger["seconds"].get(stem) for stem in ledger["grid"]]
    if not times or any(not isinstance(t, (int, float)) for t in times):
        return None
    return float(sum(times))


def _row(group: str, walk: WalkConfig, params: PolicyParameters, task: Task, result: TaskResult) -> dict:
    S = planned_samples(walk.seconds, walk.generator.period)
    scores = Scores.from_sums(result.sums, S)
    d, acc, power, samples = (float(v) for v in result.sums)
    return {
        "group": group,
        "policy": walk.policy,
        "terrain": walk.terrain,
        "speed": walk.generator.speed,
        "terrain_seed": task.terrain_seed,
        "noise_seed": task.noise_seed,
        "seconds": walk.seconds,
        "physics": walk.physics.engine,
        "search_seed": params.search_seed,
        "params": params.path,
        "params_sha256": params.sha256,
        "D": scores.D if result.ok else float("nan"),
        "S_d": scores.S_d if result.ok else float("nan"),
        "P_d": scores.P_d if result.ok else float("nan"),
        "distance": scores.distance if result.ok else float("nan"),
        "fell": int(result.termination.value == "tilt"),
        "termination": result.termination.value,
        "error": result.error,
        "d": d,
        "acc_sum": acc,
        "power_sum": power,
        "samples": samples,
        "command": rerun_command(walk, params, task.terrain_seed, task.noise_seed),
    }
