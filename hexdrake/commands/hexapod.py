"""`python -m hexdrake.hexapod [PATH]`: writes the default robot's URDF (stdout without PATH)."""

from __future__ import annotations

import sys

from hexdrake.commands.cli import CliParser, command_main, fail, path_argument
from hexdrake.common.files import atomic_write_text, check_output_file


@command_main
def main(argv: list[str] | None = None) -> int:
    """Writes the default robot's URDF: `python -m hexdrake.hexapod [PATH]` (stdout without PATH)."""
    parser = CliParser(prog="python -m hexdrake.hexapod", description=main.__doc__)
    parser.add_argument("path", nargs="?", type=path_argument, help="where to write the URDF (default: stdout)")
    args = parser.parse_args(argv)
    from hexdrake.robot.hexapod import HexapodParams

    text = HexapodParams().to_urdf()
    if args.path is None:
        sys.stdout.write(text)
        return 0
    try:
        check_output_file(args.path, "path")
    except ValueError as exc:
        return fail(str(exc))
    atomic_write_text(args.path, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
