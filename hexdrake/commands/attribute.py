"""`python -m hexdrake.attribute`: what produces each policy's distance, re-simulating an evaluation's episodes.

    python -m hexdrake.attribute --evaluation DIR [--terrain-seeds K] [--workers N] --out FILE.csv

Re-runs the first observation-noise episode on each of the first K held-out terrains of every
training run in DIR/results.csv with probes (hexdrake.experiment.attribution) and writes one row
per episode: the torso's travel split into the plan's own advance, registration's pull and the
lag, stances and foot slip. `python -m hexdrake.findings --attribution FILE.csv` reports it.
"""

from __future__ import annotations

import argparse
import sys

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.files import check_output_file
from hexdrake.common.limits import MAX_WORKERS, check_int


def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.attribute", description=(__doc__ or "").splitlines()[0])
    p.add_argument(
        "--evaluation", type=path_argument, required=True, help="evaluation directory holding results.csv (required)"
    )
    p.add_argument("--terrain-seeds", type=int, default=2, help="held-out terrains per run (default 2)")
    p.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
    p.add_argument("--out", type=path_argument, required=True, help="attribution file, .csv (required)")
    return p


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    from hexdrake.experiment.attribution import attribution_rows, pick_rows, write_attribution_csv
    from hexdrake.experiment.results import read_results_csv

    check_int("--terrain-seeds", args.terrain_seeds, 1, 100)
    check_int("--workers", args.workers, 1, MAX_WORKERS)
    check_output_file(args.out, "--out", suffix=".csv")
    if not (args.evaluation / "results.csv").is_file():
        return fail(f"{args.evaluation}: no results.csv (run python -m hexdrake.evaluate --out {args.evaluation})")
    rows = pick_rows(read_results_csv(args.evaluation / "results.csv"), args.terrain_seeds)
    write_attribution_csv(attribution_rows(rows, args.workers), args.out)
    print(f"{len(rows)} episodes -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
