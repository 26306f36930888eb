"""Running episodes for candidate parameter vectors: in process, on a local process pool, or on Ray.

A task is (theta, terrain_seed, noise_seed), optionally with its own
WalkConfig (`walk`, e.g. another policy or terrain in an evaluation grid;
None: the runner's); its result is the evaluator's episode sums
(EPISODE_SUMS), how the episode ended and, if it failed, why.
Runners receive the WalkConfig object (dataclasses pickle; no YAML in
between). Each worker builds the walking diagram once per terrain seed and
reuses it (diagrams do not pickle; only configs and numpy vectors cross
process boundaries). A task's result depends only on the task, never on
which worker ran it, so the same seed gives the same numbers with 1 worker,
K workers or Ray.

  make_runner(walk, workers=1)                 SerialRunner, in this process
  make_runner(walk, workers=K)                 PoolRunner, K spawned processes
  make_runner(walk, K, backend="ray")          RayRunner, K actors on a local Ray
  make_runner(walk, K, "ray", ray_address=A)   ... on the Ray cluster at A
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection as mp_connection
import os
import signal
import threading
import time
from collections.abc import Sequence
from typing import Literal

from hexdrake.contract.names import BACKENDS
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.ray_runner import RayRunner
from hexdrake.simulation.tasks import ClosingRunner, EpisodeCache, Runner, Task, TaskResult

Backend = Literal["local", "ray"]

log = logging.getLogger("hexdrake.simulation.runners")


_WORKER_CACHE: EpisodeCache | None = None
#: A pool worker that has built this many diagrams sends its last result, exits and is replaced: the memory of the
#: diagrams its cache evicted comes back only with the process (pydrake frees none; EpisodeCache.diagrams_built).
#: Twelve keeps a worker under about 1.1 GB on the meshed presets for a fifth less wall time than four
#: (docs/reliability.md).
DIAGRAMS_PER_WORKER = 12


def runs_in_process(workers: int, diagrams: int, diagrams_per_worker: int = DIAGRAMS_PER_WORKER) -> bool:
    """Whether tasks that build `diagrams` diagrams run in the calling process: one worker, and no more diagrams
    than a pool worker builds before it retires. Past that one worker's tasks go to a pool of one too: pydrake
    frees no diagram, and only a process that retires gives their memory back."""
    return workers <= 1 and diagrams <= diagrams_per_worker


def _exit_with_parent(parent: int) -> None:
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:  # the trainer was killed: do not linger as an orphan
            os._exit(0)


def _init_worker(walk: WalkConfig) -> None:
    global _WORKER_CACHE
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    _WORKER_CACHE = EpisodeCache(walk)


def _run_in_worker(task: Task) -> TaskResult:
    assert _WORKER_CACHE is not None
    return _WORKER_CACHE.run(task)


class SerialRunner(ClosingRunner):
    """Runs tasks in this process."""

    def __init__(self, walk: WalkConfig):
        self.cache = EpisodeCache(walk)

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]:
        return [self.cache.run(t) for t in tasks]

    def close(self) -> None:
        pass


def _worker_main(connection, walk: WalkConfig, diagrams_per_worker: int) -> None:
    """A pool worker: build the cache once, then run tasks from the pipe until told to stop.

    Ctrl-C reaches every process of the terminal's group: the trainer handles it and closes its workers, so a
    worker ignores it; a trainer that is gone (its pipe broken) ends the worker quietly."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _init_worker(walk)
    assert _WORKER_CACHE is not None
    while True:
        try:
            task = connection.recv()
            if task is None:
                return
            result = _run_in_worker(task)
            retiring = _WORKER_CACHE.diagrams_built >= diagrams_per_worker
            connection.send((result, retiring))
            if retiring:
                return
        except (EOFError, BrokenPipeError, ConnectionResetError):
            return


class PoolRunner(ClosingRunner):
    """K local worker processes (spawned), fed one task at a time over pipes.

    A worker that dies (crash, kill) is noticed through its process sentinel:
    its task goes back to the queue and a fresh worker replaces it. A worker that has built DIAGRAMS_PER_WORKER
    diagrams retires with its last result and is replaced too (not counted as a crash), so memory stays bounded.
    """

    def __init__(
        self, walk: WalkConfig, workers: int, max_restarts: int = 5, diagrams_per_worker: int = DIAGRAMS_PER_WORKER
    ):
        self.walk, self.workers = walk, workers
        self.max_restarts = max_restarts
        self.diagrams_per_worker = diagrams_per_worker
        self._context = multiprocessing.get_context("spawn")
        self._workers = [self._start_worker() for _ in range(workers)]

    def _start_worker(self):
        parent, child = self._context.Pipe()
        process = self._context.Process(
            target=_worker_main, args=(child, self.walk, self.diagrams_per_worker), daemon=True
        )
        process.start()
        child.close()
        return process, parent

    @property
    def processes(self) -> list:
        return [process for process, _ in self._workers]

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]:
        results: list[TaskResult | None] = [None] * len(tasks)
        queue = list(range(len(tasks)))
        busy: dict[int, int] = {}  # worker slot -> task index
        restarts = 0
        while queue or busy:
            for slot in range(len(self._workers)):
                if slot not in busy and queue:
                    i = queue.pop(0)
                    self._workers[slot][1].send(tasks[i])
                    busy[slot] = i
            ready = mp_connection.wait([c for _, c in self._workers] + [p.sentinel for p, _ in self._workers])
            for slot, (process, connection) in enumerate(list(self._workers)):
                if slot not in busy:
                    continue
                # Polled whatever `ready` says: a retiring worker may have sent its result and exited since the
                # wait, and its result is still in the pipe.
                if connection.poll():
                    try:
                        result, retiring = connection.recv()
                    except (EOFError, OSError):
                        pass
                    else:
                        results[busy.pop(slot)] = result
                        if retiring:
                            process.join(timeout=10.0)
                            connection.close()
                            self._workers[slot] = self._start_worker()
                        continue
                if process.sentinel in ready or not process.is_alive():
                    i = busy.pop(slot)
                    restarts += 1
                    process.join(timeout=1.0)
                    log.warning(
                        "a worker process died (exit code %s); replacing it and rerunning its task", process.exitcode
                    )
                    connection.close()
                    self._workers[slot] = self._start_worker()
                    if restarts > self.max_restarts:
                        results[i] = TaskResult.failed("worker crashed repeatedly")
                    else:
                        queue.insert(0, i)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        for _, connection in self._workers:
            try:
                connection.send(None)
            except OSError:
                pass
        for process, connection in self._workers:
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()
            connection.close()
        self._workers = []


def make_runner(
    walk: WalkConfig,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    diagrams: int = 0,
    diagrams_per_worker: int = DIAGRAMS_PER_WORKER,
) -> Runner:
    """Backend "local": in process for 1 worker, else a process pool; "ray": actors (local Ray unless an address).

    `diagrams`, the number of diagrams the tasks will build (0: a few), sends one worker's tasks to a pool of one
    process too when they exceed `diagrams_per_worker` (`runs_in_process`)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: {backend!r} is not one of {list(BACKENDS)}")
    if backend == "ray":
        return RayRunner(walk, workers, ray_address)
    if ray_address is not None:
        raise ValueError("ray_address: only used with backend 'ray'")
    if runs_in_process(workers, diagrams, diagrams_per_worker):
        return SerialRunner(walk)
    return PoolRunner(walk, max(workers, 1), diagrams_per_worker=diagrams_per_worker)
