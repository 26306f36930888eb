"""Engine-neutral contact statistics: foot slip per stance, penetration, contacts per step.

Sampled every `period` s from the physics ports every backend provides
(torso_state, joint_state, foot_contact_force), so Drake and Bullet are
measured the same way. Foot points come from forward kinematics of the
measured joints and torso pose.

  a foot is "in contact" when its contact force exceeds `contact_force` N;
  slip: the horizontal distance a foot's point travels while in contact,
    summed per stance (a run of in-contact samples) and averaged over stances (m);
  penetration: terrain height + foot radius - foot-point height while in
    contact, i.e. how far the foot sphere sinks below the exact surface (m);
    its mean and maximum;
  contacts per step: the mean number of feet in contact per sample.

Ports: inputs torso_state (13), joint_state (36), foot_contact_force (6);
output contact_stats (5) `CONTACT_STATS` [mean slip per stance (m), stances, mean penetration (m),
max penetration (m), mean feet in contact]. Discrete state: `STATISTICS_STATE`.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from hexdrake.contract.frames import matmul_in_order, quaternion_to_rpy, rpy_to_rotation
from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import JOINT_STATE, TORSO_STATE, declare_input, declare_output, eval_vector
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.robot.kinematics import forward_kinematics
from hexdrake.world.terrain import Terrain

STATISTICS_STATE = Layout(
    "contact_statistics_state",
    Field("prev_xy", 12, "m", "previous sample's foot xy, leg-major"),
    Field("prev_contact", 6, "-", "previous sample's contacts"),
    Field("open_slip", 6, "m", "slip of each open stance so far"),
    Field("slip_total", 1, "m", "slip of completed stances"),
    Field("stances", 1, "-", "completed stances"),
    Field("penetration_sum", 1, "m", "sum of in-contact depths"),
    Field("penetration_max", 1, "m", "largest depth"),
    Field("penetration_count", 1, "-", "in-contact samples"),
    Field("contact_sum", 1, "-", "sum of feet in contact"),
    Field("samples", 1, "-", "samples taken"),
)
_L = STATISTICS_STATE
_PREV_XY, _PREV_CONTACT, _OPEN_SLIP = _L.prev_xy, _L.prev_contact, _L.open_slip
_SLIP_TOTAL, _STANCES, _PEN_SUM, _PEN_MAX, _PEN_COUNT, _CONTACT_SUM, _SAMPLES = (
    _L.index(n)
    for n in (
        "slip_total",
        "stances",
        "penetration_sum",
        "penetration_max",
        "penetration_count",
        "contact_sum",
        "samples",
    )
)


class ContactStatistics(LeafSystem):
    """See the module docstring."""

    def __init__(self, params: HexapodParams, terrain: Terrain, period: float, contact_force: float = 1.0):
        super().__init__()
        self.params = params
        self.terrain = terrain
        self.contact_force = contact_force
        self.torso_state_port = declare_input(self, "torso_state")
        self.joint_state_port = declare_input(self, "joint_state")
        self.foot_contact_force_port = declare_input(self, "foot_contact_force")
        self._state_index = self.DeclareDiscreteState(STATISTICS_STATE.size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        declare_output(self, "contact_stats", self._calc, {self.xd_ticket()})

    def feet_W(self, torso_state: np.ndarray, joint_state: np.ndarray) -> np.ndarray:
        roll, pitch, yaw = quaternion_to_rpy(torso_state[TORSO_STATE.quat_WB])
        feet_B = forward_kinematics(self.params, joint_state[JOINT_STATE.q].reshape(6, 3))
        return matmul_in_order(feet_B, rpy_to_rotation(roll, pitch, yaw).T) + torso_state[TORSO_STATE.p_WB]

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._state_index).value().copy()
        feet = self.feet_W(eval_vector(self.torso_state_port, context), eval_vector(self.joint_state_port, context))
        contact = eval_vector(self.foot_contact_force_port, context) > self.contact_force
        prev_contact = x[_PREV_CONTACT] > 0.5
        prev_xy = x[_PREV_XY].reshape(6, 2)
        started = x[_SAMPLES] > 0
        moved = np.hypot(*(feet[:, :2] - prev_xy).T)
        open_slip = x[_OPEN_SLIP].copy()
        continuing = contact & prev_contact & started
        ended = prev_contact & ~contact & started
        x[_SLIP_TOTAL] += open_slip[ended].sum()
        x[_STANCES] += ended.sum()
        x[_OPEN_SLIP] = np.where(continuing, open_slip + moved, 0.0)
        if contact.any():
            surface = self.terrain.height_at(feet[contact, :2]) + self.params.foot_radius
            depth = np.maximum(surface - feet[contact, 2], 0.0)
            x[_PEN_SUM] += depth.sum()
            x[_PEN_MAX] = max(x[_PEN_MAX], float(depth.max()))
            x[_PEN_COUNT] += contact.sum()
        x[_CONTACT_SUM] += contact.sum()
        x[_SAMPLES] += 1
        x[_PREV_XY] = feet[:, :2].ravel()
        x[_PREV_CONTACT] = contact
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(x)

    def _calc(self, context: Context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state_index).value()
        stances = x[_STANCES]
        output.SetFromVector(
            [
                x[_SLIP_TOTAL] / stances if stances else 0.0,
                stances,
                x[_PEN_SUM] / x[_PEN_COUNT] if x[_PEN_COUNT] else 0.0,
                x[_PEN_MAX],
                x[_CONTACT_SUM] / x[_SAMPLES] if x[_SAMPLES] else 0.0,
            ]
        )
