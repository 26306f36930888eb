"""The movement generator (thesis Section 2.1, Algorithms 1-2) as a Drake LeafSystem.

A thin shell around `hexdrake.control.stages.MovementStep`: every `period` s one
discrete update reads the inputs and writes the next state.

Ports (sizes, units and frames from hexdrake.contract.signals)
  inputs
    command (3)              [dx, dy, turn], Table 2.1, in the torso's yaw frame.
    gait_phase (6)           per leg, > 0.5 = swing, else stance.
    torso_height_offset (1)  m, h_i of Eq. 2.1.
    leg_lift_offset (6)      m, h_i of Eq. 2.2 per leg.
    heightmap                abstract `Heightmap`.
    torso_state (13)         measured, TORSO_STATE.
    joint_state (36)         measured, JOINT_STATE (read by the feedbacks "joint_fk" and
                             "joint_fk_stance").
  outputs
    joint_position_target (18)  rad, leg-major.
    generator_state (93)        the whole discrete state, GENERATOR_STATE.
    gait_phase_state (6), stuck (6), distance_to_target (6) m,
    surface_normal (3), foot_target_W (18) m, foot_W (18) m, torso_plan (6):
    slices of the state, for plots and inspection.
"""

from __future__ import annotations

import functools

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem, OutputPort

from hexdrake.contract.signals import GENERATOR_STATE, declare_input, declare_output, eval_vector
from hexdrake.control.movement import GeneratorConfig, initial_state
from hexdrake.control.stages import MovementStep
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.perception import declare_heightmap_input, eval_heightmap

#: Extra outputs: (port name, GENERATOR_STATE field).
_STATE_SLICE_OUTPUTS = (
    ("gait_phase_state", "phase"),
    ("stuck", "stuck"),
    ("distance_to_target", "distance"),
    ("surface_normal", "normal"),
    ("foot_target_W", "targets"),
    ("foot_W", "feet"),
    ("torso_plan", "torso_plan"),
)


class MovementGenerator(LeafSystem):
    """Algorithms 1-2 of the thesis; see the module docstring for ports and hexdrake.control.stages for the steps."""

    def __init__(self, params: HexapodParams, config: GeneratorConfig):
        super().__init__()
        self.params = params
        self.config = config
        self._step = MovementStep(params, config)
        self.command_port = declare_input(self, "command")
        self.gait_phase_port = declare_input(self, "gait_phase")
        self.torso_height_offset_port = declare_input(self, "torso_height_offset")
        self.leg_lift_offset_port = declare_input(self, "leg_lift_offset")
        self.heightmap_port = declare_heightmap_input(self)
        self.torso_state_port = declare_input(self, "torso_state")
        self.joint_state_port = declare_input(self, "joint_state")  # read by the "joint_fk" feedbacks only
        self._state_index = self.DeclareDiscreteState(initial_state(params, 0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._update)
        self.generator_state_port = self.DeclareStateOutputPort("generator_state", self._state_index)
        self.joint_target_port = self._slice_output("joint_position_target", GENERATOR_STATE.q_target)
        for name, field in _STATE_SLICE_OUTPUTS:
            self._slice_output(name, GENERATOR_STATE.slice(field))

    def _slice_output(self, name: str, where: slice) -> OutputPort:
        # A method, not a closure, so that bench/callback_timer.py times it with the other callbacks.
        calc = functools.partial(self._calc_slice, where)
        if name == "joint_position_target":
            return declare_output(self, name, calc, {self.xd_ticket()})
        return self.DeclareVectorOutputPort(
            name, where.stop - where.start, calc, prerequisites_of_calc={self.xd_ticket()}
        )

    def _calc_slice(self, where: slice, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state_index).value()[where])

    def set_initial_state(
        self,
        context: Context,
        ground: float,
        xy_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0),
        feet_B: np.ndarray | None = None,
    ) -> None:
        context.SetDiscreteState(self._state_index, initial_state(self.params, ground, xy_yaw, feet_B))

    def step_inputs(self, context: Context) -> tuple[tuple, np.ndarray | None]:
        """What a step reads: (command, gait phase, torso height offset, leg lift offsets, heightmap, torso state)
        and the joint state (None where the feedback does not read it)."""
        inputs = (
            eval_vector(self.command_port, context),
            eval_vector(self.gait_phase_port, context),
            float(eval_vector(self.torso_height_offset_port, context)[0]),
            eval_vector(self.leg_lift_offset_port, context),
            eval_heightmap(self.heightmap_port, context),
            eval_vector(self.torso_state_port, context),
        )
        return inputs, eval_vector(self.joint_state_port, context) if self._step.needs_joint_state else None

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._state_index).value()
        inputs, joint_state = self.step_inputs(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(self._step.step(x, *inputs, joint_state))
