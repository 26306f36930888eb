"""The same policies on MultibodyPlant and on Bullet, side by side (`python -m hexdrake.compare`).

    python -m hexdrake.compare [--policies sa sa_lh ...] [--terrains flat bumps ...] [--seeds K]
        [--seconds T] [--params POLICY=FILE ...] [--transfer-generations G] [--out DIR]

For every policy, terrain, seed (0..K-1) and engine it runs one episode on
identical terrains and records D, S_d, P_d, the real-time factor and the
engine-neutral contact statistics (hexdrake.scoring.contact_stats). Learned
policies use, per engine, parameters trained on that engine for G
generations (`--transfer-generations`, small CMA-ES runs on seed 0 of the
first terrain) unless `--params` gives a file; every parameter set is
evaluated on both engines: sim-to-sim transfer.

Writes into DIR: `results.csv` (one row per episode), `summary.md` (means per
policy, terrain and engine, and Bullet/Drake ratios), `comparison.png`.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hexdrake.common.files import atomic_write_bytes, atomic_write_text
from hexdrake.contract.signals import CONTACT_STATS, eval_vector
from hexdrake.control.networks import NetworkConfig
from hexdrake.control.policies import policy_spec
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.trainer import Trainer
from hexdrake.physics.config import DrakePhysicsConfig, physics_config_for
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode

ENGINES = ("drake", "bullet")
FIELDS = ("policy", "params_from", "terrain", "seed", "engine", "time_step", "distance", "D", "S_d", "P_d",
          "real_time_factor", "fell", "slip_per_stance", "stances", "mean_penetration", "max_penetration",
          "feet_in_contact")


def run_episode(policy: str, terrain: str, seed: int, engine: str, seconds: float,
                theta: np.ndarray | None, network: NetworkConfig | None = None) -> dict:
    """One episode on `engine` (in `network`, the networks `theta` was trained in; default the defaults): its
    scores, real-time factor, step and contact statistics."""
    config = WalkConfig(terrain=terrain, seed=seed, policy=policy, seconds=seconds,
                        physics=physics_config_for(engine), network=network or NetworkConfig())
    walking = build_walking_diagram(config, contact_stats=True)
    episode = Episode(walking)
    if theta is not None and theta.size:
        episode.set_parameters(theta)
    r = episode.run()
    stats = eval_vector(walking.diagram.GetOutputPort("contact_stats"), episode.context)
    C = CONTACT_STATS
    step = (config.physics.time_step_for(walking.terrain) if isinstance(config.physics, DrakePhysicsConfig)
            else config.physics.time_step)
    row = {"time_step": step, "distance": r.distance, "D": r.D, "S_d": r.S_d, "P_d": r.P_d,
           "real_time_factor": r.real_time_factor, "fell": r.fell}
    row.update({name: float(stats[C.index(name)]) for name in C.names()})
    row["stances"] = int(row["stances"])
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


def summarise(rows: list[dict]) -> str:
    lines = ["| policy | params from | terrain | engine | distance m | D | S_d | P_d | RTF | slip/stance mm | "
             "penetration mm (mean/max) | feet in contact |", "|" + "---|" * 12]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["policy"], r["params_from"], r["terrain"], r["engine"]), []).append(r)

    def mean(rs, key):
        values = [float(r[key]) for r in rs if r[key] is not None and np.isfinite(float(r[key]))]
        return float(np.mean(values)) if values else float("nan")

    ratios = []
    for (policy, source, terrain, engine), rs in groups.items():
        lines.append(f"| {policy} | {source} | {terrain} | {engine} | {mean(rs, 'distance'):.3f} | "
                     f"{mean(rs, 'D'):.3g} | {mean(rs, 'S_d'):.4g} | {mean(rs, 'P_d'):.3g} | "
                     f"{mean(rs, 'real_time_factor'):.2f} | {mean(rs, 'slip_per_stance') * 1e3:.2f} | "
                     f"{mean(rs, 'mean_penetration') * 1e3:.2f} / {mean(rs, 'max_penetration') * 1e3:.2f} | "
                     f"{mean(rs, 'feet_in_contact'):.2f} |")
        if engine == "bullet" and (policy, source, terrain, "drake") in groups:
            drake = groups[(policy, source, terrain, "drake")]
            ratios.append(f"| {policy} | {source} | {terrain} | "
                          + " | ".join(f"{mean(rs, k) / mean(drake, k):.3f}" for k in
                                       ("distance", "S_d", "P_d", "real_time_factor")) + " |")
    lines += ["", "Bullet / Drake ratios:", "", "| policy | params from | terrain | distance | S_d | P_d | RTF |",
              "|" + "---|" * 7] + ratios
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    keys = sorted({(r["policy"], r["params_from"], r["terrain"]) for r in rows})
    fig = Figure(figsize=(15, 4.5))
    axes = fig.subplots(1, 3)
    for ax, metric, label in zip(axes, ("distance", "P_d", "real_time_factor"),
                                 ("distance (m)", "P_d (N m s / m)", "real-time factor")):
        x = np.arange(len(keys))
        for k, engine in enumerate(ENGINES):
            values = [np.nanmean([float(r[metric]) for r in rows if (r["policy"], r["params_from"], r["terrain"]) == key
                                  and r["engine"] == engine] or [np.nan]) for key in keys]
            ax.bar(x + (k - 0.5) * 0.4, values, 0.4, label=engine)
        ax.set_xticks(x, ["\n".join(str(v) for v in key) for key in keys], fontsize=7)
        ax.set_ylabel(label)
        ax.legend()
    fig.tight_layout()
    image = io.BytesIO()
    fig.savefig(image, format="png", dpi=110)
    atomic_write_bytes(path, image.getvalue())


def compare_engines(policies: list[str], terrains: list[str], seeds: int, seconds: float,
                    given: dict[str, np.ndarray], transfer_generations: int, out: Path,
                    progress: Callable[[str], None] | None = None,
                    networks: dict[str, NetworkConfig] | None = None) -> str:
    """Every policy x parameter set x terrain x seed on both engines; writes results.csv, summary.md and
    comparison.png into `out` and returns the summary. A learned policy without `given` parameters is trained
    on each engine for `transfer_generations` (0: its initial parameters). `networks` holds, per policy of
    `given`, the networks its parameters were trained in (a parameter file's stored settings)."""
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
            parameter_sets[policy] = [(f"trained_on_{e}", train_on(policy, terrains[0], e, transfer_generations,
                                                                   seconds, out))
                                      for e in ENGINES]
        else:
            parameter_sets[policy] = [("initial", None)]
    rows = []
    for policy in policies:
        for source, theta in parameter_sets[policy]:
            for terrain in terrains:
                for seed in range(seeds):
                    for engine in ENGINES:
                        row = {"policy": policy, "params_from": source, "terrain": terrain, "seed": seed,
                               "engine": engine}
                        row.update(run_episode(policy, terrain, seed, engine, seconds, theta,
                                               networks.get(policy) if source == "file" else None))
                        rows.append(row)
                        say(f"{policy:6s} {source:17s} {terrain:9s} seed {seed} {engine:6s}: "
                            f"{row['distance']:.3f} m, RTF {row['real_time_factor']:.2f}")
    table = io.StringIO()
    writer = csv.DictWriter(table, fieldnames=FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "results.csv", table.getvalue())
    summary = summarise(rows)
    atomic_write_text(out / "summary.md", summary)
    plot(rows, out / "comparison.png")
    return summary
