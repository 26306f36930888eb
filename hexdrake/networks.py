"""Policy networks (thesis Section 2.2) as Drake LeafSystems whose weights are numeric parameters.

A network is a stack of affine layers f(x) = W x + b = Q [x; 1] (Eq. 2.22-2.23)
with ReLU (Eq. 2.24) between hidden layers and none on the output. All layers'
Q matrices, row-major, concatenated, form the parameter vector theta. theta
lives in the system's context as a numeric parameter, so one built diagram
serves every CMA-ES candidate: set the parameter, reset, simulate.

Observations are assembled from the movement generator's state and the
physics outputs, normalised to O(1) (the scale of each entry is given in each
system's docstring), plus optional Gaussian observation noise that is a
deterministic function of (noise_seed, step index), so an episode is
repeatable bit for bit.

For the networks shared by all six legs (GP, LH), each leg sees the six-leg
vectors (phases, stuck flags, contacts) in leg-relative order: itself first,
then the others counter-clockwise around the body (lf, lm, lr, rr, rm, rf),
so one set of weights means the same thing for every leg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from hexdrake.heightmap import Heightmap
from hexdrake.hexapod import HexapodParams
from hexdrake.movement import StateLayout, quaternion_to_rpy

#: Counter-clockwise order of the legs around the body, and each leg's view of it (own leg first).
POLYGON_ORDER = np.array([0, 1, 2, 5, 4, 3])
_POSITION_IN_POLYGON = np.argsort(POLYGON_ORDER)
LEG_RELATIVE_ORDER = np.array([[POLYGON_ORDER[(_POSITION_IN_POLYGON[i] + k) % 6] for k in range(6)]
                               for i in range(6)])


def layer_shapes(sizes: list[int]) -> list[tuple[int, int]]:
    """[(rows, cols)] of each layer's Q = [W b] for layer widths `sizes` (input first)."""
    return [(sizes[k + 1], sizes[k] + 1) for k in range(len(sizes) - 1)]


def parameter_count(sizes: list[int]) -> int:
    return sum(r * c for r, c in layer_shapes(sizes))


def forward(theta: np.ndarray, sizes: list[int], x: np.ndarray) -> np.ndarray:
    """Network output for inputs x (..., sizes[0]) (Eq. 2.22-2.24)."""
    offset = 0
    shapes = layer_shapes(sizes)
    for k, (rows, cols) in enumerate(shapes):
        Q = theta[offset:offset + rows * cols].reshape(rows, cols)
        offset += rows * cols
        x = x @ Q[:, :-1].T + Q[:, -1]
        if k < len(shapes) - 1:
            x = np.maximum(x, 0.0)
    return x


@dataclass
class NetworkConfig:
    """Network architectures and observation noise.

    gp_hidden, th_hidden, lh_hidden, lua_hidden: hidden layer widths (empty =
      single-layer perceptron, the thesis's choice; Table 2.10's LUA variant
      with a hidden layer is lua_hidden=[20]).
    observation_noise: standard deviation of the Gaussian noise added to the
      normalised continuous observation entries.
    th_range: m, the torso-height offset is clipped to [-th_range, th_range].
    lh_range: [low, high] m, the leg-lift offset is clipped to this range.
    lua_range: rad, LUA's joint targets are nominal + clip(output, +-lua_range).
    """

    gp_hidden: list[int] = field(default_factory=list)
    th_hidden: list[int] = field(default_factory=list)
    lh_hidden: list[int] = field(default_factory=list)
    lua_hidden: list[int] = field(default_factory=list)
    observation_noise: float = 0.01
    th_range: float = 0.04
    lh_range: list[float] = field(default_factory=lambda: [-0.025, 0.08])
    lua_range: float = 0.8

    def __post_init__(self) -> None:
        if self.observation_noise < 0:
            raise ValueError(f"network.observation_noise: must be >= 0, got {self.observation_noise}")
        for name in ("gp_hidden", "th_hidden", "lh_hidden", "lua_hidden"):
            if any(int(w) <= 0 for w in getattr(self, name)):
                raise ValueError(f"network.{name}: hidden widths must be positive integers")
        if len(self.lh_range) != 2 or self.lh_range[0] >= self.lh_range[1]:
            raise ValueError(f"network.lh_range: expected [low, high] with low < high, got {self.lh_range}")


def _heightmap_value() -> AbstractValue:
    return AbstractValue.Make(Heightmap(np.zeros(2), 1.0, np.zeros((1, 1))))


class _Network(LeafSystem):
    """Common part: the weight parameter, the noise, and the step index from time."""

    def __init__(self, sizes: list[int], period: float, noise: float, initial: np.ndarray | None = None):
        super().__init__()
        self.sizes = [int(s) for s in sizes]
        self.num_parameters = parameter_count(self.sizes)
        self.period = period
        self.noise = noise
        initial = np.zeros(self.num_parameters) if initial is None else np.asarray(initial, dtype=float)
        if initial.shape != (self.num_parameters,):
            raise ValueError(f"initial weights: expected {self.num_parameters} values, got {initial.shape}")
        self.weights_index = self.DeclareNumericParameter(BasicVector(initial))
        self.noise_seed_index = self.DeclareNumericParameter(BasicVector([0.0]))

    def weights(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self.weights_index).value()

    def set_weights(self, context, theta: np.ndarray) -> None:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.num_parameters,):
            raise ValueError(f"{self.get_name()}: expected {self.num_parameters} weights, got {theta.shape}")
        context.get_mutable_numeric_parameter(self.weights_index).SetFromVector(theta)

    def set_noise_seed(self, context, seed: int) -> None:
        context.get_mutable_numeric_parameter(self.noise_seed_index).SetFromVector([float(seed)])

    def _noise(self, context, shape) -> np.ndarray | float:
        if self.noise <= 0:
            return 0.0
        seed = int(context.get_numeric_parameter(self.noise_seed_index).value()[0])
        step = int(round(context.get_time() / self.period))
        return np.random.default_rng([seed, step, self.num_parameters]).normal(0.0, self.noise, shape)


class GaitPhaseNetwork(_Network):
    """GP: one network shared by the six legs; leg i swings if its output > 0 (Table 2.4, arch. 2).

    The legs decide in turn (lf, lm, lr, rr, rm, rf), each seeing the phases
    already decided this step, as Algorithm 4 decides one tripod before the
    other: with one shared network and six identical legs at the start, a
    simultaneous decision could never break the symmetry (all six would lift,
    or none).

    Inputs: generator_state (93), foot_contact_force (6) N, joint_state (36).
    Output: gait_phase (6), 1 swing / 0 stance.
    Observation per leg (25, Table 2.5), six-leg blocks in leg-relative order:
      gait phases (6) {0, 1}; stuck flags (6) {0, 1}; foot contacts (6) {0, 1}
      (force > contact_force N); own distance to target (1) in units of the
      range radius; surface normal (3) unit; own joint angles (3) rad.
    """

    def __init__(self, params: HexapodParams, hidden: list[int], period: float, noise: float,
                 contact_force: float = 1.0, initial: np.ndarray | None = None):
        super().__init__([25, *hidden, 1], period, noise, initial)
        self.contact_force = contact_force
        self.radius = params.range_radius
        self.generator_state_port = self.DeclareVectorInputPort("generator_state", StateLayout.size)
        self.foot_contact_force_port = self.DeclareVectorInputPort("foot_contact_force", 6)
        self.joint_state_port = self.DeclareVectorInputPort("joint_state", 36)
        self.DeclareVectorOutputPort("gait_phase", 6, self._calc)

    def observation(self, context) -> np.ndarray:
        L = StateLayout
        x = self.generator_state_port.Eval(context)
        contact = (self.foot_contact_force_port.Eval(context) > self.contact_force).astype(float)
        q = self.joint_state_port.Eval(context)[:18].reshape(6, 3)
        obs = np.empty((6, 25))
        obs[:, 0:6] = x[L.phase][LEG_RELATIVE_ORDER]
        obs[:, 6:12] = x[L.stuck][LEG_RELATIVE_ORDER]
        obs[:, 12:18] = contact[LEG_RELATIVE_ORDER]
        obs[:, 18] = x[L.distance] / self.radius
        obs[:, 19:22] = x[L.normal]
        obs[:, 22:25] = q
        obs[:, 18:] += self._noise(context, (6, 7))
        return obs

    def decide(self, theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Legs decide in turn around the body, each seeing the phases decided before it."""
        phase = obs[:, 0].copy()  # own phases (leg-relative entry 0), in leg order
        for leg in POLYGON_ORDER:
            o = obs[leg].copy()
            o[0:6] = phase[LEG_RELATIVE_ORDER[leg]]
            phase[leg] = float(forward(theta, self.sizes, o)[0] > 0)
        return phase

    def _calc(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.decide(self.weights(context), self.observation(context)))


def tripod_like_gp_weights() -> np.ndarray:
    """Single-layer GP weights that imitate the tripod controller: a starting mean for CMA-ES.

    With a = w . o + b on the leg-relative observation (distance d in range radii):
    a stance leg swings once it or a tripod mate is stuck (15 - 21 + 10 d > 0 for d > 0.6) unless a
    neighbour, i.e. the other tripod, is swinging (-30 each); a swinging leg
    keeps swinging until it is within 0.1 radii of its target (20 - 21 + 10 d).
    """
    theta = np.zeros(26)
    theta[0] = 20.0  # own phase (swinging)
    theta[[1, 3, 5]] = -30.0  # the other tripod's phases
    theta[[6, 8, 10]] = 15.0  # own and tripod mates' stuck flags: the tripod lifts together (Algorithm 4)
    theta[18] = 10.0  # own distance to target, range radii
    theta[25] = -21.0  # bias
    # Only the signs of a matter; a larger scale leaves CMA-ES's perturbations room before the gait breaks.
    theta *= 5.0
    return theta


class TorsoHeightNetwork(_Network):
    """TH: torso-height offset h_i of Eq. 2.1 (Table 2.6).

    Inputs: generator_state (93), foot_contact_force (6) N, torso_state (13), heightmap.
    Output: torso_height_offset (1) m, clipped to [-th_range, th_range].
    Observation (25, Table 2.7): gait phases (6); stuck (6); contacts (6);
      surface normal (3); torso roll, pitch, yaw (3) rad; torso height above
      the heightmap (1) in units of the default torso height.
    """

    def __init__(self, params: HexapodParams, hidden: list[int], period: float, noise: float, th_range: float,
                 contact_force: float = 1.0, initial: np.ndarray | None = None):
        super().__init__([25, *hidden, 1], period, noise, initial)
        self.contact_force = contact_force
        self.height_scale = params.default_torso_height
        self.th_range = th_range
        self.generator_state_port = self.DeclareVectorInputPort("generator_state", StateLayout.size)
        self.foot_contact_force_port = self.DeclareVectorInputPort("foot_contact_force", 6)
        self.torso_state_port = self.DeclareVectorInputPort("torso_state", 13)
        self.heightmap_port = self.DeclareAbstractInputPort("heightmap", _heightmap_value())
        self.DeclareVectorOutputPort("torso_height_offset", 1, self._calc)

    def observation(self, context) -> np.ndarray:
        L = StateLayout
        x = self.generator_state_port.Eval(context)
        torso = self.torso_state_port.Eval(context)
        heightmap = self.heightmap_port.Eval(context)
        obs = np.empty(25)
        obs[0:6] = x[L.phase]
        obs[6:12] = x[L.stuck]
        obs[12:18] = self.foot_contact_force_port.Eval(context) > self.contact_force
        obs[18:21] = x[L.normal]
        obs[21:24] = quaternion_to_rpy(torso[3:7])
        obs[24] = (torso[2] - heightmap.sample_one(torso[0], torso[1])) / self.height_scale
        obs[18:] += self._noise(context, 7)
        return obs

    def _calc(self, context, output: BasicVector) -> None:
        a = forward(self.weights(context), self.sizes, self.observation(context))
        output.SetFromVector(np.clip(a, -self.th_range, self.th_range))


class LegLiftNetwork(_Network):
    """LH: leg-lift offsets h_i of Eq. 2.2, one network shared by the six legs (Table 2.8).

    Inputs: generator_state (93), foot_contact_force (6) N, joint_state (36), heightmap.
    Output: leg_lift_offset (6) m, clipped to lh_range.
    Observation per leg (8, Table 2.9): surface normal (3); own joint angles
      (3) rad; own ground contact (1) {0, 1}; own foot height above the
      heightmap (1) in units of the default leg lift.
    """

    def __init__(self, params: HexapodParams, hidden: list[int], period: float, noise: float,
                 lh_range: list[float], contact_force: float = 1.0, initial: np.ndarray | None = None):
        super().__init__([8, *hidden, 1], period, noise, initial)
        self.contact_force = contact_force
        self.lift_scale = max(params.default_leg_lift, 1e-3)
        self.foot_radius = params.foot_radius
        self.lh_range = lh_range
        self.generator_state_port = self.DeclareVectorInputPort("generator_state", StateLayout.size)
        self.foot_contact_force_port = self.DeclareVectorInputPort("foot_contact_force", 6)
        self.joint_state_port = self.DeclareVectorInputPort("joint_state", 36)
        self.heightmap_port = self.DeclareAbstractInputPort("heightmap", _heightmap_value())
        self.DeclareVectorOutputPort("leg_lift_offset", 6, self._calc)

    def observation(self, context) -> np.ndarray:
        L = StateLayout
        x = self.generator_state_port.Eval(context)
        feet = x[L.feet].reshape(6, 3)
        ground = self.heightmap_port.Eval(context).sample(feet[:, :2])
        obs = np.empty((6, 8))
        obs[:, 0:3] = x[L.normal]
        obs[:, 3:6] = self.joint_state_port.Eval(context)[:18].reshape(6, 3)
        obs[:, 6] = self.foot_contact_force_port.Eval(context) > self.contact_force
        obs[:, 7] = (feet[:, 2] - self.foot_radius - ground) / self.lift_scale
        obs[:, [0, 1, 2, 3, 4, 5, 7]] += self._noise(context, (6, 7))
        return obs

    def _calc(self, context, output: BasicVector) -> None:
        a = forward(self.weights(context), self.sizes, self.observation(context))[:, 0]
        output.SetFromVector(np.clip(a, self.lh_range[0], self.lh_range[1]))


class EndToEndNetwork(_Network):
    """LUA: the end-to-end network, observation (51) -> 18 joint targets (Section 2.3.3, Table 2.10).

    Inputs: torso_state (13), joint_state (36), foot_contact_force (6) N.
    Output: joint_position_target (18) rad = q_nominal + clip(a, +-lua_range),
      clipped to the joint limits; held between network steps (discrete
      state, updated every `period` s), so the plant reads a zero-order hold.
    Observation (51, Table 2.11): torso velocity in W (3) m/s; torso roll,
      pitch, yaw (3) rad; torso angular velocity in W (3) rad/s; joint angles
      (18) rad; joint velocities (18) in units of 10 rad/s; foot contacts (6) {0, 1}.
    """

    def __init__(self, params: HexapodParams, hidden: list[int], period: float, noise: float, lua_range: float,
                 q_nominal: np.ndarray, contact_force: float = 1.0, initial: np.ndarray | None = None):
        super().__init__([51, *hidden, 18], period, noise, initial)
        self.contact_force = contact_force
        self.lua_range = lua_range
        self.q_nominal = np.asarray(q_nominal, dtype=float).ravel()
        self.lower = np.tile(params.joint_lower, 6)
        self.upper = np.tile(params.joint_upper, 6)
        self.torso_state_port = self.DeclareVectorInputPort("torso_state", 13)
        self.joint_state_port = self.DeclareVectorInputPort("joint_state", 36)
        self.foot_contact_force_port = self.DeclareVectorInputPort("foot_contact_force", 6)
        self._target_index = self.DeclareDiscreteState(self.q_nominal.copy())
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_target", self._target_index)

    def observation(self, context) -> np.ndarray:
        torso = self.torso_state_port.Eval(context)
        joints = self.joint_state_port.Eval(context)
        obs = np.empty(51)
        obs[0:3] = torso[7:10]
        obs[3:6] = quaternion_to_rpy(torso[3:7])
        obs[6:9] = torso[10:13]
        obs[9:27] = joints[:18]
        obs[27:45] = joints[18:] / 10.0
        obs[45:51] = self.foot_contact_force_port.Eval(context) > self.contact_force
        obs[:45] += self._noise(context, 45)
        return obs

    def reset_targets(self, context) -> None:
        context.SetDiscreteState(self._target_index, self.q_nominal.copy())

    def _update(self, context, discrete_state) -> None:
        a = forward(self.weights(context), self.sizes, self.observation(context))
        q = self.q_nominal + np.clip(a, -self.lua_range, self.lua_range)
        discrete_state.get_mutable_vector(self._target_index).SetFromVector(np.clip(q, self.lower, self.upper))
