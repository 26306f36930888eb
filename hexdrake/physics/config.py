"""Physics backends: their configs (a tagged union on `engine`) and the one interface they satisfy.

A physics block is whatever the builder adds as the system "physics": a
Drake System whose ports are the contract's `PHYSICS_INPUTS` and
`PHYSICS_OUTPUTS` (hexdrake.contract.signals), plus a way to put the robot in its
standing pose. Two exist:

  engine "drake"   hexdrake.physics.drake_plant.make_drake_physics: MultibodyPlant + SceneGraph
  engine "bullet"  hexdrake.physics.bullet.BulletPhysics: pybullet stepped in a discrete update

Adding a backend is one config dataclass here (added to `PhysicsConfig`) and
one branch in `make_physics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import Context, System

from hexdrake.contract.names import ENGINES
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
            raise ValueError(f"physics.terrain_time_steps: expected a mapping of preset names to steps, got "
                             f"{self.terrain_time_steps!r}")
        for name, step in self.terrain_time_steps.items():
            if not isinstance(step, (int, float)) or isinstance(step, bool):
                raise ValueError(f"physics.terrain_time_steps.{name}: expected a number of seconds, got {step!r}")
            if name not in PRESET_NAMES:
                raise ValueError(f"physics.terrain_time_steps: {name!r} is not one of {list(PRESET_NAMES)}")
            _check_step(f"terrain_time_steps.{name}", step)
        if self.discrete_contact_approximation not in CONTACT_APPROXIMATIONS:
            raise ValueError(f"physics.discrete_contact_approximation: {self.discrete_contact_approximation!r} "
                             f"is not one of {list(CONTACT_APPROXIMATIONS)}")
        if not isinstance(self.terrain_contact_approximations, dict):
            raise ValueError(f"physics.terrain_contact_approximations: expected a mapping of preset names to "
                             f"approximations, got {self.terrain_contact_approximations!r}")
        for name, approximation in self.terrain_contact_approximations.items():
            if name not in PRESET_NAMES:
                raise ValueError(f"physics.terrain_contact_approximations: {name!r} is not one of "
                                 f"{list(PRESET_NAMES)}")
            if approximation not in CONTACT_APPROXIMATIONS:
                raise ValueError(f"physics.terrain_contact_approximations.{name}: {approximation!r} is not one of "
                                 f"{list(CONTACT_APPROXIMATIONS)}")
        if self.contact_surface_representation not in ("polygon", "triangle"):
            raise ValueError(f"physics.contact_surface_representation: {self.contact_surface_representation!r} "
                             "is not one of ['polygon', 'triangle']")
        _check_non_negative("terrain_friction", self.terrain_friction)
        _check_non_negative("terrain_dissipation", self.terrain_dissipation)
        if self.terrain_collision not in ("pieces", "mesh"):
            raise ValueError(f"physics.terrain_collision: {self.terrain_collision!r} "
                             "is not one of ['pieces', 'mesh']")

    def time_step_for(self, terrain: Terrain) -> float:
        """The plant step on `terrain`: its preset's entry of `terrain_time_steps` if smaller, else `time_step`."""
        return self.time_step_for_preset(terrain.name)

    def time_step_for_preset(self, name: str) -> float:
        """The plant step on preset `name` (see `time_step_for`)."""
        return min(self.time_step, self.terrain_time_steps.get(name, self.time_step))

    def contact_approximation_for_preset(self, name: str) -> str:
        """The discrete contact approximation on preset `name`: its `terrain_contact_approximations` entry, else
        `discrete_contact_approximation`."""
        return self.terrain_contact_approximations.get(name, self.discrete_contact_approximation)

    def plant_config(self, time_step: float | None = None, approximation: str | None = None) -> MultibodyPlantConfig:
        """Drake's own config of the plant these settings describe (at `time_step`, default `time_step`; with
        `approximation`, default `discrete_contact_approximation`)."""
        return MultibodyPlantConfig(time_step=self.time_step if time_step is None else time_step,
                                    contact_model="hydroelastic",
                                    discrete_contact_approximation=(self.discrete_contact_approximation
                                                                    if approximation is None else approximation),
                                    contact_surface_representation=self.contact_surface_representation)

    def plant_config_for(self, terrain: Terrain) -> MultibodyPlantConfig:
        """The plant's config on `terrain`: its preset's step and contact approximation."""
        return self.plant_config(self.time_step_for(terrain), self.contact_approximation_for_preset(terrain.name))


@dataclass
class BulletPhysicsConfig:
    """pybullet settings (engine "bullet").

    time_step: s, Bullet's step (the thesis ran PyBullet at 240 Hz).
    position_gain, velocity_gain: POSITION_CONTROL gains (dimensionless; 0.3/0.3
      makes SA's forward distance on flat match Drake's within 1 %, docs/physics.md).
    terrain_friction: lateral friction of the terrain.
    """

    engine: Literal["bullet"] = "bullet"
    time_step: float = 1 / 240
    position_gain: float = 0.3
    velocity_gain: float = 0.3
    terrain_friction: float = 0.9

    def __post_init__(self) -> None:
        if self.engine != "bullet":
            raise ValueError(f"physics.engine: {self.engine!r} is not 'bullet'")
        _check_step("time_step", self.time_step)
        for name in ("position_gain", "velocity_gain", "terrain_friction"):
            _check_non_negative(name, getattr(self, name))


PhysicsConfig = DrakePhysicsConfig | BulletPhysicsConfig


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

    def set_standing_state(self, root_context: Context, terrain_height: float = 0.0) -> None:
        """The nominal stance over flat ground at `terrain_height`, feet just above it."""
        ...


def physics_config_for(engine: str, current: PhysicsConfig | None = None) -> PhysicsConfig:
    """The default config of `engine` (the current one if it already is that engine)."""
    if engine not in ENGINES:
        raise ValueError(f"physics.engine: {engine!r} is not one of {list(ENGINES)}")
    if current is not None and current.engine == engine:
        return current
    return DrakePhysicsConfig() if engine == "drake" else BulletPhysicsConfig()
