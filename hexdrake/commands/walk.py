"""`python -m hexdrake.walk`: one walking episode of the structured algorithm (or any policy).

    python -m hexdrake.walk [--terrain NAME] [--seed S] [--command C] [--speed V]
        [--seconds T] [--physics drake|bullet|mujoco] [--policy NAME] [--params FILE.npz]
        [--noise-seed N] [--meshcat [--teleop]] [--record PATH.html] [--json] [--config FILE.yaml]

`--config` loads a WalkConfig from YAML; flags given on the command line
override it. `--json` prints one JSON object (see EpisodeResult). Bad input
exits with status 2 and a message naming the field and the accepted values.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from hexdrake.commands.cli import (
    CliParser,
    WalkDefaults,
    add_walk_arguments,
    apply_walk_arguments,
    command_main,
    fail,
    path_argument,
)
from hexdrake.common.files import check_output_file
from hexdrake.common.limits import check_seed

if TYPE_CHECKING:
    from hexdrake.simulation.diagram import WalkConfig

#: WalkConfig()'s values of the walk flags.
WALK_DEFAULTS = WalkDefaults(terrain="bumps", seed=0, command="forward", speed=1.0, feedback="registration",
                             seconds=20.0, physics="drake", policy="sa", start="on_terrain")


def make_parser() -> argparse.ArgumentParser:
    parser = CliParser(prog="python -m hexdrake.walk", description=(__doc__ or "").splitlines()[0])
    add_walk_arguments(parser, WALK_DEFAULTS)
    parser.add_argument("--params", type=path_argument,
                        help="trained parameters (.npz of python -m hexdrake.train; default: the policy's initial)")
    parser.add_argument("--noise-seed", type=int, default=0,
                        help="observation-noise seed of the episode (default 0)")
    parser.add_argument("--meshcat", action="store_true",
                        help="serve Meshcat on localhost while running (default off)")
    parser.add_argument("--meshcat-host", default="localhost",
                        help="interface Meshcat binds to (default localhost; '*' for all)")
    parser.add_argument("--teleop", action="store_true",
                        help="with --meshcat: drive the robot live from Meshcat's buttons and keys (W A S D Q E, "
                             "space) for --seconds of simulated time, in real time (default off)")
    parser.add_argument("--record", type=path_argument,
                        help="write a self-contained Meshcat HTML replay here (default none)")
    parser.add_argument("--json", action="store_true",
                        help="print the result as one JSON object (default: one line of text)")
    return parser


def resolve_config(args: argparse.Namespace) -> WalkConfig:
    """The config file (or defaults) with command-line flags applied; raises ConfigError/ValueError."""
    from hexdrake.common.config import load_yaml
    from hexdrake.simulation.diagram import WalkConfig

    config = load_yaml(WalkConfig, args.config) if args.config else WalkConfig()
    return apply_walk_arguments(config, args)


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    from hexdrake.learning.parameters import read_policy_file
    from hexdrake.simulation.live import run_teleop
    from hexdrake.simulation.replay import run_episode
    from hexdrake.viewing.meshcat import start_meshcat
    from hexdrake.viewing.teleop import TELEOP_KEYS

    config = resolve_config(args)
    check_seed("--noise-seed", args.noise_seed)
    if args.meshcat_host != "localhost" and not args.meshcat:
        return fail("--meshcat-host: only used with --meshcat")
    if args.teleop and (not args.meshcat or args.json):
        return fail("--teleop: needs --meshcat (the buttons live there) and no --json")
    if args.teleop and args.record is not None:
        return fail("--record: not with --teleop (a live session is not recorded; record a scripted walk instead)")
    if args.record is not None:
        check_output_file(args.record, "--record", suffix=".html")
    stored = None
    if args.params is not None:
        try:
            stored = read_policy_file(args.params, config)
        except ValueError as exc:
            return fail(f"--params: {exc}")
        config = stored.walk
    theta = stored.theta if stored is not None else None
    meshcat = None
    if args.meshcat:
        try:
            meshcat = start_meshcat(args.meshcat_host)
        except RuntimeError as exc:
            return fail(f"--meshcat-host: Meshcat could not listen on {args.meshcat_host!r} "
                        f"({str(exc).splitlines()[0]}); give a local interface's name or address")
        if not args.json:
            print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
        if args.meshcat_host not in ("localhost", "127.0.0.1", "::1"):
            print(f"warning: Meshcat listens on {args.meshcat_host!r}, not only on this machine "
                  f"(port {meshcat.port()})", file=sys.stderr)
    if args.teleop:
        assert meshcat is not None
        keys = ", ".join(f"{key.removeprefix('Key')} {command}" for command, key in TELEOP_KEYS.items())
        print(f"teleoperation for {config.seconds:g} s of simulated time; keys: {keys}", file=sys.stderr)
        session = run_teleop(config, meshcat, config.seconds, theta)
        dx, dy = session.displacement_xy
        print(f"teleoperation ended after {session.wall_seconds:.1f} s: moved ({dx:+.3f}, {dy:+.3f}) m, yaw "
              f"{session.yaw_change:+.3f} rad; commands {' -> '.join(session.commands)}", flush=True)
        return 0
    result = run_episode(config, theta, args.noise_seed, meshcat, args.record)
    out = result.to_json()
    out.update(terrain=config.terrain, seed=config.seed, command=config.command, speed=config.generator.speed,
               policy=config.policy)
    if args.json:
        print(json.dumps(out))
    else:
        dx, dy = result.displacement_xy
        print(f"{config.terrain} seed {config.seed} {config.command}: moved ({dx:+.3f}, {dy:+.3f}) m, "
              f"yaw {result.yaw_change:+.3f} rad, {result.termination.value} after {result.sim_seconds:.1f} s "
              f"(real-time factor {result.real_time_factor:.2f}); D {result.D:.4g}, S_d {result.S_d:.4g}, "
              f"P_d {result.P_d:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
