"""`python -m hexdrake.train`: CMA-ES on the policy networks (thesis Section 2.5, Algorithms 5-6).

    python -m hexdrake.train [--policy NAME] [--terrain NAME] [--search-seed S]
        [--terrain-seeds S ...] [--generations G] [--population J] [--evals E] [--seconds T]
        [--workers K] [--backend local|ray] [--ray-address ADDRESS] [--physics drake|bullet|mujoco]
        [--out DIR] [--resume] [--config FILE.yaml] [--no-compare]

The run directory holds `config.yaml` (the resolved TrainConfig), `log.csv`
(one row per generation), `best.npz` (parameters, policy, config; no pickle)
and `checkpoint.npz`, all written atomically after every generation. The
checkpoint stores every asked candidate and its loss; `--resume` rebuilds the
optimizer by replaying them (asks are deterministic for a seed) and carries on,
reaching the same result as an uninterrupted run.

With no arguments this is the project's main job: it trains `lsa` on
`big_bumps`, then compares the trained policy with `sa` on held-out terrain
seeds and writes a Meshcat HTML replay of the best held-out episode. The
library function behind it is `hexdrake.learning.run.train_run`.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hexdrake.commands.cli import (
    CliParser,
    apply_walk_arguments,
    command_main,
    fail,
    interrupted,
    path_argument,
)
from hexdrake.contract.names import BACKENDS, COURSE, ENGINES, PRESET_NAMES
from hexdrake.control.policies import POLICY_NAMES

if TYPE_CHECKING:
    from hexdrake.learning.config import TrainConfig


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.train", description=(__doc__ or "").splitlines()[0])
    p.add_argument("--policy", help=f"one of {', '.join(n for n in POLICY_NAMES if n != 'sa')} (default lsa)")
    p.add_argument("--terrain", help=f"one of {', '.join(PRESET_NAMES)} or {COURSE} (default big_bumps)")
    p.add_argument("--seconds", type=float, help="episode length in s (default 6)")
    p.add_argument("--physics", help=f"physics engine: one of {', '.join(ENGINES)} (default drake)")
    p.add_argument("--search-seed", type=int, help="CMA-ES and observation-noise seed (default 0)")
    p.add_argument("--terrain-seeds", type=int, nargs="+", help="training terrain seeds (default 0 1 2)")
    p.add_argument("--generations", type=int, help="CMA-ES generations G (default 10)")
    p.add_argument("--population", type=int, help="candidates J per generation (default 10)")
    p.add_argument("--evals", type=int, help="observation-noise seeds E per candidate and terrain (default 1)")
    p.add_argument("--workers", type=int, help="parallel episode processes (default 2)")
    p.add_argument("--backend", help=f"one of {', '.join(BACKENDS)} (default local)")
    p.add_argument("--ray-address", help="with --backend ray: the cluster to join (default: start a local Ray)")
    p.add_argument("--out", type=path_argument, help="run directory (default runs/<policy>_<terrain>_s<search seed>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint (default off)")
    p.add_argument("--config", type=path_argument, help="TrainConfig YAML (flags override it; default none)")
    p.add_argument(
        "--no-compare",
        action="store_true",
        help="skip the held-out comparison and replay (default: compare and record)",
    )
    return p


def resolve_config(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """`base` (default: the --config file, or the defaults) with the flags applied; raises ConfigError/ValueError."""
    from hexdrake.common.config import load_yaml
    from hexdrake.learning.config import TrainConfig

    if base is None:
        base = load_yaml(TrainConfig, args.config) if args.config else TrainConfig()
    changes: dict = {
        name: getattr(args, name)
        for name in (
            "search_seed",
            "terrain_seeds",
            "generations",
            "population",
            "evals",
            "workers",
            "backend",
            "ray_address",
        )
        if getattr(args, name) is not None
    }
    changes["walk"] = apply_walk_arguments(base.walk, args)
    return dataclasses.replace(base, **changes)


@command_main
def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = make_parser().parse_args(argv)
    from hexdrake.common.config import load_yaml
    from hexdrake.learning.config import TrainConfig
    from hexdrake.learning.heldout import format_comparison
    from hexdrake.learning.run import default_run_directory, stored_config, train_run
    from hexdrake.learning.trainer import TrainingError

    if args.resume:
        if args.out is None:
            return fail("--resume: give the run directory with --out")
        out: Path = args.out
        if not (out / "checkpoint.npz").exists() and not (out / "config.yaml").exists():
            return fail(f"--resume: no run in {out} (neither checkpoint.npz nor config.yaml)")
        stored = stored_config(out, args.workers)
        config = resolve_config(args, base=load_yaml(TrainConfig, args.config) if args.config else stored)
    else:
        config = resolve_config(args)
        out = args.out or default_run_directory(config)
    try:
        result = train_run(
            config, out, resume=args.resume, compare=not args.no_compare, progress=lambda line: print(line, flush=True)
        )
    except KeyboardInterrupt:
        return interrupted(f"python -m hexdrake.train --resume --out {shlex.quote(str(out))}")
    except TrainingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if result.comparison is not None:
        print(format_comparison(config, result.comparison))
        if result.replay is not None:
            print(f"Meshcat replay of the best held-out episode ({config.policy}, best.npz): {result.replay}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
