"""`python -m hexdrake.estimator`: fit the terrain classifier on courses and print its held-out confusion matrix."""

from __future__ import annotations

import sys

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.seeds import COURSE_FIT

DEFAULT_OUT = "models/estimator/terrain_classifier.npz"


def make_parser() -> CliParser:
    parser = CliParser(
        prog="python -m hexdrake.estimator",
        description="Fit the terrain classifier of the policy switcher on the fitting courses "
        "(hexdrake.world.terrain_classifier) and print its confusion matrix on held-out "
        "courses, window by window.",
    )
    parser.add_argument(
        "--out", type=path_argument, default=DEFAULT_OUT, help=f"classifier file (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--fit-courses",
        type=int,
        default=len(COURSE_FIT),
        help=f"how many of the fitting courses {COURSE_FIT[0]}-{COURSE_FIT[-1]} (default all)",
    )
    parser.add_argument(
        "--heldout-courses", type=int, default=20, help="held-out courses the confusion matrix is taken on (default 20)"
    )
    return parser


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    from hexdrake.common.files import check_output_file
    from hexdrake.common.limits import check_int
    from hexdrake.common.seeds import course_evaluation_seeds
    from hexdrake.control.movement import GeneratorConfig
    from hexdrake.world.terrain_classifier import confusion, confusion_markdown, fit_on_courses

    try:
        check_int("--fit-courses", args.fit_courses, 1, len(COURSE_FIT))
        check_int("--heldout-courses", args.heldout_courses, 1, 1000)
        check_output_file(args.out, "--out", suffix=".npz")
    except ValueError as exc:
        return fail(str(exc))
    tile = GeneratorConfig().tile_size
    classifier = fit_on_courses(COURSE_FIT[: args.fit_courses], tile)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    classifier.save(args.out)
    print(f"fitted on courses {COURSE_FIT[0]}-{COURSE_FIT[args.fit_courses - 1]} -> {args.out}")
    heldout = course_evaluation_seeds(args.heldout_courses)
    print(f"held-out courses {heldout[0]}-{heldout[-1]}, one window per pose (rows: true preset):")
    print(confusion_markdown(confusion(classifier, heldout, tile)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
