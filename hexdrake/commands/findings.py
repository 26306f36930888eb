"""`python -m hexdrake.findings`: the Chapter-3 report from evaluations -- tables, plots, the thesis's findings.

    python -m hexdrake.findings --evaluation DIR [--slow DIR] [--training-best DIR] [--attribution FILE.csv]
        [--sensitivity DIR] [--ppo DIR] [--policies-dir DIR] [--timings FILE] [--figures DIR] [--replays DIR]
        --out FILE.md

How each finding is judged: hexdrake.report.secondary; what the report holds: hexdrake.report.document.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.files import check_output_dir, check_output_file, check_regular_file
from hexdrake.common.locks import DirectoryLock
from hexdrake.contract.names import ENGINES


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.findings", description=(__doc__ or "").splitlines()[0])
    p.add_argument(
        "--evaluation", type=path_argument, required=True, help="evaluation directory at speed 1.0 (required)"
    )
    p.add_argument("--slow", type=path_argument, help="evaluation directory at speed 0.3, flat (default none)")
    p.add_argument("--timings", type=path_argument, help="an experiment's timings.csv (default none)")
    p.add_argument(
        "--training-best",
        type=path_argument,
        help="evaluation directory of the runs' best training candidates, the winner's curse (default none)",
    )
    p.add_argument(
        "--attribution", type=path_argument, help="attribution.csv of python -m hexdrake.attribute (default none)"
    )
    p.add_argument(
        "--sensitivity",
        type=path_argument,
        help="evaluation directory of policies trained and evaluated under another generator feedback (default none)",
    )
    p.add_argument("--ppo", type=path_argument, help="evaluation directory of the PPO-trained policies (default none)")
    p.add_argument(
        "--pilot",
        type=path_argument,
        help="a directory of an earlier campaign's results_speed*.csv: its verdicts beside these, its run "
        "spread for the power table (default none)",
    )
    p.add_argument(
        "--transfer",
        action="append",
        default=[],
        metavar="ENGINE=DIR",
        help="an evaluation directory of the same grid walked in another engine (bullet, mujoco), "
        "repeatable, an engine more than once for more grids (the Chapter-3 policies' first, then PPO's, "
        "whose Drake side is --ppo): the transfer matrix (default none)",
    )
    p.add_argument(
        "--courses",
        type=path_argument,
        help="the directory of python -m hexdrake.courses: the mixed-course section (default none)",
    )
    p.add_argument(
        "--policies-dir",
        type=path_argument,
        help="the policies' logs and selection records (default: where results.csv's parameters are)",
    )
    p.add_argument(
        "--figures", type=path_argument, help="copy the plots here and link them from the report (default none)"
    )
    p.add_argument(
        "--replays", type=path_argument, help="record a success and a failure as Meshcat HTML here (default none)"
    )
    p.add_argument("--out", type=path_argument, required=True, help="report file, .md (required)")
    return p


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    from hexdrake.experiment.timings import read_timings
    from hexdrake.report.document import write_findings

    transfer: dict[str, list[Path]] = {}
    for item in args.transfer:
        engine, _, directory = item.partition("=")
        if engine not in ENGINES or engine == "drake" or not directory:
            return fail(
                f"--transfer: expected ENGINE=DIR with ENGINE one of {[e for e in ENGINES if e != 'drake']}, "
                f"got {item!r}"
            )
        if Path(directory).resolve() in {d.resolve() for d in transfer.get(engine, [])}:
            return fail(f"--transfer: {item} given twice; give each grid's directory once")
        transfer.setdefault(engine, []).append(Path(directory))
    transfer_dirs = [d for directories in transfer.values() for d in directories]
    for directory in [args.evaluation] + [
        d
        for d in (args.slow, args.training_best, args.sensitivity, args.ppo, args.courses, *transfer_dirs)
        if d is not None
    ]:
        if not (directory / "results.csv").is_file():
            return fail(f"{directory}: no results.csv (run python -m hexdrake.evaluate --out {directory} first)")
    # Every output and option is checked before anything is written or copied (write_findings reads and
    # checks the episodes before it copies a figure).
    check_output_file(args.out, "--out", suffix=".md")
    for flag, directory in (("--figures", args.figures), ("--replays", args.replays)):
        if directory is not None:
            check_output_dir(directory, flag)
    if args.attribution is not None:
        check_regular_file(args.attribution, "--attribution")
    if args.pilot is not None and not sorted(args.pilot.glob("results_speed*.csv")):
        return fail(f"--pilot {args.pilot}: no results_speed*.csv in it (an earlier campaign's evaluations)")
    timings = None
    if args.timings is not None:
        check_regular_file(args.timings, "--timings")
        timings = read_timings(args.timings)
    # No evaluation may write into what the report reads or where it writes while it does (their locks).
    read_and_written = [
        args.evaluation,
        args.slow,
        args.training_best,
        args.sensitivity,
        args.ppo,
        args.out.parent,
        args.figures,
        args.replays,
        args.courses,
        *transfer_dirs,
    ]
    directories = {d.resolve(): d for d in read_and_written if d is not None and d.is_dir()}
    with contextlib.ExitStack() as held:
        for directory in directories.values():
            held.enter_context(DirectoryLock(directory).held())
        report = write_findings(
            args.evaluation,
            args.slow,
            args.out,
            timings,
            args.figures,
            args.replays,
            args.timings,
            args.policies_dir,
            args.training_best,
            args.attribution,
            args.sensitivity,
            args.ppo,
            args.pilot,
            transfer or None,
            args.courses,
        )
    print(f"report -> {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
