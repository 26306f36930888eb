"""`python -m hexdrake.terrain NAME --out F.obj [--points F.npy]`: a Table 2.12 terrain, or a mixed course of them,
as OBJ and point cloud."""

from __future__ import annotations

import sys

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.files import atomic_writer, check_output_file
from hexdrake.contract.names import COURSE, PRESET_NAMES


def make_parser() -> CliParser:
    parser = CliParser(
        prog="python -m hexdrake.terrain",
        description="Generate a Table 2.12 terrain, or a mixed course of them, as OBJ (and its point cloud).",
    )
    parser.add_argument(
        "name",
        help=f"preset: one of {', '.join(PRESET_NAMES)}, or {COURSE} (a seeded row of them, "
        "hexdrake.world.course; its segments and their relief are listed)",
    )
    parser.add_argument("--seed", type=int, default=0, help="terrain seed (default 0)")
    parser.add_argument("--out", type=path_argument, required=True, help="output .obj path (required)")
    parser.add_argument(
        "--points", type=path_argument, default=None, help="output .npy of the point cloud (default: not written)"
    )
    parser.add_argument(
        "--density", type=float, default=None, help="points per m^2 (default: preset's; on a course, every segment's)"
    )
    parser.add_argument("--noise", type=float, default=None, help="point noise std in m (default: preset's)")
    return parser


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    import numpy as np

    from hexdrake.world.course import Course, course_params
    from hexdrake.world.relief import course_relief
    from hexdrake.world.terrain import Terrain, terrain_params

    overrides = {}
    if args.density is not None:
        overrides["point_density"] = args.density
    if args.noise is not None:
        overrides["point_noise"] = args.noise
    if args.name not in (*PRESET_NAMES, COURSE):
        return fail(f"terrain: unknown terrain {args.name!r}; accepted values are {[*PRESET_NAMES, COURSE]}")
    try:
        check_output_file(args.out, "--out", suffix=".obj")
        if args.points is not None:
            check_output_file(args.points, "--points", suffix=".npy")
        terrain = (
            Course(course_params(args.seed, overrides, where="terrain"))
            if args.name == COURSE
            else Terrain(terrain_params(args.name, args.seed, overrides, where="terrain"), name=args.name)
        )
    except ValueError as exc:
        return fail(str(exc))
    terrain.save_obj(args.out)
    if args.points is not None:
        with atomic_writer(args.points, "wb") as f:
            np.save(f, terrain.points, allow_pickle=False)
    print(
        f"{terrain.name} seed {args.seed}: {len(terrain.mesh.faces)} triangles -> {args.out}"
        + (f", {len(terrain.points)} points -> {args.points}" if args.points else "")
    )
    if isinstance(terrain, Course):
        for segment, (_, relief) in zip(terrain.segments, course_relief(terrain)):
            edges = f", {relief.edges} edges up to {relief.edge_max:.3f} m" if relief.edges else ""
            print(
                f"  {segment.preset:9s} x {segment.x_start:5.2f} .. {segment.x_end:5.2f} m, ground at "
                f"{segment.base_height:.3f} m, peak to valley {relief.peak_to_valley:.3f} m{edges}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
