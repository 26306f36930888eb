"""Switching between trained policies on a mixed course: which parameter vector the networks run.

A switched walk carries a bank of parameter vectors, one per preset a policy was trained on, all of one policy
(the same networks): the diagram's parameter vector is the bank, concatenated in the order of `presets`. The
switcher feeds the networks the active entry through `policy_parameters` and changes it with hysteresis, at a
safe gait moment:

  * a candidate is the bank's preset of highest estimated probability, if that probability is at least
    `enter_probability` and it is not the active one;
  * it must stay the candidate for `hold_seconds` (a new candidate restarts the count) -- no chatter where the
    estimate wavers at a boundary;
  * the switch then waits for a stance change: a tick at which some leg's phase (the generator's, 1 swing, 0
    stance) differs from the tick before, so that no leg changes its plan half way through a swing it began under
    the other policy's gait or lift.

The walk starts on the `initial` entry (the start pad is flat ground, so "flat" where the bank has it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem, NumericParameterIndex

from hexdrake.common.limits import check_number
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.contract.signals import GENERATOR_STATE, declare_input, declare_output, eval_vector

SWITCH_ESTIMATORS: tuple[str, ...] = ("classifier", "oracle")

# The tracking state group: [candidate (-1 none), candidate held (s), time of the last switch (s, -1 none),
# phase at the last tick (6)]. The active entry is a group of its own, so that the networks' parameters (which
# depend on it alone) are computed again only when it changes, not at every tick.
_CANDIDATE, _HELD, _LAST_SWITCH = 0, 1, 2
_PHASE = slice(3, 9)


@dataclass
class SwitchConfig:
    """A switched walk (hexdrake.control.switcher).

    presets: the bank's presets, in the order of the parameter vector's blocks (each once, of PRESET_NAMES);
    estimator: "classifier" (hexdrake.world.terrain_estimator, from the heightmap) or "oracle" (the course's
      true segment under the torso);
    classifier: path of the fitted classifier file (hexdrake.world.terrain_classifier);
    enter_probability, hold_seconds: the hysteresis (module docstring).
    """

    presets: list[str] = field(default_factory=lambda: list(PRESET_NAMES))
    estimator: str = "classifier"
    classifier: str = "models/estimator/terrain_classifier.npz"
    enter_probability: float = 0.7
    hold_seconds: float = 0.3

    def __post_init__(self) -> None:
        if not isinstance(self.presets, list) or not self.presets or any(p not in PRESET_NAMES for p in self.presets):
            raise ValueError(f"switch.presets: {self.presets!r} must be a non-empty list of {list(PRESET_NAMES)}")
        if len(set(self.presets)) != len(self.presets):
            raise ValueError(f"switch.presets: {self.presets} names a preset twice")
        if self.estimator not in SWITCH_ESTIMATORS:
            raise ValueError(f"switch.estimator: {self.estimator!r} is not one of {list(SWITCH_ESTIMATORS)}")
        check_number("switch.enter_probability", self.enter_probability, 0.0, 1.0, low_open=True)
        check_number("switch.hold_seconds", self.hold_seconds, 0.0, 10.0)

    def initial(self) -> int:
        """The bank index the walk starts on: "flat" where the bank has it, else its first entry."""
        return self.presets.index("flat") if "flat" in self.presets else 0


class PolicySwitcher(LeafSystem):
    """Feeds the networks one parameter vector of a bank, switched by the terrain estimate (module docstring).

    Input  terrain_estimate (5, PRESET_NAMES order), generator_state (GENERATOR_STATE; its phase field).
    Output policy_parameters (abstract numpy array (n,): the active entry of the bank);
           active_policy (1): the active entry's preset as an index into PRESET_NAMES.
    Numeric parameter: the bank, (len(presets) * n,), entry k at [k n, (k + 1) n).
    Discrete state, two groups updated every `period` s: the active bank index (1); and [candidate (-1 none),
      candidate held (s), time of the last switch (s, -1 none), each leg's phase at the last tick (6)].
    """

    def __init__(self, config: SwitchConfig, entry_size: int, period: float):
        super().__init__()
        self.config = config
        self.entry_size = int(entry_size)
        self.period = period
        self.presets: Sequence[str] = tuple(config.presets)
        self._preset_index = np.array([PRESET_NAMES.index(p) for p in self.presets], dtype=np.int64)
        self.bank_index = self.DeclareNumericParameter(BasicVector(np.zeros(len(self.presets) * self.entry_size)))
        self._active_index = self.DeclareDiscreteState(np.array([float(config.initial())]))
        tracking = np.zeros(9)
        tracking[_CANDIDATE], tracking[_LAST_SWITCH] = -1.0, -1.0
        self._tracking_index = self.DeclareDiscreteState(tracking)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.terrain_estimate_port = declare_input(self, "terrain_estimate")
        self.generator_state_port = declare_input(self, "generator_state")
        active_ticket = {self.discrete_state_ticket(self._active_index)}
        bank_ticket = self.numeric_parameter_ticket(NumericParameterIndex(self.bank_index))
        self.policy_parameters_port = self.DeclareAbstractOutputPort(
            "policy_parameters",
            lambda: AbstractValue.Make(np.zeros(self.entry_size)),
            self._parameters,
            prerequisites_of_calc=active_ticket | {bank_ticket},
        )
        self.active_policy_port = declare_output(self, "active_policy", self._active, active_ticket)

    def bank(self, context: Context) -> np.ndarray:
        return cast(np.ndarray, context.get_numeric_parameter(self.bank_index).value())

    def set_bank(self, context: Context, bank: np.ndarray) -> None:
        bank = np.asarray(bank, dtype=float)
        if bank.shape != (len(self.presets) * self.entry_size,):
            raise ValueError(
                f"policy switcher: expected {len(self.presets)} x {self.entry_size} parameters, got {bank.shape}"
            )
        context.get_mutable_numeric_parameter(self.bank_index).SetFromVector(bank)

    def last_switch(self, context: Context) -> float:
        """The time (s) of the last switch, -1 before any."""
        return float(context.get_discrete_state(self._tracking_index).get_value()[_LAST_SWITCH])

    def _active_entry(self, context: Context) -> int:
        return int(context.get_discrete_state(self._active_index).get_value()[0])

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = context.get_discrete_state(self._tracking_index).get_value().copy()
        active = self._active_entry(context)
        estimate = eval_vector(self.terrain_estimate_port, context)
        phase = eval_vector(self.generator_state_port, context)[GENERATOR_STATE.phase]
        in_bank = estimate[self._preset_index]
        best = int(np.argmax(in_bank))
        if best != active and in_bank[best] >= self.config.enter_probability:
            if best == int(state[_CANDIDATE]):
                state[_HELD] += self.period
            else:
                state[_CANDIDATE], state[_HELD] = best, 0.0
        else:
            state[_CANDIDATE], state[_HELD] = -1.0, 0.0
        stance_change = bool(np.any(phase != state[_PHASE])) and context.get_time() > 0.0
        if state[_CANDIDATE] >= 0 and state[_HELD] >= self.config.hold_seconds - 1e-9 and stance_change:
            active = int(state[_CANDIDATE])
            state[_LAST_SWITCH] = context.get_time()
            state[_CANDIDATE], state[_HELD] = -1.0, 0.0
        state[_PHASE] = phase
        discrete_state.get_mutable_vector(self._tracking_index).SetFromVector(state)
        discrete_state.get_mutable_vector(self._active_index).SetFromVector([float(active)])

    def _parameters(self, context: Context, output: AbstractValue) -> None:
        active, n = self._active_entry(context), self.entry_size
        output.set_value(self.bank(context)[active * n : (active + 1) * n].copy())

    def _active(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector([float(self._preset_index[self._active_entry(context)])])
