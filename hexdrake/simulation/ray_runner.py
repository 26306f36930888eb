"""Ray as an episode backend: actors on a local Ray instance or on a cluster, and what that exposes.

What listens where (Ray 2.61, measured with `ss -ltnp`): a local Ray instance
started by `ray.init()` binds its gRPC servers -- gcs_server, raylet, every
worker and this process's own core worker -- and the dashboard and
runtime-env agents to all interfaces (`*` / 0.0.0.0), whatever
`_node_ip_address` says; Ray has no loopback-only setting. So Ray is never the
default backend (the default, a local process pool, listens on nothing), and
choosing it prints a warning. Use it on a trusted network.

Ray's processes are children of the process that started Ray. A watchdog
process (hexdrake.simulation.watchdog) follows that tree and,
when the trainer ends however it ends (kill -9 included), kills what is left,
so no Ray process outlives the trainer. Joining a cluster (`ray_address`)
first checks within `CONNECT_TIMEOUT` s that something answers at the address,
so an address with nothing behind it fails at once instead of hanging in
Ray's retries.
"""

from __future__ import annotations

import logging
import socket
import subprocess
from collections.abc import Sequence
from typing import Any, cast

from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.tasks import ClosingRunner, EpisodeCache, Task, TaskResult
from hexdrake.simulation.watchdog import start_watchdog

log = logging.getLogger("hexdrake.ray")

#: Seconds to wait for a TCP answer from a Ray cluster's address.
CONNECT_TIMEOUT = 5.0

LISTEN_WARNING = (
    "backend 'ray': a local Ray instance listens on all network interfaces (gcs_server, raylet, its "
    "workers and this process's core worker bind 0.0.0.0; Ray has no loopback-only setting). Use it "
    "on a trusted network, or --backend local, which listens on nothing. Ray's processes are stopped "
    "when this training ends, also if it is killed."
)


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
        raise ValueError(
            f"ray_address: nothing answers at {address} within {timeout:g} s "
            f"({exc.strerror or exc}); start the cluster with `ray start --head` first"
        ) from exc


# ------------------------------------------------------------------ runner
class RayRunner(ClosingRunner):
    """K Ray actors, each with its own episode cache (`address` None starts a local Ray)."""

    def __init__(self, walk: WalkConfig, workers: int, address: str | None = None):
        try:
            import ray  # heavy optional dependency (the `ray` extra), loaded only when this backend is chosen
        except ImportError as exc:
            raise RuntimeError("backend 'ray' needs the 'ray' package: pip install -e '.[ray]'") from exc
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
        from ray.util import ActorPool  # with `ray` above: only when this backend is chosen

        pool = ActorPool(self.actors)
        return [cast("TaskResult", r) for r in pool.map(lambda a, t: a.run.remote(t), list(tasks))]

    def close(self) -> None:
        for a in self.actors:
            self.ray.kill(a)
        self.actors = []
