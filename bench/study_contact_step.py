"""Which plant step a preset with vertical edges needs: SA's walks at several steps against one fine reference.

Run: python bench/study_contact_step.py [--terrain stairs] [--seeds 15] [--first-seed 0] [--seconds 10]
                                        [--steps 10 5] [--approximations similar lagged]
                                        [--reference 2.5] [--finest 1.25]

On stairs and rocks a swing foot that meets a riser or a rock's side either stops or rides up, and which it
does changes the rest of the walk: one seed's outcome is bimodal (a straight walk, or a turn of ~28 deg that
leaves the robot pressed against a riser), so a per-seed comparison is a coin toss and convergence is a
property of the distribution over seeds. SA walks `seconds` forward on held-out terrain seeds 1000.. (noise
seed 0), at each of `steps` (ms; hints at the defaults, 2 cm feet / 4 cm legs), and at the reference: a
`reference` ms step with 2x finer hints (1 cm / 2 cm), the issue's "4x smaller step and 2x finer hints" of a
10 ms default. The reference's own sensitivity is the same reference at a 4 % smaller step: how often it
changes the outcome is the floor no step can beat (chaos). With `--finest`, a run at that step with 4x finer
foot hints (0.5 cm) checks the reference itself. Each step and the reference run with each of
`approximations` (MultibodyPlantConfig's discrete_contact_approximation: "lagged" and "similar" are SAP's two
approximations of the same Hunt-Crossley contact, so they share a limit as the step shrinks; "sap" has a linear
dissipation model of its own); the first approximation's reference is the one every row is compared with.

Per configuration: the forward distances and yaw changes per seed; their mean (with its standard error over
the seeds); the mean paired difference from the reference with a 95 % interval (t); and how many seeds end in
the reference's outcome -- within 10 % of its distance (or 1 cm) and 3 deg of its yaw; and a second table
of the same walks' mean absolute yaw, S_d and P_d, each with its paired difference from the reference. A step
is converged in distribution when its mean is within the interval of the reference's own sensitivity run and
it agrees with the reference on about as many seeds as that run does.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from hexdrake.common.seeds import EVALUATION_BASE
from hexdrake.physics.config import DrakePhysicsConfig
from hexdrake.report.statistics import Summary
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode


@dataclasses.dataclass(frozen=True)
class Setting:
    name: str
    step: float  # s
    foot_hint: float  # m
    leg_hint: float  # m
    approximation: str = "lagged"


def walk_config(terrain: str, seed: int, seconds: float, setting: Setting) -> WalkConfig:
    base = WalkConfig(terrain=terrain, seed=seed, seconds=seconds)
    robot = dataclasses.replace(base.robot, foot_resolution_hint=setting.foot_hint, resolution_hint=setting.leg_hint)
    physics = base.physics
    assert isinstance(physics, DrakePhysicsConfig)
    steps = dict(physics.terrain_time_steps, **{terrain: setting.step})
    # The setting's approximation on this preset too: a preset's own entry (the stairs' "similar") would win.
    approximations = dict(physics.terrain_contact_approximations, **{terrain: setting.approximation})
    return dataclasses.replace(
        base,
        robot=robot,
        physics=dataclasses.replace(
            physics,
            terrain_time_steps=steps,
            discrete_contact_approximation=setting.approximation,
            terrain_contact_approximations=approximations,
        ),
    )


def settings(
    steps_ms: list[float], approximations: list[str], reference_ms: float, finest_ms: float | None
) -> list[Setting]:
    robot = WalkConfig().robot
    foot, leg = robot.foot_resolution_hint, robot.resolution_hint
    out = []
    for a in approximations:
        out += [Setting(f"{a} {s:g} ms", s * 1e-3, foot, leg, a) for s in steps_ms]
    for a in approximations:
        out.append(Setting(f"{a} reference {reference_ms:g} ms, hints /2", reference_ms * 1e-3, foot / 2, leg / 2, a))
        out.append(Setting(f"{a} reference at a 4 % smaller step", reference_ms * 0.96e-3, foot / 2, leg / 2, a))
    if finest_ms is not None:
        out.append(
            Setting(
                f"{approximations[0]} finest {finest_ms:g} ms, foot hint /4",
                finest_ms * 1e-3,
                foot / 4,
                leg / 2,
                approximations[0],
            )
        )
    return out


def agrees(dx: np.ndarray, yaw: np.ndarray, ref_dx: np.ndarray, ref_yaw: np.ndarray) -> np.ndarray:
    return (np.abs(dx - ref_dx) <= np.maximum(0.1 * np.abs(ref_dx), 0.01)) & (np.abs(yaw - ref_yaw) <= 3.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--terrain", default="stairs")
    parser.add_argument("--seeds", type=int, default=15)
    parser.add_argument("--first-seed", type=int, default=0, help="held-out seed index to start at (1000 + it)")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--steps", type=float, nargs="+", default=[10.0, 5.0], help="plant steps to test, ms")
    parser.add_argument(
        "--approximations",
        nargs="+",
        default=["similar", "lagged"],
        choices=["lagged", "similar", "sap"],
        help="discrete contact approximations to run",
    )
    parser.add_argument("--reference", type=float, default=2.5, help="the reference's step, ms")
    parser.add_argument("--finest", type=float, default=None, help="also a run at this step, foot hint /4, ms")
    args = parser.parse_args()
    seeds = [EVALUATION_BASE + args.first_seed + k for k in range(args.seeds)]
    chosen = settings(args.steps, args.approximations, args.reference, args.finest)
    dx = {s.name: np.zeros(len(seeds)) for s in chosen}
    yaw = {s.name: np.zeros(len(seeds)) for s in chosen}
    scores = {s.name: np.zeros((len(seeds), 2)) for s in chosen}  # S_d, P_d (NaN where undefined)
    wall = {s.name: 0.0 for s in chosen}
    print(f"{args.terrain}, SA forward {args.seconds:g} s, seeds {seeds[0]}-{seeds[-1]} (noise seed 0)")
    print(f"{'seed':>5s} " + " ".join(f"{s.name[:30]:>31s}" for s in chosen))
    for k, seed in enumerate(seeds):
        cells = []
        for s in chosen:
            start = time.perf_counter()
            result = Episode(build_walking_diagram(walk_config(args.terrain, seed, args.seconds, s))).run(args.seconds)
            wall[s.name] += time.perf_counter() - start
            dx[s.name][k], yaw[s.name][k] = result.displacement_xy[0], math.degrees(result.yaw_change)
            scores[s.name][k] = result.S_d, result.P_d
            cells.append(f"{dx[s.name][k]:8.3f} m {yaw[s.name][k]:7.1f} deg")
        print(f"{seed:5d} " + " ".join(f"{c:>31s}" for c in cells), flush=True)
    reference = chosen[len(args.steps) * len(args.approximations)].name
    print(
        "\n| configuration | mean distance m (s.e.) | minus the reference, m (95 %) | seeds in the reference's "
        "outcome | wall s per episode |"
    )
    print("| --- | --- | --- | --- | --- |")
    for s in chosen:
        d, difference = Summary.of(dx[s.name]), Summary.of(dx[s.name] - dx[reference])
        same = int(agrees(dx[s.name], yaw[s.name], dx[reference], yaw[reference]).sum())
        print(
            f"| {s.name} | {d.mean:.3f} ({d.std / math.sqrt(d.n):.3f}) | {difference.mean:+.3f} +- "
            f"{difference.high - difference.mean:.3f} | {same} of {len(seeds)} | "
            f"{wall[s.name] / len(seeds):.1f} |"
        )
    # The same walks by the other measures: how much they turn, and Chapter 3's smoothness and power.
    print(
        "\n| configuration | mean abs yaw deg | minus the reference (95 %) | S_d | minus the reference (95 %) "
        "| P_d | minus the reference (95 %) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for s in chosen:
        cells = []
        for value, ref in (
            (np.abs(yaw[s.name]), np.abs(yaw[reference])),
            (scores[s.name][:, 0], scores[reference][:, 0]),
            (scores[s.name][:, 1], scores[reference][:, 1]),
        ):
            m, d = Summary.of(value), Summary.of(value - ref)  # Summary leaves out NaN (a walk that went backwards)
            cells.append(f"{m.mean:.4g} | {d.mean:+.3g} +- {d.high - d.mean:.3g}")
        print(f"| {s.name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
