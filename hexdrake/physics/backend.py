"""The physics block a config names: Drake's MultibodyPlant or Bullet (hexdrake.physics.config)."""

from __future__ import annotations

from hexdrake.physics.config import DrakePhysicsConfig, PhysicsBlock, PhysicsConfig
from hexdrake.physics.drake_plant import make_drake_physics
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.terrain import Terrain


def make_physics(config: PhysicsConfig, robot: HexapodParams, terrain: Terrain) -> PhysicsBlock:
    """Builds the physics block `config.engine` names."""
    if isinstance(config, DrakePhysicsConfig):
        return make_drake_physics(robot, terrain, config)
    # pybullet is an optional extra (`bullet`): its module loads only when a config names it.
    from hexdrake.physics.bullet import BulletPhysics

    return BulletPhysics(robot, terrain, config)
