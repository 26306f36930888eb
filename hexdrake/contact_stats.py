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
output contact_stats (5) [mean slip per stance (m), stances, mean penetration (m),
max penetration (m), mean feet in contact].
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hexdrake.hexapod import HexapodParams
from hexdrake.kinematics import forward_kinematics
from hexdrake.movement import quaternion_to_rpy, torso_rotation
from hexdrake.terrain import Terrain

# State: previous foot xy (12), previous contact (6), open-stance slip (6), totals.
_PREV_XY, _PREV_CONTACT, _OPEN_SLIP = slice(0, 12), slice(12, 18), slice(18, 24)
_SLIP_TOTAL, _STANCES, _PEN_SUM, _PEN_MAX, _PEN_COUNT, _CONTACT_SUM, _SAMPLES = range(24, 31)
_SIZE = 31


class ContactStatistics(LeafSystem):
    """See the module docstring."""

    def __init__(self, params: HexapodParams, terrain: Terrain, period: float, contact_force: float = 1.0):
        super().__init__()
        self.params = params
        self.terrain = terrain
        self.contact_force = contact_force
        self.torso_state_port = self.DeclareVectorInputPort("torso_state", 13)
        self.joint_state_port = self.DeclareVectorInputPort("joint_state", 36)
        self.foot_contact_force_port = self.DeclareVectorInputPort("foot_contact_force", 6)
        self._state_index = self.DeclareDiscreteState(_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("contact_stats", 5, self._calc, prerequisites_of_calc={self.xd_ticket()})

    def feet_W(self, torso_state: np.ndarray, joint_state: np.ndarray) -> np.ndarray:
        roll, pitch, yaw = quaternion_to_rpy(torso_state[3:7])
        feet_B = forward_kinematics(self.params, joint_state[:18].reshape(6, 3))
        return feet_B @ torso_rotation(roll, pitch, yaw).T + torso_state[0:3]

    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state_index).value().copy()
        feet = self.feet_W(self.torso_state_port.Eval(context), self.joint_state_port.Eval(context))
        contact = self.foot_contact_force_port.Eval(context) > self.contact_force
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

    def _calc(self, context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state_index).value()
        stances = x[_STANCES]
        output.SetFromVector([x[_SLIP_TOTAL] / stances if stances else 0.0, stances,
                              x[_PEN_SUM] / x[_PEN_COUNT] if x[_PEN_COUNT] else 0.0, x[_PEN_MAX],
                              x[_CONTACT_SUM] / x[_SAMPLES] if x[_SAMPLES] else 0.0])
