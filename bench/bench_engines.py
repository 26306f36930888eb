"""Engine benchmark: Drake at its defaults against Bullet at 240 Hz, with convergence and the time budget.

Run: python bench/bench_engines.py [--presets flat bumps ...] [--policies sa lsa] [--seconds 10]
                                   [--seeds 0 1 2] [--kernels numpy compiled] [--skip-convergence]

Measured side by side in one run, per preset (seed 0, forward):
  speed      closed-loop real-time factor of Bullet (1/240 s, the thesis's rate, the
             concave terrain mesh) and of Drake at the defaults (DrakePhysicsConfig(),
             HexapodParams()), and their ratio, for each policy (untrained weights: the
             simulation's cost does not depend on them);
  stairs/5ms the stairs rows again with the lagged contact approximation at 5 ms, beside the
             defaults' "similar" at 10 ms (bench/study_contact_step.py);
  kernels    the speed and budget rows are measured for each kernel setting, side by side in the
             same run: "numpy" runs the generator's stages, the tripod, evaluator and observations on
             their numpy oracles with fresh noise draws (bench/reference_systems.py); "compiled" is the
             library (the stages of hexdrake.control.stages and the systems' kernels);
  budget     where Drake's closed-loop time per simulated second goes (SA): the
             multibody floor (the plant replaying the closed loop's joint targets with
             robot-terrain contact filtered out), contact (the same replay with contact,
             minus the floor), and the Python systems and their events (closed loop minus
             the replay); "callbacks" is the time inside the Python systems' callbacks,
             timed directly (bench/callback_timer.py: it includes the C++ work their reads
             trigger, not the simulator's dispatch into Python); "floor RTF" is the closed
             loop with contact disabled -- what Drake could approach if contact were free.
             Each figure is the least of 3 interleaved runs (the Python column is a
             difference of two). A short closed loop runs first, so one-time costs (numba
             loading its cached kernels) stay out of the figures;
  converged  per seed (SA, forward): distance and final yaw at the defaults against a
             reference at a 4x smaller time step and 2x finer resolution hints; and the
             reference's own sensitivity -- the reference rerun at a 4 % smaller step. Where
             the sensitivity is as large as the difference, the episode is chaotic at that
             seed (a foot catching a riser or not) and no finer step converges it; the
             distribution over seeds is then what converges (mean over the seeds).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from callback_timer import timed_callbacks
from pydrake.geometry import CollisionFilterDeclaration
from pydrake.systems.analysis import Simulator
from reference_systems import numpy_reference_systems

from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig
from hexdrake.physics.drake_plant import DrakePhysics
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode, EpisodeResult
from hexdrake.simulation.physics_alone import physics_alone_wall, run_recording_targets
from hexdrake.world.terrain import PRESET_NAMES


def episode(config: WalkConfig, seconds: float) -> EpisodeResult:
    walking = build_walking_diagram(config)
    runner = Episode(walking)
    runner.run(0.5)  # warm caches outside the timing
    return runner.run(seconds)


def refined(config: WalkConfig, step_factor: float = 0.25) -> WalkConfig:
    """The reference: `step_factor` x the time step and half the resolution hints."""
    physics = config.physics
    assert isinstance(physics, DrakePhysicsConfig)
    robot = dataclasses.replace(
        config.robot,
        resolution_hint=config.robot.resolution_hint / 2,
        foot_resolution_hint=config.robot.foot_resolution_hint / 2,
    )
    steps = {name: step * step_factor for name, step in physics.terrain_time_steps.items()}
    return dataclasses.replace(
        config,
        robot=robot,
        physics=dataclasses.replace(physics, time_step=physics.time_step * step_factor, terrain_time_steps=steps),
    )


def _disable_contact(physics: DrakePhysics, root_context) -> None:
    plant, scene_graph = physics.plant, physics.scene_graph
    robot = plant.CollectRegisteredGeometries([plant.get_body(b) for b in plant.GetBodyIndices(physics.model)])
    terrain = plant.CollectRegisteredGeometries([plant.world_body()])
    scene_graph.collision_filter_manager(scene_graph.GetMyMutableContextFromRoot(root_context)).Apply(
        CollisionFilterDeclaration().ExcludeBetween(robot, terrain)
    )


def time_budget(config: WalkConfig, seconds: float, repeats: int = 3) -> dict[str, float]:
    """Wall seconds per simulated second: closed loop, replay with and without contact; floor RTF.

    Each figure is the least of `repeats` runs, interleaved: the Python column is a difference of two
    figures of similar size, and the least of a few runs is what other load on the machine inflates least."""
    Episode(build_walking_diagram(config)).run(0.5)  # one-time costs (kernels loaded) outside the timing

    def closed_loop() -> tuple[float, object]:
        walking = build_walking_diagram(config)
        simulator = Simulator(walking.diagram)
        context = simulator.get_mutable_context()
        walking.set_initial_conditions(context)
        walking.diagram.GetInputPort("command").FixValue(context, config.command_vector())
        simulator.Initialize()
        wall, trajectory = run_recording_targets(walking, simulator, seconds)
        return wall / seconds, (walking, trajectory)

    def replay(walking, trajectory, contact: bool) -> float:
        return physics_alone_wall(config, walking, trajectory, seconds, prepare=None if contact else _disable_contact)

    def floor(walking) -> float:
        # The closed loop with contact disabled: the robot falls, the controller keeps running.
        floor_simulator = Simulator(walking.diagram)
        floor_context = floor_simulator.get_mutable_context()
        walking.set_initial_conditions(floor_context)
        walking.diagram.GetInputPort("command").FixValue(floor_context, config.command_vector())
        assert isinstance(walking.physics, DrakePhysics)
        _disable_contact(walking.physics, floor_context)
        floor_simulator.Initialize()
        start = time.perf_counter()
        floor_simulator.AdvanceTo(seconds)
        return (time.perf_counter() - start) / seconds

    def callbacks() -> float:
        with timed_callbacks() as times:
            closed_loop()
        return times.total / seconds

    runs: dict[str, list[float]] = {"closed": [], "replay": [], "multibody": [], "floor": [], "callbacks": []}
    for _ in range(repeats):
        closed, (walking, trajectory) = closed_loop()
        runs["closed"].append(closed)
        runs["replay"].append(replay(walking, trajectory, True))
        runs["multibody"].append(replay(walking, trajectory, False))
        runs["floor"].append(floor(build_walking_diagram(config)))
        runs["callbacks"].append(callbacks())
    best = {name: min(values) for name, values in runs.items()}
    return {
        "closed": best["closed"],
        "replay": best["replay"],
        "multibody": best["multibody"],
        "floor_rtf": 1.0 / best["floor"],
        "callbacks": best["callbacks"],
    }


KERNEL_SETTINGS = ("numpy", "compiled")


#: Lagged contact at 5 ms on the stairs, measured beside the defaults' similar contact at 10 ms
#: (bench/study_contact_step.py).
STAIRS_LAGGED_5MS = DrakePhysicsConfig(
    terrain_time_steps=dict(DrakePhysicsConfig().terrain_time_steps, stairs=0.005), terrain_contact_approximations={}
)


def drake_variants(name: str) -> list[tuple[str, DrakePhysicsConfig]]:
    """(row label, Drake physics) to measure on preset `name`: the defaults, and on stairs the lagged 5 ms physics."""
    rows = [(name, DrakePhysicsConfig())]
    if name == "stairs":
        rows.append(("stairs/5ms", STAIRS_LAGGED_5MS))
    return rows


def speed_table(presets: list[str], policies: list[str], seconds: float, kernels: list[str]) -> None:
    physics = DrakePhysicsConfig()
    special = ", ".join(f"{k} {v * 1e3:g} ms" for k, v in physics.terrain_time_steps.items())
    approximations = ", ".join(f"{k} {v}" for k, v in physics.terrain_contact_approximations.items())
    print(
        f"speed: forward, seed 0, {seconds:g} s; Drake at DrakePhysicsConfig(): {physics.time_step * 1e3:g} ms "
        f"({special}), {physics.discrete_contact_approximation} ({approximations}), terrain pieces; "
        f"stairs/5ms: lagged at 5 ms; Bullet 1/240 s, terrain mesh"
    )
    print(f"{'preset':10s} {'policy':6s} {'kernel':8s} {'Bullet RTF':>10s} {'Drake RTF':>10s} {'Drake/Bullet':>13s}")
    for name in presets:
        for policy in policies:
            for kernel in kernels:
                base = WalkConfig(terrain=name, policy=policy, seconds=seconds)
                with numpy_reference_systems(kernel == "numpy"):
                    bullet = episode(dataclasses.replace(base, physics=BulletPhysicsConfig()), seconds)
                    for label, drake_physics in drake_variants(name):
                        drake = episode(dataclasses.replace(base, physics=drake_physics), seconds)
                        print(
                            f"{label:10s} {policy:6s} {kernel:8s} {bullet.real_time_factor:10.2f} "
                            f"{drake.real_time_factor:10.2f} "
                            f"{drake.real_time_factor / bullet.real_time_factor:13.2f}",
                            flush=True,
                        )


def budget_table(presets: list[str], seconds: float, kernels: list[str]) -> None:
    print(f"\nDrake time budget, SA, ms of wall time per simulated second ({seconds:g} s episodes)")
    print(
        f"{'preset':10s} {'kernel':8s} {'closed':>7s} {'multibody':>10s} {'contact':>8s} {'python':>7s} "
        f"{'callbacks':>10s} {'floor RTF':>10s}"
    )
    for name in presets:
        for label, drake_physics in drake_variants(name):
            for kernel in kernels:
                config = WalkConfig(terrain=name, seconds=seconds, physics=drake_physics)
                with numpy_reference_systems(kernel == "numpy"):
                    b = time_budget(config, seconds)
                print(
                    f"{label:10s} {kernel:8s} {b['closed'] * 1e3:7.1f} {b['multibody'] * 1e3:10.1f} "
                    f"{(b['replay'] - b['multibody']) * 1e3:8.1f} {(b['closed'] - b['replay']) * 1e3:7.1f} "
                    f"{b['callbacks'] * 1e3:10.1f} {b['floor_rtf']:10.1f}",
                    flush=True,
                )


def convergence_table(presets: list[str], seeds: list[int], seconds: float) -> None:
    reference = refined(WalkConfig())
    assert isinstance(reference.physics, DrakePhysicsConfig)
    print(
        f"\nconvergence, SA forward {seconds:g} s: defaults against the reference "
        f"({reference.physics.time_step * 1e3:g} ms, "
        f"{', '.join(f'{k} {v * 1e3:g} ms' for k, v in reference.physics.terrain_time_steps.items())}, "
        f"hints {reference.robot.foot_resolution_hint * 100:g} cm feet / "
        f"{reference.robot.resolution_hint * 100:g} cm legs); sensitivity = reference at a 4 % smaller step"
    )
    print(
        f"{'preset':10s} {'seed':>4s} {'dx default':>10s} {'dx ref':>7s} {'diff %':>7s} {'sens %':>7s} "
        f"{'yaw default':>11s} {'yaw ref':>8s} {'diff deg':>8s} {'sens deg':>8s} {'verdict':>10s}"
    )
    for name in presets:
        rows = []
        for seed in seeds[:1] if name == "flat" else seeds:  # flat ground is the same for every seed
            base = WalkConfig(terrain=name, seed=seed, seconds=seconds)
            a, b = episode(base, seconds), episode(refined(base), seconds)
            c = episode(refined(base, 0.24), seconds)
            dx, ref, sens = a.displacement_xy[0], b.displacement_xy[0], c.displacement_xy[0]
            diff, sens_diff = abs(dx - ref) / abs(ref) * 100, abs(sens - ref) / abs(ref) * 100
            dyaw, sens_yaw = np.degrees(abs(a.yaw_change - b.yaw_change)), np.degrees(abs(c.yaw_change - b.yaw_change))
            ok = diff <= 2.0 and dyaw <= 1.0
            verdict = "converged" if ok else ("chaotic" if sens_diff >= 0.5 * diff or sens_yaw >= 0.5 * dyaw else "NOT")
            rows.append((dx, ref))
            print(
                f"{name:10s} {seed:4d} {dx:10.4f} {ref:7.4f} {diff:7.2f} {sens_diff:7.2f} "
                f"{np.degrees(a.yaw_change):11.2f} {np.degrees(b.yaw_change):8.2f} {dyaw:8.2f} {sens_yaw:8.2f} "
                f"{verdict:>10s}",
                flush=True,
            )
        mean_default, mean_ref = np.mean([r[0] for r in rows]), np.mean([r[1] for r in rows])
        print(
            f"{name:10s} mean {mean_default:10.4f} {mean_ref:7.4f} "
            f"{abs(mean_default - mean_ref) / abs(mean_ref) * 100:7.2f}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--presets", nargs="+", default=list(PRESET_NAMES))
    parser.add_argument("--policies", nargs="+", default=["sa", "lsa"])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--kernels",
        nargs="+",
        default=list(KERNEL_SETTINGS),
        choices=KERNEL_SETTINGS,
        help="numpy: the numpy references of the generator and the systems; compiled: the defaults",
    )
    parser.add_argument("--skip-convergence", action="store_true")
    args = parser.parse_args()
    speed_table(args.presets, args.policies, args.seconds, args.kernels)
    budget_table(args.presets, args.seconds, args.kernels)
    if not args.skip_convergence:
        convergence_table(args.presets, args.seeds, args.seconds)


if __name__ == "__main__":
    main()
