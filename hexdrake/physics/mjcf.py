"""The MuJoCo model of the hexapod on a terrain, generated from `HexapodParams` and a `Terrain`.

The robot is the URDF every engine loads (`HexapodParams.to_urdf`), parsed by
MuJoCo into an `MjSpec` and completed there, so no second description of the
robot exists:

  torso            a free joint (URDF roots are welded to the world otherwise);
                   static links kept as bodies, so each foot is its own body.
  joints           the URDF's limits; armature rotor_inertia * gear_ratio^2, the
                   reflected inertia Drake adds from the same two URDF numbers.
  servos           one position actuator per joint: tau = kp (q_d - q) - kd v,
                   clamped to +-effort_limit -- Drake's implicit PD actuator law
                   and gains (`drake:controller_gains`).
  contact          robot shapes touch only the terrain (contype/conaffinity), as
                   Drake filters the robot's self-collision; Coulomb friction
                   `params.friction` on the robot, `terrain_friction` on the
                   ground (MuJoCo takes the larger; equal by default, as in Drake).

The terrain comes from the same `Terrain` object as Drake's and Bullet's:

  flat             a plane, tilted by the terrain's slope.
  bumps, big bumps a height field on the terrain's own vertex grid (MuJoCo's
                   hfield samples are the mesh's vertex heights).
  rocks, stairs    boxes, one per maximal rectangle of equal cell height
                   (hexdrake.physics.collision.merged_cell_boxes): their faces are
                   vertical, which a height field cannot represent.

`mujoco_model_xml` gives the MJCF text of the same model, to inspect or load in
MuJoCo's own viewer.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hexdrake.physics.collision import merged_cell_boxes
from hexdrake.physics.config import MujocoPhysicsConfig
from hexdrake.robot.hexapod import LEG_NAMES, HexapodParams, joint_names
from hexdrake.world.course import Course, terrain_parts
from hexdrake.world.terrain import Terrain

#: contype/conaffinity: MuJoCo tests a pair when one's contype shares a bit with the other's conaffinity, so
#: robot shapes (type 1, affinity 0) meet the terrain (type 0, affinity 1) and never each other.
ROBOT_CONTYPE, TERRAIN_CONAFFINITY = 1, 1


def import_mujoco() -> Any:
    """MuJoCo's Python bindings (the optional extra `mujoco`), with an error that says how to get them."""
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - exercised only where the extra is missing
        raise ImportError("physics engine 'mujoco' needs the optional extra: pip install -e '.[mujoco]'") from error
    return mujoco


def mujoco_model_spec(params: HexapodParams, terrain: Terrain, config: MujocoPhysicsConfig) -> Any:
    """The `mujoco.MjSpec` of the robot on `terrain` (see the module docstring)."""
    mujoco = import_mujoco()
    spec = mujoco.MjSpec.from_string(params.to_urdf())
    spec.modelname = "hexapod"
    spec.compiler.fusestatic = False
    spec.option.timestep = config.time_step
    spec.option.integrator = {
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    }[config.integrator]
    spec.option.cone = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}[
        config.cone
    ]
    spec.option.iterations = config.solver_iterations
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.body("torso").add_freejoint(name="torso_free")
    armature = params.rotor_inertia * params.gear_ratio**2
    for name in joint_names():
        joint = spec.joint(name)
        joint.armature = armature  # the URDF gives no damping or friction: MuJoCo keeps both 0
        actuator = spec.add_actuator(name=f"{name}_servo", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=params.kp, kv=params.kd)
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-params.effort_limit, params.effort_limit]
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, 0
        geom.condim = 3
        geom.friction = [params.friction, 0.0, 0.0]
    _add_terrain(mujoco, spec, terrain, config.terrain_friction)
    return spec


def mujoco_model_xml(params: HexapodParams, terrain: Terrain, config: MujocoPhysicsConfig) -> str:
    """The MJCF text of `mujoco_model_spec` (compiled once, as MuJoCo requires before writing)."""
    spec = mujoco_model_spec(params, terrain, config)
    spec.compile()
    return spec.to_xml()


def foot_geom_names() -> list[str]:
    """The foot spheres' geom names in LEG_NAMES order (the URDF's collision names)."""
    return [f"{leg}_foot_collision" for leg in LEG_NAMES]


def _add_terrain(mujoco: Any, spec: Any, terrain: Terrain | Course, friction: float) -> None:
    """The terrain's geoms: each part's (a course's segments, named terrain_<segment>...) of its own kind."""
    parts = terrain_parts(terrain)
    for index, part in enumerate(parts):
        _add_terrain_part(
            mujoco, spec, part, friction, "terrain" if len(parts) == 1 else f"terrain_{index}", bounded=len(parts) > 1
        )


def _add_terrain_part(mujoco: Any, spec: Any, terrain: Terrain, friction: float, name: str, bounded: bool) -> None:
    world = spec.worldbody
    common = {"contype": 0, "conaffinity": TERRAIN_CONAFFINITY, "condim": 3, "friction": [friction, 0.0, 0.0]}
    params = terrain.params
    if params.kind == "flat" and not bounded:
        # The plane z = tan(slope) x: the z axis turned about y by -slope.
        half = -0.5 * math.atan(math.tan(math.radians(params.slope)))
        (lx, ly), (cx, cy) = params.size, params.position
        world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[lx / 2 + cx, ly / 2 + abs(cy), 0.1],
            quat=[math.cos(half), 0.0, math.sin(half), 0.0],
            **common,
        )
        return
    if terrain.vertex_heights is not None:
        H = terrain.vertex_heights  # (nx+1, ny+1), x-major
        low, high = float(H.min()), float(H.max())
        span = max(high - low, 1e-6)
        xs, ys = terrain.xs, terrain.ys
        field = spec.add_hfield(
            name=f"{name}_heights",
            nrow=len(ys),
            ncol=len(xs),
            size=[0.5 * (xs[-1] - xs[0]), 0.5 * (ys[-1] - ys[0]), span, max(low - terrain.z_base, 1e-3)],
        )
        # MuJoCo's rows run along y (the first at y_min), its columns along x, scaled into [0, 1] by `span`.
        field.userdata = ((H.T - low) / span).ravel().tolist()
        world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname=f"{name}_heights",
            pos=[0.5 * (xs[0] + xs[-1]), 0.5 * (ys[0] + ys[-1]), low],
            **common,
        )
        return
    assert terrain.cell_heights is not None  # a terrain has vertex or cell heights
    boxes = merged_cell_boxes(terrain.xs, terrain.ys, terrain.cell_heights, terrain.z_base)
    for k, (x0, y0, z0, x1, y1, z1) in enumerate(np.asarray(boxes).tolist()):
        world.add_geom(
            name=f"{name}_box_{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * (z1 - z0)],
            pos=[0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)],
            **common,
        )
