"""`python -m hexdrake.train`: CMA-ES on the policy networks (thesis Sections 2.5, Algorithms 5-6).

    python -m hexdrake.train [--policy NAME] [--terrain NAME] [--seed S] [--generations G]
        [--population J] [--evals E] [--seconds T] [--workers K] [--ray [ADDRESS]]
        [--physics drake|bullet] [--out DIR] [--resume] [--config FILE.yaml]

Each generation asks nevergrad's CMA-ES for J candidates, evaluates each on
every training terrain seed E times (different observation noise, the same
noise for every candidate of a generation), and tells it the loss -D: the
sparse reward of Section 2.5 is the distance score D (Eq. 2.26) over all of a
candidate's episodes. CMA-ES searches z with theta = theta_0 + scale * z, so
one step size fits networks whose outputs are in metres and in gait logits.

The run directory holds `config.yaml` (the resolved TrainConfig), `log.csv`
(one row per generation), `best.npz` (parameters, policy, config; no pickle)
and `checkpoint.npz`, all written atomically after every generation. The
checkpoint stores every asked candidate and its loss; `--resume` rebuilds the
optimizer by replaying them (asks are deterministic for a seed) and carries on,
reaching the same result as an uninterrupted run.

With no arguments this is the project's main job: it trains `lsa` on
`big_bumps`, then compares the trained policy with `sa` on held-out terrain
seeds and writes a Meshcat HTML replay of the best held-out episode.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import logging
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexdrake.config import CliParser, ConfigError, dump_yaml, load_dataclass, load_yaml
from hexdrake.diagram import WalkConfig
from hexdrake.evaluator import Scores
from hexdrake.plant import PhysicsConfig
from hexdrake.policies import POLICY_NAMES, policy_spec, save_parameters
from hexdrake.terrain import PRESET_NAMES

log = logging.getLogger("hexdrake.train")

#: Reward given to a candidate whose simulation failed (D is metres per step, ~1e-3 when walking).
WORST_REWARD = -1.0
#: Search scale per network: a unit step in z moves theta by this much.
SEARCH_SCALE = {"gp": 2.0, "th": 0.03, "lh": 0.03, "lua": 0.05}


@dataclass
class TrainConfig:
    """A training run.

    policy, terrain: names (hexdrake.policies, hexdrake.terrain).
    seed: optimizer and observation-noise seed.
    terrain_seeds: terrains every candidate is evaluated on.
    heldout_seeds: terrains for the final comparison (never trained on).
    generations (G), population (J), evals (E), seconds (T): Algorithm 5's loops.
    sigma: CMA-ES initial step size in the scaled search space.
    workers: parallel episode workers; ray: "" for none, "local", or an address.
    walk: the walking setup (robot, generator, network, physics, ...).
    """

    policy: str = "lsa"
    terrain: str = "big_bumps"
    seed: int = 0
    terrain_seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    heldout_seeds: list[int] = field(default_factory=lambda: [101, 102, 103, 104])
    generations: int = 10
    population: int = 10
    evals: int = 1
    seconds: float = 6.0
    sigma: float = 0.5
    workers: int = 2
    ray: str = ""
    walk: WalkConfig = field(default_factory=WalkConfig)

    def __post_init__(self) -> None:
        policy_spec(self.policy)
        if self.terrain not in PRESET_NAMES:
            raise ValueError(f"terrain: unknown preset {self.terrain!r}; accepted values are {list(PRESET_NAMES)}")
        for name in ("generations", "population", "evals", "workers"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if self.population < 2:
            raise ValueError(f"population: must be >= 2 for CMA-ES, got {self.population}")
        if not self.seconds > 0:
            raise ValueError(f"seconds: must be > 0, got {self.seconds}")
        if not self.sigma > 0:
            raise ValueError(f"sigma: must be > 0, got {self.sigma}")
        if not self.terrain_seeds:
            raise ValueError("terrain_seeds: need at least one seed")
        if self.policy == "sa":
            raise ValueError("policy: 'sa' has no parameters to train; choose one of "
                             f"{[p for p in POLICY_NAMES if p != 'sa']}")
        self.walk = dataclasses.replace(self.walk, policy=self.policy, terrain=self.terrain, seconds=self.seconds)


# ----------------------------------------------------------------- the loop
class Trainer:
    """Owns ask -> evaluate -> tell, the log, the checkpoint and `best.npz`."""

    def __init__(self, config: TrainConfig, out: Path, evaluator, progress: bool = True):
        import nevergrad as ng

        from hexdrake.diagram import build_walking_diagram

        self.config = config
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.evaluator = evaluator
        self.progress = progress
        walking = build_walking_diagram(dataclasses.replace(config.walk, seed=config.terrain_seeds[0]))
        self.theta0 = walking.initial_parameters()
        self.scale = np.concatenate([np.full(net.num_parameters, SEARCH_SCALE[name])
                                     for name, net in walking.networks.items()])
        parametrization = ng.p.Array(init=np.zeros(len(self.theta0))).set_mutation(sigma=config.sigma)
        parametrization.random_state = np.random.RandomState(config.seed)
        self.optimizer = ng.optimizers.ParametrizedCMA(popsize=config.population)(
            parametrization=parametrization, budget=None, num_workers=config.population)
        self.config_yaml = dump_yaml(config)
        self.history_z: list[np.ndarray] = []  # (J, n) per generation
        self.history_loss: list[np.ndarray] = []  # (J,)
        self.rows: list[dict] = []
        self.best_reward = -np.inf
        self.best_theta = self.theta0.copy()

    def theta(self, z: np.ndarray) -> np.ndarray:
        return self.theta0 + self.scale * z


    # --------------------------------------------------------- checkpoints
    def resume(self) -> int:
        """Replays the checkpoint into the optimizer; returns the generations already done."""
        path = self.out / "checkpoint.npz"
        with np.load(path, allow_pickle=False) as data:
            if str(data["config"]) != self.config_yaml:
                raise ConfigError(f"{path}: the checkpoint was made with another configuration; "
                                  "use a new --out directory or the same settings")
            zs, losses = data["z"], data["loss"]
            self.best_reward, self.best_theta = float(data["best_reward"]), data["best_theta"].copy()
        for g in range(len(zs)):
            candidates = [self.optimizer.ask() for _ in range(self.config.population)]
            asked = np.array([c.value for c in candidates])
            if not np.array_equal(asked, zs[g]):
                raise RuntimeError(f"{path}: replaying generation {g} asked other candidates than recorded "
                                   "(nevergrad version changed?)")
            for c, loss in zip(candidates, losses[g]):
                self.optimizer.tell(c, float(loss))
            self.history_z.append(zs[g])
            self.history_loss.append(losses[g])
            self.rows.append(self._row(g, -losses[g]))
        return len(zs)

    def _save(self) -> None:
        tmp = self.out / ".checkpoint.npz.part"
        with open(tmp, "wb") as f:
            np.savez(f, z=np.array(self.history_z), loss=np.array(self.history_loss), config=np.array(self.config_yaml),
                     best_reward=np.array(self.best_reward), best_theta=self.best_theta)
        os.replace(tmp, self.out / "checkpoint.npz")
        save_parameters(self.out / "best.npz", self.best_theta, self.config.policy, self.config_yaml,
                        self.best_reward)
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(self.rows[0]))
        writer.writeheader()
        writer.writerows(self.rows)
        tmp = self.out / ".log.csv.part"
        tmp.write_text(buffer.getvalue())
        os.replace(tmp, self.out / "log.csv")

    def _row(self, generation: int, rewards: np.ndarray) -> dict:
        def g9(value: float) -> float:
            return float(f"{value:.9g}")

        best_so_far = max([r["best_so_far"] for r in self.rows] + [g9(rewards.max())])
        return {"generation": generation + 1, "evaluations": (generation + 1) * len(rewards),
                "best_reward": g9(rewards.max()), "mean_reward": g9(rewards.mean()),
                "std_reward": g9(rewards.std()), "best_so_far": best_so_far}

    # ------------------------------------------------------------ evaluate
    def evaluate(self, thetas: list[np.ndarray], generation: int) -> np.ndarray:
        from hexdrake.parallel import Task

        cfg = self.config
        tasks, owner = [], []
        for k, theta in enumerate(thetas):
            for terrain_seed in cfg.terrain_seeds:
                for e in range(cfg.evals):
                    # Common random numbers: every candidate of a generation sees the same noise.
                    noise_seed = (cfg.seed * 1_000_003 + generation * 1009 + e) % (2**31)
                    tasks.append(Task(theta, terrain_seed, noise_seed))
                    owner.append(k)
        results = self.evaluator.map(tasks)
        rewards = np.empty(len(thetas))
        for k in range(len(thetas)):
            mine = [r for r, o in zip(results, owner) if o == k]
            failed = [r.status for r in mine if r.status != "ok"]
            if failed:
                log.warning("generation %d candidate %d: %s -> worst reward %g", generation + 1, k, failed[0],
                            WORST_REWARD)
                rewards[k] = WORST_REWARD
            else:
                rewards[k] = Scores.from_sums([r.sums for r in mine]).D
        return rewards

    def run(self, start_generation: int = 0) -> None:
        from tqdm import tqdm

        cfg = self.config
        bar = tqdm(total=cfg.generations, initial=start_generation, disable=not self.progress, unit="gen",
                   dynamic_ncols=True, file=sys.stderr)
        episodes_per_gen = cfg.population * cfg.evals * len(cfg.terrain_seeds)
        for g in range(start_generation, cfg.generations):
            t0 = time.perf_counter()
            candidates = [self.optimizer.ask() for _ in range(cfg.population)]
            zs = np.array([c.value for c in candidates])
            rewards = self.evaluate([self.theta(z) for z in zs], g)
            for c, r in zip(candidates, rewards):
                self.optimizer.tell(c, float(-r))
            self.history_z.append(zs)
            self.history_loss.append(-rewards)
            if rewards.max() > self.best_reward:
                self.best_reward = float(rewards.max())
                self.best_theta = self.theta(zs[int(np.argmax(rewards))])
            self.rows.append(self._row(g, rewards))
            self._save()
            rate = episodes_per_gen / max(time.perf_counter() - t0, 1e-9) * 60
            bar.set_postfix(best=f"{rewards.max():.3g}", mean=f"{rewards.mean():.3g}",
                            best_ever=f"{self.best_reward:.3g}", episodes_per_min=f"{rate:.0f}")
            bar.update(1)
        bar.close()


def compare_on_heldout(config: TrainConfig, candidates: dict[str, np.ndarray], evaluator_factory) -> dict:
    """Scores of each labelled parameter set of `config.policy`, and of `sa`, on the held-out seeds."""
    from hexdrake.parallel import Task

    out = {}
    runs = [(label, config.policy, theta) for label, theta in candidates.items()] + [("sa", "sa", np.zeros(0))]
    for label, policy, parameters in runs:
        walk = dataclasses.replace(config.walk, policy=policy)
        evaluator = evaluator_factory(dump_yaml(walk))
        try:
            results = evaluator.map([Task(parameters, s, 10_000 + s) for s in config.heldout_seeds])
        finally:
            evaluator.close()
        per_seed = [Scores.from_sums(r.sums) if r.status == "ok" else None for r in results]
        ok = [r.sums for r in results if r.status == "ok"]
        total = Scores.from_sums(ok) if ok else None
        out[label] = {"per_seed_distance": [s.distance if s else None for s in per_seed],
                      "scores": dataclasses.asdict(total) if total else None, "theta": parameters}
    return out


# ---------------------------------------------------------------------- CLI
def make_parser() -> argparse.ArgumentParser:
    p = CliParser(prog="python -m hexdrake.train", description=__doc__.splitlines()[0])
    p.add_argument("--policy", help=f"one of {', '.join(n for n in POLICY_NAMES if n != 'sa')} (default lsa)")
    p.add_argument("--terrain", help=f"one of {', '.join(PRESET_NAMES)} (default big_bumps)")
    p.add_argument("--seed", type=int)
    p.add_argument("--terrain-seeds", type=int, nargs="+", help="training terrain seeds (default 0)")
    p.add_argument("--generations", type=int)
    p.add_argument("--population", type=int)
    p.add_argument("--evals", type=int)
    p.add_argument("--seconds", type=float)
    p.add_argument("--workers", type=int)
    p.add_argument("--physics", help="physics engine: drake or bullet (default drake)")
    p.add_argument("--ray", nargs="?", const="local", default=None, help="use Ray: local, or join ADDRESS")
    p.add_argument("--out", type=Path, help="run directory (default runs/<policy>_<terrain>_s<seed>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--config", type=Path, help="TrainConfig YAML")
    p.add_argument("--no-compare", action="store_true", help="skip the held-out comparison and replay")
    return p


def resolve_config(args: argparse.Namespace) -> TrainConfig:
    config = load_yaml(TrainConfig, args.config) if args.config else TrainConfig()
    changes = {}
    for name in ("policy", "terrain", "seed", "generations", "population", "evals", "seconds", "workers", "ray"):
        value = getattr(args, name)
        if value is not None:
            changes[name] = value
    if args.terrain_seeds is not None:
        changes["terrain_seeds"] = args.terrain_seeds
    data = dataclasses.asdict(config) | changes
    walk = config.walk
    if args.physics is not None:
        physics = load_dataclass(PhysicsConfig, dataclasses.asdict(walk.physics) | {"engine": args.physics},
                                 "physics")
        walk = dataclasses.replace(walk, physics=physics)
    data["walk"] = walk
    return load_dataclass(TrainConfig, data)


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = make_parser().parse_args(argv)
    try:
        config = resolve_config(args)
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / f"{config.policy}_{config.terrain}_s{config.seed}"
    checkpoint = out / "checkpoint.npz"
    if checkpoint.exists() and not args.resume:
        print(f"error: {out} already holds a run; pass --resume to continue it or choose another --out",
              file=sys.stderr)
        return 2
    if args.resume and not checkpoint.exists():
        print(f"error: --resume: no checkpoint in {out}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)

    from hexdrake.parallel import make_evaluator

    ray_address = False if not config.ray else (True if config.ray == "local" else config.ray)
    evaluator = make_evaluator(dump_yaml(config.walk), config.seconds, config.workers, ray_address)
    try:
        trainer = Trainer(config, out, evaluator)
        start = 0
        if args.resume:
            try:
                start = trainer.resume()
            except (ConfigError, RuntimeError) as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
        else:
            tmp = out / ".config.yaml.part"
            tmp.write_text(trainer.config_yaml)
            os.replace(tmp, out / "config.yaml")
        t0 = time.perf_counter()
        trainer.run(start)
        print(f"trained {config.policy} on {config.terrain}: best reward D = {trainer.best_reward:.6g} "
              f"after {config.generations} generations ({time.perf_counter() - t0:.0f} s) -> {out / 'best.npz'}")
    finally:
        evaluator.close()
    if args.no_compare:
        return 0
    candidates = {"best.npz": trainer.best_theta}
    comparison = compare_on_heldout(
        config, candidates, lambda walk_yaml: make_evaluator(walk_yaml, config.seconds, config.workers, ray_address))
    print_comparison(config, comparison)
    if config.walk.physics.engine != "drake":
        print("no Meshcat replay: it needs physics.engine drake (replay with python -m hexdrake.walk --params)")
        return 0
    # The best episode: the (best) trained parameter set with the longest held-out walk, on its best seed.
    label = max(candidates, key=lambda k: np.nanmean([d if d is not None else np.nan
                                                      for d in comparison[k]["per_seed_distance"]]))
    distances = [d if d is not None else -np.inf for d in comparison[label]["per_seed_distance"]]
    seed = config.heldout_seeds[int(np.argmax(distances))]
    replay = write_replay_of(config, candidates[label], seed, out / "best_episode.html")
    print(f"Meshcat replay of the best held-out episode ({config.policy}, {label}, seed {seed}): {replay}")
    return 0


def print_comparison(config: TrainConfig, comparison: dict) -> None:
    print(f"held-out {config.terrain} seeds {config.heldout_seeds}, {config.seconds:g} s episodes:")
    print(f"  {'policy':22s} {'distance m':>10s} {'D':>10s} {'S_d':>10s} {'P_d':>8s}  per-seed distance m")
    for label, row in comparison.items():
        policy = label if label == "sa" else f"{config.policy} ({label})"
        s = row["scores"]
        seeds = " ".join(f"{d:.3f}" if d is not None else "fail" for d in row["per_seed_distance"])
        if s is None:
            print(f"  {policy:22s} all episodes failed")
            continue
        print(f"  {policy:22s} {s['distance']:10.3f} {s['D']:10.3g} {s['S_d']:10.4g} {s['P_d']:8.3f}  {seeds}")


def write_replay_of(config: TrainConfig, theta: np.ndarray, seed: int, path: Path) -> Path:
    """Records one episode of the trained policy on terrain `seed` as a self-contained Meshcat HTML file."""
    from hexdrake.diagram import build_walking_diagram
    from hexdrake.episode import Episode
    from hexdrake.walk import start_meshcat, write_replay

    meshcat = start_meshcat()
    walking = build_walking_diagram(dataclasses.replace(config.walk, seed=seed), meshcat=meshcat)
    episode = Episode(walking)
    episode.set_parameters(theta)
    walking.visualizer.StartRecording()
    episode.run(noise_seed=10_000 + seed)
    walking.visualizer.StopRecording()
    walking.visualizer.PublishRecording()
    return write_replay(meshcat, path)


if __name__ == "__main__":
    sys.exit(main())
