"""Physics backends: their configs (a tagged union on `engine`) and the one interface they satisfy.

A physics block is whatever the builder adds as the system "physics": a
Drake System whose ports are the contract's `PHYSICS_INPUTS` and
`PHYSICS_OUTPUTS` (hexdrake.contract.signals), plus a way to put the robot in its
standing pose. Two exist:

  engine "drake"   hexdrake.physics.drake_plant.make_drake_physics: MultibodyPlant + SceneGraph
  engine "bullet"  hexdrake.physics.bullet.BulletPhysics: pybullet stepped in a discrete update
  engine "mujoco"  hexdrake.physics.mujoco_block.MujocoPhysics: MuJoCo stepped in a discrete update

Adding a backend is one config dataclass here (added to `PhysicsConfig`), its
name in hexdrake.contract.names.ENGINES and one branch in `make_physics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import Context, System

from hexdrake.contract.names import ENGINES
from hexdrake.world.course import Course, terrain_presets
from hexdrake.world.terrain import PRESET_NAMES, Terrain

#: MultibodyPlantConfig.discrete_contact_approximation values hexdrake accepts: those SAP solves.
CONTACT_APPROXIMATIONS: tuple[str, ...] = ("lagged", "similar", "sap")


def _check_step(name: str, value: float) -> None:
    if not (math.isfinite(value) and 0 < value <= 0.02):
        raise ValueError(f"physics.{name}: must be in (0, 0.02] s, got {value}")


def _check_non_negative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"physics.{name}: must be a finite number >= 0, got {value}")


@dataclass
class DrakePhysicsConfig:
    """MultibodyPlant settings (engine "drake").

    time_step: s, the plant's discrete step: 20 ms, the generator's period,
      on the smooth presets (flat, bumps, big_bumps).
    terrain_time_steps: s per preset name, a smaller step where feet meet
      vertical edges: rocks 10 ms (over 30 seeds its walks keep a 2.5 ms
      reference's distance and yaw; at 20 ms they turn 8 deg less), stairs
      10 ms (with the "similar" approximation, below).
      The smaller of this and `time_step` is used; {} uses `time_step`
      everywhere. The studies: bench/bench_engines.py,
      bench/study_contact_step.py, docs/physics.md.
    discrete_contact_approximation: "lagged", "similar" or "sap" (all solved by
      SAP, as the implicit PD actuators need), as in Drake's MultibodyPlantConfig:
      "lagged" and "similar" approximate the same Hunt-Crossley contact
      (`terrain_dissipation`, the robot's `hunt_crossley_dissipation`), "sap" has
      a linear dissipation of its own.
    terrain_contact_approximations: preset name -> discrete_contact_approximation
      used on that preset instead ({} uses `discrete_contact_approximation`
      everywhere): stairs "similar". A swing foot that meets a riser stops or
      rides up; over 30 stairs seeds "similar" at 10 ms walks the 2.5 ms
      reference's distribution (mean distance within 0.005 +- 0.029 m) where
      "lagged" at 10 ms rides up twice as often (+0.062 +- 0.036 m);
      bench/study_contact_step.py, docs/physics.md.
    contact_surface_representation: "polygon" or "triangle" hydroelastic
      contact surfaces, as in MultibodyPlantConfig.
    terrain_friction: Coulomb friction of the terrain (combined with the robot's).
    terrain_dissipation: s/m, Hunt-Crossley dissipation of the terrain.
    terrain_collision: "pieces" (a HalfSpace for flat ground, Boxes for the
      stairs, tiles of the surface mesh for bumps and rocks: the same solid,
      far cheaper contact) or "mesh" (the one closed triangle mesh);
      hexdrake.physics.collision.
    The contact model is always strict hydroelastic (hexdrake.physics.drake_plant explains why).
    """

    engine: Literal["drake"] = "drake"
    time_step: float = 0.02
    terrain_time_steps: dict[str, float] = field(default_factory=lambda: {"rocks": 0.01, "stairs": 0.01})
    discrete_contact_approximation: Literal["lagged", "similar", "sap"] = "lagged"
    terrain_contact_approximations: dict[str, str] = field(default_factory=lambda: {"stairs": "similar"})
    contact_surface_representation: Literal["polygon", "triangle"] = "polygon"
    terrain_friction: float = 0.9
    terrain_dissipation: float = 5.0
    terrain_collision: Literal["pieces", "mesh"] = "pieces"

    def __post_init__(self) -> None:
        if self.engine != "drake":
            raise ValueError(f"physics.engine: {self.engine!r} is not 'drake'")
        _check_step("time_step", self.time_step)
        if not isinstance(self.terrain_time_steps, dict):
            raise ValueError(
                f"physics.terrain_time_steps: expected a mapping of preset names to steps, got "
                f"{self.terrain_time_steps!r}"
            )
        for name, step in self.terrain_time_steps.items():
            if not isinstance(step, (int, float)) or isinstance(step, bool):
                raise ValueError(f"physics.terrain_time_steps.{name}: expected a number of seconds, got {step!r}")
            if name not in PRESET_NAMES:
                raise ValueError(f"physics.terrain_time_steps: {name!r} is not one of {list(PRESET_NAMES)}")
            _check_step(f"terrain_time_steps.{name}", step)
        if self.discrete_contact_approximation not in CONTACT_APPROXIMATIONS:
            raise ValueError(
                f"physics.discrete_contact_approximation: {self.discrete_contact_approximation!r} "
                f"is not one of {list(CONTACT_APPROXIMATIONS)}"
            )
        if not isinstance(self.terrain_contact_approximations, dict):
            raise ValueError(
                f"physics.terrain_contact_approximations: expected a mapping of preset names to "
                f"approximations, got {self.terrain_contact_approximations!r}"
            )
        for name, approximation in self.terrain_contact_approximations.items():
            if name not in PRESET_NAMES:
                raise ValueError(f"physics.terrain_contact_approximations: {name!r} is not one of {list(PRESET_NAMES)}")
            if approximation not in CONTACT_APPROXIMATIONS:
                raise ValueError(
                    f"physics.terrain_contact_approximations.{name}: {approximation!r} is not one of "
                    f"{list(CONTACT_APPROXIMATIONS)}"
                )
        if self.contact_surface_representation not in ("polygon", "triangle"):
            raise ValueError(
                f"physics.contact_surface_representation: {self.contact_surface_representation!r} "
                "is not one of ['polygon', 'triangle']"
            )
        _check_non_negative("terrain_friction", self.terrain_friction)
        _check_non_negative("terrain_dissipation", self.terrain_dissipation)
        if self.terrain_collision not in ("pieces", "mesh"):
            raise ValueError(f"physics.terrain_collision: {self.terrain_collision!r} is not one of ['pieces', 'mesh']")

    def time_step_for(self, terrain: Terrain | Course) -> float:
        """The plant step on `terrain`: the smallest of its presets' `time_step_for_preset` (a course holds
        several)."""
        return self.time_step_for_presets(terrain_presets(terrain))

    def time_step_for_preset(self, name: str) -> float:
        """The plant step on preset `name`: its entry of `terrain_time_steps` if smaller, else `time_step`."""
        return min(self.time_step, self.terrain_time_steps.get(name, self.time_step))

    def time_step_for_presets(self, names: Sequence[str]) -> float:
        """The plant step on ground holding every preset of `names`: the smallest of theirs."""
        return min(self.time_step_for_preset(name) for name in names)

    def contact_approximation_for_preset(self, name: str) -> str:
        """The discrete contact approximation on preset `name`: its `terrain_contact_approximations` entry, else
        `discrete_contact_approximation`."""
        return self.terrain_contact_approximations.get(name, self.discrete_contact_approximation)

    def contact_approximation_for_presets(self, names: Sequence[str]) -> str:
        """The approximation on ground holding every preset of `names`: a preset's own entry of
        `terrain_contact_approximations` where one has one (the stairs' "similar", which their risers need),
        else `discrete_contact_approximation`."""
        own = [self.terrain_contact_approximations[n] for n in names if n in self.terrain_contact_approximations]
        return own[0] if own else self.discrete_contact_approximation

    def plant_config(self, time_step: float | None = None, approximation: str | None = None) -> MultibodyPlantConfig:
        """Drake's own config of the plant these settings describe (at `time_step`, default `time_step`; with
        `approximation`, default `discrete_contact_approximation`)."""
        return MultibodyPlantConfig(
            time_step=self.time_step if time_step is None else time_step,
            contact_model="hydroelastic",
            discrete_contact_approximation=(
                self.discrete_contact_approximation if approximation is None else approximation
            ),
            contact_surface_representation=self.contact_surface_representation,
        )

    def plant_config_for(self, terrain: Terrain | Course) -> MultibodyPlantConfig:
        """The plant's config on `terrain`: its presets' step and contact approximation."""
        return self.plant_config(
            self.time_step_for(terrain), self.contact_approximation_for_presets(terrain_presets(terrain))
        )


@dataclass
class BulletPhysicsConfig:
    """pybullet settings (engine "bullet").

    time_step: s, Bullet's step (the thesis ran PyBullet at 240 Hz).
    position_gain, velocity_gain: POSITION_CONTROL gains (dimensionless; 0.3/0.3
      makes SA's forward distance on flat match Drake's within 1 %, docs/physics.md).
    terrain_friction: lateral friction of the terrain.
    terrain_shape: "mesh" (the terrain's closed triangle mesh as one concave
      shape, GEOM_FORCE_CONCAVE_TRIMESH) or "heightfield" (Bullet's height field
      on the terrain's vertex grid where the terrain is a height function --
      flat and the bumps; rocks and stairs, with vertical faces, keep the mesh).
    servo: "position_control" (Bullet's velocity-level motor constraint with the
      gains above, capped at the effort limit: the thesis's PyBullet servo) or
      "pd_torque" (Drake's and MuJoCo's law tau = kp (q_d - q) - kd v within the
      effort limit, applied explicitly as joint torques each step; Bullet's URDF
      carries no rotor inertia, so it needs a step of about 1 ms to stay stable).
    """

    engine: Literal["bullet"] = "bullet"
    time_step: float = 1 / 240
    position_gain: float = 0.3
    velocity_gain: float = 0.3
    terrain_friction: float = 0.9
    terrain_shape: Literal["mesh", "heightfield"] = "mesh"
    servo: Literal["position_control", "pd_torque"] = "position_control"

    def __post_init__(self) -> None:
        if self.engine != "bullet":
            raise ValueError(f"physics.engine: {self.engine!r} is not 'bullet'")
        _check_step("time_step", self.time_step)
        for name in ("position_gain", "velocity_gain", "terrain_friction"):
            _check_non_negative(name, getattr(self, name))
        if self.servo not in BULLET_SERVOS:
            raise ValueError(f"physics.servo: {self.servo!r} is not one of {list(BULLET_SERVOS)}")
        if self.terrain_shape not in BULLET_TERRAIN_SHAPES:
            raise ValueError(
                f"physics.terrain_shape: {self.terrain_shape!r} is not one of {list(BULLET_TERRAIN_SHAPES)}"
            )


#: How Bullet represents the terrain (BulletPhysicsConfig.terrain_shape).
BULLET_TERRAIN_SHAPES: tuple[str, ...] = ("mesh", "heightfield")
#: Bullet's servo models (BulletPhysicsConfig.servo).
BULLET_SERVOS: tuple[str, ...] = ("position_control", "pd_torque")
#: MuJoCo integrators hexdrake accepts: the implicit ones treat the servos' damping implicitly, as Drake's PD does.
MUJOCO_INTEGRATORS: tuple[str, ...] = ("implicitfast", "implicit", "euler")
#: MuJoCo friction cones.
MUJOCO_CONES: tuple[str, ...] = ("pyramidal", "elliptic")


@dataclass
class MujocoPhysicsConfig:
    """MuJoCo settings (engine "mujoco"; hexdrake.physics.mjcf builds the model).

    time_step: s, MuJoCo's step, one per discrete update of the block.
    integrator: "implicitfast" (the servos' kd and the joint damping implicit,
      as in Drake's implicit PD), "implicit" or "euler".
    cone: the friction cone, "pyramidal" (MuJoCo's default) or "elliptic".
    solver_iterations: the constraint solver's iteration cap (MuJoCo's default 100).
    terrain_friction: Coulomb friction of the terrain (MuJoCo combines it with
      the robot's by the maximum; 0.9 both, as in Drake).
    Contact softness is MuJoCo's default (solref 0.02 s, damping ratio 1).
    """

    engine: Literal["mujoco"] = "mujoco"
    time_step: float = 0.002
    integrator: Literal["implicitfast", "implicit", "euler"] = "implicitfast"
    cone: Literal["pyramidal", "elliptic"] = "pyramidal"
    solver_iterations: int = 100
    terrain_friction: float = 0.9

    def __post_init__(self) -> None:
        if self.engine != "mujoco":
            raise ValueError(f"physics.engine: {self.engine!r} is not 'mujoco'")
        _check_step("time_step", self.time_step)
        if self.integrator not in MUJOCO_INTEGRATORS:
            raise ValueError(f"physics.integrator: {self.integrator!r} is not one of {list(MUJOCO_INTEGRATORS)}")
        if self.cone not in MUJOCO_CONES:
            raise ValueError(f"physics.cone: {self.cone!r} is not one of {list(MUJOCO_CONES)}")
        if (
            not isinstance(self.solver_iterations, int)
            or isinstance(self.solver_iterations, bool)
            or not 1 <= self.solver_iterations <= 10000
        ):
            raise ValueError(
                f"physics.solver_iterations: expected an integer in [1, 10000], got {self.solver_iterations!r}"
            )
        _check_non_negative("terrain_friction", self.terrain_friction)


PhysicsConfig = DrakePhysicsConfig | BulletPhysicsConfig | MujocoPhysicsConfig


@runtime_checkable
class PhysicsBlock(Protocol):
    """What the builder needs of a physics backend."""

    @property
    def system(self) -> System:
        """The System added as "physics"; its ports are the contract's PHYSICS_INPUTS/PHYSICS_OUTPUTS."""
        ...

    @property
    def has_scene_graph(self) -> bool:
        """Whether `system` exports `query_object` (needed by Meshcat)."""
        ...

    def set_standing_state(
        self, root_context: Context, terrain_height: float = 0.0, feet_B: np.ndarray | None = None
    ) -> None:
        """At rest, feet just above their ground: the torso `default_torso_height` above `terrain_height`, the feet
        at `feet_B` (6, 3) m in B (default: the nominal stance over flat ground)."""
        ...


def physics_config_for(engine: str, current: PhysicsConfig | None = None) -> PhysicsConfig:
    """The default config of `engine` (the current one if it already is that engine)."""
    if engine not in ENGINES:
        raise ValueError(f"physics.engine: {engine!r} is not one of {list(ENGINES)}")
    if current is not None and current.engine == engine:
        return current
    defaults = {"drake": DrakePhysicsConfig, "bullet": BulletPhysicsConfig, "mujoco": MujocoPhysicsConfig}
    return defaults[engine]()
