"""`python -m hexdrake.evaluate`: every policy on every terrain, on held-out seeds, with statistics (Chapter 3).

    python -m hexdrake.evaluate [--policies P ...] [--terrains T ...] [--seeds K] [--evals E]
        [--speed V] [--seconds T] [--params-dir DIR] [--physics drake|bullet] [--workers K]
        [--speed-sweep V ...] [--out DIR]

For each policy x terrain it runs K held-out terrain seeds (HELDOUT_SEED_BASE + k,
never trained on) x E observation-noise seeds, forward, and reports D, S_d, P_d
(Section 2.6), distance and falls as mean +- std and a 95 % interval over the
terrain seeds (hexdrake.statistics). The parameters of a learned policy come from
`DIR/<policy>_<terrain>[_speed<V>].npz` (`policy_file_name`); every file is read
and checked -- policy, length, robot, speed -- before any episode runs. SA needs
no file. The speed sweep runs SA on flat at each speed (Fig. 2.7).

Writes into --out: `results.csv` (one row per episode, with the command that
reruns it), `summary.json`, `tables.md` (Tables 3.1-3.6's layout) and the plots
of hexdrake.report. Episodes run in parallel on --workers processes; the numbers
depend only on the settings, never on the worker count.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import io
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexdrake.cli import CliParser, exits_2_on_bad_input, fail
from hexdrake.diagram import WalkConfig
from hexdrake.evaluator import planned_samples
from hexdrake.files import atomic_write_text, check_output_dir, load_parameters
from hexdrake.limits import MAX_EVALS, MAX_WORKERS, SEED_LIMIT, check_int, check_number
from hexdrake.networks import policy_parameter_count
from hexdrake.parallel import Task, TaskResult, make_runner
from hexdrake.physics import ENGINES, physics_config_for
from hexdrake.policies import POLICY_NAMES, policy_spec
from hexdrake.statistics import METRICS, Summary, seed_scores
from hexdrake.terrain import PRESET_NAMES

#: Held-out terrain seeds are HELDOUT_SEED_BASE + k: training uses small seeds, and the experiment's budgets
#: keep them below this.
HELDOUT_SEED_BASE = 1000
DEFAULT_PARAMS_DIR = Path("models/policies")
DEFAULT_SPEED_SWEEP: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
MAX_HELDOUT_SEEDS = 100


def policy_file_name(policy: str, terrain: str, speed: float = 1.0) -> str:
    """`<policy>_<terrain>.npz`, or `<policy>_<terrain>_speed<V>.npz` for a generator speed other than 1.

    LUA has no movement generator, so the speed changes nothing for it and its file has no speed in its name
    (the thesis's LUA rows of Tables 3.1 and 3.2 are the same numbers).
    """
    if speed == 1.0 or not uses_generator(policy):
        return f"{policy}_{terrain}.npz"
    return f"{policy}_{terrain}_speed{speed:g}.npz"


def uses_generator(policy: str) -> bool:
    return policy_spec(policy).structured


def noise_seed(terrain_seed: int, evaluation: int) -> int:
    """The observation-noise seed of evaluation `evaluation` on held-out terrain `terrain_seed`."""
    return (30_000 + 64 * terrain_seed + evaluation) % SEED_LIMIT


@dataclass
class EvaluationConfig:
    """The grid: policies x terrains x `seeds` held-out terrains x `evals` noise seeds, `seconds` each."""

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

    def __post_init__(self) -> None:
        for name, one, accepted in (("policies", "policy", POLICY_NAMES), ("terrains", "terrain", PRESET_NAMES)):
            values = getattr(self, name)
            if not values:
                raise ValueError(f"--{name}: give at least one of {list(accepted)}")
            for value in values:
                if value not in accepted:
                    raise ValueError(f"--{name}: unknown {one} {value!r}; accepted values are {list(accepted)}")
        check_int("--seeds", self.seeds, 1, MAX_HELDOUT_SEEDS)
        check_int("--evals", self.evals, 1, MAX_EVALS)
        check_int("--workers", self.workers, 1, MAX_WORKERS)
        check_number("--speed", self.speed, 0.0, 5.0, low_open=True)
        check_number("--seconds", self.seconds, 0.0, 600.0, low_open=True)
        for v in self.speed_sweep:
            check_number("--speed-sweep", v, 0.0, 5.0, low_open=True)
        if self.physics not in ENGINES:
            raise ValueError(f"--physics: {self.physics!r} is not one of {list(ENGINES)}")

    def terrain_seeds(self) -> list[int]:
        return [HELDOUT_SEED_BASE + k for k in range(self.seeds)]

    def walk(self, policy: str, terrain: str, speed: float | None = None) -> WalkConfig:
        base = WalkConfig(terrain=terrain, policy=policy, seconds=self.seconds)
        return dataclasses.replace(base, physics=physics_config_for(self.physics),
                                   generator=dataclasses.replace(base.generator,
                                                                 speed=self.speed if speed is None else speed))


@dataclass(frozen=True)
class PolicyParameters:
    theta: np.ndarray
    path: str  # "" for SA
    sha256: str


def load_grid_parameters(config: EvaluationConfig) -> dict[tuple[str, str], PolicyParameters]:
    """Every parameter file the grid needs, read and checked (raises ValueError naming the file and problem)."""
    from hexdrake.config import ConfigError, parse_yaml
    from hexdrake.train import TrainConfig

    out: dict[tuple[str, str], PolicyParameters] = {}
    robot = WalkConfig().robot
    for policy in config.policies:
        for terrain in config.terrains:
            if not policy_spec(policy).networks:
                out[policy, terrain] = PolicyParameters(np.zeros(0), "", "")
                continue
            path = Path(config.params_dir) / policy_file_name(policy, terrain, config.speed)
            if not path.is_file():
                raise ValueError(f"--params-dir: {path} is missing: policy {policy!r} on {terrain!r} at speed "
                                 f"{config.speed:g} needs it (train it with python -m hexdrake.experiment or "
                                 f"hexdrake.train, or leave {policy!r} out of --policies)")
            walk = config.walk(policy, terrain)
            data = load_parameters(path, policy=policy, expected_size=policy_parameter_count(policy, walk.network))
            if data["config"]:
                from hexdrake.config import load_dataclass

                try:
                    trained = load_dataclass(TrainConfig, parse_yaml(data["config"]), f"{path}: config")
                except (ConfigError, ValueError) as exc:
                    raise ValueError(f"{path}: its stored training config cannot be read: {exc}") from exc
                if trained.walk.robot != robot:
                    raise ValueError(f"{path}: trained for another robot (its HexapodParams differ from the "
                                     "default robot this evaluation uses)")
                if uses_generator(policy) and trained.walk.generator.speed != config.speed:
                    raise ValueError(f"{path}: trained at generator speed {trained.walk.generator.speed:g}, not "
                                     f"the requested --speed {config.speed:g}")
            out[policy, terrain] = PolicyParameters(data["theta"], str(path),
                                                    hashlib.sha256(path.read_bytes()).hexdigest()[:16])
    return out


def rerun_command(walk: WalkConfig, params: PolicyParameters, terrain_seed: int, noise: int) -> str:
    parts = ["python -m hexdrake.walk", f"--policy {walk.policy}", f"--terrain {walk.terrain}",
             f"--seed {terrain_seed}", f"--speed {walk.generator.speed:g}", f"--seconds {walk.seconds:g}",
             f"--physics {walk.physics.engine}", f"--noise-seed {noise}"]
    if params.path:
        parts.append(f"--params {params.path}")
    return " ".join(parts)


RESULT_COLUMNS = ("group", "policy", "terrain", "speed", "terrain_seed", "noise_seed", "seconds", "physics",
                  "params", "params_sha256", "D", "S_d", "P_d", "distance", "fell", "termination", "error",
                  "d", "acc_sum", "power_sum", "samples", "command")


def run_grid(config: EvaluationConfig, parameters: dict[tuple[str, str], PolicyParameters],
             progress: bool = True) -> list[dict]:
    """Every episode of the grid (and the speed sweep), one row each (RESULT_COLUMNS)."""
    from tqdm import tqdm

    groups: list[tuple[str, WalkConfig, PolicyParameters]] = []
    for policy in config.policies:
        for terrain in config.terrains:
            groups.append(("grid", config.walk(policy, terrain), parameters[policy, terrain]))
    if config.speed_sweep and "flat" in config.terrains:
        for speed in config.speed_sweep:
            groups.append(("speed_sweep", config.walk("sa", "flat", speed), PolicyParameters(np.zeros(0), "", "")))
    seeds = config.terrain_seeds()
    total = len(groups) * len(seeds) * config.evals
    rows: list[dict] = []
    runner = make_runner(groups[0][1], config.workers)
    bar = tqdm(total=total, disable=not progress, unit="episode", dynamic_ncols=True, file=sys.stderr)
    try:
        for group, walk, params in groups:
            tasks = [Task(params.theta, s, noise_seed(s, e), walk) for s in seeds for e in range(config.evals)]
            for task, result in zip(tasks, runner.map(tasks)):
                rows.append(_row(group, walk, params, task, result))
            bar.update(len(tasks))
    finally:
        bar.close()
        runner.close()
    return rows


def _row(group: str, walk: WalkConfig, params: PolicyParameters, task: Task, result: TaskResult) -> dict:
    from hexdrake.evaluator import Scores

    S = planned_samples(walk.seconds, walk.generator.period)
    scores = Scores.from_sums(result.sums, S)
    d, acc, power, samples = (float(v) for v in result.sums)
    return {"group": group, "policy": walk.policy, "terrain": walk.terrain, "speed": walk.generator.speed,
            "terrain_seed": task.terrain_seed, "noise_seed": task.noise_seed, "seconds": walk.seconds,
            "physics": walk.physics.engine, "params": params.path, "params_sha256": params.sha256,
            "D": scores.D if result.ok else float("nan"), "S_d": scores.S_d if result.ok else float("nan"),
            "P_d": scores.P_d if result.ok else float("nan"),
            "distance": scores.distance if result.ok else float("nan"),
            "fell": int(result.termination.value == "tilt"), "termination": result.termination.value,
            "error": result.error, "d": d, "acc_sum": acc, "power_sum": power, "samples": samples,
            "command": rerun_command(walk, params, task.terrain_seed, task.noise_seed)}


def write_results_csv(rows: list[dict], path: Path) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(RESULT_COLUMNS))
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in row.items()})
    atomic_write_text(path, buffer.getvalue())


def read_results_csv(path: Path) -> list[dict]:
    """The rows of a results.csv, numbers as numbers."""
    numeric = {"speed", "seconds", "D", "S_d", "P_d", "distance", "d", "acc_sum", "power_sum", "samples"}
    integer = {"terrain_seed", "noise_seed", "fell"}
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for k in numeric:
            row[k] = float(row[k])
        for k in integer:
            row[k] = int(row[k])
    return rows


def summarize(rows: list[dict], group: str = "grid") -> dict[tuple[str, str, float], dict]:
    """Per (policy, terrain, speed): per-seed metrics and their Summary, computed from the episode rows' sums."""
    cells: dict[tuple[str, str, float], dict[int, list[dict]]] = {}
    for row in rows:
        if row["group"] == group:
            cells.setdefault((row["policy"], row["terrain"], row["speed"]), {}).setdefault(row["terrain_seed"],
                                                                                            []).append(row)
    out = {}
    for key, by_seed in cells.items():
        per_seed: dict[str, dict[int, float]] = {m: {} for m in METRICS}
        failed = 0
        for seed, episodes in sorted(by_seed.items()):
            ok = [e for e in episodes if not e["error"]]
            failed += len(episodes) - len(ok)
            if not ok:
                continue
            sums = [np.array([e["d"], e["acc_sum"], e["power_sum"], e["samples"]]) for e in ok]
            planned = planned_samples(ok[0]["seconds"], WalkConfig().generator.period)
            for metric, value in seed_scores(sums, [bool(e["fell"]) for e in ok], planned).items():
                per_seed[metric][seed] = value
        out[key] = {"per_seed": per_seed, "summary": {m: Summary.of(list(v.values())) for m, v in per_seed.items()},
                    "episodes": sum(len(v) for v in by_seed.values()), "failed": failed}
    return out


def summary_json(summary: dict) -> str:
    def plain(s: Summary) -> dict:
        return {k: (None if not np.isfinite(v) else v) for k, v in dataclasses.asdict(s).items()}

    data = [{"policy": p, "terrain": t, "speed": v, "episodes": cell["episodes"], "failed": cell["failed"],
             **{m: plain(s) for m, s in cell["summary"].items()}} for (p, t, v), cell in sorted(summary.items())]
    return json.dumps(data, indent=1) + "\n"


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.evaluate", description=(__doc__ or "").splitlines()[0])
    p.add_argument("--policies", nargs="+", help=f"of {', '.join(POLICY_NAMES)} (default: all)")
    p.add_argument("--terrains", nargs="+", help=f"of {', '.join(PRESET_NAMES)} (default: all)")
    p.add_argument("--seeds", type=int, help="held-out terrain seeds per terrain (default 5)")
    p.add_argument("--evals", type=int, help="observation-noise seeds per terrain seed (default 2)")
    p.add_argument("--speed", type=float, help="movement generator speed (default 1.0; 0.3 for Table 3.1)")
    p.add_argument("--seconds", type=float, help="episode length in s (default 10)")
    p.add_argument("--params-dir", type=Path, help=f"parameter files (default {DEFAULT_PARAMS_DIR})")
    p.add_argument("--physics", help="drake or bullet (default drake)")
    p.add_argument("--workers", type=int, help="parallel episode processes (default 2)")
    p.add_argument("--speed-sweep", type=float, nargs="*", help="SA speeds on flat for Fig. 2.7 (none: skip)")
    p.add_argument("--out", type=Path, default=Path("runs/evaluation"), help="output directory")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    return p


def config_from_args(args: argparse.Namespace) -> EvaluationConfig:
    changes = {name: getattr(args, name) for name in ("policies", "terrains", "seeds", "evals", "speed", "seconds",
                                                      "physics", "workers", "speed_sweep")
               if getattr(args, name) is not None}
    if args.params_dir is not None:
        changes["params_dir"] = str(args.params_dir)
    return EvaluationConfig(**changes)


def evaluate(config: EvaluationConfig, out: Path, plots: bool = True, progress: bool = True,
             training_logs: Callable[[], dict[str, Path]] | None = None) -> dict:
    """Runs the grid and writes every output into `out`; returns the summary."""
    from hexdrake.report import write_plots, write_tables

    parameters = load_grid_parameters(config)
    rows = run_grid(config, parameters, progress)
    out.mkdir(parents=True, exist_ok=True)
    write_results_csv(rows, out / "results.csv")
    summary = summarize(rows)
    atomic_write_text(out / "summary.json", summary_json(summary))
    write_tables(summary, config, out / "tables.md")
    if plots:
        write_plots(rows, summary, config, out, training_logs() if training_logs else None)
    return summary


@exits_2_on_bad_input
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    config = config_from_args(args)
    check_output_dir(args.out, "--out")
    try:
        load_grid_parameters(config)  # every file checked before any episode
    except ValueError as exc:
        return fail(str(exc))
    from hexdrake.report import training_logs_in

    evaluate(config, args.out, plots=not args.no_plots,
             training_logs=lambda: training_logs_in(Path(config.params_dir)))
    print(f"{len(config.policies)} policies x {len(config.terrains)} terrains x {config.seeds} seeds x "
          f"{config.evals} evals -> {args.out / 'results.csv'}, {args.out / 'tables.md'}")
    print((args.out / "tables.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
