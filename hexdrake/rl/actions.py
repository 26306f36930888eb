"""What an agent's action is: LUA's 18 joint targets, or what the GP, TH and LH networks output.

`ActionSource` is a LeafSystem that provides the signals of one action space from an action
held as a numeric parameter of its context (the environment sets it before each step), so the
walking diagram is built unchanged around it (`build_walking_diagram(..., extra_systems=...)`):

  "lua"  action (18) in [-1, 1], joint-major per leg (lf, lm, lr, rf, rm, rr; coxa, femur,
         tibia): joint_position_target = clip(q_nominal + lua_range * a, joint limits) rad --
         the EndToEndNetwork's output map (Section 2.3.3) with its clip to +-lua_range
         replaced by the box [-1, 1]. The plant's step at the start of the env step reads it:
         the timing of the network, whose latched target is read by the next step (an agent
         that repeats the network's decisions, holding q_nominal on the first step as the
         network does, walks the network's episode exactly);
  "lsa"  action (13) in [-1, 1] = `LSA_ACTION`:
           gait  (6)  leg i swings when a_i > 0 (the GP network's decision, Table 2.4);
           torso (1)  torso-height offset h = th_range * a (m, Eq. 2.1);
           lift  (6)  leg-lift offsets h_i = lo + (a_i + 1) / 2 * (hi - lo) (m, Eq. 2.2),
                      [lo, hi] = lh_range;
         fed to the movement generator as gait_phase, torso_height_offset and leg_lift_offset.

Ports: no inputs; outputs joint_position_target (18) rad ("lua"), or gait_phase (6),
torso_height_offset (1) m and leg_lift_offset (6) m ("lsa"). Numeric parameter: the action.
"""

from __future__ import annotations

from typing import Literal, cast

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import declare_output
from hexdrake.control.networks import NetworkConfig
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics

ActionKind = Literal["lua", "lsa"]
ACTION_KINDS: tuple[str, ...] = ("lua", "lsa")

LSA_ACTION = Layout(
    "lsa_action",
    Field("gait", 6, "-", "swing when > 0, one per leg (lf, lm, lr, rf, rm, rr)"),
    Field("torso", 1, "th_range", "torso-height offset"),
    Field("lift", 6, "-", "leg-lift offsets, -1 at lh_range[0], +1 at lh_range[1]"),
)
LUA_ACTION_SIZE = 18


def action_size(kind: str) -> int:
    if kind not in ACTION_KINDS:
        raise ValueError(f"action: {kind!r} is not one of {list(ACTION_KINDS)}")
    return LUA_ACTION_SIZE if kind == "lua" else LSA_ACTION.size


def neutral_action(kind: str, network: NetworkConfig) -> np.ndarray:
    """The action that changes nothing: LUA's nominal joints; LSA's stance everywhere, no offsets."""
    if kind == "lua":
        return np.zeros(LUA_ACTION_SIZE)
    a = np.zeros(LSA_ACTION.size)
    a[LSA_ACTION.gait] = -1.0
    lo, hi = network.lh_range
    a[LSA_ACTION.lift] = -1.0 + 2.0 * (0.0 - lo) / (hi - lo)  # the offset 0 m
    return a


class ActionSource(LeafSystem):
    """The action space `kind` as diagram signals (see the module docstring for the maps and ports)."""

    def __init__(self, kind: str, params: HexapodParams, network: NetworkConfig):
        super().__init__()
        self.kind = kind
        self.size = action_size(kind)
        self.network = network
        self.action_index = self.DeclareNumericParameter(BasicVector(neutral_action(kind, network)))
        if kind == "lua":
            self.q_nominal = analytic_inverse_kinematics(params, params.nominal_feet_B()).ravel()
            self.lower, self.upper = np.tile(params.joint_lower, 6), np.tile(params.joint_upper, 6)
            declare_output(self, "joint_position_target", self._joint_targets)
        else:
            declare_output(self, "gait_phase", self._gait_phase)
            declare_output(self, "torso_height_offset", self._torso_height_offset)
            declare_output(self, "leg_lift_offset", self._leg_lift_offset)

    def set_action(self, context: Context, action: np.ndarray) -> None:
        """Holds `action` (clipped to [-1, 1]) until the next call; refuses (ValueError) anything but `size` finite
        real numbers, before it reaches the diagram."""
        raw = np.asarray(action)
        if raw.dtype.kind not in "biuf":
            raise ValueError(
                f"action: expected {self.size} real numbers for action space {self.kind!r}, got dtype {raw.dtype}"
            )
        a = raw.astype(float).ravel()
        if a.shape != (self.size,):
            raise ValueError(f"action: expected {self.size} values for action space {self.kind!r}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(
                f"action: entries {np.flatnonzero(~np.isfinite(a)).tolist()} are NaN or infinite; "
                "expected finite numbers in [-1, 1]"
            )
        a = np.clip(a, -1.0, 1.0)
        context.get_mutable_numeric_parameter(self.action_index).SetFromVector(a)

    def _action(self, context: Context) -> np.ndarray:
        return cast(np.ndarray, context.get_numeric_parameter(self.action_index).value())

    def _joint_targets(self, context: Context, output: BasicVector) -> None:
        q = self.q_nominal + self.network.lua_range * self._action(context)
        output.SetFromVector(np.clip(q, self.lower, self.upper))

    def _gait_phase(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector((self._action(context)[LSA_ACTION.gait] > 0).astype(float))

    def _torso_height_offset(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.network.th_range * self._action(context)[LSA_ACTION.torso])

    def _leg_lift_offset(self, context: Context, output: BasicVector) -> None:
        lo, hi = self.network.lh_range
        output.SetFromVector(lo + (self._action(context)[LSA_ACTION.lift] + 1.0) / 2.0 * (hi - lo))
