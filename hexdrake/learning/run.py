"""One training run, start to finish: CMA-ES on the policy networks (thesis Section 2.5, Algorithms 5-6).

`train_run(config, out)` owns the run directory's lifecycle:

1. refuse a directory that already holds a run (unless resuming), take its lock
   (hexdrake.learning.rundir: a second trainer is refused);
2. write `config.yaml` (the resolved TrainConfig) or, on resume, rebuild the
   optimizer from `checkpoint.npz`;
3. run the generations (hexdrake.learning.trainer), every file written atomically, then
   the selection (re-scoring the best candidates on fresh terrains, if configured);
4. optionally compare the best parameters with `sa` on held-out terrain seeds and
   write a Meshcat replay of the best held-out episode.

A start that fails (a refused lock, a runner that cannot start) leaves nothing: it
fails before `config.yaml` is written, and the directories it made are removed; files
that were there before are never touched.

Each generation asks nevergrad's CMA-ES for J candidates, evaluates each on every
training terrain seed E times (different observation noise, the same noise for
every candidate of a generation), and tells it the loss -D: the sparse reward of
Section 2.5 is the distance score D (Eq. 2.26) over all of a candidate's episodes.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexdrake.common.config import ConfigError, stored_run_config
from hexdrake.common.files import (
    atomic_write_text,
    check_output_dir,
    make_dirs_undoably,
    remove_created,
)
from hexdrake.common.seeds import train_heldout_noise_seed
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.heldout import compare_on_heldout
from hexdrake.learning.rundir import RESUMABLE_FIELDS, RunDirectory, differences
from hexdrake.learning.trainer import SELECTION_FILE, TRAINING_BEST, Trainer, load_checked_checkpoint
from hexdrake.simulation.replay import record_episode

#: The files of a run directory; any of them present means the directory holds a run.
RUN_FILES: tuple[str, ...] = (
    "checkpoint.npz",
    "config.yaml",
    "log.csv",
    "best.npz",
    "episodes.csv",
    TRAINING_BEST,
    SELECTION_FILE,
)


@dataclass
class RunResult:
    """What a finished `train_run` produced.

    out: the run directory. config: the TrainConfig it ran (the stored one on resume).
    best_theta, best_reward: the shipped candidate's parameters and its reward D (its training reward, or its
      re-score when the run re-scores its best candidates: TrainConfig.selection).
    first_generation: the generation the run started from (0 unless resumed).
    seconds: wall time of the training loop. comparison: the held-out comparison
    (hexdrake.learning.heldout) or None. replay: the Meshcat replay written, or None.
    """

    out: Path
    config: TrainConfig
    best_theta: np.ndarray
    best_reward: float
    first_generation: int
    seconds: float
    comparison: dict[str, Any] | None = None
    replay: Path | None = None


def default_run_directory(config: TrainConfig) -> Path:
    """runs/<policy>_<terrain>_s<search seed>."""
    return Path("runs") / f"{config.policy}_{config.terrain}_s{config.search_seed}"


def holds_run(out: Path) -> bool:
    """Whether `out` holds any file of a training run (a checkpoint, a config, a log, parameters)."""
    return any((out / name).exists() for name in RUN_FILES)


def stored_config(out: Path, workers: int | None = None) -> TrainConfig:
    """The TrainConfig a run directory's config.yaml holds (hexdrake.common.config.stored_run_config)."""
    return stored_run_config(TrainConfig, out, workers)


def check_resumable(stored: TrainConfig, requested: TrainConfig, where: Path) -> None:
    """Refuses a resume that asks to change a setting other than RESUMABLE_FIELDS."""
    conflicts = differences(stored, requested, ignore=RESUMABLE_FIELDS)
    if conflicts:
        name, was, asked = conflicts[0]
        raise ConfigError(
            f"--resume: {name} is {was!r} in {where} but {asked!r} was asked; a resumed run "
            f"keeps its settings (only {', '.join(RESUMABLE_FIELDS)} may change)"
        )


#: Simulated seconds per wall second of one worker for LSA on big bumps at the 20 ms physics: the main job's
#: training, 1800 simulated s in 133 s on 2 workers (83-89 s on a quieter machine, docs/physics.md); rockier
#: presets run slower.
TYPICAL_SPEED_PER_WORKER = 7.0


def opening_line(config: TrainConfig, out: Path, resume: bool, compare: bool) -> str:
    """What a run is about to do, in one line: the policy, terrain and seeds, the episodes and their simulated
    time, a rough wall time, what follows the training, and where it writes."""
    seeds = config.terrain_seeds
    episodes = config.generations * config.population * len(seeds) * config.evals
    simulated = episodes * config.walk.seconds
    minutes = simulated / (TYPICAL_SPEED_PER_WORKER * config.workers) / 60.0
    after = (
        f"; then compares it with sa on held-out terrain seeds {' '.join(map(str, config.heldout_seeds))} "
        "and records its best held-out episode"
        if compare
        else ""
    )
    return (
        f"{'resuming' if resume else 'training'} {config.policy} on {config.terrain} by CMA-ES (search seed "
        f"{config.search_seed}): {config.generations} generations x {config.population} candidates x terrain "
        f"seeds {' '.join(map(str, seeds))} x {config.evals} noise seed(s) = {episodes} episodes of "
        f"{config.walk.seconds:g} s, roughly {max(minutes, 0.1):.1f} min on {config.workers} worker(s){after}; "
        f"writing {out}/"
    )


def train_run(
    config: TrainConfig,
    out: str | Path,
    resume: bool = False,
    compare: bool = True,
    progress: Callable[[str], None] | None = None,
) -> RunResult:
    """Trains `config` in the run directory `out` (see the module docstring).

    With `resume`, `config` must agree with the run's stored config.yaml except
    in RESUMABLE_FIELDS, and training continues from the checkpoint. Raises
    ConfigError (bad input, nothing created or removed) and TrainingError (a
    failure during the generations; the checkpoint holds every finished one).
    `progress` receives one line per stage (default: nothing).
    """
    out = Path(out)
    say = progress if progress is not None else (lambda line: None)
    check_output_dir(out, "--out")
    run_dir = RunDirectory(out)
    resumed = None
    if resume:
        # A run stopped before its first checkpoint has only its config.yaml: it resumes from generation 0.
        if not run_dir.checkpoint_path.exists() and not run_dir.config_path.exists():
            raise ConfigError(f"--resume: no run in {out} (neither checkpoint.npz nor config.yaml)")
        check_resumable(stored_config(out, config.workers), config, out / "config.yaml")
        if run_dir.checkpoint_path.exists():
            resumed = load_checked_checkpoint(config, run_dir)
        else:
            results = [name for name in RUN_FILES if name != "config.yaml" and (out / name).exists()]
            if results:  # a run's results without their checkpoint (restored from shipped files): not to redo
                raise ConfigError(
                    f"--resume: {out} holds {', '.join(results)} but no checkpoint.npz; there is nothing to resume"
                )
    elif holds_run(out):
        present = [name for name in RUN_FILES if (out / name).exists()]
        raise ConfigError(
            f"{out} already holds a run ({', '.join(present)}); pass --resume to continue it or choose another --out"
        )

    say(opening_line(config, out, resume, compare))
    created = make_dirs_undoably(out)
    started = False
    try:
        with run_dir.locked(), config.make_runner() as runner:
            trainer = Trainer(config, out, runner)
            start = trainer.resume(resumed) if resumed is not None else 0
            if not resume:
                atomic_write_text(run_dir.config_path, trainer.config_yaml)
            started = True
            t0 = time.perf_counter()
            trainer.run(start)
            trainer.select()
            seconds = time.perf_counter() - t0
    except BaseException:
        if not started:  # nothing of the run was written yet: only the directories this call made go
            remove_created(created)
        raise
    result = RunResult(out, config, trainer.best_theta, trainer.best_reward, start, seconds)
    say(
        f"trained {config.policy} on {config.terrain}: best reward D = {trainer.best_reward:.6g} after "
        f"{config.generations} generations ({seconds:.0f} s) -> {out / 'best.npz'}"
    )
    if compare:
        result.comparison, result.replay = _compare_and_replay(config, trainer.best_theta, out)
    return result


def _compare_and_replay(config: TrainConfig, best_theta: np.ndarray, out: Path) -> tuple[dict[str, Any], Path | None]:
    candidates = {"best.npz": best_theta}
    comparison = compare_on_heldout(config, candidates, config.make_runner)
    # The best episode: the trained parameter set's longest held-out walk, on its best seed.
    distances = [d if d is not None else -np.inf for d in comparison["best.npz"]["per_seed_distance"]]
    seed = config.heldout_seeds[int(np.argmax(distances))]
    replay = record_episode(
        dataclasses.replace(config.walk, seed=seed),
        best_theta,
        out / "best_episode.html",
        noise_seed=train_heldout_noise_seed(seed),
    )
    return comparison, replay
