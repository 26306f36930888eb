"""A marker above the robot in Meshcat that shows which trained policy a switched walk runs, live and in replays.

One small sphere per preset of the bank sits under "/hexdrake/active_policy/<preset>" (the names are Meshcat's
scene tree: its controls panel lists them), each in its preset's colour (PRESET_COLOURS); only the active one is
visible. Every `period` s the marker moves over the torso and the visibilities follow `active_policy`; both are
recorded with their times (`time_in_recording`), so an HTML replay shows the switches where they happened.

  input  active_policy (1)   index into PRESET_NAMES of the policy the switcher feeds the networks
  input  torso_state (13)    [p_WB (3) m, quat_WB (4), v_WB (3) m/s, w_WB (3) rad/s]
  no outputs (publish events only)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, EventStatus, LeafSystem

from hexdrake.contract.names import PRESET_NAMES
from hexdrake.contract.signals import TORSO_STATE, declare_input, eval_vector

MARKER_PATH = "/hexdrake/active_policy"
#: m above the torso's origin.
MARKER_HEIGHT = 0.12
#: The presets' colours (matplotlib's first five, as in the report's course plot).
PRESET_COLOURS: dict[str, tuple[float, float, float]] = {
    "flat": (0.12, 0.47, 0.71),
    "bumps": (1.0, 0.5, 0.05),
    "big_bumps": (0.17, 0.63, 0.17),
    "rocks": (0.84, 0.15, 0.16),
    "stairs": (0.58, 0.4, 0.74),
}


class ActivePolicyMarker(LeafSystem):
    """Shows the active policy over the robot (see the module docstring for ports)."""

    def __init__(self, meshcat: Meshcat, presets: Sequence[str], period: float = 1 / 30):
        super().__init__()
        self.meshcat = meshcat
        self.presets = tuple(presets)
        self.active_policy_port = declare_input(self, "active_policy")
        self.torso_state_port = declare_input(self, "torso_state")
        self.DeclareInitializationPublishEvent(self._create)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._update)

    def _create(self, context: Context) -> EventStatus:
        for preset in self.presets:
            self.meshcat.SetObject(f"{MARKER_PATH}/{preset}", Sphere(0.025), Rgba(*PRESET_COLOURS[preset], 1.0))
        return self._update(context)

    def _update(self, context: Context) -> EventStatus:
        p = eval_vector(self.torso_state_port, context)[TORSO_STATE.p_WB]
        active = PRESET_NAMES[int(eval_vector(self.active_policy_port, context)[0])]
        time = context.get_time()
        self.meshcat.SetTransform(MARKER_PATH, RigidTransform(np.array([p[0], p[1], p[2] + MARKER_HEIGHT])), time)
        for preset in self.presets:
            self.meshcat.SetProperty(f"{MARKER_PATH}/{preset}", "visible", preset == active, time)
        return EventStatus.Succeeded()
