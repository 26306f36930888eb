"""A Meshcat camera that frames the robot and follows it, live and in recorded replays.

Meshcat's camera sits in the scene tree under "/Cameras/default"; moving that
path moves the camera and its orbit target together, so the user can still
orbit and zoom while the view follows. `CameraFollower` places the camera
once (`VIEW_FROM`, looking at the torso) and then, every `period` s, moves
"/Cameras/default" to the torso's (x, y): Meshcat records the move into the
visualizer's recording (the `time_in_recording` argument), so an HTML replay
follows the robot as the live view does.

  input  torso_state (13)   [p_WB (3) m, quat_WB (4), v_WB (3) m/s, w_WB (3) rad/s]
  no outputs (publish events only)
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, EventStatus, LeafSystem

from hexdrake.contract.signals import TORSO_STATE, declare_input, eval_vector

#: Camera position relative to the torso's ground point (m): behind, to the right, above -- the robot fills about
#: a third of a 16:9 view.
VIEW_FROM = np.array([-0.75, -0.75, 0.55])
#: Height (m) of the point the camera looks at, above the ground point under the torso.
TARGET_HEIGHT = 0.08


class CameraFollower(LeafSystem):
    """Keeps the Meshcat camera on the robot (see the module docstring for ports)."""

    def __init__(self, meshcat: Meshcat, period: float = 1 / 30):
        super().__init__()
        self.meshcat = meshcat
        self.torso_state_port = declare_input(self, "torso_state")
        self.DeclareInitializationPublishEvent(self._place)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._follow)

    def _place(self, context: Context) -> EventStatus:
        # Meshcat's default grid and axes sit at z = 0, through the terrain, and only clutter the view.
        self.meshcat.SetProperty("/Grid", "visible", False)
        self.meshcat.SetProperty("/Axes", "visible", False)
        self.meshcat.SetCameraPose(VIEW_FROM, np.array([0.0, 0.0, TARGET_HEIGHT]))
        return self._follow(context)

    def _follow(self, context: Context) -> EventStatus:
        p = eval_vector(self.torso_state_port, context)[TORSO_STATE.p_WB]
        self.meshcat.SetTransform(
            "/Cameras/default", RigidTransform([float(p[0]), float(p[1]), 0.0]), context.get_time()
        )
        return EventStatus.Succeeded()
