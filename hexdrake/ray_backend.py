"""Ray as an episode backend: actors on a local Ray instance or on a cluster, and what that exposes.

What listens where (Ray 2.61, measured with `ss -ltnp`): a local Ray instance
started by `ray.init()` binds its gRPC servers -- gcs_server, raylet, every
worker and this process's own core worker -- and the dashboard and
runtime-env agents to all interfaces (`*` / 0.0.0.0), whatever
`_node_ip_address` says; Ray has no loopback-only setting. So Ray is never the
default backend (the default, a local process pool, listens on nothing), and
choosing it prints a warning. Use it on a trusted network.

Ray's processes are children of the process that started Ray. A watchdog
process (`python -m hexdrake.ray_backend --watch PID`) follows that tree and,
when the trainer ends however it ends (kill -9 included), kills what is left,
so no Ray process outlives the trainer. Joining a cluster (`ray_address`)
first checks within `CONNECT_TIMEOUT` s that something answers at the address,
so an address with nothing behind it fails at once instead of hanging in
Ray's retries.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:
    from hexdrake.diagram import WalkConfig
    from hexdrake.parallel import Task, TaskResult

log = logging.getLogger("hexdrake.ray")

#: Seconds to wait for a TCP answer from a Ray cluster's address.
CONNECT_TIMEOUT = 5.0

LISTEN_WARNING = ("backend 'ray': a local Ray instance listens on all network interfaces (gcs_server, raylet, its "
                  "workers and this process's core worker bind 0.0.0.0; Ray has no loopback-only setting). Use it "
                  "on a trusted network, or --backend local, which listens on nothing. Ray's processes are stopped "
                  "when this training ends, also if it is killed.")


def parse_ray_address(address: str) -> tuple[str, int]:
    """(host, port) of "HOST:PORT"; ValueError naming the field otherwise."""
    host, sep, port = str(address).rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"ray_address: expected HOST:PORT (e.g. 127.0.0.1:6379), got {address!r}")
    return host.strip("[]"), int(port)


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Raises ValueError unless a TCP connection to the Ray address opens within `timeout` s."""
    host, port = parse_ray_address(address)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ValueError(f"ray_address: nothing answers at {address} within {timeout:g} s "
                         f"({exc.strerror or exc}); start the cluster with `ray start --head` first") from exc


# ------------------------------------------------------------- the watchdog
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
    """Starts the watchdog of this process's Ray children (it ends by itself after this process)."""
    return subprocess.Popen([sys.executable, "-m", "hexdrake.ray_backend", "--watch", str(os.getpid())],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


# ------------------------------------------------------------------ runner
class RayRunner:
    """K Ray actors, each with its own episode cache (`address` None starts a local Ray)."""

    def __init__(self, walk: WalkConfig, workers: int, address: str | None = None):
        try:
            import ray
        except ImportError as exc:
            raise RuntimeError("backend 'ray' needs the 'ray' package: pip install -e '.[ray]'") from exc
        from hexdrake.parallel import EpisodeCache

        self.ray = ray
        self.watchdog: subprocess.Popen | None = None
        if not ray.is_initialized():
            if address:
                check_reachable(address)
                ray.init(address=address, log_to_driver=False)
            else:
                log.warning(LISTEN_WARNING)
                self.watchdog = start_watchdog()
                # "local": a new instance, never a cluster that `ray start` left on this machine (which ray.init()
                # without an address would join).
                ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=False)
        actor = ray.remote(max_restarts=3, max_task_retries=3)(EpisodeCache)
        self.actors: list[Any] = [actor.remote(walk) for _ in range(workers)]

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]:
        from ray.util import ActorPool

        pool = ActorPool(self.actors)
        return [cast("TaskResult", r) for r in pool.map(lambda a, t: a.run.remote(t), list(tasks))]

    def close(self) -> None:
        for a in self.actors:
            self.ray.kill(a)
        self.actors = []


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--watch":
        watch(int(sys.argv[2]))
    else:
        sys.exit("usage: python -m hexdrake.ray_backend --watch PID")
