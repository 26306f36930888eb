"""Study: how each policy walks or fails, from the episodes of an evaluation's results.csv.

Run: python bench/study_failure_modes.py [--results docs/results/results_speed1.csv]
     [--policies ...] [--terrains ...] [--seeds 5] [--workers 2]

Reruns every grid episode of the file (noise seed of evaluation 0, so one
episode per policy x terrain x terrain seed) with the same settings, stepping
at the evaluator's period, and measures what the replays show:

  stalled: fraction of the episode's 1 s windows in which the torso advanced
    less than 2 cm along x (a walk that stops: feet stuck, pushing a riser);
  |y|, |yaw|: lateral drift (m) and heading change (deg) at the end;
  tilt: the largest torso roll or pitch (deg); fell: the episode tipped over;
  belly: fraction of samples in which the torso's bottom face is within 5 mm
    of the terrain (the body resting or sliding on the ground);
  halted: fraction of generator ticks in which a stance leg was at the edge
    of its range ("stuck", Section 2.1.4), which halts the torso's plan until
    the tripod swings that leg (structured policies only);
  longest swing: the longest single swing phase of any leg (s): a foot that
    cannot reach its target (pressed against a riser) keeps swinging;
  first stall at: x (m, from the start) where the first stalled window began.

Prints one markdown table row per policy x terrain (means over the seeds) and
checks that every rerun reproduces the distance in results.csv.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from collections import defaultdict

import numpy as np

BELLY_CLEARANCE = 0.005  # m
STALL_PROGRESS = 0.02  # m per 1 s window


def anatomy(row: dict) -> dict:
    """The measurements of one results.csv row's episode (see the module docstring)."""
    from hexdrake.common.files import load_parameters
    from hexdrake.contract.frames import quaternion_to_rpy, rpy_to_rotation, wrap_angle
    from hexdrake.contract.signals import GENERATOR_STATE as G
    from hexdrake.contract.signals import TORSO_STATE as T
    from hexdrake.contract.signals import eval_vector
    from hexdrake.experiment.episodes import walk_of_row
    from hexdrake.scoring.evaluator import Scores, planned_samples
    from hexdrake.simulation.diagram import build_walking_diagram
    from hexdrake.simulation.episode import Episode

    walk = walk_of_row(row)
    walking = build_walking_diagram(walk)
    episode = Episode(walking)
    if row["params"]:
        episode.set_parameters(load_parameters(row["params"])["theta"])
    episode.reset(row["noise_seed"])
    context = episode.context
    diagram = walking.diagram
    diagram.GetInputPort("command").FixValue(context, walk.command_vector())
    torso_port = diagram.GetOutputPort("torso_state")
    generator_port = diagram.GetOutputPort("generator_state") if diagram.HasOutputPort("generator_state") else None
    length, width, height = walk.robot.torso_size
    gx, gy = np.meshgrid(np.linspace(-length / 2, length / 2, 7), np.linspace(-width / 2, width / 2, 3))
    bottom_B = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, -height / 2)])
    period = walk.generator.period
    x0 = eval_vector(torso_port, context)[0]
    xs, belly, tilt, halted = [x0], 0, 0.0, []
    yaw_prev = quaternion_to_rpy(eval_vector(torso_port, context)[T.quat_WB])[2]
    yaw_total, fell, steps = 0.0, False, int(round(walk.seconds / period))
    swing_ticks, longest_swing = np.zeros(6), 0
    check_every = int(round(episode.check_period / period))  # the tilt check of Episode.run, at its times
    for k in range(1, steps + 1):
        episode.simulator.AdvanceTo(k * period)
        state = eval_vector(torso_port, context)
        roll, pitch, yaw = quaternion_to_rpy(state[T.quat_WB])
        yaw_total += wrap_angle(yaw - yaw_prev)
        yaw_prev = yaw
        tilt = max(tilt, abs(np.degrees(roll)), abs(np.degrees(pitch)))
        p_WBottom = state[T.p_WB][:, None] + rpy_to_rotation(roll, pitch, yaw) @ bottom_B
        clearance = p_WBottom[2] - walking.terrain.height_at(p_WBottom[:2].T)
        belly += int(clearance.min() < BELLY_CLEARANCE)
        if k % int(round(1.0 / period)) == 0:
            xs.append(state[0])
        if generator_port is not None:
            g = eval_vector(generator_port, context)
            halted.append(bool((g[G.stuck] > 0.5).any()))
            swinging = g[G.phase] > 0.5
            swing_ticks = np.where(swinging, swing_ticks + 1, 0)
            longest_swing = max(longest_swing, int(swing_ticks.max()))
        if k % check_every == 0 and np.degrees(max(abs(roll), abs(pitch))) > walk.max_tilt_deg:
            fell = True
            break
    sums = eval_vector(diagram.GetOutputPort("episode_sums"), context)
    distance = Scores.from_sums(sums, planned_samples(walk.seconds, period)).distance
    progress = np.diff(xs)
    samples = max(k, 1)
    return {
        "policy": row["policy"],
        "terrain": row["terrain"],
        "seed": row["terrain_seed"],
        "distance": float(distance),
        "expected": float(row["distance"]),
        "stalled": float(np.mean(progress < STALL_PROGRESS)) if progress.size else 1.0,
        "stall_x": next((float(xs[i] - x0) for i, p in enumerate(progress) if p < STALL_PROGRESS), float("nan")),
        "y": abs(float(state[1])),
        "yaw": abs(np.degrees(yaw_total)),
        "tilt": tilt,
        "fell": fell,
        "belly": belly / samples,
        "halted": float(np.mean(halted)) if halted else float("nan"),
        "longest_swing": longest_swing * period if halted else float("nan"),
    }


def _or_dash(value: float, spec: str) -> str:
    """`value` formatted, or "-" where it does not apply (NaN: a policy without a generator, no stall)."""
    return format(value, spec) if np.isfinite(value) else "-"


def main(argv: list[str] | None = None) -> int:
    from hexdrake.experiment.results import read_results_csv

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="docs/results/results_speed1.csv")
    parser.add_argument("--policies", nargs="+")
    parser.add_argument("--terrains", nargs="+")
    parser.add_argument("--seeds", type=int, default=5, help="terrain seeds per policy x terrain")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    rows = [r for r in read_results_csv(args.results) if r["group"] == "grid"]
    first_noise = {}
    for r in rows:
        first_noise.setdefault((r["policy"], r["terrain"], r["terrain_seed"]), r)
    chosen = [
        r
        for (p, t, s), r in first_noise.items()
        if (not args.policies or p in args.policies) and (not args.terrains or t in args.terrains)
    ]
    seeds = sorted({r["terrain_seed"] for r in chosen})[: args.seeds]
    chosen = [r for r in chosen if r["terrain_seed"] in seeds]
    t0 = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        results = pool.map(anatomy, chosen, chunksize=1)
    mismatched = [r for r in results if abs(r["distance"] - r["expected"]) > 1e-6]
    print(
        f"{len(results)} episodes rerun in {time.perf_counter() - t0:.0f} s; "
        f"{len(mismatched)} differ from results.csv" + (f": {mismatched[:2]}" if mismatched else "")
    )
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in results:
        groups[r["policy"], r["terrain"]].append(r)
    print(
        "\n| policy | terrain | distance m | stalled | abs y m | abs yaw deg | max tilt deg | fell | belly | "
        "halted | longest swing s | first stall at m |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for (policy, terrain), rs in groups.items():

        def mean(key: str, rs: list[dict] = rs) -> float:
            return float(np.mean([r[key] for r in rs]))

        stall_x = [r["stall_x"] for r in rs if np.isfinite(r["stall_x"])]
        print(
            f"| {policy} | {terrain} | {mean('distance'):.3f} | {mean('stalled'):.0%} | {mean('y'):.3f} | "
            f"{mean('yaw'):.1f} | {mean('tilt'):.1f} | {sum(r['fell'] for r in rs)}/{len(rs)} | "
            f"{mean('belly'):.0%} | {_or_dash(mean('halted'), '.0%')} | {_or_dash(mean('longest_swing'), '.2f')} | "
            f"{_or_dash(float(np.mean(stall_x)) if stall_x else float('nan'), '.2f')} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
