"""How much memory an evaluation takes: the largest process's peak RSS, for several diagrams-per-worker settings.

Run: python bench/bench_evaluate_memory.py [--settings 12 3] [--seeds 16] [--seconds 4]

Each setting runs, side by side in one invocation, `python -m hexdrake.evaluate --policies sa lsa --terrains bumps
rocks stairs --seeds S --evals 1 --seconds T --workers 2 --speed-sweep --no-plots --diagrams-per-worker K` into a
scratch directory, and prints its wall time and the peak resident set of the largest process it ran (the command
or one of its workers: getrusage's RUSAGE_CHILDREN of this script, whose only child is that command). pydrake frees
no diagram it built, so a worker grows by one diagram's memory (about 40 MB on bumps, 55 on rocks) until it
retires after K diagrams.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time


def peak_of(settings: int, seeds: int, seconds: float) -> tuple[float, float]:
    """(wall s, peak RSS MB of the largest process) of one evaluation at `settings` diagrams per worker."""
    code = (
        "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
        "stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    with tempfile.TemporaryDirectory(prefix="hexdrake_bench_") as out:
        command = [
            sys.executable,
            "-m",
            "hexdrake.evaluate",
            "--policies",
            "sa",
            "lsa",
            "--terrains",
            "bumps",
            "rocks",
            "stairs",
            "--seeds",
            str(seeds),
            "--evals",
            "1",
            "--seconds",
            str(seconds),
            "--workers",
            "2",
            "--speed-sweep",
            "--no-plots",
            "--diagrams-per-worker",
            str(settings),
            "--out",
            out + "/e",
        ]
        start = time.perf_counter()
        # A fresh interpreter per setting: RUSAGE_CHILDREN keeps the largest child of this process for good.
        run = subprocess.run([sys.executable, "-c", code, *command], check=True, capture_output=True, text=True)
        return time.perf_counter() - start, int(run.stdout.strip()) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--settings", type=int, nargs="+", default=[12, 3])
    parser.add_argument("--seeds", type=int, default=16)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    print(f"sa, lsa x bumps, rocks, stairs x {args.seeds} seeds, {args.seconds:g} s episodes, 2 workers")
    for settings in args.settings:
        wall, peak = peak_of(settings, args.seeds, args.seconds)
        print(f"  {settings:3d} diagrams per worker: {wall:6.1f} s, largest process {peak:6.0f} MB", flush=True)


if __name__ == "__main__":
    main()
