"""`python -m hexdrake.terrain NAME --out F.obj [--points F.npy]`: a Table 2.12 terrain as OBJ and point cloud."""

from __future__ import annotations

import sys

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.files import atomic_writer, check_output_file
from hexdrake.contract.names import PRESET_NAMES


def make_parser() -> CliParser:
    parser = CliParser(prog="python -m hexdrake.terrain",
                       description="Generate a Table 2.12 terrain as OBJ (and its point cloud).")
    parser.add_argument("name", help=f"preset: one of {', '.join(PRESET_NAMES)}")
    parser.add_argument("--seed", type=int, default=0, help="terrain seed (default 0)")
    parser.add_argument("--out", type=path_argument, required=True, help="output .obj path (required)")
    parser.add_argument("--points", type=path_argument, default=None,
                        help="output .npy of the point cloud (default: not written)")
    parser.add_argument("--density", type=float, default=None, help="points per m^2 (default: preset's)")
    parser.add_argument("--noise", type=float, default=None, help="point noise std in m (default: preset's)")
    return parser


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    import numpy as np

    from hexdrake.world.terrain import Terrain, terrain_params

    overrides = {}
    if args.density is not None:
        overrides["point_density"] = args.density
    if args.noise is not None:
        overrides["point_noise"] = args.noise
    try:
        check_output_file(args.out, "--out", suffix=".obj")
        if args.points is not None:
            check_output_file(args.points, "--points", suffix=".npy")
        terrain = Terrain(terrain_params(args.name, args.seed, overrides, where="terrain"), name=args.name)
    except ValueError as exc:
        return fail(str(exc))
    terrain.save_obj(args.out)
    if args.points is not None:
        with atomic_writer(args.points, "wb") as f:
            np.save(f, terrain.points, allow_pickle=False)
    print(f"{terrain.name} seed {args.seed}: {len(terrain.mesh.faces)} triangles -> {args.out}"
          + (f", {len(terrain.points)} points -> {args.points}" if args.points else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
