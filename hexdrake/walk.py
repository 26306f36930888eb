"""`python -m hexdrake.walk`: one walking episode of the structured algorithm.

    python -m hexdrake.walk --terrain NAME [--seed S] [--command C] [--speed V]
        [--seconds T] [--policy NAME] [--params FILE.npz] [--meshcat] [--record PATH.html]
        [--json] [--config FILE.yaml]

`--config` loads a WalkConfig from YAML; flags given on the command line
override it. `--json` prints one JSON object (see EpisodeResult). Bad input
exits with status 2 and a message naming the field and the accepted values.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from hexdrake.config import CliParser, ConfigError, load_dataclass, load_yaml
from hexdrake.diagram import COMMANDS, WalkConfig, build_walking_diagram
from hexdrake.plant import PhysicsConfig
from hexdrake.policies import POLICY_NAMES, load_parameters
from hexdrake.terrain import PRESET_NAMES


def make_parser() -> argparse.ArgumentParser:
    parser = CliParser(prog="python -m hexdrake.walk", description=__doc__.splitlines()[0])
    parser.add_argument("--terrain", help=f"one of {', '.join(PRESET_NAMES)} (default: bumps)")
    parser.add_argument("--seed", type=int, help="terrain seed (default 0)")
    parser.add_argument("--command", help=f"one of {', '.join(COMMANDS)} (default: forward)")
    parser.add_argument("--speed", type=float, help="movement generator speed (default 1.0)")
    parser.add_argument("--seconds", type=float, help="episode length in s (default 20)")
    parser.add_argument("--physics", help="physics engine: drake or bullet (default drake)")
    parser.add_argument("--meshcat", action="store_true", help="serve Meshcat on localhost while running")
    parser.add_argument("--meshcat-host", default="localhost",
                        help="interface Meshcat binds to (default localhost; '*' for all)")
    parser.add_argument("--record", type=Path, help="write a self-contained Meshcat HTML replay here")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--policy", help=f"one of {', '.join(POLICY_NAMES)} (default: sa)")
    parser.add_argument("--params", type=Path, help="trained parameters (.npz from hexdrake.train)")
    parser.add_argument("--noise-seed", type=int, default=0, help="observation-noise seed of the episode")
    parser.add_argument("--config", type=Path, help="WalkConfig YAML file")
    return parser


def resolve_config(args: argparse.Namespace) -> WalkConfig:
    """The config file (or defaults) with command-line flags applied; raises ConfigError/ValueError."""
    config = load_yaml(WalkConfig, args.config) if args.config else WalkConfig()
    changes = {k: getattr(args, k) for k in ("terrain", "seed", "command", "seconds", "policy")
               if getattr(args, k) is not None}
    if args.command is not None:
        changes["direction"] = None
    if args.speed is not None:
        if not args.speed > 0:
            raise ValueError(f"speed: must be > 0, got {args.speed}")
        changes["generator"] = dataclasses.replace(config.generator, speed=args.speed)
    if args.seconds is not None and not args.seconds > 0:
        raise ValueError(f"seconds: must be > 0, got {args.seconds}")
    data = dataclasses.asdict(config) | changes
    physics = config.physics
    if args.physics is not None:
        physics = load_dataclass(PhysicsConfig, dataclasses.asdict(physics) | {"engine": args.physics}, "physics")
    data.update(robot=config.robot, network=config.network, physics=physics,
                generator=changes.get("generator", config.generator))
    return load_dataclass(WalkConfig, data)


def start_meshcat(host: str = "localhost"):
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = host
    params.port = 0  # any free port
    return Meshcat(params)


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        config = resolve_config(args)
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.record is not None and args.record.suffix.lower() != ".html":
        print(f"error: --record: expected a .html path, got {args.record}", file=sys.stderr)
        return 2

    from hexdrake.episode import Episode

    meshcat = start_meshcat(args.meshcat_host) if (args.meshcat or args.record) else None
    if meshcat is not None and args.meshcat and not args.json:
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
    walking = build_walking_diagram(config, meshcat=meshcat)
    episode = Episode(walking)
    if args.params is not None:
        try:
            stored = load_parameters(args.params, policy=config.policy, expected_size=walking.num_parameters)
        except ValueError as exc:
            print(f"error: --params: {exc}", file=sys.stderr)
            return 2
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
              f"yaw {result.yaw_change:+.3f} rad, {result.termination} after {result.sim_seconds:.1f} s "
              f"(real-time factor {result.real_time_factor:.2f}); D {result.D:.4g}, S_d {result.S_d:.4g}, "
              f"P_d {result.P_d:.4g}")
    return 0


def write_replay(meshcat, path: Path) -> Path:
    """Writes meshcat's self-contained HTML (atomically: no half-written file)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(meshcat.StaticHtml())
    tmp.replace(path)
    return path


if __name__ == "__main__":
    sys.exit(main())
