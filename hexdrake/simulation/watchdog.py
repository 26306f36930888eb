"""A watchdog process that, when the process it watches ends however it ends (kill -9 included), kills every
process that was below it in the process tree: the Ray instance a training started (hexdrake.simulation.ray_runner).

It follows the tree through /proc while the watched process lives; processes
below dead ones are reparented, so it finds them again by their start times.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time


def _stat(pid: int) -> tuple[int, int] | None:
    """(parent pid, start time) of a process, or None if it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return int(fields[1]), int(fields[19])


def descendants(root: int) -> dict[int, int]:
    """{pid: start time} of every process below `root` in the process tree."""
    children: dict[int, list[int]] = {}
    starts: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            stat = _stat(int(entry))
            if stat is not None:
                children.setdefault(stat[0], []).append(int(entry))
                starts[int(entry)] = stat[1]
    out: dict[int, int] = {}
    stack = list(children.get(root, []))
    while stack:
        pid = stack.pop()
        if pid in starts and pid not in out:
            out[pid] = starts[pid]
            stack.extend(children.get(pid, []))
    return out


def watch(parent: int, period: float = 0.5) -> None:
    """Follows `parent`'s process tree while it lives; then kills what is left of it."""
    me = os.getpid()
    seen: dict[int, int] = {}
    while os.getppid() == parent:  # once the parent is gone, we are reparented
        seen.update({pid: start for pid, start in descendants(parent).items() if pid != me})
        time.sleep(period)
    for _ in range(3):  # processes below the dead ones are reparented, so look for them by their start times
        for pid, start in list(seen.items()):
            stat = _stat(pid)
            if stat is not None and stat[1] == start:
                seen.update({p: s for p, s in descendants(pid).items() if p != me})
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
        time.sleep(0.2)


def start_watchdog() -> subprocess.Popen:
    """Starts the watchdog of this process's children (it ends by itself after this process)."""
    code = f"from hexdrake.simulation.watchdog import watch; watch({os.getpid()})"
    return subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
