"""The hand-designed tripod controller of the structured algorithm (Section 2.3.2, Algorithm 4).

`TripodController.decide` runs the rule as one numba kernel (`placing`, `_decide`) over the six legs' scalars,
without numpy's per-call overhead on six-element arrays at every tick. The decisions are comparisons and logic:
tests/test_system_kernels.py requires the numpy oracle's phases (tests/reference/systems.py) on every tick of
real episodes.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydrake.systems.framework import BasicVector, LeafSystem

from hexdrake.contract.signals import GENERATOR_STATE, declare_input, declare_output, eval_vector
from hexdrake.control.movement import SWING_PLACE
from hexdrake.robot.hexapod import TRIPOD_GROUPS

_NO_FORCE = np.zeros(6)
_PHASE = GENERATOR_STATE.slice("phase").start
_SUBPHASE = GENERATOR_STATE.slice("swing_subphase").start
_STUCK = GENERATOR_STATE.slice("stuck").start
_DISTANCE = GENERATOR_STATE.slice("distance").start
_GROUP_OF_LEG = np.zeros(6, dtype=np.int64)
_GROUP_OF_LEG[list(TRIPOD_GROUPS[1])] = 1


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

    def _calc_phase(self, context, output: BasicVector) -> None:
        state = eval_vector(self.generator_state_port, context)
        # The foot forces matter only to a foot being placed; reading them makes the plant compute its
        # ContactResults, so they are read only when some foot is in that sub-phase (the same decisions).
        force = eval_vector(self.foot_contact_force_port, context) if placing(state) else _NO_FORCE
        output.SetFromVector(self.decide(state, force))

    def decide(self, generator_state: np.ndarray, foot_force: np.ndarray) -> np.ndarray:
        """Algorithm 4's gait phases (6,) from the generator's state (GENERATOR_STATE) and the foot forces (N)."""
        return _decide(generator_state, foot_force, self.stance_threshold, self.touchdown_force, _GROUP_OF_LEG)


@njit(cache=True)
def placing(state):
    """Whether some swinging foot is being placed (the only time Algorithm 4's touchdown rule reads forces)."""
    for leg in range(6):
        if state[_PHASE + leg] > 0.5 and state[_SUBPHASE + leg] == SWING_PLACE:
            return True
    return False


@njit(cache=True)
def _decide(state, foot_force, stance_threshold, touchdown_force, group_of_leg):
    """Algorithm 4 over the legs' scalars (group_of_leg: 0 for TRIPOD_GROUPS[0], 1 for [1])."""
    swinging_in = np.zeros(2, dtype=np.bool_)
    stuck_in = np.zeros(2, dtype=np.bool_)
    for leg in range(6):
        g = group_of_leg[leg]
        swinging_in[g] |= state[_PHASE + leg] > 0.5
        stuck_in[g] |= state[_STUCK + leg] > 0.5
    lift = np.zeros(2, dtype=np.bool_)
    if not swinging_in[0] and stuck_in[1]:
        lift[1] = True
    # Rule 2 sees rule 1's result: group 2 now swinging keeps group 1 down.
    if not (swinging_in[1] or lift[1]) and stuck_in[0]:
        lift[0] = True
    phase = np.zeros(6)
    for leg in range(6):
        swinging = state[_PHASE + leg] > 0.5
        on = swinging or lift[group_of_leg[leg]]
        arrived = state[_DISTANCE + leg] < stance_threshold
        landed = state[_SUBPHASE + leg] == SWING_PLACE and foot_force[leg] > touchdown_force
        if arrived or (swinging and landed):
            on = False
        phase[leg] = 1.0 if on else 0.0
    return phase
