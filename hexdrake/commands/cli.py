"""What every command line of hexdrake shares: the parser, the common walking flags, the error exit.

Bad input exits with status 2 and one line `error: ...` on stderr that names
the field and the accepted values; usage errors from argparse do the same.

The command modules import only light modules at their top (this one, hexdrake.contract, hexdrake.common and
hexdrake.control.policies) and the library inside `main`, so that `--help` answers without loading Drake.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from hexdrake.common.config import ConfigError
from hexdrake.contract.commands import COMMANDS
from hexdrake.contract.names import COURSE, ENGINES, FEEDBACK, PRESET_NAMES, STARTS, SWITCH
from hexdrake.control.policies import ALL_POLICY_NAMES

if TYPE_CHECKING:
    from hexdrake.simulation.diagram import WalkConfig

#: Exit status of every bad-input error.
BAD_INPUT = 2


class CliParser(argparse.ArgumentParser):
    """argparse whose usage errors print `error: ...` and exit 2, like every other bad input."""

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(BAD_INPUT)


def path_argument(text: str) -> Path:
    """An argparse `type` for paths: refuses the empty string (which Path would read as the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give a file or directory name")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # bytes the file system encoding could not decode (surrogate escapes)
        raise argparse.ArgumentTypeError(
            f"{text.encode('utf-8', 'backslashreplace').decode()!r} is not a UTF-8 path; give a name of UTF-8 text"
        ) from None
    return Path(text)


def fail(message: str) -> int:
    """Prints `error: message` to stderr and returns the bad-input exit status."""
    print(f"error: {message}", file=sys.stderr)
    return BAD_INPUT


#: Exit status of a command stopped by Ctrl-C or SIGTERM (128 + SIGINT, the shell's convention).
INTERRUPTED = 130


def interrupted(resume_command: str | None = None) -> int:
    """Prints `interrupted` (and how to resume) to stderr and returns the interrupted exit status."""
    print("interrupted" + (f": resume with `{resume_command}`" if resume_command else ""), file=sys.stderr)
    return INTERRUPTED


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def command_main(main: Callable[..., int]) -> Callable[..., int]:
    """Wraps a command's `main`: a ConfigError/ValueError raised while it checks input, or an OSError from a file it
    cannot write, becomes `fail(...)` (exit 2),
    and Ctrl-C or SIGTERM ends it with `interrupted` (exit 130) instead of a traceback. Commands that can say how
    to resume catch KeyboardInterrupt themselves first."""

    def wrapped(*args, **kwargs) -> int:
        in_main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _interrupt) if in_main_thread else None
        try:
            return main(*args, **kwargs)
        except (ConfigError, ValueError) as exc:
            return fail(str(exc))
        except OSError as exc:  # a file that cannot be written (a full disk, a read-only place): say which
            where = f"{exc.filename}: " if exc.filename else ""
            return fail(f"{where}{exc.strerror or exc}")
        except KeyboardInterrupt:
            return interrupted()
        finally:
            if in_main_thread:
                signal.signal(signal.SIGTERM, previous)

    wrapped.__doc__ = main.__doc__
    wrapped.__name__ = main.__name__
    return wrapped


@dataclass(frozen=True)
class WalkDefaults:
    """The defaults `add_walk_arguments` shows: a command's WalkConfig's (tests/test_commands.py checks each
    command's against the config it builds without flags)."""

    terrain: str
    seed: int
    command: str
    speed: float
    feedback: str
    seconds: float
    physics: str
    policy: str
    start: str
    switchable: bool = False


def add_walk_arguments(parser: argparse.ArgumentParser, defaults: WalkDefaults) -> None:
    """The flags that set a WalkConfig's common fields (each defaulting to the config's value)."""
    parser.add_argument("--terrain", help=f"one of {', '.join(PRESET_NAMES)} or {COURSE} (default {defaults.terrain})")
    parser.add_argument("--seed", type=int, help=f"terrain seed (default {defaults.seed})")
    parser.add_argument("--command", help=f"one of {', '.join(COMMANDS)} (default {defaults.command})")
    parser.add_argument("--speed", type=float, help=f"movement generator speed (default {defaults.speed:g})")
    parser.add_argument(
        "--feedback", help=f"movement generator feedback: one of {', '.join(FEEDBACK)} (default {defaults.feedback})"
    )
    parser.add_argument("--seconds", type=float, help=f"episode length in s (default {defaults.seconds:g})")
    parser.add_argument("--physics", help=f"physics engine: one of {', '.join(ENGINES)} (default {defaults.physics})")
    parser.add_argument(
        "--policy",
        help=f"one of {', '.join(ALL_POLICY_NAMES)} (default {defaults.policy})"
        + (f", or {SWITCH}" if defaults.switchable else ""),
    )
    parser.add_argument(
        "--start", help=f"how the robot stands at t = 0: one of {', '.join(STARTS)} (default {defaults.start})"
    )
    parser.add_argument("--config", type=path_argument, help="YAML config file (flags override it; default none)")


def apply_walk_arguments(walk: WalkConfig, args: argparse.Namespace) -> WalkConfig:
    """`walk` with the flags of `add_walk_arguments` applied (validated again by `dataclasses.replace`)."""
    from hexdrake.physics.config import physics_config_for

    changes: dict = {
        k: getattr(args, k)
        for k in ("terrain", "seed", "command", "seconds", "policy", "start")
        if getattr(args, k, None) is not None
    }
    if getattr(args, "command", None) is not None:
        changes["direction"] = None
    generator = {k: getattr(args, k) for k in ("speed", "feedback") if getattr(args, k, None) is not None}
    if generator:
        changes["generator"] = dataclasses.replace(walk.generator, **generator)
    if getattr(args, "physics", None) is not None:
        changes["physics"] = physics_config_for(args.physics, walk.physics)
    return dataclasses.replace(walk, **changes)
