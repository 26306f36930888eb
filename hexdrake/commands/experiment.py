"""`python -m hexdrake.experiment`: the Chapter-3 campaign -- train every learnable policy, evaluate, report.

    python -m hexdrake.experiment [--out DIR] [--budget small|full] [--workers K]
        [--config FILE.yaml] [--policies P ...] [--terrains T ...] [--ship DIR] [--part cma_es|ppo|episodes]

`--part ppo` runs the PPO comparison of the budget's `ppo` section instead (hexdrake.experiment.ppo_runs;
needs the extra `ppo`): PPO trainings, their held-out evaluation, and the report again with its PPO section.

`--part episodes` gives the shipped LUA runs (their reward is shaped, so their logs are not D) their training
episodes for as many generations as the structured runs' experience takes, rerunning each from its file's config
and search seed and checking the rerun against its log (hexdrake.learning.training_episodes; needs --ship): the
report's training-speed claim reads LUA's training D from them.

What it trains, where it writes and how it resumes: hexdrake.experiment.campaign
(`run_campaign`).
"""

from __future__ import annotations

import argparse
import importlib.util
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hexdrake.commands.cli import CliParser, command_main, fail, interrupted, path_argument
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.control.policies import POLICY_NAMES

if TYPE_CHECKING:
    from hexdrake.experiment.campaign import Budget

PARTS: tuple[str, ...] = ("cma_es", "ppo", "episodes")


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.experiment", description=(__doc__ or "").splitlines()[0])
    p.add_argument(
        "--out",
        type=path_argument,
        default=Path("runs/experiment"),
        help="campaign directory (default runs/experiment)",
    )
    p.add_argument("--budget", default="full", help="small or full (default full)")
    p.add_argument("--workers", type=int, default=2, help="parallel episode processes (default 2)")
    p.add_argument(
        "--config", type=path_argument, help="budget file (default models/configs/experiment.yaml of the checkout)"
    )
    p.add_argument("--policies", nargs="+", help=f"subset of {', '.join(POLICY_NAMES)} (default all)")
    p.add_argument("--terrains", nargs="+", help=f"subset of {', '.join(PRESET_NAMES)} (default all)")
    p.add_argument(
        "--ship",
        type=path_argument,
        help="also copy each finished policy here, e.g. models/policies (default: nowhere)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots (default: draw them)")
    p.add_argument(
        "--part",
        default="cma_es",
        help="cma_es (the Chapter-3 campaign; default), ppo (the PPO comparison) or episodes (LUA's training D)",
    )
    return p


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    if args.budget not in ("small", "full"):
        return fail(f"--budget: {args.budget!r} is not one of ['small', 'full']")
    if args.part not in PARTS:
        return fail(f"--part: {args.part!r} is not one of {list(PARTS)}")
    from hexdrake.common.config import load_yaml
    from hexdrake.experiment.campaign import (
        DEFAULT_CONFIG,
        ExperimentConfig,
        Reporting,
        run_campaign,
        run_ppo_comparison,
    )
    from hexdrake.report.document import write_report
    from hexdrake.report.tables import EvaluationFiles

    reporting = Reporting(describer=EvaluationFiles, write_report=write_report)

    budget: Budget = getattr(load_yaml(ExperimentConfig, args.config or DEFAULT_CONFIG), args.budget)
    try:
        if args.part == "episodes":
            if args.ship is None:
                return fail("--part episodes: give --ship, the shipped policies' directory (e.g. models/policies)")
            _rerun_episodes(budget, args)
            return 0
        if args.part == "ppo":
            if importlib.util.find_spec("stable_baselines3") is None or importlib.util.find_spec("torch") is None:
                return fail(
                    "--part ppo: needs the extra 'ppo' (pip install -e \".[ppo]\" in the checkout: torch, "
                    "stable-baselines3)"
                )
            if args.policies or args.terrains:
                return fail("--policies, --terrains: the PPO part trains the budget's ppo.policies on ppo.terrains")
            run_ppo_comparison(
                budget,
                args.out,
                args.workers,
                args.ship,
                progress=lambda line: print(line, flush=True),
                reporting=reporting,
            )
            return 0
        run_campaign(
            budget,
            args.budget,
            args.out,
            args.policies,
            args.terrains,
            args.workers,
            args.ship,
            plots=not args.no_plots,
            progress=lambda line: print(line, flush=True),
            reporting=reporting,
        )
    except KeyboardInterrupt:
        return interrupted(
            shlex.join(["python", "-m", "hexdrake.experiment", *(argv if argv is not None else sys.argv[1:])])
        )
    return 0


def _rerun_episodes(budget: Budget, args: argparse.Namespace) -> None:
    """`--part episodes`: the budget's LUA runs, rerun for the generations the structured runs' experience takes."""
    from hexdrake.experiment.campaign import plan
    from hexdrake.learning.training_episodes import rerun_shaped_runs
    from hexdrake.report.primary import LEARNED_STRUCTURED

    candidates = max(budget.for_policy(p).generations * budget.for_policy(p).population for p in LEARNED_STRUCTURED)
    generations = min(-(-candidates // budget.lua.population), budget.lua.generations)
    jobs = [j for j in plan(["lua"], args.terrains or list(PRESET_NAMES), budget.search_seeds) if j.speed == 1.0]
    rerun_shaped_runs(
        args.ship,
        [job.name for job in jobs],
        generations,
        args.out / "episodes",
        args.workers,
        progress=lambda line: print(line, flush=True),
    )


if __name__ == "__main__":
    sys.exit(main())
