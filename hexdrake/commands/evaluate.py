"""`python -m hexdrake.evaluate`: every policy on every terrain, on held-out seeds, with statistics (Chapter 3).

    python -m hexdrake.evaluate [--policies P ...] [--terrains T ...] [--seeds K] [--evals E]
        [--speed V] [--seconds T] [--params-dir DIR] [--physics drake|bullet|mujoco] [--workers K]
        [--speed-sweep V ...] [--out DIR]

The grid is hexdrake.experiment.grid; what is written into --out,
hexdrake.experiment.evaluation (`evaluate`). Rerun into the same --out, it walks only the cells
an interrupted run had not finished.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.files import check_output_dir
from hexdrake.contract.names import ENGINES, FEEDBACK, PRESET_NAMES
from hexdrake.control.policies import ALL_POLICY_NAMES, POLICY_NAMES

if TYPE_CHECKING:
    from hexdrake.experiment.grid import EvaluationConfig

#: hexdrake.experiment.grid.DEFAULT_PARAMS_DIR (tests/test_commands.py checks they agree).
DEFAULT_PARAMS_DIR = "models/policies"


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.evaluate", description=(__doc__ or "").splitlines()[0])
    p.add_argument(
        "--policies",
        nargs="+",
        help=f"of {', '.join(ALL_POLICY_NAMES)} (default: the six of Chapter 3, {', '.join(POLICY_NAMES)})",
    )
    p.add_argument("--terrains", nargs="+", help=f"of {', '.join(PRESET_NAMES)} (default: all)")
    p.add_argument("--seeds", type=int, help="held-out terrain seeds per terrain (default 5)")
    p.add_argument("--evals", type=int, help="observation-noise seeds per terrain seed (default 2)")
    p.add_argument("--speed", type=float, help="movement generator speed (default 1.0; 0.3 for Table 3.1)")
    p.add_argument("--seconds", type=float, help="episode length in s (default 10)")
    p.add_argument("--params-dir", type=path_argument, help=f"parameter files (default {DEFAULT_PARAMS_DIR})")
    p.add_argument("--physics", help=f"one of {', '.join(ENGINES)} (default drake)")
    p.add_argument("--workers", type=int, help="parallel episode processes (default 2)")
    p.add_argument(
        "--diagrams-per-worker",
        type=int,
        help="diagrams a worker process builds before a fresh one replaces it: pydrake frees none, so "
        "this bounds each process's memory (default 3: about 580 MB per process)",
    )
    p.add_argument(
        "--speed-sweep",
        type=float,
        nargs="*",
        help="SA speeds on flat for Fig. 2.7 (default 0.2 0.4 0.6 0.8 1 1.2; the flag alone: skip)",
    )
    p.add_argument(
        "--feedback",
        help=f"the movement generator's feedback, one of {', '.join(FEEDBACK)} (default "
        "registration; the policies must have been trained with it)",
    )
    p.add_argument(
        "--search-seeds",
        type=int,
        nargs="+",
        help="the training runs to evaluate: <policy>_<terrain>[_speed<V>]_s<seed>.npz (default 0)",
    )
    p.add_argument(
        "--out", type=path_argument, default=Path("runs/evaluation"), help="output directory (default runs/evaluation)"
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots (default: draw them)")
    return p


def config_from_args(args: argparse.Namespace) -> EvaluationConfig:
    from hexdrake.experiment.grid import EvaluationConfig

    changes = {
        name: getattr(args, name)
        for name in (
            "policies",
            "terrains",
            "seeds",
            "evals",
            "speed",
            "seconds",
            "physics",
            "workers",
            "speed_sweep",
            "search_seeds",
            "feedback",
            "diagrams_per_worker",
        )
        if getattr(args, name) is not None
    }
    if args.params_dir is not None:
        changes["params_dir"] = str(args.params_dir)
    return EvaluationConfig(**changes)


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    from hexdrake.experiment.evaluation import evaluate
    from hexdrake.experiment.grid import load_grid_parameters
    from hexdrake.report.tables import EvaluationFiles

    config = config_from_args(args)
    check_output_dir(args.out, "--out")
    try:
        load_grid_parameters(config)  # every file checked before any episode
    except ValueError as exc:
        return fail(str(exc))
    evaluate(config, args.out, describer=EvaluationFiles(plots=not args.no_plots))
    print(
        f"{len(config.policies)} policies x {len(config.terrains)} terrains x {config.seeds} seeds x "
        f"{config.evals} evals -> {args.out / 'results.csv'}, {args.out / 'tables.md'}"
    )
    print((args.out / "tables.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
