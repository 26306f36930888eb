"""Why SA stalls on Bullet on the calibrated presets: each candidate cause switched, and what touches the ground.

Run: python bench/study_bullet_stall.py [--seeds 10] [--seconds 10] [--terrains flat bumps big_bumps rocks]

First, per preset, how deep the level start (WalkConfig.start "level": the nominal stance over flat
ground at the origin's height) puts feet inside the relief on those seeds. Then SA walks `seconds`
forward on held-out terrain seeds 1000.. (noise seed 0) in
  drake, mujoco, bullet           each engine at its defaults, from the level start and from the
                                  start on the terrain (start "on_terrain": every foot resting on
                                  the ground under it);
  bullet heightfield              Bullet's height field instead of the mesh (flat and the bumps:
                                  triangle edges of the mesh ruled in or out), level start;
  bullet pd_torque 1 kHz          Drake's PD law and gains as joint torques (the servo model ruled
                                  in or out), at the 1 ms step an explicit PD needs here, level start;
  bullet 960 Hz                   a 4x smaller step, gains unchanged, from the start on the terrain.
Per configuration it prints the mean forward distance, its ratio to Drake's (level start), and how
often a robot shape other than a foot (a shin, a thigh, the torso) touches the terrain: the share of
the 20 ms samples with such a contact.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hexdrake.common.seeds import EVALUATION_BASE
from hexdrake.physics.config import BulletPhysicsConfig, DrakePhysicsConfig, MujocoPhysicsConfig, PhysicsConfig
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.simulation.diagram import COMMANDS, WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.terrain import make_terrain


def configurations(terrain: str) -> dict[str, tuple[PhysicsConfig, str]]:
    """Label -> (physics, start)."""
    configs: dict[str, tuple[PhysicsConfig, str]] = {}
    for engine, physics in (
        ("drake", DrakePhysicsConfig()),
        ("mujoco", MujocoPhysicsConfig()),
        ("bullet", BulletPhysicsConfig()),
    ):
        configs[f"{engine}, level start"] = (physics, "level")
        configs[f"{engine}, start on the terrain"] = (physics, "on_terrain")
    if terrain in ("flat", "bumps", "big_bumps"):
        configs["bullet heightfield, level start"] = (BulletPhysicsConfig(terrain_shape="heightfield"), "level")
    configs["bullet pd_torque 1 kHz, level start"] = (BulletPhysicsConfig(time_step=0.001, servo="pd_torque"), "level")
    configs["bullet 960 Hz, start on the terrain"] = (BulletPhysicsConfig(time_step=1 / 960), "on_terrain")
    return configs


def buried_feet(terrain: str, seeds: list[int]) -> str:
    """How many feet the level start puts inside the relief, and how deep (the foot sphere below the surface)."""
    params = HexapodParams()
    depths = []
    for seed in seeds:
        world = make_terrain(terrain, seed)
        z_torso = float(world.height_at(np.zeros(2))) + 0.003 + params.default_torso_height
        feet = params.nominal_feet_B() + [0.0, 0.0, z_torso]
        depths.append(world.height_at(feet[:, :2]) + params.foot_radius - feet[:, 2])
    depth = np.array(depths)
    deepest = depth.max(axis=1)
    return (
        f"level start: {int((depth > 0).sum())} of {depth.size} feet start inside the relief, on "
        f"{int((deepest > 0).sum())} of {len(seeds)} seeds; the deepest per seed "
        f"{1000 * np.median(deepest):.0f} mm at the median, {1000 * deepest.max():.0f} mm at most"
    )


def _other_shape_touches(walking) -> bool:
    """Whether a robot shape other than a foot touches the terrain now (each engine asked its own way)."""
    physics = walking.physics
    engine = walking.config.physics.engine
    if engine == "bullet":
        pb, c = physics._pb, physics._client
        feet = set(physics._feet)
        return any(
            p[3] not in feet and p[9] > 0
            for p in pb.getContactPoints(bodyA=physics._robot, bodyB=physics._terrain, physicsClientId=c)
        )
    if engine == "mujoco":
        model, data = physics.model, physics.data
        for i in range(data.ncon):
            contact = data.contact[i]
            robot = contact.geom1 if model.geom_bodyid[contact.geom1] != 0 else contact.geom2
            if physics._leg_of_geom[int(robot)] < 0:
                return True
        return False
    return False  # Drake: counted from its contact results below


def _drake_other_shape_touches(walking, context) -> bool:
    physics = walking.physics
    inspector = physics.scene_graph.model_inspector()
    results = physics.diagram.GetOutputPort("contact_results").Eval(physics.diagram.GetMyContextFromRoot(context))
    for k in range(results.num_hydroelastic_contacts()):
        surface = results.hydroelastic_contact_info(k).contact_surface()
        robot = [n for n in (inspector.GetName(surface.id_M()), inspector.GetName(surface.id_N())) if "hexapod" in n]
        if robot and "foot" not in robot[0]:
            return True
    return False


def walk(config: WalkConfig) -> tuple[float, float]:
    """Forward distance (m) and the share of 20 ms samples with a non-foot shape on the terrain."""
    walking = build_walking_diagram(config)
    episode = Episode(walking)
    episode.reset(0)
    walking.diagram.GetInputPort("command").FixValue(episode.context, COMMANDS["forward"])
    touching, samples = 0, int(round(config.seconds / 0.02))
    for k in range(1, samples + 1):
        episode.simulator.AdvanceTo(0.02 * k)
        if config.physics.engine == "drake":
            touching += _drake_other_shape_touches(walking, episode.context)
        else:
            touching += _other_shape_touches(walking)
    x = walking.diagram.GetOutputPort("torso_state").Eval(episode.context)[0]
    return float(x), touching / samples


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--terrains", nargs="+", default=["flat", "bumps", "big_bumps", "rocks"])
    args = parser.parse_args()
    for terrain in args.terrains:
        seeds = [EVALUATION_BASE + k for k in range(1 if terrain == "flat" else args.seeds)]
        print(f"\n{terrain}, SA {args.seconds:g} s forward, seeds {seeds[0]}-{seeds[-1]}\n")
        print(buried_feet(terrain, [EVALUATION_BASE + k for k in range(max(args.seeds, 20))]) + "\n")
        print(
            "| configuration | mean distance m | / drake | per seed m | samples with a shin, thigh or torso "
            "on the ground | wall s |"
        )
        print("| --- | --- | --- | --- | --- | --- |")
        drake_mean = None
        for name, (physics, start) in configurations(terrain).items():
            t0 = time.perf_counter()
            runs = [
                walk(
                    WalkConfig(
                        policy="sa", terrain=terrain, seed=seed, seconds=args.seconds, physics=physics, start=start
                    )
                )
                for seed in seeds
            ]
            distances = np.array([d for d, _ in runs])
            share = float(np.mean([s for _, s in runs]))
            drake_mean = distances.mean() if name == "drake, level start" else drake_mean
            ratio = distances.mean() / drake_mean if drake_mean else float("nan")
            print(
                f"| {name} | {distances.mean():.3f} | {ratio:.2f} | {' '.join(f'{d:.2f}' for d in distances)} | "
                f"{100 * share:.0f} % | {time.perf_counter() - t0:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
