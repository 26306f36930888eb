"""`python -m hexdrake.walk`: one walking episode of the structured algorithm (or any policy).

    python -m hexdrake.walk [--terrain NAME] [--seed S] [--command C] [--speed V]
        [--seconds T] [--physics drake|bullet] [--policy NAME] [--params FILE.npz]
        [--noise-seed N] [--meshcat [--teleop]] [--record PATH.html] [--json] [--config FILE.yaml]

`--config` loads a WalkConfig from YAML; flags given on the command line
override it. `--json` prints one JSON object (see EpisodeResult). Bad input
exits with status 2 and a message naming the field and the accepted values.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hexdrake.cli import CliParser, add_walk_arguments, apply_walk_arguments, exits_2_on_bad_input, fail
from hexdrake.config import load_yaml
from hexdrake.diagram import WalkConfig
from hexdrake.files import check_output_file, load_parameters
from hexdrake.limits import check_seed


def make_parser() -> argparse.ArgumentParser:
    parser = CliParser(prog="python -m hexdrake.walk", description=(__doc__ or "").splitlines()[0])
    add_walk_arguments(parser, WalkConfig())
    parser.add_argument("--params", type=Path, help="trained parameters (.npz from hexdrake.train)")
    parser.add_argument("--noise-seed", type=int, default=0, help="observation-noise seed of the episode")
    parser.add_argument("--meshcat", action="store_true", help="serve Meshcat on localhost while running")
    parser.add_argument("--meshcat-host", default="localhost",
                        help="interface Meshcat binds to (default localhost; '*' for all)")
    parser.add_argument("--teleop", action="store_true",
                        help="with --meshcat: drive the robot live from Meshcat's buttons and keys (W A S D Q E, "
                             "space) for --seconds of simulated time, in real time")
    parser.add_argument("--record", type=Path, help="write a self-contained Meshcat HTML replay here")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    return parser


def resolve_config(args: argparse.Namespace) -> WalkConfig:
    """The config file (or defaults) with command-line flags applied; raises ConfigError/ValueError."""
    config = load_yaml(WalkConfig, args.config) if args.config else WalkConfig()
    return apply_walk_arguments(config, args)


@exits_2_on_bad_input
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    config = resolve_config(args)
    check_seed("--noise-seed", args.noise_seed)
    if args.record is not None:
        check_output_file(args.record, "--record", suffix=".html")
    stored = None
    if args.params is not None:
        from hexdrake.networks import policy_parameter_count

        try:
            stored = load_parameters(args.params, policy=config.policy,
                                     expected_size=policy_parameter_count(config.policy, config.network))
        except ValueError as exc:
            return fail(f"--params: {exc}")

    from hexdrake.diagram import build_walking_diagram
    from hexdrake.episode import Episode
    from hexdrake.replay import start_meshcat, write_replay

    meshcat = start_meshcat(args.meshcat_host if args.meshcat else "localhost") if (args.meshcat or args.record) \
        else None
    if meshcat is not None and args.meshcat and not args.json:
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
        if args.meshcat_host not in ("localhost", "127.0.0.1", "::1"):
            print(f"warning: Meshcat listens on {args.meshcat_host!r}, not only on this machine "
                  f"(port {meshcat.port()})", file=sys.stderr)
    if args.teleop:
        if not args.meshcat or args.json:
            return fail("--teleop: needs --meshcat (the buttons live there) and no --json")
        from hexdrake.teleop import TELEOP_KEYS, run_teleop

        assert meshcat is not None
        keys = ", ".join(f"{key.removeprefix('Key')} {command}" for command, key in TELEOP_KEYS.items())
        print(f"teleoperation for {config.seconds:g} s of simulated time; keys: {keys}", file=sys.stderr)
        run_teleop(config, meshcat, config.seconds, stored["theta"] if stored is not None else None)
        return 0
    walking = build_walking_diagram(config, meshcat=meshcat)
    episode = Episode(walking)
    if stored is not None:
        episode.set_parameters(stored["theta"])
    if args.record is not None:
        walking.visualizer.StartRecording()
    result = episode.run(noise_seed=args.noise_seed)
    if args.record is not None:
        walking.visualizer.StopRecording()
        walking.visualizer.PublishRecording()
        write_replay(meshcat, args.record)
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
