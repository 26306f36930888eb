"""The same policies on MultibodyPlant, Bullet and MuJoCo, side by side (`python -m hexdrake.compare`).

    python -m hexdrake.compare [--policies sa sa_lh ...] [--terrains flat bumps ...] [--seeds K]
        [--engines drake bullet mujoco] [--seconds T] [--params POLICY=FILE ...] [--transfer-generations G]
        [--out DIR]

For every policy, terrain, held-out terrain seed (EVALUATION_BASE + 0..K-1,
noise seed 0) and engine it runs one episode on identical terrains and records
D, S_d, P_d, the closed loop's wall time per simulated second and the
engine-neutral contact statistics (hexdrake.scoring.contact_stats). On the
first seed of each policy, terrain and engine the closed loop is run again
recording its joint targets, and the physics block alone replays them: the
physics' own wall time per simulated second (hexdrake.simulation.physics_alone).
Learned policies use, per engine, parameters trained on that engine for G
generations (`--transfer-generations`, small CMA-ES runs on seed 0 of the
first terrain) unless `--params` gives a file; every parameter set is
evaluated on every engine: sim-to-sim transfer.

`compare_engines` writes `results.csv` (one row per episode); the summary with
intervals and per-seed ratios is hexdrake.report.engines.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hexdrake.common.files import atomic_write_text
from hexdrake.common.seeds import EVALUATION_BASE
from hexdrake.contract.names import ENGINES
from hexdrake.contract.signals import CONTACT_STATS, eval_vector
from hexdrake.control.networks import NetworkConfig
from hexdrake.control.policies import policy_spec
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.trainer import Trainer
from hexdrake.physics.config import DrakePhysicsConfig, physics_config_for
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.simulation.physics_alone import physics_alone_wall, run_recording_targets

FIELDS = (
    "policy",
    "params_from",
    "terrain",
    "seed",
    "engine",
    "time_step",
    "distance",
    "D",
    "S_d",
    "P_d",
    "real_time_factor",
    "wall_per_second",
    "physics_wall_per_second",
    "fell",
    "slip_per_stance",
    "stances",
    "mean_penetration",
    "max_penetration",
    "feet_in_contact",
)


def run_episode(
    policy: str,
    terrain: str,
    seed: int,
    engine: str,
    seconds: float,
    theta: np.ndarray | None,
    network: NetworkConfig | None = None,
    physics_alone: bool = False,
) -> dict:
    """One episode on `engine` (in `network`, the networks `theta` was trained in; default the defaults): its
    scores, real-time factor, step and contact statistics; with `physics_alone`, also the physics block's own wall
    time per simulated second replaying this walk's joint targets (NaN otherwise)."""
    config = WalkConfig(
        terrain=terrain,
        seed=seed,
        policy=policy,
        seconds=seconds,
        physics=physics_config_for(engine),
        network=network or NetworkConfig(),
    )
    walking = build_walking_diagram(config, contact_stats=True)
    episode = Episode(walking)
    if theta is not None and theta.size:
        episode.set_parameters(theta)
    r = episode.run()
    stats = eval_vector(walking.diagram.GetOutputPort("contact_stats"), episode.context)
    C = CONTACT_STATS
    step = (
        config.physics.time_step_for(walking.terrain)
        if isinstance(config.physics, DrakePhysicsConfig)
        else config.physics.time_step
    )
    row = {
        "time_step": step,
        "distance": r.distance,
        "D": r.D,
        "S_d": r.S_d,
        "P_d": r.P_d,
        "real_time_factor": r.real_time_factor,
        "wall_per_second": 1.0 / r.real_time_factor,
        "physics_wall_per_second": math.nan,
        "fell": r.fell,
    }
    row.update({name: float(stats[C.index(name)]) for name in C.names()})
    row["stances"] = int(row["stances"])
    if physics_alone:
        # The same walk again (a fresh diagram: the same numbers), its joint targets recorded for the replay.
        replayed = build_walking_diagram(config)
        again = Episode(replayed)
        if theta is not None and theta.size:
            again.set_parameters(theta)
        again.reset(0)
        replayed.diagram.GetInputPort("command").FixValue(again.context, config.command_vector())
        _, targets = run_recording_targets(replayed, again.simulator, seconds)
        row["physics_wall_per_second"] = physics_alone_wall(config, replayed, targets, seconds)
    return row


def train_on(policy: str, terrain: str, engine: str, generations: int, seconds: float, out: Path) -> np.ndarray:
    walk = WalkConfig(policy=policy, terrain=terrain, seconds=seconds, physics=physics_config_for(engine))
    config = TrainConfig(terrain_seeds=[0], generations=generations, population=6, workers=2, walk=walk)
    run_dir = out / f"train_{policy}_{engine}"
    run_dir.mkdir(parents=True, exist_ok=True)
    with config.make_runner() as runner:
        trainer = Trainer(config, run_dir, runner, progress=False)
        trainer.run()
    return trainer.best_theta


def compare_engines(
    policies: list[str],
    terrains: list[str],
    seeds: int,
    seconds: float,
    given: dict[str, np.ndarray],
    transfer_generations: int,
    out: Path,
    progress: Callable[[str], None] | None = None,
    networks: dict[str, NetworkConfig] | None = None,
    engines: tuple[str, ...] = ENGINES,
) -> list[dict]:
    """Every policy x parameter set x terrain x held-out seed on every engine of `engines`; writes results.csv into
    `out` and returns its rows. A learned policy without `given` parameters is trained on each engine for
    `transfer_generations` (0: its initial parameters). `networks` holds, per policy of `given`, the networks its
    parameters were trained in (a parameter file's stored settings)."""
    networks = networks or {}
    say = progress if progress is not None else (lambda line: None)
    out.mkdir(parents=True, exist_ok=True)
    parameter_sets: dict[str, list[tuple[str, np.ndarray | None]]] = {}
    for policy in policies:
        if not policy_spec(policy).networks:
            parameter_sets[policy] = [("-", None)]
        elif policy in given:
            parameter_sets[policy] = [("file", given[policy])]
        elif transfer_generations > 0:
            parameter_sets[policy] = [
                (f"trained_on_{e}", train_on(policy, terrains[0], e, transfer_generations, seconds, out))
                for e in engines
            ]
        else:
            parameter_sets[policy] = [("initial", None)]
    rows = []
    for policy in policies:
        for source, theta in parameter_sets[policy]:
            for terrain in terrains:
                for k in range(seeds):
                    seed = EVALUATION_BASE + k
                    for engine in engines:
                        row = {
                            "policy": policy,
                            "params_from": source,
                            "terrain": terrain,
                            "seed": seed,
                            "engine": engine,
                        }
                        row.update(
                            run_episode(
                                policy,
                                terrain,
                                seed,
                                engine,
                                seconds,
                                theta,
                                networks.get(policy) if source == "file" else None,
                                physics_alone=k == 0,
                            )
                        )
                        rows.append(row)
                        say(
                            f"{policy:6s} {source:17s} {terrain:9s} seed {seed} {engine:6s}: "
                            f"{row['distance']:.3f} m, {row['wall_per_second']:.2f} s per simulated s"
                        )
    table = io.StringIO()
    writer = csv.DictWriter(table, fieldnames=FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "results.csv", table.getvalue())
    return rows
