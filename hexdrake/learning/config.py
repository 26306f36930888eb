"""A training run's settings: the search (CMA-ES, seeds, loops, workers, backend) and the walk it scores.

`TrainConfig` is what `config.yaml` in every run directory holds; `train_run`
(hexdrake.learning.run) and the campaign (hexdrake.experiment.campaign) take one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from hexdrake.common.config import ConfigError, load_dataclass, parse_yaml
from hexdrake.common.limits import (
    MAX_EVALS,
    MAX_GENERATIONS,
    MAX_POPULATION,
    MAX_WORKERS,
    check_int,
    check_number,
    check_seed,
    check_seeds,
)
from hexdrake.common.seeds import SELECTION, TRAIN_HELDOUT
from hexdrake.control.networks import NetworkConfig
from hexdrake.control.policies import POLICY_NAMES, policy_spec
from hexdrake.scoring.reward import RewardConfig
from hexdrake.simulation.diagram import WalkConfig
from hexdrake.simulation.ray_runner import parse_ray_address
from hexdrake.simulation.runners import BACKENDS, Backend, Runner, make_runner

#: Search scale per network (TrainConfig.search_scale): a unit step in z moves theta by this much. The GP's
#: 0.2 is a fifth of its largest initial weight (O(1) logits, NetworkConfig.gp_initial_scale).
DEFAULT_SEARCH_SCALE: dict[str, float] = {"gp": 0.2, "th": 0.03, "lh": 0.03, "lua": 0.05}


@dataclass
class SelectionConfig:
    """Which candidate a run ships: the best of training, or the best of the top few re-scored on fresh terrains.

    The best training reward is the maximum over every candidate's noisy score, so it overstates what the
    candidate walks elsewhere (the winner's curse). With `candidates` > 0, the run re-scores that many of its
    best candidates (by training reward, over all generations) on `terrain_seeds` x `evals` fresh episodes
    and ships the best of those re-scores.

    candidates: how many to re-score; 0 ships the best training candidate (Algorithm 5 as the thesis has it).
    terrain_seeds: validation terrains, none of them a training or held-out terrain.
    evals: observation-noise repetitions per validation terrain.
    """

    candidates: int = 0
    terrain_seeds: list[int] = field(default_factory=lambda: list(SELECTION))
    evals: int = 1

    def __post_init__(self) -> None:
        check_int("selection.candidates", self.candidates, 0, MAX_POPULATION)
        check_seeds("selection.terrain_seeds", self.terrain_seeds)
        check_int("selection.evals", self.evals, 1, MAX_EVALS)


def _default_training_walk() -> WalkConfig:
    return WalkConfig(policy="lsa", terrain="big_bumps", seconds=6.0)


@dataclass
class TrainConfig:
    """A training run: the search settings and the walking setup every candidate is scored in.

    search_seed: CMA-ES and observation-noise seed.
    terrain_seeds: terrains every candidate is evaluated on (the walk's `seed` is replaced by each).
    heldout_seeds: terrains for the final comparison (never trained on).
    generations (G), population (J), evals (E): Algorithm 5's loops.
    sigma: CMA-ES initial step size in the scaled search space.
    workers: parallel episode workers.
    backend: "local" (in process for 1 worker, else a process pool) or "ray".
    ray_address: the Ray cluster to join with backend "ray" (None: start a local Ray).
    search_scale: per network ("gp", "th", "lh", "lua"), how far theta moves for a unit step in z.
    reward: shaping of the training reward (hexdrake.scoring.reward); all weights 0, the default, is the thesis's D.
    selection: which candidate the run ships (SelectionConfig; the default ships the best of training).
    walk: the walking setup: policy, terrain, episode seconds, robot, generator, network, physics.
    """

    search_seed: int = 0
    terrain_seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    heldout_seeds: list[int] = field(default_factory=lambda: list(TRAIN_HELDOUT))
    generations: int = 10
    population: int = 10
    evals: int = 1
    sigma: float = 0.5
    workers: int = 2
    backend: Backend = "local"
    ray_address: str | None = None
    search_scale: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_SEARCH_SCALE))
    reward: RewardConfig = field(default_factory=RewardConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    walk: WalkConfig = field(default_factory=_default_training_walk)

    def __post_init__(self) -> None:
        check_seed("search_seed", self.search_seed)
        check_seeds("terrain_seeds", self.terrain_seeds)
        check_seeds("heldout_seeds", self.heldout_seeds)
        check_int("generations", self.generations, 1, MAX_GENERATIONS)
        if isinstance(self.population, int) and not isinstance(self.population, bool) and self.population < 2:
            raise ValueError(f"population: must be >= 2 for CMA-ES, got {self.population}")
        check_int("population", self.population, 2, MAX_POPULATION)
        check_int("evals", self.evals, 1, MAX_EVALS)
        check_int("workers", self.workers, 1, MAX_WORKERS)
        check_number("sigma", self.sigma, 0.0, 10.0, low_open=True)
        if not isinstance(self.search_scale, dict) or set(self.search_scale) != set(DEFAULT_SEARCH_SCALE):
            raise ValueError(
                f"search_scale: expected a value for each of {sorted(DEFAULT_SEARCH_SCALE)}, got {self.search_scale!r}"
            )
        for name, value in self.search_scale.items():
            check_number(f"search_scale.{name}", value, 0.0, 100.0, low_open=True)
        if self.backend not in BACKENDS:
            raise ValueError(f"backend: {self.backend!r} is not one of {list(BACKENDS)}")
        if self.ray_address is not None:
            if self.backend != "ray":
                raise ValueError("ray_address: only used with backend 'ray'")
            parse_ray_address(self.ray_address)
        if self.selection.candidates:
            shared = sorted(set(self.selection.terrain_seeds) & set(self.terrain_seeds + self.heldout_seeds))
            if shared:
                raise ValueError(
                    f"selection.terrain_seeds: {shared} are training or held-out terrains; re-scoring "
                    "needs terrains the run neither trained nor is judged on"
                )
        if policy_spec(self.walk.policy).trainer != "cma_es":
            raise ValueError(
                f"policy: {self.walk.policy!r} is trained by PPO (python -m hexdrake.rl); CMA-ES trains "
                f"{[p for p in POLICY_NAMES if p != 'sa']}"
            )
        if self.walk.policy == "sa":
            raise ValueError(
                f"policy: 'sa' has no parameters to train; choose one of {[p for p in POLICY_NAMES if p != 'sa']}"
            )

    @property
    def policy(self) -> str:
        return self.walk.policy

    @property
    def terrain(self) -> str:
        return self.walk.terrain

    def make_runner(self, walk: WalkConfig | None = None) -> Runner:
        """The episode runner these settings ask for (for `walk`, default: the training walk)."""
        return make_runner(self.walk if walk is None else walk, self.workers, self.backend, self.ray_address)


#: The start a stored training config without a `walk.start` entry was trained from: the field's one behaviour
#: when such files were written.
UNRECORDED_START = "level"


#: Entries a stored config may hold that chose how the generator's step was computed, not what it computes: the
#: step has one implementation now, giving the numbers each choice gave, bit for bit (tests/test_compiled.py).
HOW_COMPUTED: dict[str, tuple[str, ...]] = {"generator": ("kernel",)}


def as_stored(stored: dict) -> dict:
    """A stored training config's mapping as this code reads it: its walk's start made explicit
    (`UNRECORDED_START` where none is recorded) and the `HOW_COMPUTED` entries dropped."""
    walk = stored.get("walk")
    if isinstance(walk, dict):
        walk.setdefault("start", UNRECORDED_START)
        for section, keys in HOW_COMPUTED.items():
            if isinstance(walk.get(section), dict):
                for key in keys:
                    walk[section].pop(key, None)
    return stored


def trained_config(path: str | Path, stored_yaml: str) -> TrainConfig:
    """The TrainConfig a parameter file was trained with (its worker count ignored: that is the machine's; read by
    `as_stored`)."""
    try:
        data = parse_yaml(stored_yaml)
        if not isinstance(data, dict):
            raise ConfigError("expected a mapping of TrainConfig's fields")
        data["workers"] = 1
        as_stored(data)
        return load_dataclass(TrainConfig, data, f"{path}: config")
    except (ConfigError, ValueError) as exc:
        raise ValueError(f"{path}: its stored training config cannot be read: {exc}") from exc


def trained_network(path: str | Path, stored_yaml: str) -> NetworkConfig | None:
    """The network architecture and decisions a parameter file was trained with (None for a file without a stored
    config): a file's weights only mean something in the networks they were trained in."""
    return trained_config(path, stored_yaml).walk.network if stored_yaml else None


def check_trained_for(path: str | Path, stored_yaml: str, walk: WalkConfig, terrain: str | None = None) -> None:
    """The one rule for a parameter file: its stored training config is the truth. Refuses (ValueError naming the
    file and the setting) parameters trained for another robot, or -- for a policy with the movement generator --
    at another generator speed or feedback; with `terrain`, also parameters trained on another terrain (a grid
    cell's file).
    A file without a stored config (written by hand) is taken as it is."""
    if not stored_yaml:
        return
    trained = trained_config(path, stored_yaml)
    if trained.walk.robot != walk.robot:
        raise ValueError(f"{path}: trained for another robot (its HexapodParams differ from this walk's)")
    if policy_spec(walk.policy).structured and trained.walk.generator.speed != walk.generator.speed:
        raise ValueError(
            f"{path}: trained at generator speed {trained.walk.generator.speed:g}, not the requested "
            f"--speed {walk.generator.speed:g}"
        )
    if policy_spec(walk.policy).structured and trained.walk.generator.feedback != walk.generator.feedback:
        raise ValueError(
            f"{path}: trained with generator feedback {trained.walk.generator.feedback!r}, not the "
            f"requested {walk.generator.feedback!r}"
        )
    if terrain is not None and trained.walk.terrain != terrain:
        raise ValueError(f"{path}: trained on {trained.walk.terrain!r}, not {terrain!r} as its name says")
