"""A training's episodes read as D, and the rerun that recovers them for a shipped run.

A run's log (`log.csv`) records its reward per generation. Where the reward is D (the structured policies) that is
the training D; where it is shaped (LUA: `reward.shaped`), the log cannot say how far the candidates walked. The
run's `episodes.csv` can: one row per episode (generation, candidate, terrain seed, eval, termination, distance,
the episode's sum d of Eq. 2.25), so a candidate's training D is the sum of its episodes' d over S x E (Eq. 2.26:
S planned samples an episode, E episodes a candidate; hexdrake.scoring.evaluator.Scores). `training_d_log` turns
it into the log's shape: per generation, the candidates so far (`evaluations`) and the best D so far
(`best_so_far`). A shaped run ships it beside its policy as `<name>.episodes.csv` (hexdrake.learning.shipping).

A run shipped without it is rerun: `rerun_generations` trains the file's own config (hexdrake.learning.config:
`trained_config`) with its search seed for the first G generations. CMA-ES asks the same candidates and the
episodes walk the same numbers on any machine (hexdrake.common.blas), so the rerun's log must equal the shipped
log's first G rows to the digit; `check_rerun` refuses it where it does not, naming the generation and the column.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

from hexdrake.common.files import atomic_write_bytes, read_number_csv
from hexdrake.learning.config import TrainConfig, trained_config
from hexdrake.learning.parameters import load_parameters
from hexdrake.learning.run import train_run
from hexdrake.learning.shipping import EPISODES_SUFFIX
from hexdrake.scoring.evaluator import distance_per_planned_step, planned_samples
from hexdrake.simulation.episode import Termination

EPISODES_COLUMNS: tuple[str, ...] = ("generation", "candidate", "terrain_seed", "eval", "termination", "distance")
#: The log's columns a rerun must reproduce exactly.
LOG_COLUMNS: tuple[str, ...] = (
    "generation",
    "evaluations",
    "best_reward",
    "mean_reward",
    "std_reward",
    "best_so_far",
    "fell",
    "errors",
)


def _episodes(path: Path) -> list[dict]:
    return read_number_csv(
        path,
        "a training's episodes.csv",
        "a training's episodes.csv",
        EPISODES_COLUMNS,
        floats=("distance",),
        integers=("generation", "candidate", "terrain_seed", "eval"),
    )


def _log(path: Path, what: str) -> list[dict]:
    integers = ("generation", "evaluations", "fell", "errors")
    floats = [c for c in LOG_COLUMNS if c not in integers]
    return read_number_csv(path, what, "a training's log.csv", LOG_COLUMNS, floats=floats, integers=integers)


def training_d_log(episodes: Path, config: TrainConfig) -> list[dict[str, float]]:
    """Per generation of `episodes` (a run's episodes.csv, trained with `config`): {"generation", "evaluations"
    (candidates so far), "best_D" (the generation's best candidate's training D), "best_so_far"}. A candidate with
    an episode that failed, or with fewer episodes than the config walks, has no D."""
    per_candidate = len(config.terrain_seeds) * config.evals
    samples = planned_samples(config.walk.seconds, config.walk.generator.period)
    sums: dict[int, dict[int, list[float]]] = {}
    for row in _episodes(episodes):
        distance = math.nan if row["termination"] == Termination.ERROR.value else row["distance"]
        sums.setdefault(row["generation"], {}).setdefault(row["candidate"], []).append(distance)
    out, best_so_far, evaluations = [], -math.inf, 0
    for generation in sorted(sums):
        candidates = sums[generation]
        walked = [
            distance_per_planned_step(sum(d), samples, per_candidate)
            for d in candidates.values()
            if len(d) == per_candidate and all(math.isfinite(x) for x in d)
        ]
        best = max(walked, default=-math.inf)
        best_so_far = max(best_so_far, best)
        evaluations += len(candidates)
        out.append({"generation": generation, "evaluations": evaluations, "best_D": best, "best_so_far": best_so_far})
    return out


def rerun_config(params: Path, generations: int, workers: int) -> TrainConfig:
    """The config `params` (a shipped .npz) was trained with, for its first `generations` generations on
    `workers` processes, re-scoring nothing at the end (the rerun ships episodes, not a policy)."""
    stored = trained_config(params, load_parameters(params)["config"])
    if not 1 <= generations <= stored.generations:
        raise ValueError(f"generations: {params} was trained for {stored.generations}, got {generations}")
    selection = dataclasses.replace(stored.selection, candidates=0)
    return dataclasses.replace(stored, generations=generations, workers=workers, selection=selection)


class RerunRefused(ValueError):
    """A rerun that does not reproduce the shipped training (its episodes are not that training's)."""


def check_rerun(rerun_log: Path, shipped_log: Path) -> None:
    """Raises RerunRefused unless every row of `rerun_log` equals the same generation's row of `shipped_log` in
    LOG_COLUMNS (as numbers)."""
    got, want = _log(rerun_log, "the rerun's log.csv"), _log(shipped_log, "the shipped log.csv")
    if len(got) > len(want):
        raise RerunRefused(f"{rerun_log}: {len(got)} generations, but {shipped_log} holds {len(want)}")
    for mine, theirs in zip(got, want):
        for column in LOG_COLUMNS:
            if mine[column] != theirs[column]:
                raise RerunRefused(
                    f"{rerun_log}: generation {mine['generation']}'s {column} is {mine[column]}, the shipped run's "
                    f"{theirs[column]} ({shipped_log}): the rerun does not reproduce the training, so its episodes "
                    "are not that training's"
                )


def rerun_generations(params: Path, generations: int, out: Path, workers: int = 2) -> Path:
    """Trains `params`' config for its first `generations` in `out` (resuming a rerun interrupted there), checks
    its log against the shipped `<name>.log.csv` beside `params` (`check_rerun`) and writes its episodes beside
    `params` as `<name>.episodes.csv`; returns that path. Nothing is shipped when the check fails."""
    name = params.name[: -len(".npz")]
    shipped_log = params.with_name(f"{name}.log.csv")
    if not shipped_log.is_file():
        raise ValueError(f"{params}: no {shipped_log.name} beside it to check a rerun against")
    config = rerun_config(params, generations, workers)
    log = out / "log.csv"
    done = len(_log(log, "the rerun's log.csv")) if log.is_file() else 0
    if done:
        check_rerun(log, shipped_log)
    # The first generation is checked before the others are run: a training the rerun cannot reproduce (another
    # code's arithmetic) usually parts from it there already.
    for upto in sorted({1, generations} - set(range(done + 1))):
        train_run(
            dataclasses.replace(config, generations=upto), out, resume=(out / "config.yaml").is_file(), compare=False
        )
        check_rerun(log, shipped_log)
    target = params.with_name(name + EPISODES_SUFFIX)
    atomic_write_bytes(target, (out / "episodes.csv").read_bytes())
    return target


def shipped_generations(episodes: Path) -> int:
    """How many generations a shipped `<name>.episodes.csv` holds (0 where there is none)."""
    if not episodes.is_file():
        return 0
    return len({row["generation"] for row in _episodes(episodes)})


def rerun_shaped_runs(
    ship: Path,
    names: list[str],
    generations: int,
    out: Path,
    workers: int = 2,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """For each shipped run `names` in `ship` whose reward is shaped and whose `<name>.episodes.csv` holds fewer
    than `generations`: `rerun_generations` in `out`/<name>; returns the episode files written. A run whose rerun
    does not reproduce its log ships nothing and the others go on; the refusals are raised together at the end
    (RerunRefused)."""
    say = progress if progress is not None else (lambda line: None)
    written, refused = [], []
    for k, name in enumerate(names, 1):
        params = ship / f"{name}.npz"
        if not params.is_file():
            raise ValueError(f"{params}: no such shipped policy (train it first: python -m hexdrake.experiment)")
        if not trained_config(params, load_parameters(params)["config"]).reward.shaped:
            say(f"[episodes {k}/{len(names)}] {name}: its reward is D, its log is its training D")
            continue
        if shipped_generations(params.with_name(name + EPISODES_SUFFIX)) >= generations:
            say(f"[episodes {k}/{len(names)}] {name}: its episodes of {generations} generations are shipped")
            continue
        say(f"[episodes {k}/{len(names)}] {name}: rerunning its first {generations} generations")
        try:
            written.append(rerun_generations(params, generations, out / name, workers))
        except RerunRefused as exc:
            refused.append(str(exc))
            say(f"  {name}: refused: {exc}")
            continue
        say(f"  {name}: the rerun reproduces its log; episodes -> {written[-1]}")
    if refused:
        raise RerunRefused(f"{len(refused)} of {len(names)} reruns refused, the others shipped:\n" + "\n".join(refused))
    return written
