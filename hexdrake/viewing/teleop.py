"""Teleoperation: the seven commands of Table 2.1 from Meshcat buttons and keys, scaled by a slider.

`MeshcatTeleop` is a LeafSystem that feeds the walking diagram's `command`
input. Every `period` s it reads Meshcat's click counters: the button whose
count rose last becomes the current command (a key press is a click of its
button, `TELEOP_KEYS`), held until another is clicked. Its output is that
command's Table 2.1 vector [dx, dy, turn] times the "command scale" slider in
[0, 1], which slows the torso's translation and turn (the generator's leg
speeds are its `speed` setting).

  output command (3)   [dx, dy, turn], |dx, dy| <= 1, turn in [-1, 1]
  discrete state       [current command index (into COMMAND_NAMES), scale,
                        click count of each button (7)]

Every value read from the page is checked: a slider value that is not a finite
number in [0, 1], or a click count that is not finite or went down, is ignored
(the last good value stays), so a malformed message cannot stop the session.

`hexdrake.simulation.live.run_teleop` drives a walking diagram live in real time
from these controls (`python -m hexdrake.walk --meshcat --teleop`).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from hexdrake.contract.commands import COMMANDS
from hexdrake.contract.signals import declare_output

COMMAND_NAMES: tuple[str, ...] = tuple(COMMANDS)
#: Keyboard shortcut of each command's button (JavaScript KeyboardEvent.code).
TELEOP_KEYS: dict[str, str] = {
    "nothing": "Space",
    "forward": "KeyW",
    "backward": "KeyS",
    "left": "KeyA",
    "right": "KeyD",
    "turn_left": "KeyQ",
    "turn_right": "KeyE",
}
SCALE_SLIDER = "command scale"


def button_name(command: str) -> str:
    return f"{command.replace('_', ' ')} ({TELEOP_KEYS[command].removeprefix('Key')})"


class MeshcatTeleop(LeafSystem):
    """The command port from Meshcat's controls (see the module docstring for ports and state)."""

    def __init__(self, meshcat: Meshcat, period: float = 0.05, initial: str = "nothing"):
        super().__init__()
        if initial not in COMMANDS:
            raise ValueError(f"initial command: {initial!r} is not one of {list(COMMAND_NAMES)}")
        self.meshcat = meshcat
        self._buttons = [button_name(c) for c in COMMAND_NAMES]
        for command, name in zip(COMMAND_NAMES, self._buttons):
            meshcat.AddButton(name, TELEOP_KEYS[command])
        meshcat.AddSlider(SCALE_SLIDER, 0.0, 1.0, 0.05, 1.0)
        x0 = np.zeros(2 + len(COMMAND_NAMES))
        x0[0], x0[1] = COMMAND_NAMES.index(initial), 1.0
        x0[2:] = [meshcat.GetButtonClicks(name) for name in self._buttons]
        self._state = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._poll)
        declare_output(self, "command", self._calc, {self.xd_ticket()})

    def _poll(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._state).value().copy()
        counts = np.array([self.meshcat.GetButtonClicks(name) for name in self._buttons], dtype=float)
        # Values come from a web page: a count that is not a finite number at least the last one is ignored.
        counts = np.where(np.isfinite(counts) & (counts >= x[2:]), counts, x[2:])
        rose = np.nonzero(counts > x[2:])[0]
        if len(rose):
            x[0] = float(rose[-1])
        scale = float(self.meshcat.GetSliderValue(SCALE_SLIDER))
        if np.isfinite(scale) and 0.0 <= scale <= 1.0:  # anything else from the page keeps the last scale
            x[1] = scale
        x[2:] = counts
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)

    def _calc(self, context: Context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state).value()
        output.SetFromVector(np.asarray(COMMANDS[COMMAND_NAMES[int(x[0])]], dtype=float) * x[1])

    def current_command(self, context: Context) -> str:
        return COMMAND_NAMES[int(self.GetMyContextFromRoot(context).get_discrete_state(self._state).value()[0])]

    def remove_controls(self) -> None:
        for name in self._buttons:
            self.meshcat.DeleteButton(name)
        self.meshcat.DeleteSlider(SCALE_SLIDER)
