"""The hand-designed tripod controller of the structured algorithm (Section 2.3.2, Algorithm 4)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hexdrake.contract.signals import GENERATOR_STATE, declare_input, declare_output, eval_vector
from hexdrake.control.movement import SWING_PLACE
from hexdrake.robot.hexapod import TRIPOD_GROUPS

_NO_FORCE = np.zeros(6)


class TripodController(LeafSystem):
    """Gait phases of a tripod gait, and the default torso and lift heights.

    Algorithm 4, evaluated in order on the generator's current phases:
      1. if group 1 is all in stance and a group-2 leg is stuck, group 2 swings;
      2. if group 2 is all in stance and a group-1 leg is stuck, group 1 swings
         (rule 1 having already acted, both groups never lift at once);
      3. a leg within `stance_threshold` of its target goes to stance.
    One addition: a swinging foot that is being placed and already carries
    more than `touchdown_force` goes to stance (it landed early on higher
    ground), so a foot pressing on an obstacle cannot hold the gait forever.

    Inputs
      generator_state (93)     the movement generator's state (GENERATOR_STATE).
      foot_contact_force (6)   N, per foot.
    Outputs
      gait_phase (6)           1 swing, 0 stance.
      torso_height_offset (1)  m, always 0 (the default height).
      leg_lift_offset (6)      m, always 0 (the default lift).
    """

    def __init__(self, stance_threshold: float = 0.005, touchdown_force: float = 1.0):
        super().__init__()
        self.stance_threshold = stance_threshold
        self.touchdown_force = touchdown_force
        self._groups = [np.array(g) for g in TRIPOD_GROUPS]
        self.generator_state_port = declare_input(self, "generator_state")
        self.foot_contact_force_port = declare_input(self, "foot_contact_force")
        self.gait_phase_port = declare_output(self, "gait_phase", self._calc_phase)
        declare_output(self, "torso_height_offset", lambda c, o: o.SetFromVector([0.0]), {self.nothing_ticket()})
        declare_output(self, "leg_lift_offset", lambda c, o: o.SetFromVector(np.zeros(6)), {self.nothing_ticket()})

    def decide(self, generator_state: np.ndarray, foot_force: np.ndarray) -> np.ndarray:
        L = GENERATOR_STATE
        swinging = generator_state[L.phase] > 0.5
        phase = swinging.copy()
        stuck = generator_state[L.stuck] > 0.5
        g1, g2 = self._groups
        if not phase[g1].any() and stuck[g2].any():
            phase[g2] = True
        if not phase[g2].any() and stuck[g1].any():
            phase[g1] = True
        arrived = generator_state[L.distance] < self.stance_threshold
        landed = (generator_state[L.swing_subphase] == SWING_PLACE) & (foot_force > self.touchdown_force)
        phase[arrived | (swinging & landed)] = False
        return phase.astype(float)

    def _calc_phase(self, context, output: BasicVector) -> None:
        state = eval_vector(self.generator_state_port, context)
        L = GENERATOR_STATE
        # The foot forces matter only to a foot being placed; reading them makes the plant compute its
        # ContactResults, so they are read only when some foot is in that sub-phase (the same decisions).
        placing = np.any((state[L.phase] > 0.5) & (state[L.swing_subphase] == SWING_PLACE))
        force = eval_vector(self.foot_contact_force_port, context) if placing else _NO_FORCE
        output.SetFromVector(self.decide(state, force))
