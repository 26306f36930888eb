"""`python -m hexdrake.walk`: one walking episode of the structured algorithm (or any policy).

    python -m hexdrake.walk [--terrain NAME] [--seed S] [--command C] [--speed V]
        [--seconds T] [--physics drake|bullet|mujoco] [--policy NAME] [--params FILE.npz]
        [--noise-seed N] [--meshcat [--teleop]] [--record PATH.html] [--json] [--config FILE.yaml]
    python -m hexdrake.walk --terrain course --policy switch [--switch-policy lsa] [--switch-estimator oracle]
        [--steer on|off]

`--config` loads a WalkConfig from YAML; flags given on the command line
override it. `--json` prints one JSON object (see EpisodeResult). Bad input
exits with status 2 and a message naming the field and the accepted values.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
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
from hexdrake.contract.names import COURSE, PRESET_NAMES, SWITCH

if TYPE_CHECKING:
    from hexdrake.simulation.diagram import WalkConfig

#: WalkConfig()'s values of the walk flags.
WALK_DEFAULTS = WalkDefaults(
    terrain="bumps",
    seed=0,
    command="forward",
    speed=1.0,
    feedback="registration",
    seconds=20.0,
    physics="drake",
    policy="sa",
    start="on_terrain",
    switchable=True,
)


def make_parser() -> argparse.ArgumentParser:
    parser = CliParser(prog="python -m hexdrake.walk", description=(__doc__ or "").splitlines()[0])
    add_walk_arguments(parser, WALK_DEFAULTS)
    parser.add_argument(
        "--params",
        type=path_argument,
        help="trained parameters (.npz of python -m hexdrake.train; default: the policy's initial)",
    )
    parser.add_argument(
        "--switch-policy",
        default="lsa",
        help="with --policy switch: the policy whose trained files are switched (default lsa)",
    )
    parser.add_argument(
        "--switch-estimator",
        default="classifier",
        help="with --policy switch: what picks the file, 'classifier' (the terrain estimate from "
        "the heightmap) or 'oracle' (a course's true segment) (default classifier)",
    )
    parser.add_argument(
        "--bank",
        type=path_argument,
        default=Path("models/policies"),
        help="with --policy switch: the directory of the trained files, POLICY_PRESET_sK.npz (default models/policies)",
    )
    parser.add_argument(
        "--search-seed", type=int, default=0, help="with --policy switch: the training run K of the files (default 0)"
    )
    parser.add_argument(
        "--steer",
        choices=("on", "off"),
        help="hold the course's centre line y = 0 by adding a turn to the command "
        "(hexdrake.control.steering; default on for --terrain course without --teleop, else "
        "the config's, off)",
    )
    parser.add_argument("--noise-seed", type=int, default=0, help="observation-noise seed of the episode (default 0)")
    parser.add_argument("--meshcat", action="store_true", help="serve Meshcat on localhost while running (default off)")
    parser.add_argument(
        "--meshcat-host", default="localhost", help="interface Meshcat binds to (default localhost; '*' for all)"
    )
    parser.add_argument(
        "--teleop",
        action="store_true",
        help="with --meshcat: drive the robot live from Meshcat's buttons and keys (W A S D Q E, "
        "space) for --seconds of simulated time, in real time (default off)",
    )
    parser.add_argument(
        "--record", type=path_argument, help="write a self-contained Meshcat HTML replay here (default none)"
    )
    parser.add_argument(
        "--json", action="store_true", help="print the result as one JSON object (default: one line of text)"
    )
    return parser


def resolve_config(args: argparse.Namespace) -> WalkConfig:
    """The config file (or defaults) with command-line flags applied; raises ConfigError/ValueError. `--policy
    switch` walks `--switch-policy` switched (WalkConfig.switch)."""
    import dataclasses

    from hexdrake.common.config import load_yaml
    from hexdrake.control.steering import SteeringConfig
    from hexdrake.control.switcher import SwitchConfig
    from hexdrake.simulation.diagram import WalkConfig

    config = load_yaml(WalkConfig, args.config) if args.config else WalkConfig()
    switched = args.policy == SWITCH
    if switched:
        args.policy = args.switch_policy
    config = apply_walk_arguments(config, args)
    if switched:
        config = dataclasses.replace(config, switch=SwitchConfig(estimator=args.switch_estimator))
    steer = args.steer
    if steer is None and config.terrain == COURSE and not args.teleop:
        steer = "on"
    if steer is not None:
        config = dataclasses.replace(config, steer=(config.steer or SteeringConfig()) if steer == "on" else None)
    return config


@command_main
def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    from hexdrake.learning.parameters import read_policy_bank, read_policy_file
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
    if args.teleop and config.steer is not None:
        return fail("--steer: not with --teleop (the operator steers; give --steer off or leave it out)")
    if args.teleop and args.record is not None:
        return fail("--record: not with --teleop (a live session is not recorded; record a scripted walk instead)")
    if args.record is not None:
        check_output_file(args.record, "--record", suffix=".html")
    stored = None
    if config.switch is not None:
        if args.params is not None:
            return fail("--params: not with --policy switch (its files come from --bank and --search-seed)")
        check_seed("--search-seed", args.search_seed)
        try:
            bank = read_policy_bank(args.bank, config, args.search_seed)
        except ValueError as exc:
            return fail(f"--bank: {exc}")
        config = bank.walk
    if args.params is not None:
        try:
            stored = read_policy_file(args.params, config)
        except ValueError as exc:
            return fail(f"--params: {exc}")
        config = stored.walk
    theta = stored.theta if stored is not None else bank.theta if config.switch is not None else None
    meshcat = None
    if args.meshcat:
        try:
            meshcat = start_meshcat(args.meshcat_host)
        except RuntimeError as exc:
            return fail(
                f"--meshcat-host: Meshcat could not listen on {args.meshcat_host!r} "
                f"({str(exc).splitlines()[0]}); give a local interface's name or address"
            )
        if not args.json:
            print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
        if args.meshcat_host not in ("localhost", "127.0.0.1", "::1"):
            print(
                f"warning: Meshcat listens on {args.meshcat_host!r}, not only on this machine (port {meshcat.port()})",
                file=sys.stderr,
            )
    if args.teleop:
        assert meshcat is not None
        keys = ", ".join(f"{key.removeprefix('Key')} {command}" for command, key in TELEOP_KEYS.items())
        print(f"teleoperation for {config.seconds:g} s of simulated time; keys: {keys}", file=sys.stderr)
        session = run_teleop(config, meshcat, config.seconds, theta)
        dx, dy = session.displacement_xy
        print(
            f"teleoperation ended after {session.wall_seconds:.1f} s: moved ({dx:+.3f}, {dy:+.3f}) m, yaw "
            f"{session.yaw_change:+.3f} rad; commands {' -> '.join(session.commands)}",
            flush=True,
        )
        return 0
    result = run_episode(config, theta, args.noise_seed, meshcat, args.record)
    out = result.to_json()
    out.update(
        terrain=config.terrain,
        seed=config.seed,
        command=config.command,
        speed=config.generator.speed,
        policy=config.policy,
    )
    if config.switch is not None:
        out.update(switched=config.switch.presets, estimator=config.switch.estimator, search_seed=args.search_seed)
    if args.json:
        print(json.dumps(out))
    else:
        dx, dy = result.displacement_xy
        print(
            f"{config.terrain} seed {config.seed} {config.command}: moved ({dx:+.3f}, {dy:+.3f}) m, "
            f"yaw {result.yaw_change:+.3f} rad, {result.termination.value} after {result.sim_seconds:.1f} s "
            f"(real-time factor {result.real_time_factor:.2f}); D {result.D:.4g}, S_d {result.S_d:.4g}, "
            f"P_d {result.P_d:.4g}"
        )
        for when, x, before, after in result.switches:
            print(
                f"  switched at {when:.2f} s (x {x:.2f} m): {PRESET_NAMES[int(before)]} -> {PRESET_NAMES[int(after)]}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
