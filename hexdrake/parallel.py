"""Evaluating candidate parameter vectors: in process, on a local process pool, or on Ray.

A task is (theta, terrain_seed, noise_seed); its result is the evaluator's
episode sums [d, acc_sum, power_sum, S] and a status ("ok" or the error).
Each worker builds the walking diagram once per terrain seed and reuses it
(diagrams do not pickle; only numpy vectors cross process boundaries). A
task's result depends only on the task, never on which worker ran it, so the
same seed gives the same numbers with 1 worker, K workers or Ray.
"""

from __future__ import annotations

import concurrent.futures as futures
import logging
import multiprocessing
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


def _init_worker(config_yaml: str, seconds: float) -> None:
    global _WORKER_CACHE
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


class PoolEvaluator:
    """A local pool of K worker processes; a crashed worker's pool is replaced and its tasks rerun."""

    def __init__(self, config_yaml: str, seconds: float, workers: int, max_restarts: int = 5):
        self.config_yaml, self.seconds, self.workers = config_yaml, seconds, workers
        self.max_restarts = max_restarts
        self._pool = self._new_pool()

    def _new_pool(self) -> futures.ProcessPoolExecutor:
        return futures.ProcessPoolExecutor(max_workers=self.workers,
                                           mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_init_worker, initargs=(self.config_yaml, self.seconds))

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]:
        results: list[TaskResult | None] = [None] * len(tasks)
        restarts = 0
        pending = list(range(len(tasks)))
        while pending:
            submitted = {self._pool.submit(_run_in_worker, tasks[i]): i for i in pending}
            broken = False
            for future in futures.as_completed(submitted):
                i = submitted[future]
                try:
                    results[i] = future.result()
                except futures.process.BrokenProcessPool:
                    broken = True
            pending = [i for i in pending if results[i] is None]
            if broken:
                restarts += 1
                log.warning("a worker process died; replacing the pool and rerunning %d task(s)", len(pending))
                self._pool.shutdown(wait=False, cancel_futures=True)
                if restarts > self.max_restarts:
                    for i in pending:
                        results[i] = TaskResult(np.zeros(4), "error: worker crashed repeatedly")
                    pending = []
                self._pool = self._new_pool()
        return results  # type: ignore[return-value]

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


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
