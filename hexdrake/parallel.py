"""Evaluating candidate parameter vectors: in process, on a local process pool, or on Ray.

A task is (theta, terrain_seed, noise_seed); its result is the evaluator's
episode sums [d, acc_sum, power_sum, S] and a status ("ok" or the error).
Each worker builds the walking diagram once per terrain seed and reuses it
(diagrams do not pickle; only numpy vectors cross process boundaries). A
task's result depends only on the task, never on which worker ran it, so the
same seed gives the same numbers with 1 worker, K workers or Ray.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection as mp_connection
import os
import threading
import time
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

log = logging.getLogger("hexdrake.parallel")


@dataclass(frozen=True)
class Task:
    theta: np.ndarray
    terrain_seed: int
    noise_seed: int


@dataclass
class TaskResult:
    sums: np.ndarray  # [d, acc_sum, power_sum, S]
    status: str = "ok"


class EpisodeCache:
    """Per-process cache: one built diagram and Episode per terrain seed."""

    def __init__(self, config_yaml: str, seconds: float):
        from hexdrake.config import load_dataclass
        from hexdrake.diagram import WalkConfig

        import yaml

        self.config = load_dataclass(WalkConfig, yaml.safe_load(config_yaml) or {})
        self.seconds = seconds
        self._episodes: dict[int, object] = {}

    def episode(self, terrain_seed: int):
        from hexdrake.diagram import build_walking_diagram
        from hexdrake.episode import Episode

        if terrain_seed not in self._episodes:
            self._episodes[terrain_seed] = Episode(build_walking_diagram(replace(self.config, seed=terrain_seed)))
        return self._episodes[terrain_seed]

    def run(self, task: Task) -> TaskResult:
        try:
            episode = self.episode(task.terrain_seed)
            episode.set_parameters(task.theta)
            result = episode.run(self.seconds, noise_seed=task.noise_seed)
        except (RuntimeError, ValueError) as exc:
            return TaskResult(np.zeros(4), f"error: {exc}".splitlines()[0][:300])
        sums = np.asarray(result.episode_sums, dtype=float)
        if result.termination.startswith("error") or not np.all(np.isfinite(sums)):
            return TaskResult(np.zeros(4), result.termination if result.termination.startswith("error")
                              else "error: non-finite scores")
        return TaskResult(sums)


_WORKER_CACHE: EpisodeCache | None = None


def _exit_with_parent(parent: int) -> None:
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:  # the trainer was killed: do not linger as an orphan
            os._exit(0)


def _init_worker(config_yaml: str, seconds: float) -> None:
    global _WORKER_CACHE
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    _WORKER_CACHE = EpisodeCache(config_yaml, seconds)


def _run_in_worker(task: Task) -> TaskResult:
    assert _WORKER_CACHE is not None
    return _WORKER_CACHE.run(task)


class SerialEvaluator:
    """Runs tasks in this process."""

    def __init__(self, config_yaml: str, seconds: float):
        self.cache = EpisodeCache(config_yaml, seconds)

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]:
        return [self.cache.run(t) for t in tasks]

    def close(self) -> None:
        pass


def _worker_main(connection, config_yaml: str, seconds: float) -> None:
    """A pool worker: build the cache once, then run tasks from the pipe until told to stop."""
    _init_worker(config_yaml, seconds)
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        connection.send(_run_in_worker(task))


class PoolEvaluator:
    """K local worker processes (spawned), fed one task at a time over pipes.

    A worker that dies (crash, kill) is noticed through its process sentinel:
    its task goes back to the queue and a fresh worker replaces it.
    """

    def __init__(self, config_yaml: str, seconds: float, workers: int, max_restarts: int = 5):
        self.config_yaml, self.seconds, self.workers = config_yaml, seconds, workers
        self.max_restarts = max_restarts
        self._context = multiprocessing.get_context("spawn")
        self._workers = [self._start_worker() for _ in range(workers)]

    def _start_worker(self):
        parent, child = self._context.Pipe()
        process = self._context.Process(target=_worker_main, args=(child, self.config_yaml, self.seconds),
                                        daemon=True)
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
                if connection in ready and connection.poll():
                    try:
                        results[busy.pop(slot)] = connection.recv()
                        continue
                    except (EOFError, OSError):
                        pass
                if process.sentinel in ready or not process.is_alive():
                    i = busy.pop(slot)
                    restarts += 1
                    process.join(timeout=1.0)
                    log.warning("a worker process died (exit code %s); replacing it and rerunning its task",
                                process.exitcode)
                    connection.close()
                    self._workers[slot] = self._start_worker()
                    if restarts > self.max_restarts:
                        results[i] = TaskResult(np.zeros(4), "error: worker crashed repeatedly")
                    else:
                        queue.insert(0, i)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        for process, connection in self._workers:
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


class RayEvaluator:
    """K Ray actors, each with its own episode cache (`address` None starts a local Ray)."""

    def __init__(self, config_yaml: str, seconds: float, workers: int, address: str | None = None):
        try:
            import ray
        except ImportError as exc:
            raise RuntimeError("--ray needs the 'ray' package: pip install -e '.[ray]'") from exc
        self.ray = ray
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        actor = ray.remote(max_restarts=3, max_task_retries=3)(EpisodeCache)
        self.actors = [actor.remote(config_yaml, seconds) for _ in range(workers)]

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]:
        from ray.util import ActorPool

        pool = ActorPool(self.actors)
        return list(pool.map(lambda a, t: a.run.remote(t), list(tasks)))

    def close(self) -> None:
        for a in self.actors:
            self.ray.kill(a)
        self.actors = []


def make_evaluator(config_yaml: str, seconds: float, workers: int, ray_address: str | None | bool = False):
    """workers=1 and no Ray: in process; Ray if `ray_address` is True (local) or an address string."""
    if ray_address is not False and ray_address is not None:
        return RayEvaluator(config_yaml, seconds, workers, None if ray_address is True else str(ray_address))
    if workers <= 1:
        return SerialEvaluator(config_yaml, seconds)
    return PoolEvaluator(config_yaml, seconds, workers)
