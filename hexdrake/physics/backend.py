"""The physics block a config names: Drake's MultibodyPlant, Bullet or MuJoCo (hexdrake.physics.config)."""

from __future__ import annotations

from hexdrake.physics.config import DrakePhysicsConfig, MujocoPhysicsConfig, PhysicsBlock, PhysicsConfig
from hexdrake.physics.drake_plant import make_drake_physics
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.terrain import Terrain


def make_physics(config: PhysicsConfig, robot: HexapodParams, terrain: Terrain) -> PhysicsBlock:
    """Builds the physics block `config.engine` names."""
    if isinstance(config, DrakePhysicsConfig):
        return make_drake_physics(robot, terrain, config)
    # pybullet and mujoco are optional extras: their modules load only when a config names them.
    if isinstance(config, MujocoPhysicsConfig):
        from hexdrake.physics.mujoco_block import MujocoPhysics

        return MujocoPhysics(robot, terrain, config)
    from hexdrake.physics.bullet import BulletPhysics

    return BulletPhysics(robot, terrain, config)
