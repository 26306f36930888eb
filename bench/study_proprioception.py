"""Would what the robot feels tell bumps from big bumps where the heightmap's windows cannot?

Run: python bench/study_proprioception.py [--fit-seeds 600 ... ] [--heldout-seeds 620 ...] [--seconds 20]

The terrain estimator reads the heightmap only (hexdrake.world.terrain_estimator); on the calibrated presets its
windows confuse bumps with big bumps, one noise at two amplitudes. This study asks whether the torso's motion and
the joints' effort over the last gait cycle carry what the windows miss. SA (no network, so the walk is the
movement generator's alone) walks `seconds` forward from the start on the terrain on each terrain seed of both
presets (seeds no run of the project uses). Every SAMPLE_PERIOD s, once the torso is past the start pad, it takes:

  heightmap  the estimator's own window features at the torso's pose (hexdrake.world.terrain_features);
  feel       over the last FEEL_WINDOW s of generator ticks, log10 of: the standard deviation of the torso's roll
             and of its pitch (rad), of its vertical speed (m/s), the mean of |w_WB| over roll and pitch rates
             (rad/s), the mean |joint torque| (N*m), the standard deviation over time of the joint torques (mean
             over the 18, N*m) and of the feet's summed contact force (N).

A two-class logistic regression (standardised features, L2, fixed gradient steps from zero) is fitted on the fit
seeds' samples of each feature set (heightmap, feel, both) and scored on the held-out seeds' samples: the share of
each preset's samples classified as that preset, and the share of held-out walks whose mean log-odds name it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.contract.signals import TORSO_STATE
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.heightmap import Heightmap
from hexdrake.world.terrain_classifier import START_PAD_CLEAR
from hexdrake.world.terrain_features import NUM_FEATURES, window_features

PRESETS = ("bumps", "big_bumps")
SAMPLE_PERIOD = 0.1
#: s, the motion a sample's feel features summarise: about one tripod cycle of SA at speed 1.
FEEL_WINDOW = 1.0
FEEL_NAMES = ("roll_std", "pitch_std", "vz_std", "tilt_rate", "torque_mean", "torque_std", "force_std")
SETS = {
    "heightmap": slice(0, NUM_FEATURES),
    "feel": slice(NUM_FEATURES, NUM_FEATURES + len(FEEL_NAMES)),
    "both": slice(0, NUM_FEATURES + len(FEEL_NAMES)),
}


def walk_samples(preset: str, seed: int, seconds: float) -> np.ndarray:
    """(n, heightmap + feel features) of one SA walk, one row per sample past the start pad."""
    walk = WalkConfig(policy="sa", terrain=preset, seed=seed, seconds=seconds, start="on_terrain")
    walking = build_walking_diagram(walk)
    grid = Heightmap.from_points(walking.terrain.points, walk.generator.tile_size).grid_arrays()
    episode = Episode(walking)
    episode.reset()
    simulator, context = episode.simulator, episode.context
    walking.diagram.GetInputPort("command").FixValue(context, walk.command_vector())
    ports = {
        name: walking.diagram.GetOutputPort(name) for name in ("torso_state", "joint_torque", "foot_contact_force")
    }
    period = walk.generator.period
    ticks, per_sample, history = int(round(seconds / period)), int(round(SAMPLE_PERIOD / period)), []
    window = int(round(FEEL_WINDOW / period))
    rows = []
    for k in range(1, ticks + 1):
        simulator.AdvanceTo(k * period)
        torso = ports["torso_state"].Eval(context)
        roll, pitch, yaw = quaternion_to_rpy(torso[TORSO_STATE.quat_WB])
        # One row per tick: roll, pitch (rad), vertical speed (m/s), roll and pitch rates (rad/s), 18 joint torques
        # (N*m), the feet's summed contact force (N).
        history.append(
            np.concatenate(
                [
                    [roll, pitch, torso[TORSO_STATE.v_WB][2]],
                    torso[TORSO_STATE.w_WB][:2],
                    ports["joint_torque"].Eval(context),
                    [np.sum(ports["foot_contact_force"].Eval(context))],
                ]
            )
        )
        if k % per_sample or len(history) < window or torso[0] < START_PAD_CLEAR:
            continue
        recent = np.array(history[-window:])
        feel = [
            np.std(recent[:, 0]),
            np.std(recent[:, 1]),
            np.std(recent[:, 2]),
            np.mean(np.abs(recent[:, 3:5])),
            np.mean(np.abs(recent[:, 5:23])),
            np.mean(np.std(recent[:, 5:23], axis=0)),
            np.std(recent[:, 23]),
        ]
        rows.append(np.concatenate([window_features(grid, torso[0], torso[1], yaw), np.log10(np.array(feel) + 1e-6)]))
    return np.array(rows).reshape(-1, NUM_FEATURES + len(FEEL_NAMES))


def fit_logistic(
    features: np.ndarray, labels: np.ndarray, l2: float = 1e-3, steps: int = 3000, step_size: float = 0.5
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(mean, scale, weights, bias) of p(big bumps | features)."""
    mean, scale = features.mean(axis=0), features.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    z = (features - mean) / scale
    weights, bias = np.zeros(z.shape[1]), 0.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(z @ weights + bias)))
        error = (p - labels) / len(z)
        weights -= step_size * (z.T @ error + l2 * weights)
        bias -= step_size * float(error.sum())
    return mean, scale, weights, bias


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fit-seeds", type=int, nargs="+", default=list(range(600, 620)))
    parser.add_argument("--heldout-seeds", type=int, nargs="+", default=list(range(620, 630)))
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    t0 = time.perf_counter()
    data: dict[str, list[tuple[np.ndarray, int]]] = {"fit": [], "heldout": []}
    for part, seeds in (("fit", args.fit_seeds), ("heldout", args.heldout_seeds)):
        for label, preset in enumerate(PRESETS):
            for seed in seeds:
                data[part].append((walk_samples(preset, seed, args.seconds), label))
        print(
            f"{part}: {sum(len(s) for s, _ in data[part])} samples of {len(data[part])} walks "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    fit_x = np.concatenate([s for s, _ in data["fit"]])
    fit_y = np.concatenate([np.full(len(s), label) for s, label in data["fit"]])
    print(
        f"\nSA {args.seconds:g} s, fit seeds {args.fit_seeds[0]}-{args.fit_seeds[-1]}, held-out seeds "
        f"{args.heldout_seeds[0]}-{args.heldout_seeds[-1]}; share of held-out samples (walks) recognised:\n"
    )
    print("| features | bumps, samples | big bumps, samples | bumps, walks | big bumps, walks |")
    print("| --- | --- | --- | --- | --- |")
    for name, columns in SETS.items():
        mean, scale, weights, bias = fit_logistic(fit_x[:, columns], fit_y)
        sample_share, walk_share = [[], []], [[], []]
        for samples, label in data["heldout"]:
            if not len(samples):
                continue
            log_odds = ((samples[:, columns] - mean) / scale) @ weights + bias
            sample_share[label].extend(((log_odds > 0) == bool(label)).tolist())
            walk_share[label].append((np.mean(log_odds) > 0) == bool(label))
        cells = [f"{100 * np.mean(v):.0f} %" for v in sample_share] + [
            f"{100 * np.mean(v):.0f} % of {len(v)}" for v in walk_share
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
