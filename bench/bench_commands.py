"""Command start-up: the wall time of each command's `--help` in a fresh process, beside a bare interpreter.

Run: python bench/bench_commands.py [runs]
Target: every command's --help under 1 s on 2 cores. The parsers import only hexdrake.commands.cli,
hexdrake.contract and hexdrake.common; Drake, numba, trimesh and nevergrad load inside `main` after parsing.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

COMMANDS = ("walk", "train", "evaluate", "attribute", "compare", "findings", "experiment", "terrain", "hexapod", "rl")


def wall_seconds(argv: list[str], runs: int) -> list[float]:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    bare = wall_seconds([sys.executable, "-c", "pass"], runs)
    print(f"{'command':<34} {'median s':>9} {'max s':>7}")
    print(f"{'python -c pass':<34} {statistics.median(bare):9.3f} {max(bare):7.3f}")
    for name in COMMANDS:
        times = wall_seconds([sys.executable, "-m", f"hexdrake.{name}", "--help"], runs)
        print(f"{'python -m hexdrake.' + name + ' --help':<34} {statistics.median(times):9.3f} {max(times):7.3f}")


if __name__ == "__main__":
    main()
