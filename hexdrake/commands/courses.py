"""`python -m hexdrake.courses`: the switched policies on held-out mixed courses, against each single policy and
the oracle (hexdrake.experiment.courses); writes results.csv, courses.md and course.png into --out.

    python -m hexdrake.courses [--courses N] [--seconds T] [--policy lsa] [--search-seeds K ...]
        [--params-dir DIR] [--workers W] [--out DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument


def make_parser() -> CliParser:
    p = CliParser(prog="python -m hexdrake.courses", description=(__doc__ or "").splitlines()[0])
    p.add_argument("--courses", type=int, default=20, help="held-out courses (default 20)")
    p.add_argument("--seconds", type=float, default=60.0, help="each walk's length in s (default 60)")
    p.add_argument("--policy", default="lsa", help="the policy whose trained files are switched (default lsa)")
    p.add_argument(
        "--search-seeds",
        type=int,
        nargs="+",
        default=[0, 1, 2],
        help="the training runs: POLICY_PRESET_sK.npz (default 0 1 2)",
    )
    p.add_argument(
        "--params-dir",
        type=path_argument,
        default=Path("models/policies"),
        help="the trained files (default models/policies)",
    )
    p.add_argument("--workers", type=int, default=2, help="parallel walk processes (default 2)")
    p.add_argument(
        "--out",
        type=path_argument,
        default=Path("runs/courses"),
        help="output directory; a stopped evaluation resumes there (default runs/courses)",
    )
    return p


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    import dataclasses

    from hexdrake.common.files import atomic_write_text, check_output_dir
    from hexdrake.experiment.courses import CourseEvaluationConfig, evaluate_courses
    from hexdrake.learning.parameters import read_policy_bank
    from hexdrake.report.courses import COURSE_FIGURE, course_figure, courses_markdown
    from hexdrake.simulation.diagram import build_walking_diagram
    from hexdrake.simulation.episode import Episode
    from hexdrake.world.course import Course

    try:
        config = CourseEvaluationConfig(
            courses=args.courses,
            seconds=args.seconds,
            policy=args.policy,
            search_seeds=args.search_seeds,
            params_dir=str(args.params_dir),
            workers=args.workers,
        )
        check_output_dir(args.out, "--out")
        rows = evaluate_courses(config, args.out)
    except ValueError as exc:
        return fail(str(exc))
    atomic_write_text(args.out / "courses.md", courses_markdown(rows))
    walk = config.switched_walk(int(rows[0]["course"]), "classifier")
    bank = read_policy_bank(config.params_dir, walk, config.search_seeds[0])
    walking = build_walking_diagram(dataclasses.replace(bank.walk))
    episode = Episode(walking)
    episode.set_parameters(bank.theta)
    from hexdrake.common.seeds import course_noise_seed

    result = episode.run(noise_seed=course_noise_seed(walk.seed))
    assert isinstance(walking.terrain, Course)
    segments = [(s.preset, s.x_start, s.x_end) for s in walking.terrain.segments]
    course_figure(result.switch_trace, segments, args.out / COURSE_FIGURE)
    print(f"{len(rows)} walks -> {args.out / 'results.csv'}, {args.out / 'courses.md'}, {args.out / COURSE_FIGURE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
