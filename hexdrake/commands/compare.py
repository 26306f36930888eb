"""`python -m hexdrake.compare`: the same policies on MultibodyPlant and on Bullet, side by side.

    python -m hexdrake.compare [--policies sa sa_lh ...] [--terrains flat bumps ...] [--seeds K]
        [--seconds T] [--params POLICY=FILE ...] [--transfer-generations G] [--out DIR]

What it runs and writes: hexdrake.experiment.compare (`compare_engines`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from hexdrake.commands.cli import CliParser, command_main, path_argument
from hexdrake.common.files import check_output_dir
from hexdrake.common.limits import MAX_GENERATIONS, MAX_SEEDS, check_int
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.control.policies import POLICY_NAMES


@command_main
def main(argv: list[str] | None = None) -> int:
    parser = CliParser(prog="python -m hexdrake.compare", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--policies", nargs="+", default=["sa", "sa_lh"],
                        help=f"of {', '.join(POLICY_NAMES)} (default sa sa_lh)")
    parser.add_argument("--terrains", nargs="+", default=["flat", "bumps"],
                        help=f"of {', '.join(PRESET_NAMES)} (default flat bumps)")
    parser.add_argument("--seeds", type=int, default=2, help="terrain seeds per terrain (default 2)")
    parser.add_argument("--seconds", type=float, default=10.0, help="episode length in s (default 10)")
    parser.add_argument("--params", nargs="*", default=[],
                        help="POLICY=FILE.npz, trained parameters (default: each policy trained in each engine)")
    parser.add_argument("--transfer-generations", type=int, default=3,
                        help="CMA-ES generations of each engine's own training (default 3)")
    parser.add_argument("--out", type=path_argument, default=Path("runs/compare"),
                        help="output directory (default runs/compare)")
    args = parser.parse_args(argv)
    from hexdrake.experiment.compare import compare_engines
    from hexdrake.learning.parameters import read_policy_file
    from hexdrake.simulation.diagram import WalkConfig

    # Every input is checked before the first episode and before --out is created.
    check_int("--seeds", args.seeds, 1, MAX_SEEDS)
    check_int("--transfer-generations", args.transfer_generations, 0, MAX_GENERATIONS)
    for policy in args.policies:
        for terrain in args.terrains:
            WalkConfig(terrain=terrain, policy=policy, seconds=args.seconds)  # names, seconds: validated
    given, networks = {}, {}
    for item in args.params:
        policy, _, path = item.partition("=")
        if policy not in POLICY_NAMES or not path:
            raise ValueError(f"--params: expected POLICY=FILE with POLICY one of {list(POLICY_NAMES)}, got {item!r}")
        if policy in given:
            raise ValueError(f"--params: {policy} given twice; give one file per policy")
        # The weights walk in the networks they were trained in (the file's stored settings), as walk does.
        stored = read_policy_file(path, WalkConfig(policy=policy, seconds=args.seconds))
        given[policy], networks[policy] = stored.theta, stored.walk.network
    check_output_dir(args.out, "--out")
    summary = compare_engines(args.policies, args.terrains, args.seeds, args.seconds, given,
                              args.transfer_generations, args.out,
                              progress=lambda line: print(line, file=sys.stderr), networks=networks)
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
