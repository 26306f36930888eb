"""Can each foot's contact force come from the plant's generalized contact forces instead of its ContactResults?

Run: python bench/study_foot_forces.py [--terrains flat rocks ...] [--seeds 1007 1008] [--seconds 4]

With only the foot touching, the contact torques on a leg's three joints are tau = J^T f, J the 3x3
translational Jacobian of the point the force acts at with respect to those joints, so f = J^-T tau from the
plant's `get_generalized_contact_forces_output_port` -- no walk over ContactResults in Python. This study
walks SA (the default physics of each preset) and, every 20 ms for every foot carrying more than 5 N,
compares |J^-T tau| with the foot's force from ContactResults (the vector sum over its contact patches), for
J at the sphere's centre and at its lowest point, in three classes of sample: the foot alone on one patch, the
foot on two or more patches (two rock faces), and a leg link (coxa, femur, tibia) touching too, where the
link's force enters tau and J^-T tau is no foot force at all. It prints the relative error's median, 90th
percentile and maximum per class. A third row per terrain reads the force where no other contact can enter it:
each foot is its own body welded to its tibia, so the weld's reaction force (the plant's
`get_reaction_forces_output_port`, the force on the foot from the tibia) and the foot's own mass times its
acceleration less gravity give the contact force exactly, f = m (a - g) - f_reaction. The per-foot sum of patch
magnitudes that `ContactForcesPerFoot` reports
differs from the vector sum where a foot touches two faces; `--magnitudes` compares with that instead.
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from hexdrake.robot.hexapod import LEG_NAMES
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram

LOADED = 5.0  # N: a foot in stance
CLASSES = ("foot, one patch", "foot, several patches", "a leg link touches")
METHODS = ("centre", "lowest point", "weld reaction")


def study(terrain: str, seed: int, seconds: float, magnitudes: bool) -> dict[str, dict[str, list[float]]]:
    walk = WalkConfig(policy="sa", terrain=terrain, seed=seed, seconds=seconds)
    walking = build_walking_diagram(walk)
    simulator = Simulator(walking.diagram)
    context = simulator.get_mutable_context()
    walking.set_initial_conditions(context)
    simulator.Initialize()
    plant, model = walking.physics.plant, walking.physics.model
    plant_context = plant.GetMyContextFromRoot(context)
    feet = [plant.GetBodyByName(f"{leg}_foot", model) for leg in LEG_NAMES]
    foot_geometry = {g: i for i, foot in enumerate(feet) for g in plant.GetCollisionGeometriesForBody(foot)}
    link_geometry = {
        g: i
        for i, leg in enumerate(LEG_NAMES)
        for link in ("coxa", "femur", "tibia")
        for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(f"{leg}_{link}", model))
    }
    # The plant's velocity index of each leg joint, and its index in the model's own vectors (the contact torques').
    plant_columns = [
        [plant.GetJointByName(f"{leg}_{j}_joint", model).velocity_start() for j in ("coxa", "femur", "tibia")]
        for leg in LEG_NAMES
    ]
    in_model = {
        int(v): i
        for i, v in enumerate(plant.GetVelocitiesFromArray(model, np.arange(plant.num_velocities(), dtype=float)))
    }
    columns = [[in_model[c] for c in leg] for leg in plant_columns]
    contact_torque_port = plant.get_generalized_contact_forces_output_port(model)
    welds = [plant.GetJointByName(f"{leg}_foot_joint", model) for leg in LEG_NAMES]
    gravity_W = plant.gravity_field().gravity_vector()
    radius = walk.robot.foot_radius
    errors: dict[str, dict[str, list[float]]] = {p: {c: [] for c in CLASSES} for p in METHODS}
    for k in range(1, int(round(seconds / 0.02))):
        simulator.AdvanceTo(k * 0.02)
        results = plant.get_contact_results_output_port().Eval(plant_context)
        f_W, magnitude, patches, links = np.zeros((6, 3)), np.zeros(6), np.zeros(6), set()
        for c in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(c)
            surface = info.contact_surface()
            for g in (surface.id_M(), surface.id_N()):
                if g in link_geometry:
                    links.add(link_geometry[g])
            leg = foot_geometry.get(surface.id_M(), foot_geometry.get(surface.id_N()))
            if leg is not None:
                f = info.F_Ac_W().translational()  # on the body of geometry M
                f_W[leg] += f if surface.id_M() in foot_geometry else -f
                magnitude[leg] += float(np.linalg.norm(f))
                patches[leg] += 1
        reference = magnitude if magnitudes else np.linalg.norm(f_W, axis=1)
        tau = contact_torque_port.Eval(plant_context)
        reactions = plant.get_reaction_forces_output_port().Eval(plant_context)
        accelerations = plant.get_body_spatial_accelerations_output_port().Eval(plant_context)
        for leg, foot in enumerate(feet):
            if reference[leg] < LOADED:
                continue
            kind = CLASSES[2] if leg in links else CLASSES[1] if patches[leg] > 1 else CLASSES[0]
            R_WF = plant.EvalBodyPoseInWorld(plant_context, foot).rotation()
            for point, p_FQ in (("centre", np.zeros(3)), ("lowest point", R_WF.inverse() @ np.array([0, 0, -radius]))):
                J = plant.CalcJacobianTranslationalVelocity(
                    plant_context,
                    JacobianWrtVariable.kV,
                    foot.body_frame(),
                    p_FQ,
                    plant.world_frame(),
                    plant.world_frame(),
                )
                J_leg = J[:, plant_columns[leg]]
                f = np.linalg.solve(J_leg.T, tau[columns[leg]])
                errors[point][kind].append(abs(float(np.linalg.norm(f)) - reference[leg]) / reference[leg])
            weld = welds[leg]
            R_WJ = weld.frame_on_child().CalcPoseInWorld(plant_context).rotation()
            f_reaction_W = R_WJ @ reactions[int(weld.index())].translational()
            a_W = accelerations[int(foot.index())].translational()
            f = foot.default_mass() * (a_W - gravity_W) - f_reaction_W
            errors["weld reaction"][kind].append(abs(float(np.linalg.norm(f)) - reference[leg]) / reference[leg])
    return errors


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--terrains", nargs="+", default=["flat", "bumps", "big_bumps", "rocks", "stairs"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1007, 1008])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument(
        "--magnitudes",
        action="store_true",
        help="compare with the sum of patch magnitudes (ContactForcesPerFoot) instead",
    )
    args = parser.parse_args()
    print("| terrain | force from | " + " | ".join(f"{c}: n, median, p90, max" for c in CLASSES) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in CLASSES) + " |")
    for terrain in args.terrains:
        pooled: dict[str, dict[str, list[float]]] = {}
        for seed in args.seeds:
            for point, by_class in study(terrain, seed, args.seconds, args.magnitudes).items():
                for kind, values in by_class.items():
                    pooled.setdefault(point, {}).setdefault(kind, []).extend(values)
        for point, by_class in pooled.items():
            cells = []
            for kind in CLASSES:
                e = np.asarray(by_class[kind])
                cells.append(
                    f"{e.size}, {100 * np.median(e):.2f} %, {100 * np.percentile(e, 90):.2f} %, {100 * e.max():.2f} %"
                    if e.size
                    else "none"
                )
            print(f"| {terrain} | {point} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
