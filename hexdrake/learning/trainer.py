"""The CMA-ES loop: ask -> evaluate -> tell, the run's log, its checkpoint and `best.npz` (Algorithm 5).

Each generation asks nevergrad's CMA-ES for J candidates z, evaluates theta = theta_0 + scale * z
on every training terrain seed E times (the same observation noise for every candidate of a
generation: common random numbers) and tells it the loss -reward (hexdrake.scoring.reward: D by default).
A resume replays the checkpoint's candidates and losses into a fresh optimizer (asks are
deterministic for a seed) and checks that each re-asked candidate equals the recorded one.
"""

from __future__ import annotations

import csv
import io
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path

import nevergrad as ng
import numpy as np
from tqdm import tqdm

from hexdrake.common.blas import blas_kernel_pinned, one_blas_thread
from hexdrake.common.config import ConfigError, dump_yaml
from hexdrake.common.files import atomic_write_text, save_parameters
from hexdrake.common.seeds import selection_noise_seed, training_noise_seed
from hexdrake.contract.signals import EPISODE_SUMS
from hexdrake.control.networks import initial_policy_parameters, network_sizes, parameter_count, policy_parameter_count
from hexdrake.control.policies import policy_spec
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.rundir import Checkpoint, RunDirectory, result_yaml
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.simulation.episode import Termination
from hexdrake.simulation.runners import Runner, Task

log = logging.getLogger("hexdrake.learning.trainer")

#: Termination codes of the checkpoint's per-episode record (index = code).
TERMINATIONS: tuple[Termination, ...] = (Termination.TIME_LIMIT, Termination.TILT, Termination.ERROR)


class TrainingError(RuntimeError):
    """Training cannot go on (every episode of a generation failed)."""


#: The record of a finished selection (Trainer.select); its presence marks the run's selection as done.
SELECTION_FILE = "selection.csv"
#: The best training candidate of a run whose selection shipped another (Trainer.select).
TRAINING_BEST = "training_best.npz"

#: Reward given to a candidate whose simulation failed (D is metres per step, ~1e-3 when walking).
WORST_REWARD = -1.0


def load_checked_checkpoint(config: TrainConfig, run_dir: RunDirectory) -> Checkpoint:
    """The run directory's checkpoint, checked against `config` (shapes, settings, generations)."""
    path = run_dir.checkpoint_path
    checkpoint = run_dir.load_checkpoint(config.population, policy_parameter_count(config.policy, config.walk.network))
    if checkpoint.result_yaml != result_yaml(config):
        raise ConfigError(
            f"{path}: the checkpoint was made with other settings than {run_dir.config_path}; use a new --out directory"
        )
    episodes = len(config.terrain_seeds) * config.evals
    if checkpoint.episodes.shape[2] != episodes:
        raise ConfigError(
            f"{path}: the checkpoint records {checkpoint.episodes.shape[2]} episodes per candidate; the "
            f"run has {episodes}"
        )
    if len(checkpoint.z) > config.generations:
        raise ConfigError(
            f"{path}: the checkpoint holds {len(checkpoint.z)} generations; the run asks for {config.generations}"
        )
    return checkpoint


class Trainer:
    """Owns ask -> evaluate -> tell, the log, the checkpoint and `best.npz`."""

    def __init__(self, config: TrainConfig, out: Path, runner: Runner, progress: bool = True):

        self.config = config
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.run_dir = RunDirectory(self.out)
        self.runner = runner
        self.progress = progress
        network = config.walk.network
        self.theta0 = initial_policy_parameters(config.walk.policy, network)
        kinds = policy_spec(config.walk.policy).networks
        self.scale = (
            np.concatenate(
                [np.full(parameter_count(network_sizes(kind, network)), config.search_scale[kind]) for kind in kinds]
            )
            if kinds
            else np.zeros(0)
        )
        parametrization = ng.p.Array(init=np.zeros(len(self.theta0))).set_mutation(sigma=config.sigma)
        parametrization.random_state = np.random.RandomState(config.search_seed)
        self.optimizer = ng.optimizers.ParametrizedCMA(popsize=config.population)(
            parametrization=parametrization, budget=None, num_workers=config.population
        )
        self.config_yaml = dump_yaml(config)
        self.planned_samples = planned_samples(config.walk.seconds, config.walk.generator.period)
        self.result_yaml = result_yaml(config)
        self.history_z: list[np.ndarray] = []  # (J, n) per generation
        self.history_loss: list[np.ndarray] = []  # (J,)
        self.history_episodes: list[np.ndarray] = []  # (J, K, 2): [termination code, distance m] per episode
        self.rows: list[dict] = []
        self.best_reward = -np.inf
        self.best_theta = self.theta0.copy()

    def theta(self, z: np.ndarray) -> np.ndarray:
        return self.theta0 + self.scale * z

    # --------------------------------------------------------- checkpoints
    def resume(self, checkpoint: Checkpoint | None = None) -> int:
        """Replays the checkpoint (default: the run directory's) into the optimizer; returns the generations done."""
        with one_blas_thread():
            return self._replay(checkpoint)

    def _replay(self, checkpoint: Checkpoint | None) -> int:
        path = self.run_dir.checkpoint_path
        if checkpoint is None:
            checkpoint = load_checked_checkpoint(self.config, self.run_dir)
        zs, losses = checkpoint.z, checkpoint.loss
        episodes = checkpoint.episodes
        self.best_reward, self.best_theta = checkpoint.best_reward, checkpoint.best_theta.copy()
        for g in range(len(zs)):
            candidates = [self.optimizer.ask() for _ in range(self.config.population)]
            asked = np.array([c.value for c in candidates])
            if not np.array_equal(asked, zs[g]):
                raise ConfigError(
                    f"{path}: generation {g}'s candidates are not the ones this search seed asks (the "
                    "file was changed, or another nevergrad or BLAS kernel made it); use a new --out"
                )
            for c, loss in zip(candidates, losses[g]):
                self.optimizer.tell(c, float(loss))
            self.history_z.append(zs[g])
            self.history_loss.append(losses[g])
            self.history_episodes.append(episodes[g])
            self.rows.append(self._row(g, -losses[g], episodes[g]))
        if len(zs):
            # A finished selection is redone after the replay: best.npz goes back to the best of training first.
            (self.out / SELECTION_FILE).unlink(missing_ok=True)
            # The checkpoint is the truth: a run killed between writing it and the files derived from it
            # (best.npz, log.csv, episodes.csv) gets those rewritten from it here.
            self._save_derived()
        return len(zs)

    def _save(self) -> None:
        self.run_dir.save_checkpoint(
            Checkpoint(
                np.array(self.history_z),
                np.array(self.history_loss),
                self.result_yaml,
                self.best_reward,
                self.best_theta,
                np.array(self.history_episodes),
            )
        )
        self._save_derived()

    def _save_derived(self) -> None:
        save_parameters(self.out / "best.npz", self.best_theta, self.config.policy, self.config_yaml, self.best_reward)
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(self.rows[0]))
        writer.writeheader()
        writer.writerows(self.rows)
        atomic_write_text(self.out / "log.csv", buffer.getvalue())
        atomic_write_text(self.out / "episodes.csv", self._episodes_csv())

    def _episodes_csv(self) -> str:
        """One row per episode: where it ran, how it ended, how far it went."""
        cfg = self.config
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        writer.writerow(["generation", "candidate", "terrain_seed", "eval", "termination", "distance"])
        for g, episodes in enumerate(self.history_episodes):
            for k in range(episodes.shape[0]):
                for j, (code, distance) in enumerate(episodes[k]):
                    seed, e = cfg.terrain_seeds[j // cfg.evals], j % cfg.evals
                    writer.writerow([g + 1, k, seed, e, TERMINATIONS[int(code)].value, f"{distance:.9g}"])
        return buffer.getvalue()

    def _row(self, generation: int, rewards: np.ndarray, episodes: np.ndarray) -> dict:
        def g9(value: float) -> float:
            return float(f"{value:.9g}")

        best_so_far = max([r["best_so_far"] for r in self.rows] + [g9(rewards.max())])
        codes = episodes[..., 0].astype(int)
        return {
            "generation": generation + 1,
            "evaluations": (generation + 1) * len(rewards),
            "best_reward": g9(rewards.max()),
            "mean_reward": g9(rewards.mean()),
            "std_reward": g9(rewards.std()),
            "best_so_far": best_so_far,
            "fell": int((codes == TERMINATIONS.index(Termination.TILT)).sum()),
            "errors": int((codes == TERMINATIONS.index(Termination.ERROR)).sum()),
        }

    # ------------------------------------------------------------ evaluate
    def evaluate(self, thetas: list[np.ndarray], generation: int) -> tuple[np.ndarray, np.ndarray]:
        """Rewards (J,) of the candidates and their episodes (J, K, 2): [termination code, distance m]."""
        cfg = self.config
        # Common random numbers: every candidate of a generation sees the same noise.
        episodes = [
            (terrain_seed, training_noise_seed(cfg.search_seed, generation, e))
            for terrain_seed in cfg.terrain_seeds
            for e in range(cfg.evals)
        ]
        rewards, outcomes = self._score(thetas, episodes, f"generation {generation + 1}")
        return rewards, outcomes

    def _score(
        self, thetas: list[np.ndarray], episodes: list[tuple[int, int]], what: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rewards (J,) of the candidates, each over the same (terrain seed, noise seed) episodes, and the
        episodes' outcomes (J, K, 2): [termination code, distance m]."""
        cfg = self.config
        tasks = [Task(theta, terrain_seed, noise) for theta in thetas for terrain_seed, noise in episodes]
        results = self.runner.map(tasks)
        if not any(r.ok for r in results):
            raise TrainingError(f"{what}: every episode failed ({results[0].error}); the setup cannot be simulated")
        rewards = np.empty(len(thetas))
        outcomes = np.array([[TERMINATIONS.index(r.termination), r.sums[EPISODE_SUMS.index("d")]] for r in results])
        for k in range(len(thetas)):
            mine = results[k * len(episodes) : (k + 1) * len(episodes)]
            failed = [r.error for r in mine if not r.ok]
            if failed:
                log.warning("%s candidate %d: error: %s -> worst reward %g", what, k, failed[0], WORST_REWARD)
                rewards[k] = WORST_REWARD
            else:
                D = Scores.from_sums([r.sums for r in mine], self.planned_samples).D
                power = float(sum(r.sums[EPISODE_SUMS.index("power_sum")] for r in mine))
                rewards[k] = cfg.reward.reward(D, power, np.array([r.features for r in mine]), self.planned_samples)
        return rewards, outcomes.reshape(len(thetas), -1, 2)

    # ----------------------------------------------------------- selection
    def select(self) -> None:
        """Re-scores the best candidates on the validation terrains and makes the best re-score `best.npz`
        (SelectionConfig); writes `training_best.npz` (the best of training) and `selection.csv`, last, so
        a run whose selection.csv exists has finished its selection. Does nothing with 0 candidates."""
        selection = self.config.selection
        if not selection.candidates or not self.history_z:
            return
        training_rewards = -np.concatenate(self.history_loss)
        zs = np.concatenate(self.history_z)
        population = self.config.population
        order = np.argsort(-training_rewards, kind="stable")[: selection.candidates]
        thetas = [self.theta(zs[i]) for i in order]
        episodes = [
            (terrain_seed, selection_noise_seed(terrain_seed, e))
            for terrain_seed in selection.terrain_seeds
            for e in range(selection.evals)
        ]
        rescored, _ = self._score(thetas, episodes, "selection")
        chosen = int(np.argmax(rescored))
        save_parameters(
            self.out / TRAINING_BEST, self.best_theta, self.config.policy, self.config_yaml, self.best_reward
        )
        self.best_theta, self.best_reward = thetas[chosen], float(rescored[chosen])
        save_parameters(self.out / "best.npz", self.best_theta, self.config.policy, self.config_yaml, self.best_reward)
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        writer.writerow(["rank", "generation", "candidate", "training_reward", "rescored_reward", "chosen"])
        for rank, (i, score) in enumerate(zip(order, rescored)):
            writer.writerow(
                [
                    rank + 1,
                    int(i) // population + 1,
                    int(i) % population,
                    f"{training_rewards[i]:.9g}",
                    f"{score:.9g}",
                    int(rank == chosen),
                ]
            )
        atomic_write_text(self.out / SELECTION_FILE, buffer.getvalue())

    def run(self, start_generation: int = 0, on_generation: Callable[[list[dict]], None] | None = None) -> None:
        """Generations `start_generation`..G-1, saving after each; `on_generation(rows)` sees log.csv's rows so far."""
        if not blas_kernel_pinned():
            log.warning(
                "CMA-ES runs on this machine's own OpenBLAS kernel: its candidates may differ in their last "
                "bits on another machine (python -m hexdrake.train pins one; hexdrake.common.blas)"
            )
        with one_blas_thread():
            self._generations(start_generation, on_generation)

    def _generations(self, start_generation: int, on_generation: Callable[[list[dict]], None] | None) -> None:
        cfg = self.config
        bar = tqdm(
            total=cfg.generations,
            initial=start_generation,
            disable=not self.progress,
            unit="gen",
            dynamic_ncols=True,
            file=sys.stderr,
        )
        episodes_per_gen = cfg.population * cfg.evals * len(cfg.terrain_seeds)
        for g in range(start_generation, cfg.generations):
            t0 = time.perf_counter()
            candidates = [self.optimizer.ask() for _ in range(cfg.population)]
            zs = np.array([c.value for c in candidates])
            rewards, episodes = self.evaluate([self.theta(z) for z in zs], g)
            for c, r in zip(candidates, rewards):
                self.optimizer.tell(c, float(-r))
            self.history_z.append(zs)
            self.history_loss.append(-rewards)
            self.history_episodes.append(episodes)
            if rewards.max() > self.best_reward:
                self.best_reward = float(rewards.max())
                self.best_theta = self.theta(zs[int(np.argmax(rewards))])
            self.rows.append(self._row(g, rewards, episodes))
            self._save()
            rate = episodes_per_gen / max(time.perf_counter() - t0, 1e-9) * 60
            bar.set_postfix(
                best=f"{rewards.max():.3g}",
                mean=f"{rewards.mean():.3g}",
                best_ever=f"{self.best_reward:.3g}",
                episodes_per_min=f"{rate:.0f}",
            )
            bar.update(1)
            if on_generation is not None:
                on_generation(list(self.rows))
        bar.close()
