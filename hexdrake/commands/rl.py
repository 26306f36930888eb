"""`python -m hexdrake.rl`: PPO (Stable-Baselines3) on hexdrake's Gymnasium environments.

    python -m hexdrake.rl [--action lua|lsa] [--terrain NAME] [--seed S] [--terrain-seeds S ...]
        [--timesteps N | --simulated-seconds T] [--seconds T] [--workers K] [--physics drake|bullet|mujoco]
        [--out DIR] [--resume] [--config FILE.yaml]

Trains with two environments stepped in parallel, shows progress, and after every update writes the run
directory (hexdrake.rl.ppo): config.yaml, log.csv, checkpoint.pt and policy.npz -- the actor as a hexdrake
parameter file, walked with `python -m hexdrake.walk --policy ppo_<action> --params DIR/policy.npz` with no
torch. `--resume` continues a run from its last update. Needs the extra `ppo` (torch, stable-baselines3).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hexdrake.commands.cli import CliParser, command_main, fail, interrupted, path_argument
from hexdrake.contract.names import COURSE, ENGINES, PRESET_NAMES

if TYPE_CHECKING:
    from hexdrake.rl.ppo_config import PPOConfig


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.rl", description=(__doc__ or "").splitlines()[0])
    p.add_argument("--action", help="lua (18 joint targets) or lsa (gait phases, torso height, leg lifts; default)")
    p.add_argument("--terrain", help=f"one of {', '.join(PRESET_NAMES)} or {COURSE} (default flat)")
    p.add_argument("--seed", type=int, help="PPO's seed (default 0)")
    p.add_argument("--terrain-seeds", type=int, nargs="+", help="training terrain seeds (default 0 1)")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--timesteps", type=int, help="environment steps of 20 ms (default 20480)")
    budget.add_argument(
        "--simulated-seconds", type=float, help="experience budget in simulated seconds (default: --timesteps)"
    )
    p.add_argument("--seconds", type=float, help="episode length in s (default 6)")
    p.add_argument("--workers", type=int, help="processes the two environments step in (default 2)")
    p.add_argument("--physics", help=f"physics engine: one of {', '.join(ENGINES)} (default drake)")
    p.add_argument("--out", type=path_argument, help="run directory (default runs/ppo_<action>_<terrain>_s<seed>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint (default off)")
    p.add_argument("--config", type=path_argument, help="PPOConfig YAML (flags override it; default none)")
    return p


def resolve_config(args: argparse.Namespace, base: PPOConfig) -> PPOConfig:
    """`base` with the flags applied (validated again by `dataclasses.replace`)."""
    from hexdrake.physics.config import physics_config_for

    walk_changes: dict = {}
    if args.action is not None:
        walk_changes["policy"] = args.action
    if args.terrain is not None:
        walk_changes["terrain"] = args.terrain
    if args.seconds is not None:
        walk_changes["seconds"] = args.seconds
    if args.physics is not None:
        walk_changes["physics"] = physics_config_for(args.physics, base.walk.physics)
    changes: dict = {"walk": dataclasses.replace(base.walk, **walk_changes)}
    for name in ("seed", "terrain_seeds", "timesteps", "workers"):
        if getattr(args, name) is not None:
            changes[name] = getattr(args, name)
    if args.simulated_seconds is not None:
        seconds = args.simulated_seconds
        if not (math.isfinite(seconds) and seconds > 0):
            raise ValueError(f"--simulated-seconds: must be a finite number > 0, got {seconds}")
        changes["timesteps"] = max(1, round(seconds / changes["walk"].generator.period))
    return dataclasses.replace(base, **changes)


@command_main
def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = make_parser().parse_args(argv)
    try:
        from hexdrake.rl.ppo import stored_ppo_config, train_ppo
    except ImportError as exc:
        return fail(f"PPO needs the extra 'ppo' (pip install -e \".[ppo]\" in the checkout): {exc}")
    from tqdm import tqdm

    from hexdrake.common.config import load_yaml
    from hexdrake.rl.ppo_config import PPOConfig

    if args.resume:
        if args.out is None:
            return fail("--resume: give the run directory with --out")
        out: Path = args.out
        if not (out / "checkpoint.pt").exists() and not (out / "config.yaml").exists():
            return fail(f"--resume: no run in {out} (neither checkpoint.pt nor config.yaml)")
        stored = stored_ppo_config(out, args.workers)
        config = resolve_config(args, load_yaml(PPOConfig, args.config) if args.config else stored)
        from hexdrake.learning.rundir import differences

        changed = differences(stored, config, ignore=("workers", "timesteps"))
        if changed:
            name, was, asked = changed[0]
            return fail(
                f"--resume: {name} is {was!r} in {out / 'config.yaml'} but {asked!r} was asked; a resumed "
                "run keeps its settings (only --workers and --timesteps may change)"
            )
    else:
        config = resolve_config(args, load_yaml(PPOConfig, args.config) if args.config else PPOConfig())
        out = args.out or Path("runs") / f"ppo_{config.policy}_{config.walk.terrain}_s{config.seed}"
    steps = config.updates * config.n_steps * config.n_envs
    print(
        f"PPO {config.policy} on {config.walk.terrain}: {steps} steps ({steps * config.walk.generator.period:g} "
        f"simulated s) in {config.updates} updates -> {out}",
        file=sys.stderr,
    )
    try:
        with tqdm(total=steps, unit="step", file=sys.stderr, mininterval=2.0) as bar:
            run = train_ppo(config, out, resume=args.resume, progress=bar)
    except KeyboardInterrupt:
        return interrupted(f"python -m hexdrake.rl --resume --out {shlex.quote(str(out))}")
    print(
        f"trained ppo {config.policy} on {config.walk.terrain}: {run.policy_path} (log {run.log_path}); walk it "
        f"with python -m hexdrake.walk --policy ppo_{config.policy} --terrain {config.walk.terrain} --params "
        f"{run.policy_path}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
