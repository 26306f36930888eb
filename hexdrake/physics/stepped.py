"""The Drake side of an external physics engine: a LeafSystem that steps it in a discrete update.

Bullet and MuJoCo keep their own state inside the engine. `SteppedPhysics`
gives such an engine the physics block's ports and Drake's semantics:

  every `time_step` a periodic discrete update applies the joint targets,
  steps the engine once (`_step`) and stores what the rest of the diagram reads
  in the discrete state, so the outputs are ordinary state outputs;
  if the context's state is not what this system last wrote (a reset from a
  clean clone, a new context, `set_standing_state`), the engine is first put
  into that state (`_restore`), so episodes restart cleanly like Drake's.

Ports (as hexdrake.physics.drake_plant):
  input  joint_position_target (18) rad
  output torso_state (13), joint_state (36), foot_contact_force (6) N, joint_torque (18) N*m
Discrete state: `STEPPED_STATE`, the four outputs stacked in PHYSICS_OUTPUTS order.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import JOINT_STATE, PHYSICS_OUTPUTS, SIGNALS, TORSO_STATE, declare_input, declare_output
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics

#: The discrete state: the physics outputs of the contract, in PHYSICS_OUTPUTS order.
STEPPED_STATE = Layout(
    "stepped_state", *(Field(name, int(SIGNALS[name].size or 0), SIGNALS[name].unit) for name in PHYSICS_OUTPUTS)
)


class SteppedPhysics(LeafSystem):
    """See the module docstring; subclasses implement `_restore` and `_step`."""

    def __init__(self, params: HexapodParams, time_step: float):
        super().__init__()
        self.params = params
        self.time_step = time_step
        self.joint_target_port = declare_input(self, "joint_position_target")
        self._state_index = self.DeclareDiscreteState(self.standing_state(0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        for name in PHYSICS_OUTPUTS:
            self._slice_output(name, STEPPED_STATE.slice(name))
        self._last_written: np.ndarray | None = None

    @property
    def system(self) -> SteppedPhysics:
        return self

    @property
    def has_scene_graph(self) -> bool:
        return False

    def _slice_output(self, name: str, where: slice) -> None:
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(context.get_discrete_state(self._state_index).value()[where])

        declare_output(self, name, calc, {self.xd_ticket()})

    # ------------------------------------------------------------ state
    def standing_state(self, ground: float, drop: float = 0.003, feet_B: np.ndarray | None = None) -> np.ndarray:
        """The state of a stance at rest, `drop` m above its ground: the torso `default_torso_height` above
        `ground`, the feet at `feet_B` (6, 3) m in B (default the nominal stance over flat ground)."""
        p = self.params
        x = np.zeros(STEPPED_STATE.size)
        torso, joints = x[STEPPED_STATE.torso_state], x[STEPPED_STATE.joint_state]
        torso[TORSO_STATE.p_WB] = [0.0, 0.0, ground + drop + p.default_torso_height]
        torso[TORSO_STATE.quat_WB.start] = 1.0
        joints[JOINT_STATE.q] = analytic_inverse_kinematics(p, p.nominal_feet_B() if feet_B is None else feet_B).ravel()
        return x

    def set_standing_state(
        self, root_context: Context, terrain_height: float = 0.0, feet_B: np.ndarray | None = None
    ) -> None:
        self.GetMyMutableContextFromRoot(root_context).SetDiscreteState(
            self._state_index, self.standing_state(terrain_height, feet_B=feet_B)
        )

    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state_index).value()
        if self._last_written is None or not np.array_equal(x, self._last_written):
            self._restore(x[STEPPED_STATE.torso_state], x[STEPPED_STATE.joint_state])
        new = np.empty(STEPPED_STATE.size)
        self._step(self.joint_target_port.Eval(context), new)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)
        self._last_written = new

    # ------------------------------------------------------------ the engine
    def _restore(self, torso_state: np.ndarray, joint_state: np.ndarray) -> None:
        """Puts the engine into this torso state (13) and joint state (36), at rest otherwise."""
        raise NotImplementedError

    def _step(self, joint_position_target: np.ndarray, out: np.ndarray) -> None:
        """Applies the targets (18 rad), steps the engine once and writes the new STEPPED_STATE into `out`."""
        raise NotImplementedError
