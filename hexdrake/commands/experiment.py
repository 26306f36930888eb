"""`python -m hexdrake.experiment`: the Chapter-3 campaign -- train every learnable policy, evaluate, report.

    python -m hexdrake.experiment [--out DIR] [--budget small|full] [--workers K]
        [--config FILE.yaml] [--policies P ...] [--terrains T ...] [--ship DIR] [--part cma_es|ppo]

`--part ppo` runs the PPO comparison of the budget's `ppo` section instead (hexdrake.experiment.ppo_runs;
needs the extra `ppo`): PPO trainings, their held-out evaluation, and the report again with its PPO section.

What it trains, where it writes and how it resumes: hexdrake.experiment.campaign
(`run_campaign`).
"""

from __future__ import annotations

import argparse
import importlib.util
import shlex
import sys
from pathlib import Path

from hexdrake.commands.cli import CliParser, command_main, fail, interrupted, path_argument
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.control.policies import POLICY_NAMES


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
        "--part", default="cma_es", help="cma_es (the Chapter-3 campaign; default) or ppo (the PPO comparison)"
    )
    return p


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    if args.budget not in ("small", "full"):
        return fail(f"--budget: {args.budget!r} is not one of ['small', 'full']")
    if args.part not in ("cma_es", "ppo"):
        return fail(f"--part: {args.part!r} is not one of ['cma_es', 'ppo']")
    from hexdrake.common.config import load_yaml
    from hexdrake.experiment.campaign import (
        DEFAULT_CONFIG,
        Budget,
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


if __name__ == "__main__":
    sys.exit(main())
