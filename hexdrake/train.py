"""`python -m hexdrake.train`: CMA-ES on the policy networks (thesis Sections 2.5, Algorithms 5-6).

    python -m hexdrake.train [--policy NAME] [--terrain NAME] [--search-seed S]
        [--terrain-seeds S ...] [--generations G] [--population J] [--evals E] [--seconds T]
        [--workers K] [--backend local|ray] [--ray-address ADDRESS] [--physics drake|bullet]
        [--out DIR] [--resume] [--config FILE.yaml] [--no-compare]

Each generation asks nevergrad's CMA-ES for J candidates, evaluates each on
every training terrain seed E times (different observation noise, the same
noise for every candidate of a generation), and tells it the loss -D: the
sparse reward of Section 2.5 is the distance score D (Eq. 2.26) over all of a
candidate's episodes. CMA-ES searches z with theta = theta_0 + scale * z, so
one step size fits networks whose outputs are in metres and in gait logits.

The run directory holds `config.yaml` (the resolved TrainConfig), `log.csv`
(one row per generation), `best.npz` (parameters, policy, config; no pickle)
and `checkpoint.npz`, all written atomically after every generation. The
checkpoint stores every asked candidate and its loss; `--resume` rebuilds the
optimizer by replaying them (asks are deterministic for a seed) and carries on,
reaching the same result as an uninterrupted run.

With no arguments this is the project's main job: it trains `lsa` on
`big_bumps`, then compares the trained policy with `sa` on held-out terrain
seeds and writes a Meshcat HTML replay of the best held-out episode.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexdrake.cli import CliParser, apply_walk_arguments, exits_2_on_bad_input, fail
from hexdrake.config import ConfigError, load_yaml
from hexdrake.diagram import WalkConfig
from hexdrake.files import (
    atomic_write_text,
    check_output_dir,
    make_dirs_undoably,
    remove_created,
)
from hexdrake.heldout import compare_on_heldout, heldout_noise_seed, print_comparison
from hexdrake.limits import (
    MAX_EVALS,
    MAX_GENERATIONS,
    MAX_POPULATION,
    MAX_WORKERS,
    check_int,
    check_number,
    check_seed,
    check_seeds,
)
from hexdrake.parallel import BACKENDS, Backend, Runner, make_runner
from hexdrake.policies import POLICY_NAMES
from hexdrake.ray_backend import parse_ray_address
from hexdrake.reward import RewardConfig
from hexdrake.rundir import RESUMABLE_FIELDS, RunDirectory, differences
from hexdrake.terrain import PRESET_NAMES
from hexdrake.trainer import Trainer, TrainingError, load_checked_checkpoint

log = logging.getLogger("hexdrake.train")

#: Search scale per network (TrainConfig.search_scale): a unit step in z moves theta by this much. The GP's
#: 0.2 is a fifth of its largest initial weight (O(1) logits, NetworkConfig.gp_initial_scale).
DEFAULT_SEARCH_SCALE: dict[str, float] = {"gp": 0.2, "th": 0.03, "lh": 0.03, "lua": 0.05}


def _default_training_walk() -> WalkConfig:
    return WalkConfig(policy="lsa", terrain="big_bumps", seconds=6.0)


@dataclass
class TrainConfig:
    """A training run: the search settings and the walking setup every candidate is scored in.

    search_seed: CMA-ES and observation-noise seed.
    terrain_seeds: terrains every candidate is evaluated on (the walk's `seed` is replaced by each).
    heldout_seeds: terrains for the final comparison (never trained on).
    generations (G), population (J), evals (E): Algorithm 5's loops.
    sigma: CMA-ES initial step size in the scaled search space.
    workers: parallel episode workers.
    backend: "local" (in process for 1 worker, else a process pool) or "ray".
    ray_address: the Ray cluster to join with backend "ray" (None: start a local Ray).
    search_scale: per network ("gp", "th", "lh", "lua"), how far theta moves for a unit step in z.
    reward: shaping of the training reward (hexdrake.reward); all weights 0, the default, is the thesis's D.
    walk: the walking setup: policy, terrain, episode seconds, robot, generator, network, physics.
    """

    search_seed: int = 0
    terrain_seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    heldout_seeds: list[int] = field(default_factory=lambda: [101, 102, 103, 104])
    generations: int = 10
    population: int = 10
    evals: int = 1
    sigma: float = 0.5
    workers: int = 2
    backend: Backend = "local"
    ray_address: str | None = None
    search_scale: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_SEARCH_SCALE))
    reward: RewardConfig = field(default_factory=RewardConfig)
    walk: WalkConfig = field(default_factory=_default_training_walk)

    def __post_init__(self) -> None:
        check_seed("search_seed", self.search_seed)
        check_seeds("terrain_seeds", self.terrain_seeds)
        check_seeds("heldout_seeds", self.heldout_seeds)
        check_int("generations", self.generations, 1, MAX_GENERATIONS)
        if isinstance(self.population, int) and not isinstance(self.population, bool) and self.population < 2:
            raise ValueError(f"population: must be >= 2 for CMA-ES, got {self.population}")
        check_int("population", self.population, 2, MAX_POPULATION)
        check_int("evals", self.evals, 1, MAX_EVALS)
        check_int("workers", self.workers, 1, MAX_WORKERS)
        check_number("sigma", self.sigma, 0.0, 10.0, low_open=True)
        if not isinstance(self.search_scale, dict) or set(self.search_scale) != set(DEFAULT_SEARCH_SCALE):
            raise ValueError(f"search_scale: expected a value for each of {sorted(DEFAULT_SEARCH_SCALE)}, got "
                             f"{self.search_scale!r}")
        for name, value in self.search_scale.items():
            check_number(f"search_scale.{name}", value, 0.0, 100.0, low_open=True)
        if self.backend not in BACKENDS:
            raise ValueError(f"backend: {self.backend!r} is not one of {list(BACKENDS)}")
        if self.ray_address is not None:
            if self.backend != "ray":
                raise ValueError("ray_address: only used with backend 'ray'")
            parse_ray_address(self.ray_address)
        if self.walk.policy == "sa":
            raise ValueError("policy: 'sa' has no parameters to train; choose one of "
                             f"{[p for p in POLICY_NAMES if p != 'sa']}")

    @property
    def policy(self) -> str:
        return self.walk.policy

    @property
    def terrain(self) -> str:
        return self.walk.terrain

    def make_runner(self, walk: WalkConfig | None = None) -> Runner:
        """The episode runner these settings ask for (for `walk`, default: the training walk)."""
        return make_runner(self.walk if walk is None else walk, self.workers, self.backend, self.ray_address)


# ----------------------------------------------------------------- the loop
# ---------------------------------------------------------------------- CLI
def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.train", description=(__doc__ or "").splitlines()[0])
    p.add_argument("--policy", help=f"one of {', '.join(n for n in POLICY_NAMES if n != 'sa')} (default lsa)")
    p.add_argument("--terrain", help=f"one of {', '.join(PRESET_NAMES)} (default big_bumps)")
    p.add_argument("--seconds", type=float, help="episode length in s (default 6)")
    p.add_argument("--physics", help="physics engine: drake or bullet (default drake)")
    p.add_argument("--search-seed", type=int, help="CMA-ES and observation-noise seed (default 0)")
    p.add_argument("--terrain-seeds", type=int, nargs="+", help="training terrain seeds (default 0 1 2)")
    p.add_argument("--generations", type=int)
    p.add_argument("--population", type=int)
    p.add_argument("--evals", type=int)
    p.add_argument("--workers", type=int)
    p.add_argument("--backend", help=f"one of {', '.join(BACKENDS)} (default local)")
    p.add_argument("--ray-address", help="with --backend ray: the cluster to join (default: start a local Ray)")
    p.add_argument("--out", type=Path, help="run directory (default runs/<policy>_<terrain>_s<search seed>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--config", type=Path, help="TrainConfig YAML")
    p.add_argument("--no-compare", action="store_true", help="skip the held-out comparison and replay")
    return p


def resolve_config(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """`base` (default: the --config file, or the defaults) with the flags applied; raises ConfigError/ValueError."""
    if base is None:
        base = load_yaml(TrainConfig, args.config) if args.config else TrainConfig()
    changes: dict = {name: getattr(args, name) for name in ("search_seed", "terrain_seeds", "generations",
                                                            "population", "evals", "workers", "backend",
                                                            "ray_address")
                     if getattr(args, name) is not None}
    changes["walk"] = apply_walk_arguments(base.walk, args)
    return dataclasses.replace(base, **changes)


def resume_config(args: argparse.Namespace, out: Path) -> TrainConfig:
    """The run's own config.yaml, with the flags given with --resume, which must agree with it."""
    stored_path = out / "config.yaml"
    if not stored_path.is_file():
        raise ConfigError(f"--resume: {out} holds no run (no config.yaml)")
    stored = load_yaml(TrainConfig, stored_path)
    requested = resolve_config(args, base=load_yaml(TrainConfig, args.config) if args.config else stored)
    conflicts = differences(stored, requested, ignore=RESUMABLE_FIELDS)
    if conflicts:
        field, was, asked = conflicts[0]
        raise ConfigError(f"--resume: {field} is {was!r} in {stored_path} but {asked!r} was asked; a resumed run "
                          f"keeps its settings (only {', '.join(RESUMABLE_FIELDS)} may change)")
    return requested


@exits_2_on_bad_input
def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = make_parser().parse_args(argv)
    flags_config = resolve_config(args)
    out = args.out or Path("runs") / f"{flags_config.policy}_{flags_config.terrain}_s{flags_config.search_seed}"
    check_output_dir(out, "--out")
    checkpoint = out / "checkpoint.npz"
    resumed = None
    if args.resume:
        if not checkpoint.exists():
            return fail(f"--resume: no checkpoint in {out}")
        config = resume_config(args, out)
        resumed = load_checked_checkpoint(config, RunDirectory(out))
    else:
        if checkpoint.exists():
            return fail(f"{out} already holds a run; pass --resume to continue it or choose another --out")
        config = flags_config

    created = make_dirs_undoably(out)
    run_dir = RunDirectory(out)
    started = False
    try:
        run_dir.lock()
        runner = config.make_runner()
        try:
            trainer = Trainer(config, out, runner)
            start = trainer.resume(resumed) if args.resume else 0
            if not args.resume:
                atomic_write_text(out / "config.yaml", trainer.config_yaml)
            started = True
            t0 = time.perf_counter()
            try:
                trainer.run(start)
            except TrainingError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 1
            print(f"trained {config.policy} on {config.terrain}: best reward D = {trainer.best_reward:.6g} after "
                  f"{config.generations} generations ({time.perf_counter() - t0:.0f} s) -> {out / 'best.npz'}")
        finally:
            runner.close()
    except BaseException:
        if not started:  # a failed start leaves nothing behind
            run_dir.unlock()
            if not args.resume:
                with contextlib.suppress(OSError):
                    (out / "config.yaml").unlink(missing_ok=True)
            remove_created(created)
        raise
    finally:
        run_dir.unlock()
    if args.no_compare:
        return 0
    candidates = {"best.npz": trainer.best_theta}
    comparison = compare_on_heldout(config, candidates, config.make_runner)
    print_comparison(config, comparison)
    if config.walk.physics.engine != "drake":
        print("no Meshcat replay: it needs physics.engine drake (replay with python -m hexdrake.walk --params)")
        return 0
    from hexdrake.replay import record_episode

    # The best episode: the (best) trained parameter set with the longest held-out walk, on its best seed.
    label = max(candidates, key=lambda k: np.nanmean([d if d is not None else np.nan
                                                      for d in comparison[k]["per_seed_distance"]]))
    distances = [d if d is not None else -np.inf for d in comparison[label]["per_seed_distance"]]
    seed = config.heldout_seeds[int(np.argmax(distances))]
    replay = record_episode(dataclasses.replace(config.walk, seed=seed), candidates[label],
                            out / "best_episode.html", noise_seed=heldout_noise_seed(seed))
    print(f"Meshcat replay of the best held-out episode ({config.policy}, {label}, seed {seed}): {replay}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
