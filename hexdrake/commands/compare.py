"""`python -m hexdrake.compare`: the same policies on MultibodyPlant, Bullet and MuJoCo, side by side.

    python -m hexdrake.compare [--policies sa sa_lh ...] [--terrains flat bumps ...] [--seeds K]
        [--engines drake bullet mujoco] [--seconds T] [--params POLICY=FILE ...] [--transfer-generations G]
        [--out DIR]

What it runs: hexdrake.experiment.compare (`compare_engines`, results.csv); what it writes from that:
hexdrake.report.engines (summary.md, comparison.png).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from hexdrake.commands.cli import CliParser, command_main, path_argument
from hexdrake.common.files import atomic_write_text, check_output_dir
from hexdrake.common.limits import MAX_GENERATIONS, MAX_SEEDS, check_int
from hexdrake.contract.names import ENGINES, PRESET_NAMES
from hexdrake.control.policies import POLICY_NAMES


@command_main
def main(argv: list[str] | None = None) -> int:
    parser = CliParser(prog="python -m hexdrake.compare", description=(__doc__ or "").splitlines()[0])
    parser.add_argument(
        "--policies", nargs="+", default=["sa", "sa_lh"], help=f"of {', '.join(POLICY_NAMES)} (default sa sa_lh)"
    )
    parser.add_argument(
        "--terrains",
        nargs="+",
        default=["flat", "bumps"],
        help=f"of {', '.join(PRESET_NAMES)} or course (default flat bumps)",
    )
    parser.add_argument(
        "--seeds", type=int, default=2, help="held-out terrain seeds per terrain, from 1000 (default 2)"
    )
    parser.add_argument(
        "--engines",
        nargs="+",
        default=list(ENGINES),
        help=f"of {', '.join(ENGINES)} (default all; bullet and mujoco are extras)",
    )
    parser.add_argument("--seconds", type=float, default=10.0, help="episode length in s (default 10)")
    parser.add_argument(
        "--params",
        nargs="*",
        default=[],
        help="POLICY=FILE.npz, trained parameters (default: each policy trained in each engine)",
    )
    parser.add_argument(
        "--transfer-generations",
        type=int,
        default=3,
        help="CMA-ES generations of each engine's own training (default 3)",
    )
    parser.add_argument(
        "--out", type=path_argument, default=Path("runs/compare"), help="output directory (default runs/compare)"
    )
    args = parser.parse_args(argv)
    from hexdrake.experiment.compare import compare_engines
    from hexdrake.learning.parameters import read_policy_file
    from hexdrake.report.engines import engine_plot, engine_summary
    from hexdrake.simulation.diagram import WalkConfig

    # Every input is checked before the first episode and before --out is created.
    check_int("--seeds", args.seeds, 1, MAX_SEEDS)
    check_int("--transfer-generations", args.transfer_generations, 0, MAX_GENERATIONS)
    for engine in args.engines:
        if engine not in ENGINES:
            raise ValueError(f"--engines: {engine!r} is not one of {list(ENGINES)}")
    if len(set(args.engines)) != len(args.engines):
        raise ValueError(f"--engines: {args.engines} names an engine twice")
    for engine, module, extra in (("bullet", "pybullet", "bullet"), ("mujoco", "mujoco", "mujoco")):
        if engine in args.engines and importlib.util.find_spec(module) is None:
            raise ValueError(
                f"--engines: {engine} needs the optional extra (pip install -e '.[{extra}]'), "
                f"or leave it out: --engines {' '.join(e for e in args.engines if e != engine)}"
            )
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
    rows = compare_engines(
        args.policies,
        args.terrains,
        args.seeds,
        args.seconds,
        given,
        args.transfer_generations,
        args.out,
        progress=lambda line: print(line, file=sys.stderr),
        networks=networks,
        engines=tuple(args.engines),
    )
    summary = engine_summary(rows)
    atomic_write_text(args.out / "summary.md", summary)
    engine_plot(rows, args.out / "comparison.png")
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
