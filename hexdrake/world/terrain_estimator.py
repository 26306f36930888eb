"""Systems that say which preset the robot is on: the estimate from the heightmap, and the course's ground truth.

The estimator is a discrete Bayes filter over the five presets, advanced by the distance the torso walks (a
robot standing still gathers no new evidence):

  predict  p <- (1 - h) p + h (1 - p) / (C - 1),   h = min(ds / MEAN_SEGMENT_LENGTH, 1)
  correct  p <- p * q ** min(ds / EVIDENCE_LENGTH, 1), normalised,

where ds is the torso's horizontal travel since the last update (m), q the classifier's p(preset | window)
(hexdrake.world.terrain_classifier) of the window around the torso now, and C = 5. The exponent tempers each
window's evidence by how far the torso moved since the last one: neighbouring windows overlap, so their evidence is
not independent. The first update takes q as it is. It is exteroceptive only: on the calibrated presets the
heightmap's windows separate flat ground, rocks and stairs from each other and from the smooth presets, and confuse
bumps with big bumps (the same noise at two amplitudes; docs/fidelity.md). Joint torques, foot forces and torso
motion are not used: over the last second of SA's walk they add 3 points on bumps and none on big bumps to the
heightmap's features, and alone tell the two apart far worse (bench/study_proprioception.py, docs/fidelity.md).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.contract.signals import TORSO_STATE, declare_input, declare_output, eval_vector
from hexdrake.world.course import Course
from hexdrake.world.heightmap import GridArrays
from hexdrake.world.perception import declare_heightmap_input, eval_heightmap
from hexdrake.world.terrain_classifier import TerrainClassifier
from hexdrake.world.terrain_features import window_features

#: s between estimates.
ESTIMATE_PERIOD = 0.1
#: m of travel over which one window's evidence counts fully (module docstring).
EVIDENCE_LENGTH = 0.02
#: m, the expected distance between terrain changes (the filter's prior hazard).
MEAN_SEGMENT_LENGTH = 1.2

_CLASSES = len(PRESET_NAMES)
# Discrete state: [p (5), x and y of the torso at the last update (m), 1 once the first update ran].
_P = slice(0, _CLASSES)
_LAST_XY = slice(_CLASSES, _CLASSES + 2)
_STARTED = _CLASSES + 2


class TerrainEstimator(LeafSystem):
    """The preset under the torso, estimated from the heightmap (module docstring).

    Input  heightmap (abstract Heightmap, W), torso_state (13, TORSO_STATE).
    Output terrain_estimate (5): p(preset) in PRESET_NAMES order, from the discrete state.
    Discrete state (8): [p (5), last torso x, y (m), started (0 or 1)], updated every `period` s.
    """

    def __init__(self, classifier: TerrainClassifier, period: float = ESTIMATE_PERIOD):
        super().__init__()
        self.classifier = classifier
        self.period = period
        self.heightmap_port = declare_heightmap_input(self)
        self.torso_state_port = declare_input(self, "torso_state")
        initial = np.concatenate([np.full(_CLASSES, 1.0 / _CLASSES), np.zeros(3)])
        self._state_index = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.terrain_estimate_port = declare_output(
            self, "terrain_estimate", self._output, {self.discrete_state_ticket(self._state_index)}
        )
        self._grid = GridArrays()

    def window_probabilities(self, context: Context) -> np.ndarray:
        """The classifier's p(preset) of the window around the torso now (no filtering)."""
        heightmap = eval_heightmap(self.heightmap_port, context)
        torso = eval_vector(self.torso_state_port, context)
        yaw = quaternion_to_rpy(torso[TORSO_STATE.quat_WB])[2]
        return self.classifier.probabilities(window_features(self._grid.of(heightmap), torso[0], torso[1], yaw))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = context.get_discrete_state(self._state_index).get_value().copy()
        q = self.window_probabilities(context)
        torso = eval_vector(self.torso_state_port, context)
        if state[_STARTED] == 0.0:
            p = q
        else:
            dx, dy = torso[0] - state[_LAST_XY][0], torso[1] - state[_LAST_XY][1]
            travel = float(np.hypot(dx, dy))
            hazard = min(travel / MEAN_SEGMENT_LENGTH, 1.0)
            p = state[_P]
            p = (1.0 - hazard) * p + hazard * (1.0 - p) / (_CLASSES - 1)
            p = p * np.power(np.maximum(q, 1e-12), min(travel / EVIDENCE_LENGTH, 1.0))
            p = p / p.sum()
        state[_P] = p
        state[_LAST_XY] = torso[:2]
        state[_STARTED] = 1.0
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(state)

    def _output(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state_index).get_value()[_P])


class TrueTerrain(LeafSystem):
    """The oracle's estimate: probability 1 on the preset of the course segment under the torso's centre.

    Input  torso_state (13, TORSO_STATE).
    Output terrain_estimate (5): one-hot in PRESET_NAMES order.
    """

    def __init__(self, course: Course):
        super().__init__()
        self.course = course
        self.torso_state_port = declare_input(self, "torso_state")
        self.terrain_estimate_port = declare_output(self, "terrain_estimate", self._output)

    def _output(self, context: Context, output: BasicVector) -> None:
        x = eval_vector(self.torso_state_port, context)[0]
        onehot = np.zeros(_CLASSES)
        onehot[int(self.course.label_at(np.array([x]))[0])] = 1.0
        output.SetFromVector(onehot)
