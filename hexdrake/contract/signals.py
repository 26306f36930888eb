"""The port contract: every engine-neutral signal of the walking diagram, declared in one place.

Each system declares its ports from `SIGNALS` (`declare_input`,
`declare_output`, `declare_state_output`), so a port's size, unit and frame
are written once; the builder then connects ports by name
(`hexdrake.simulation.diagram.connect_by_name`): an input named `torso_state` is fed by
whichever system provides the output `torso_state`.

| signal | size | unit | frame | meaning |
|---|---|---|---|---|
| command | 3 | - | torso yaw frame | [dx, dy, turn] of Table 2.1, abs(d) <= 1, turn in [-1, 1] (+1 left) |
| operator_command | 3 | - | torso yaw frame | the walk's own command before course following (control.steering) |
| gait_phase | 6 | - | - | per leg, > 0.5 swing, else stance |
| torso_height_offset | 1 | m | W (vertical) | h_i of Eq. 2.1 |
| leg_lift_offset | 6 | m | W (vertical) | h_i of Eq. 2.2 per leg |
| joint_position_target | 18 | rad | joint | leg-major [coxa, femur, tibia] x 6 |
| torso_state | 13 | SI | W | `TORSO_STATE` |
| joint_state | 36 | rad, rad/s | joint | `JOINT_STATE` |
| foot_contact_force | 6 | N | W | per foot, the sum of its contacts' force magnitudes |
| joint_torque | 18 | N*m | joint | actuation torques (after limits) |
| generator_state | 93 | SI | W | the movement generator's state, `GENERATOR_STATE` |
| episode_sums | 4 | SI | - | the evaluator's sums, `EPISODE_SUMS` |
| contact_stats | 5 | SI | - | `CONTACT_STATS` |
| terrain_estimate | 5 | - | - | p(preset) under the torso, PRESET_NAMES order |
| active_policy | 1 | - | - | index (PRESET_NAMES) of the policy a switcher feeds the networks |
| policy_parameters | abstract | - | - | numpy array: the parameter vector a switcher feeds the networks |
| heightmap | abstract | m | W | `hexdrake.world.heightmap.Heightmap` |
| point_cloud | abstract | m | W | numpy array (N, 3) |

Legs are ordered `hexdrake.robot.hexapod.LEG_NAMES` (lf lm lr rf rm rr) in every
six-leg vector.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, InputPort, LeafSystem, OutputPort

from hexdrake.contract.layout import Field, Layout

TORSO_STATE = Layout(
    "torso_state",
    Field("p_WB", 3, "m", "torso origin in W"),
    Field("quat_WB", 4, "-", "torso orientation, unit quaternion [w, x, y, z]"),
    Field("v_WB", 3, "m/s", "torso linear velocity in W"),
    Field("w_WB", 3, "rad/s", "torso angular velocity in W"),
)

JOINT_STATE = Layout(
    "joint_state",
    Field("q", 18, "rad", "joint angles, leg-major"),
    Field("v", 18, "rad/s", "joint velocities, leg-major"),
)

GENERATOR_STATE = Layout(
    "generator_state",
    Field("torso_plan", 6, "m, rad", "planned torso [x, y, z, roll, pitch, yaw] in W"),
    Field("feet", 18, "m", "commanded foot points in W, leg-major xyz"),
    Field("targets", 18, "m", "foot targets t_i in W (Eq. 2.3-2.5)"),
    Field("phase", 6, "-", "1 swing, 0 stance"),
    Field("swing_subphase", 6, "-", "0 lift, 1 translate, 2 place (Algorithm 2)"),
    Field("stuck", 6, "-", "1 stuck (Section 2.1.4)"),
    Field("distance", 6, "m", "abs(foot - target)"),
    Field("lift_ground", 6, "m", "terrain height h_t of Eq. 2.2 sampled when the lift began"),
    Field("normal", 3, "-", "surface normal, unit (Eq. 2.6-2.7)"),
    Field("q_target", 18, "rad", "joint targets"),
)

EPISODE_SUMS = Layout(
    "episode_sums",
    Field("d", 1, "m", "x_S - x_1 along W's x"),
    Field("acc_sum", 1, "m^2/s^4", "sum of squared torso accelerations (Eq. 2.28)"),
    Field("power_sum", 1, "N*m*s", "sum of abs(torque) dt (Eq. 2.29)"),
    Field("samples", 1, "-", "S, the number of samples taken"),
)

CONTACT_STATS = Layout(
    "contact_stats",
    Field("slip_per_stance", 1, "m", "mean horizontal foot travel per stance"),
    Field("stances", 1, "-", "completed stances"),
    Field("mean_penetration", 1, "m", "mean depth of the foot sphere below the exact surface"),
    Field("max_penetration", 1, "m", "maximum of that depth"),
    Field("feet_in_contact", 1, "-", "mean number of feet in contact per sample"),
)


@dataclass(frozen=True)
class Signal:
    """One entry of the contract; `size` None marks an abstract (non-vector) signal."""

    name: str
    size: int | None
    unit: str
    frame: str
    meaning: str
    model: Callable[[], Any] | None = None  # a default value for abstract signals


SIGNALS: dict[str, Signal] = {
    s.name: s
    for s in (
        Signal("command", 3, "-", "torso yaw frame", "[dx, dy, turn], Table 2.1"),
        Signal("operator_command", 3, "-", "torso yaw frame", "the walk's command before course following"),
        Signal("gait_phase", 6, "-", "-", "per leg, > 0.5 swing"),
        Signal("torso_height_offset", 1, "m", "W", "h_i of Eq. 2.1"),
        Signal("leg_lift_offset", 6, "m", "W", "h_i of Eq. 2.2"),
        Signal("joint_position_target", 18, "rad", "joint", "leg-major joint targets"),
        Signal("torso_state", TORSO_STATE.size, "SI", "W", "TORSO_STATE"),
        Signal("joint_state", JOINT_STATE.size, "rad, rad/s", "joint", "JOINT_STATE"),
        Signal("foot_contact_force", 6, "N", "W", "per foot, the sum of its contacts' force magnitudes"),
        Signal("joint_torque", 18, "N*m", "joint", "actuation torques"),
        Signal("generator_state", GENERATOR_STATE.size, "SI", "W", "GENERATOR_STATE"),
        Signal("episode_sums", EPISODE_SUMS.size, "SI", "-", "EPISODE_SUMS"),
        Signal("contact_stats", CONTACT_STATS.size, "SI", "-", "CONTACT_STATS"),
        Signal("terrain_estimate", 5, "-", "-", "p(preset) under the torso, PRESET_NAMES order"),
        Signal("active_policy", 1, "-", "-", "index (PRESET_NAMES) of the policy a switcher feeds the networks"),
        Signal(
            "policy_parameters",
            None,
            "-",
            "-",
            "the parameter vector a switcher feeds the networks",
            lambda: np.zeros(0),
        ),
        Signal("heightmap", None, "m", "W", "Heightmap (hexdrake.world.heightmap; its systems pass the model value)"),
        Signal("point_cloud", None, "m", "W", "(N, 3) points", lambda: np.zeros((1, 3))),
    )
}

#: The ports every physics backend provides (hexdrake.physics.config.PhysicsBlock).
PHYSICS_INPUTS: tuple[str, ...] = ("joint_position_target",)
PHYSICS_OUTPUTS: tuple[str, ...] = ("torso_state", "joint_state", "foot_contact_force", "joint_torque")


def signal(name: str) -> Signal:
    if name not in SIGNALS:
        raise KeyError(f"unknown signal {name!r}; the contract has {sorted(SIGNALS)}")
    return SIGNALS[name]


def model_value(name: str, model: Callable[[], Any] | None = None) -> AbstractValue:
    """The abstract model value of signal `name`: `model()` if given, else the contract's default."""
    s = signal(name)
    make = model if model is not None else s.model
    if make is None:
        raise ValueError(f"{name}: an abstract signal without a default model value; pass `model`")
    return AbstractValue.Make(make())


def declare_input(system: LeafSystem, name: str, model: Callable[[], Any] | None = None) -> InputPort:
    """Declares the input port `name` with the contract's size (or abstract model value, `model` if given)."""
    s = signal(name)
    if s.size is None:
        return system.DeclareAbstractInputPort(name, model_value(name, model))
    return system.DeclareVectorInputPort(name, s.size)


def declare_output(system: LeafSystem, name: str, calc: Callable, prerequisites: set | None = None) -> OutputPort:
    """Declares the vector output `name` (contract size) computed by `calc(context, output)`."""
    s = signal(name)
    if s.size is None:
        raise ValueError(f"{name} is abstract; declare it with DeclareAbstractOutputPort")
    if prerequisites is None:
        return system.DeclareVectorOutputPort(name, s.size, calc)
    return system.DeclareVectorOutputPort(name, s.size, calc, prerequisites_of_calc=prerequisites)


def eval_vector(port: InputPort | OutputPort, context: Context) -> np.ndarray:
    """The value of a vector port as a numpy array (pydrake's stubs type `Eval` as `object`)."""
    return cast(np.ndarray, port.Eval(context))
