"""What runners exchange: a task (theta, terrain seed, noise seed), its result, and the per-process episode cache.

A task's result depends only on the task, never on which worker ran it (the
cache builds one diagram per terrain seed and resets it for every task).
Every runner (hexdrake.simulation.runners, hexdrake.simulation.ray_runner) is a
context manager that closes its workers on exit.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from types import TracebackType
from typing import Protocol

import numpy as np

from hexdrake.contract.signals import EPISODE_SUMS
from hexdrake.scoring.reward import SHAPING_FEATURES
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode, Termination


@dataclass(frozen=True)
class Task:
    theta: np.ndarray
    terrain_seed: int
    noise_seed: int
    walk: WalkConfig | None = None  # None: the runner's own WalkConfig


@dataclass
class TaskResult:
    """sums: EPISODE_SUMS (zeros when the task failed); error: why it failed ("" if it did not)."""

    sums: np.ndarray = field(default_factory=lambda: np.zeros(EPISODE_SUMS.size))
    termination: Termination = Termination.TIME_LIMIT
    error: str = ""
    features: np.ndarray = field(default_factory=lambda: np.zeros(SHAPING_FEATURES.size))  # for reward shaping

    @property
    def ok(self) -> bool:
        return not self.error

    @staticmethod
    def failed(error: str) -> TaskResult:
        return TaskResult(termination=Termination.ERROR, error=error.splitlines()[0][:300] if error else "failed")


class EpisodeCache:
    """Per-process cache: one built diagram and Episode per terrain seed of the runner's WalkConfig, and the
    `OTHER_CONFIGS_KEPT` most recently used (WalkConfig, terrain seed) pairs of tasks that bring their own."""

    OTHER_CONFIGS_KEPT = 4

    def __init__(self, walk: WalkConfig):
        self.config = walk
        self._episodes: dict[int, Episode] = {}
        self._others: OrderedDict[tuple[str, int], Episode] = OrderedDict()
        #: Diagrams this cache has built. pydrake frees no diagram with Python systems (about 38 MB each), so an
        #: evicted one still holds its memory: a pool worker retires once it has built DIAGRAMS_PER_WORKER.
        self.diagrams_built = 0

    def _build(self, walk: WalkConfig) -> Episode:
        self.diagrams_built += 1
        return Episode(build_walking_diagram(walk))

    def episode(self, terrain_seed: int, walk: WalkConfig | None = None) -> Episode:
        if walk is not None and walk != self.config:
            key = (repr(walk), terrain_seed)
            if key in self._others:
                self._others.move_to_end(key)
            else:
                self._others[key] = self._build(replace(walk, seed=terrain_seed))
                while len(self._others) > self.OTHER_CONFIGS_KEPT:
                    self._others.popitem(last=False)
            return self._others[key]
        if terrain_seed not in self._episodes:
            self._episodes[terrain_seed] = self._build(replace(self.config, seed=terrain_seed))
        return self._episodes[terrain_seed]

    def run(self, task: Task) -> TaskResult:
        try:
            episode = self.episode(task.terrain_seed, task.walk)
            episode.set_parameters(task.theta)
            result = episode.run(noise_seed=task.noise_seed)
        except (RuntimeError, ValueError, SystemExit) as exc:  # Drake reports some failed checks as SystemExit
            return TaskResult.failed(str(exc) or type(exc).__name__)
        sums = np.asarray(result.episode_sums, dtype=float)
        if result.termination is Termination.ERROR:
            return TaskResult.failed(result.error)
        if not np.all(np.isfinite(sums)):
            return TaskResult.failed("non-finite scores")
        features = np.zeros(SHAPING_FEATURES.size)
        F = SHAPING_FEATURES
        features[F.index("lateral")] = abs(result.displacement_xy[1])
        features[F.index("heading")] = abs(result.yaw_change)
        features[F.index("tilt")] = np.radians(result.max_tilt_deg)
        features[F.index("fell")] = float(result.fell)
        return TaskResult(sums, result.termination, features=features)


class Runner(Protocol):
    """What the trainer needs of an episode runner (SerialRunner, PoolRunner, ray_runner.RayRunner)."""

    def map(self, tasks: Sequence[Task]) -> list[TaskResult]: ...

    def close(self) -> None: ...

    def __enter__(self) -> Runner: ...

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None: ...


class ClosingRunner:
    """The context-manager half of every runner: `with make_runner(...) as runner:` closes it on exit."""

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()
