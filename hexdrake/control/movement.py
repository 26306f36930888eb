"""The movement generator's settings and its starting stance (thesis Section 2.1).

`GeneratorConfig` holds the generator's rates, thresholds and choices (feedback, lift terrain, IK);
`initial_state` and `stance_on_terrain` give the state a walk starts from, and `turn_directions_B` the Eq. 2.4
directions the step reads. The step itself, stage by stage, is hexdrake.control.stages.

The state vector's layout is `hexdrake.contract.signals.GENERATOR_STATE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hexdrake.contract.frames import matmul_in_order, rot_z
from hexdrake.contract.names import FEEDBACK
from hexdrake.contract.signals import GENERATOR_STATE
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics

#: The swing's sub-phases (GENERATOR_STATE.swing_subphase, Algorithm 2).
SWING_LIFT, SWING_TRANSLATE, SWING_PLACE = 0.0, 1.0, 2.0
#: What h_t of Eq. 2.2 is (`GeneratorConfig.lift_terrain`).
LIFT_TERRAIN: tuple[str, ...] = ("lift_off", "under_foot", "path_max")
#: The inverse-kinematics solvers (hexdrake.control.stages): the closed form, or the thesis's CCD.
IK: tuple[str, ...] = ("analytic", "ccd")


@dataclass
class GeneratorConfig:
    """Movement generator settings (SI units).

    period: s between generator steps (its update rate).
    speed: the thesis's speed parameter, a multiplier of the nominal rates below.
    torso_speed: m/s torso translation at speed 1.
    turn_rate: rad/s torso yaw rate at speed 1.
    swing_speed: m/s horizontal and placing speed of a swinging foot at speed 1.
    lift_speed: m/s vertical speed of the lift sub-phase at speed 1.
    height_rate: m/s at which the torso height follows Eq. 2.1.
    tilt_rate: rad/s at which torso pitch/roll follow the surface normal.
    place_threshold: m, xy distance to the target below which the swing foot
      stops translating and is placed (Algorithm 2).
    edge_margin: m, a foot this close to its range's edge is "at the edge".
    registration_gain: fraction of the plan-to-measured planar pose error
      removed per step (0 = open loop).
    tile_size: m, heightmap tile size.
    feedback: how the plan follows the robot (the slip feedback):
      "registration" the plan's planar pose is pulled toward the measured
                     torso by `registration_gain` per step, the commanded feet
                     move rigidly with it (the default, chosen by measurement:
                     docs/fidelity.md);
      "joint_fk"     Algorithm 2 line 1: every step the feet are computed from
                     the measured joint angles by forward kinematics in the
                     measured torso pose, and the planar pose is the measured one;
      "joint_fk_stance" the stance feet from forward kinematics of the measured
                     joints (where they really are, slip included), the swing
                     feet as planned, the planar pose registered as above.
    ik: "analytic" (the default: exact, the same branch as the thesis's CCD,
      ~45x cheaper) or "ccd" (Algorithm 3 itself, hexdrake.robot.kinematics).
    lift_terrain: which terrain height h_t the Eq. 2.2 lift height uses:
      "lift_off"   sampled under the foot when the swing starts and held (the
                   default; Eq. 2.2 read literally);
      "under_foot" sampled under the moving foot at every step, and the foot
                   rises before it moves on whenever it is below that height
                   (Algorithm 2's per-step "foot height < required" check);
      "path_max"   as "under_foot", with h_t the highest heightmap point on the
                   straight path from the foot to its target.
    """

    period: float = 0.02
    speed: float = 1.0
    torso_speed: float = 0.08
    turn_rate: float = 0.35
    swing_speed: float = 0.45
    lift_speed: float = 0.35
    height_rate: float = 0.08
    tilt_rate: float = 0.5
    place_threshold: float = 0.015
    edge_margin: float = 0.002
    registration_gain: float = 0.1
    tile_size: float = 0.03
    feedback: Literal["registration", "joint_fk", "joint_fk_stance"] = "registration"
    lift_terrain: Literal["lift_off", "under_foot", "path_max"] = "lift_off"
    ik: Literal["analytic", "ccd"] = "analytic"

    def __post_init__(self) -> None:
        if not 0 < self.period <= 0.1:
            raise ValueError(f"generator.period: must be in (0, 0.1] s, got {self.period}")
        if not 0 < self.speed <= 5:
            raise ValueError(f"generator.speed: must be in (0, 5], got {self.speed}")
        for name in (
            "torso_speed",
            "turn_rate",
            "swing_speed",
            "lift_speed",
            "height_rate",
            "tilt_rate",
            "place_threshold",
            "tile_size",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"generator.{name}: must be a finite number > 0, got {value}")
        if not (math.isfinite(self.edge_margin) and self.edge_margin >= 0):
            raise ValueError(f"generator.edge_margin: must be a finite number >= 0, got {self.edge_margin}")
        if not 0 <= self.registration_gain <= 1:
            raise ValueError(f"generator.registration_gain: must be in [0, 1], got {self.registration_gain}")
        if self.feedback not in FEEDBACK:
            raise ValueError(f"generator.feedback: {self.feedback!r} is not one of {list(FEEDBACK)}")
        if self.ik not in IK:
            raise ValueError(f"generator.ik: {self.ik!r} is not one of {list(IK)}")
        if self.lift_terrain not in LIFT_TERRAIN:
            raise ValueError(f"generator.lift_terrain: {self.lift_terrain!r} is not one of {list(LIFT_TERRAIN)}")


def turn_directions_B(params: HexapodParams) -> np.ndarray:
    """(6, 2) unit xy of w = (J_coxa - c) x z_world (Eq. 2.4) in B: where a range centre moves when turning left."""
    J = np.asarray(params.coxa_positions, dtype=float)[:, :2]
    c = params.range_centers_B()[:, :2]
    w = np.column_stack([J[:, 1] - c[:, 1], -(J[:, 0] - c[:, 0])])
    return w / np.maximum(np.hypot(w[:, 0], w[:, 1]), 1e-12)[:, None]


def initial_state(
    params: HexapodParams,
    ground: float,
    xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0),
    feet_B: np.ndarray | None = None,
) -> np.ndarray:
    """The stance at torso (x, y, yaw), the torso `default_torso_height` above `ground` (GENERATOR_STATE): the
    nominal stance over flat ground, or the feet at `feet_B` (6, 3) m in B (a stance on the terrain,
    `stance_on_terrain`)."""
    L = GENERATOR_STATE
    centers_B = params.range_centers_B() if feet_B is None else np.asarray(feet_B, dtype=float)
    x0 = np.zeros(L.size)
    x, y, yaw = xy_yaw
    z = ground + params.default_torso_height
    x0[L.torso_plan] = [x, y, z, 0.0, 0.0, yaw]
    feet_W = matmul_in_order(centers_B, rot_z(yaw).T) + np.array([x, y, z])
    x0[L.feet] = feet_W.ravel()
    x0[L.targets] = feet_W.ravel()
    x0[L.normal] = [0.0, 0.0, 1.0]
    x0[L.lift_ground] = ground
    x0[L.q_target] = analytic_inverse_kinematics(params, centers_B).ravel()
    return x0


def stance_on_terrain(params: HexapodParams, heights_at_feet: np.ndarray) -> tuple[float, np.ndarray]:
    """A standing stance whose feet rest on the terrain: each foot at its nominal x, y (torso at the origin, yaw 0)
    with the sphere on the ground under it (`heights_at_feet` (6,) m), the torso `default_torso_height` above their
    mean ground (Eq. 2.1). Returns that mean ground (m) and the feet in B (6, 3) m."""
    heights = np.asarray(heights_at_feet, dtype=float)
    mean_ground = float(heights.mean())
    feet_B = params.range_centers_B().copy()
    feet_B[:, 2] = heights - mean_ground - params.default_torso_height + params.foot_radius
    return mean_ground, feet_B
