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
repeatable bit for bit. The draws are kept per system (`NOISE_CACHE_SEEDS`
seeds): CMA-ES gives every candidate of a generation the same noise seeds
(common random numbers), so all but the first candidate reuse them instead
of seeding a generator at every step.

For the networks shared by all six legs (GP, LH), each leg sees the six-leg
vectors (phases, stuck flags, contacts) in leg-relative order: itself first,
then the others counter-clockwise around the body (lf, lm, lr, rr, rm, rf),
so one set of weights means the same thing for every leg.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, cast

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, InputPort, LeafSystem

from hexdrake.common.limits import MAX_HIDDEN_WIDTH, check_int, check_number, check_vector
from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import (
    JOINT_STATE,
    TORSO_STATE,
    declare_input,
    declare_output,
    eval_vector,
)
from hexdrake.control.network_kernels import (
    forward_rows,
    forward_vector,
    gp_sequential_decisions,
    layer_shape_array,
)
from hexdrake.control.observation_kernels import gp_observation, lh_observation, noisy_indices, th_observation
from hexdrake.control.policies import policy_spec
from hexdrake.robot.hexapod import LEG_RELATIVE_ORDER, POLYGON_ORDER, HexapodParams
from hexdrake.robot.kinematics import analytic_inverse_kinematics
from hexdrake.world.heightmap import GridArrays
from hexdrake.world.perception import declare_heightmap_input, eval_heightmap

#: GP's observation of one leg (Table 2.5); six-leg blocks in the leg's own LEG_RELATIVE_ORDER.
GP_OBSERVATION = Layout(
    "gp_observation",
    Field("phases", 6, "-", "gait phases, 1 swing", noisy=False),
    Field("stuck", 6, "-", "stuck flags", noisy=False),
    Field("contacts", 6, "-", "foot contacts (force > contact_force)", noisy=False),
    Field("distance", 1, "range radii", "own distance to target", noisy=True),
    Field("normal", 3, "-", "surface normal, unit", noisy=True),
    Field("joint_angles", 3, "rad", "own joint angles", noisy=True),
)

_GP_PHASES = GP_OBSERVATION.phases
_POLYGON_ORDER = np.asarray(POLYGON_ORDER, dtype=np.int64)
_RELATIVE_ORDER = np.asarray(LEG_RELATIVE_ORDER, dtype=np.int64)

#: TH's observation (Table 2.7).
TH_OBSERVATION = Layout(
    "th_observation",
    Field("phases", 6, "-", "gait phases, 1 swing", noisy=False),
    Field("stuck", 6, "-", "stuck flags", noisy=False),
    Field("contacts", 6, "-", "foot contacts", noisy=False),
    Field("normal", 3, "-", "surface normal, unit", noisy=True),
    Field("rpy", 3, "rad", "torso roll, pitch, yaw", noisy=True),
    Field("height", 1, "default torso heights", "torso height above the heightmap", noisy=True),
)

#: LH's observation of one leg (Table 2.9).
LH_OBSERVATION = Layout(
    "lh_observation",
    Field("normal", 3, "-", "surface normal, unit", noisy=True),
    Field("joint_angles", 3, "rad", "own joint angles", noisy=True),
    Field("contact", 1, "-", "own foot contact", noisy=False),
    Field("foot_height", 1, "default leg lifts", "own foot height above the heightmap", noisy=True),
)

#: LUA's observation (Table 2.11).
LUA_OBSERVATION = Layout(
    "lua_observation",
    Field("v_WB", 3, "m/s", "torso velocity in W", noisy=True),
    Field("rpy", 3, "rad", "torso roll, pitch, yaw", noisy=True),
    Field("w_WB", 3, "rad/s", "torso angular velocity in W", noisy=True),
    Field("joint_angles", 18, "rad", "joint angles, leg-major", noisy=True),
    Field("joint_velocities", 18, "10 rad/s", "joint velocities, leg-major", noisy=True),
    Field("contacts", 6, "-", "foot contacts", noisy=False),
)


def layer_shapes(sizes: list[int]) -> list[tuple[int, int]]:
    """[(rows, cols)] of each layer's Q = [W b] for layer widths `sizes` (input first)."""
    return [(sizes[k + 1], sizes[k] + 1) for k in range(len(sizes) - 1)]


def parameter_count(sizes: list[int]) -> int:
    return sum(r * c for r, c in layer_shapes(sizes))


def forward(theta: np.ndarray, sizes: list[int], x: np.ndarray) -> np.ndarray:
    """Network output for one input x (sizes[0],) or for a row each of x (m, sizes[0]) (Eq. 2.22-2.24), summed in
    the fixed order of hexdrake.control.network_kernels."""
    theta = np.ascontiguousarray(theta, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"network input: expected (n,) or (m, n), got shape {x.shape}")
    return _forward_shaped(theta, layer_shape_array(sizes), x)


def _forward_shaped(theta: np.ndarray, shapes: np.ndarray, x: np.ndarray) -> np.ndarray:
    return forward_vector(theta, shapes, x) if x.ndim == 1 else forward_rows(theta, shapes, x)


#: Noise seeds whose draws a network keeps (a generation's episodes use a handful).
NOISE_CACHE_SEEDS = 16
#: Without noise the kernels get an empty draw of their observation's number of dimensions (one or two).
_NO_NOISE = {0: np.zeros(0), 1: np.zeros((0, 0))}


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
    gp_decisions: "sequential" (legs decide in turn, each seeing the phases
      decided before it; the default) or "simultaneous" (every leg from the
      same observation, as a plain shared network would).
    gp_initial_scale: the single-layer GP's initial weights are Algorithm 4's
      imitation (`tripod_like_gp_weights`) times this: 1/30 gives O(1) logits.
    """

    gp_hidden: list[int] = field(default_factory=list)
    gp_initial_scale: float = 1.0 / 30.0
    gp_decisions: Literal["sequential", "simultaneous"] = "sequential"
    th_hidden: list[int] = field(default_factory=list)
    lh_hidden: list[int] = field(default_factory=list)
    lua_hidden: list[int] = field(default_factory=list)
    observation_noise: float = 0.01
    th_range: float = 0.04
    lh_range: list[float] = field(default_factory=lambda: [-0.025, 0.08])
    lua_range: float = 0.8

    def __post_init__(self) -> None:
        check_number("network.observation_noise", self.observation_noise, 0.0, 1.0)
        for name in ("gp_hidden", "th_hidden", "lh_hidden", "lua_hidden"):
            widths = getattr(self, name)
            if not isinstance(widths, list) or len(widths) > 8:
                raise ValueError(f"network.{name}: expected a list of at most 8 hidden widths, got {widths!r}")
            for k, w in enumerate(widths):
                check_int(f"network.{name}[{k}]", w, 1, MAX_HIDDEN_WIDTH)
        check_number("network.th_range", self.th_range, 0.0, 0.5, low_open=True)
        check_number("network.gp_initial_scale", self.gp_initial_scale, 0.0, 100.0)
        if self.gp_decisions not in ("sequential", "simultaneous"):
            raise ValueError(
                f"network.gp_decisions: {self.gp_decisions!r} is not one of ['sequential', 'simultaneous']"
            )
        low, high = check_vector("network.lh_range", self.lh_range, 2, -0.5, 0.5)
        if low >= high:
            raise ValueError(f"network.lh_range: expected [low, high] with low < high, got {self.lh_range}")
        check_number("network.lua_range", self.lua_range, 0.0, 3.2, low_open=True)


class PolicyNetwork(LeafSystem):
    """Common part: the weight parameter, the noise, and the step index from time.

    Subclasses set `observation_layout` (whose noisy fields get the noise) and
    `provides`, the contract signal their output feeds.
    """

    observation_layout: Layout
    provides: str

    def __init__(self, sizes: list[int], period: float, noise: float, initial: np.ndarray | None = None):
        super().__init__()
        self.sizes = [int(s) for s in sizes]
        self.num_parameters = parameter_count(self.sizes)
        self._shapes = layer_shape_array(self.sizes)
        self.period = period
        self.noise = noise
        self._noisy = self.observation_layout.noisy_columns()
        self._num_noisy = int(self.observation_layout.noisy_mask().sum())
        initial = np.zeros(self.num_parameters) if initial is None else np.asarray(initial, dtype=float)
        if initial.shape != (self.num_parameters,):
            raise ValueError(f"initial weights: expected {self.num_parameters} values, got {initial.shape}")
        self.weights_index = self.DeclareNumericParameter(BasicVector(initial))
        self.noise_seed_index = self.DeclareNumericParameter(BasicVector([0.0]))
        self._parameters_port: InputPort | None = None
        self._parameters_offset = 0
        self._noise_draws: dict[int, dict[tuple[int, tuple[int, ...]], np.ndarray]] = {}

    def weights(self, context: Context) -> np.ndarray:
        """The weights the network runs: its numeric parameter, or its slice of a switcher's `policy_parameters`
        (`read_weights_from_input`)."""
        if self._parameters_port is not None:
            fed = cast(np.ndarray, self._parameters_port.Eval(context))
            return fed[self._parameters_offset : self._parameters_offset + self.num_parameters]
        return cast(np.ndarray, context.get_numeric_parameter(self.weights_index).value())

    def context_weights(self, context: Context) -> np.ndarray:
        """The network's own weights parameter (what `set_weights` wrote)."""
        return cast(np.ndarray, context.get_numeric_parameter(self.weights_index).value())

    def read_weights_from_input(self, offset: int) -> None:
        """Runs the weights at [offset, offset + num_parameters) of the input `policy_parameters` (a policy
        switcher's, hexdrake.control.switcher) instead of the numeric parameter. Call before building the diagram."""
        self._parameters_offset = int(offset)
        self._parameters_port = declare_input(self, "policy_parameters")

    def observation(self, context: Context) -> np.ndarray:
        """The network's observation now (its layout's noisy fields with their noise)."""
        raise NotImplementedError(f"{type(self).__name__} defines no observation")

    def _forward(self, context: Context) -> np.ndarray:
        """The network's output for its observation now (hexdrake.control.network_kernels' order)."""
        return _forward_shaped(self.weights(context), self._shapes, self.observation(context))

    def set_weights(self, context: Context, theta: np.ndarray) -> None:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.num_parameters,):
            raise ValueError(f"{self.get_name()}: expected {self.num_parameters} weights, got {theta.shape}")
        context.get_mutable_numeric_parameter(self.weights_index).SetFromVector(theta)

    def set_noise_seed(self, context: Context, seed: int) -> None:
        context.get_mutable_numeric_parameter(self.noise_seed_index).SetFromVector([float(seed)])

    def _add_noise(self, context: Context, obs: np.ndarray) -> np.ndarray:
        """Adds the observation noise to the layout's noisy entries (last axis), in place."""
        if self.noise > 0:
            obs[..., self._noisy] += self._noise_now(context, obs.shape[:-1])
        return obs

    def _noise_now(self, context: Context, rows: tuple[int, ...]) -> np.ndarray:
        """This step's noise for observations of leading shape `rows`: (*rows, noisy entries); empty (of the same
        number of dimensions) without noise."""
        if self.noise <= 0:
            return _NO_NOISE[len(rows)]
        seed = int(context.get_numeric_parameter(self.noise_seed_index).value()[0])
        return self._noise_draw(seed, int(round(context.get_time() / self.period)), (*rows, self._num_noisy))

    def _noise_draw(self, seed: int, step: int, shape: tuple[int, ...]) -> np.ndarray:
        """The noise of (seed, step): N(0, noise^2) from a generator seeded [seed, step, num_parameters]."""
        draws = self._noise_draws.get(seed)
        if draws is None:
            if len(self._noise_draws) >= NOISE_CACHE_SEEDS:
                del self._noise_draws[next(iter(self._noise_draws))]  # the oldest seed
            draws = self._noise_draws[seed] = {}
        draw = draws.get((step, shape))
        if draw is None:
            draw = np.random.default_rng([seed, step, self.num_parameters]).normal(0.0, self.noise, shape)
            draw.flags.writeable = False
            draws[(step, shape)] = draw
        return draw


class GaitPhaseNetwork(PolicyNetwork):
    """GP: one network shared by the six legs; leg i swings if its output > 0 (Table 2.4, arch. 2).

    The legs decide in turn (lf, lm, lr, rr, rm, rf), each seeing the phases
    already decided this step, as Algorithm 4 decides one tripod before the
    other: with one shared network and six identical legs at the start, a
    simultaneous decision could never break the symmetry (all six would lift,
    or none).

    Inputs: generator_state (93), foot_contact_force (6) N, joint_state (36).
    Output: gait_phase (6), 1 swing / 0 stance.
    Observation per leg (25, Table 2.5, `GP_OBSERVATION`), six-leg blocks in
    leg-relative order (own leg first, then counter-clockwise):

    | index | field | size | unit | noisy | meaning |
    |---|---|---|---|---|---|
    | 0-5 | phases | 6 | - | no | gait phases, 1 swing |
    | 6-11 | stuck | 6 | - | no | stuck flags |
    | 12-17 | contacts | 6 | - | no | foot contacts (force > contact_force) |
    | 18 | distance | 1 | range radii | yes | own distance to target |
    | 19-21 | normal | 3 | - | yes | surface normal, unit |
    | 22-24 | joint_angles | 3 | rad | yes | own joint angles |
    """

    observation_layout = GP_OBSERVATION
    provides = "gait_phase"

    def __init__(
        self,
        params: HexapodParams,
        hidden: list[int],
        period: float,
        noise: float,
        contact_force: float = 1.0,
        initial: np.ndarray | None = None,
        sequential: bool = True,
    ):
        super().__init__([GP_OBSERVATION.size, *hidden, 1], period, noise, initial)
        self.contact_force = contact_force
        self.sequential = sequential
        self.radius = params.range_radius
        self.generator_state_port = declare_input(self, "generator_state")
        self.foot_contact_force_port = declare_input(self, "foot_contact_force")
        self.joint_state_port = declare_input(self, "joint_state")
        self._noisy_indices = noisy_indices(GP_OBSERVATION)
        declare_output(self, "gait_phase", self._calc)

    def observation(self, context: Context) -> np.ndarray:
        """(6, 25) observations, assembled by hexdrake.control.observation_kernels (the numpy oracle's
        numbers, tests/reference/systems.py)."""
        return gp_observation(
            eval_vector(self.generator_state_port, context),
            eval_vector(self.foot_contact_force_port, context),
            eval_vector(self.joint_state_port, context),
            self.radius,
            self.contact_force,
            LEG_RELATIVE_ORDER,
            self._noise_now(context, (6,)),
            self._noisy_indices,
            self.noise > 0,
        )

    def decide(self, theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Legs decide in turn around the body, each seeing the phases decided before it (or all at once)."""
        theta = np.ascontiguousarray(theta, dtype=float)
        if not self.sequential:
            return (forward_rows(theta, self._shapes, obs)[:, 0] > 0).astype(float)
        return gp_sequential_decisions(theta, self._shapes, obs, _POLYGON_ORDER, _RELATIVE_ORDER, _GP_PHASES.start)

    def _calc(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.decide(self.weights(context), self.observation(context)))


def tripod_like_gp_weights(scale: float = 1.0 / 30.0) -> np.ndarray:
    """Single-layer GP weights that imitate the tripod controller: a starting mean for CMA-ES.

    With a = w . o + b on the leg-relative observation (distance d in range radii):
    a stance leg swings once it or a tripod mate is stuck (15 - 21 + 10 d > 0 for d > 0.6) unless a
    neighbour, i.e. the other tripod, is swinging (-30 each); a swinging leg
    keeps swinging until it is within 0.1 radii of its target (20 - 21 + 10 d).
    Only the signs of a matter for the gait; `scale` sets the logits' size: the default 1/30 gives
    O(1) logits (largest weight 1), so CMA-ES steps of its search scale can change the gait (a x5 scale
    puts the weights at 75-150, out of reach of unit steps).
    """
    O = GP_OBSERVATION
    theta = np.zeros(O.size + 1)
    phases, stuck = O.phases.start, O.stuck.start
    theta[phases] = 20.0  # own phase (swinging)
    theta[[phases + 1, phases + 3, phases + 5]] = -30.0  # the other tripod's phases
    theta[[stuck, stuck + 2, stuck + 4]] = 15.0  # own and tripod mates' stuck flags: the tripod lifts together
    theta[O.distance.start] = 10.0  # own distance to target, range radii
    theta[O.size] = -21.0  # bias
    return theta * scale


class TorsoHeightNetwork(PolicyNetwork):
    """TH: torso-height offset h_i of Eq. 2.1 (Table 2.6).

    Inputs: generator_state (93), foot_contact_force (6) N, torso_state (13), heightmap.
    Output: torso_height_offset (1) m, clipped to [-th_range, th_range].
    Observation (25, Table 2.7, `TH_OBSERVATION`):

    | index | field | size | unit | noisy | meaning |
    |---|---|---|---|---|---|
    | 0-5 | phases | 6 | - | no | gait phases, 1 swing |
    | 6-11 | stuck | 6 | - | no | stuck flags |
    | 12-17 | contacts | 6 | - | no | foot contacts |
    | 18-20 | normal | 3 | - | yes | surface normal, unit |
    | 21-23 | rpy | 3 | rad | yes | torso roll, pitch, yaw |
    | 24 | height | 1 | default torso heights | yes | torso height above the heightmap |
    """

    observation_layout = TH_OBSERVATION
    provides = "torso_height_offset"

    def __init__(
        self,
        params: HexapodParams,
        hidden: list[int],
        period: float,
        noise: float,
        th_range: float,
        contact_force: float = 1.0,
        initial: np.ndarray | None = None,
    ):
        super().__init__([TH_OBSERVATION.size, *hidden, 1], period, noise, initial)
        self.contact_force = contact_force
        self.height_scale = params.default_torso_height
        self.th_range = th_range
        self.generator_state_port = declare_input(self, "generator_state")
        self.foot_contact_force_port = declare_input(self, "foot_contact_force")
        self.torso_state_port = declare_input(self, "torso_state")
        self.heightmap_port = declare_heightmap_input(self)
        self._noisy_indices = noisy_indices(TH_OBSERVATION)
        self._grid = GridArrays()
        declare_output(self, "torso_height_offset", self._calc)

    def observation(self, context: Context) -> np.ndarray:
        """(25,) observation, assembled by hexdrake.control.observation_kernels (the numpy oracle's
        numbers, tests/reference/systems.py)."""
        ox, oy, tile, shape, heights = self._grid.of(eval_heightmap(self.heightmap_port, context))
        return th_observation(
            eval_vector(self.generator_state_port, context),
            eval_vector(self.foot_contact_force_port, context),
            eval_vector(self.torso_state_port, context),
            ox,
            oy,
            tile,
            shape,
            heights,
            self.height_scale,
            self.contact_force,
            self._noise_now(context, ()),
            self._noisy_indices,
            self.noise > 0,
        )

    def _calc(self, context: Context, output: BasicVector) -> None:
        a = self._forward(context)
        output.SetFromVector(np.clip(a, -self.th_range, self.th_range))


class LegLiftNetwork(PolicyNetwork):
    """LH: leg-lift offsets h_i of Eq. 2.2, one network shared by the six legs (Table 2.8).

    Inputs: generator_state (93), foot_contact_force (6) N, joint_state (36), heightmap.
    Output: leg_lift_offset (6) m, clipped to lh_range.
    Observation per leg (8, Table 2.9, `LH_OBSERVATION`):

    | index | field | size | unit | noisy | meaning |
    |---|---|---|---|---|---|
    | 0-2 | normal | 3 | - | yes | surface normal, unit |
    | 3-5 | joint_angles | 3 | rad | yes | own joint angles |
    | 6 | contact | 1 | - | no | own foot contact |
    | 7 | foot_height | 1 | default leg lifts | yes | own foot height above the heightmap |
    """

    observation_layout = LH_OBSERVATION
    provides = "leg_lift_offset"

    def __init__(
        self,
        params: HexapodParams,
        hidden: list[int],
        period: float,
        noise: float,
        lh_range: list[float],
        contact_force: float = 1.0,
        initial: np.ndarray | None = None,
    ):
        super().__init__([LH_OBSERVATION.size, *hidden, 1], period, noise, initial)
        self.contact_force = contact_force
        self.lift_scale = max(params.default_leg_lift, 1e-3)
        self.foot_radius = params.foot_radius
        self.lh_range = lh_range
        self.generator_state_port = declare_input(self, "generator_state")
        self.foot_contact_force_port = declare_input(self, "foot_contact_force")
        self.joint_state_port = declare_input(self, "joint_state")
        self.heightmap_port = declare_heightmap_input(self)
        self._noisy_indices = noisy_indices(LH_OBSERVATION)
        self._grid = GridArrays()
        declare_output(self, "leg_lift_offset", self._calc)

    def observation(self, context: Context) -> np.ndarray:
        """(6, 8) observations, assembled by hexdrake.control.observation_kernels (the numpy oracle's
        numbers, tests/reference/systems.py)."""
        ox, oy, tile, shape, heights = self._grid.of(eval_heightmap(self.heightmap_port, context))
        return lh_observation(
            eval_vector(self.generator_state_port, context),
            eval_vector(self.foot_contact_force_port, context),
            eval_vector(self.joint_state_port, context),
            ox,
            oy,
            tile,
            shape,
            heights,
            self.foot_radius,
            self.lift_scale,
            self.contact_force,
            self._noise_now(context, (6,)),
            self._noisy_indices,
            self.noise > 0,
        )

    def _calc(self, context: Context, output: BasicVector) -> None:
        a = self._forward(context)[:, 0]
        output.SetFromVector(np.clip(a, self.lh_range[0], self.lh_range[1]))


class EndToEndNetwork(PolicyNetwork):
    """LUA: the end-to-end network, observation (51) -> 18 joint targets (Section 2.3.3, Table 2.10).

    Inputs: torso_state (13), joint_state (36), foot_contact_force (6) N.
    Output: joint_position_target (18) rad = q_nominal + clip(a, +-lua_range),
      clipped to the joint limits; held between network steps (discrete
      state, updated every `period` s), so the plant reads a zero-order hold.
    Observation (51, Table 2.11, `LUA_OBSERVATION`):

    | index | field | size | unit | noisy | meaning |
    |---|---|---|---|---|---|
    | 0-2 | v_WB | 3 | m/s | yes | torso velocity in W |
    | 3-5 | rpy | 3 | rad | yes | torso roll, pitch, yaw |
    | 6-8 | w_WB | 3 | rad/s | yes | torso angular velocity in W |
    | 9-26 | joint_angles | 18 | rad | yes | joint angles, leg-major |
    | 27-44 | joint_velocities | 18 | 10 rad/s | yes | joint velocities, leg-major |
    | 45-50 | contacts | 6 | - | no | foot contacts |
    """

    observation_layout = LUA_OBSERVATION
    provides = "joint_position_target"

    def __init__(
        self,
        params: HexapodParams,
        hidden: list[int],
        period: float,
        noise: float,
        lua_range: float,
        q_nominal: np.ndarray,
        contact_force: float = 1.0,
        initial: np.ndarray | None = None,
    ):
        super().__init__([LUA_OBSERVATION.size, *hidden, 18], period, noise, initial)
        self.contact_force = contact_force
        self.lua_range = lua_range
        self.q_nominal = np.asarray(q_nominal, dtype=float).ravel()
        self.lower = np.tile(params.joint_lower, 6)
        self.upper = np.tile(params.joint_upper, 6)
        self.torso_state_port = declare_input(self, "torso_state")
        self.joint_state_port = declare_input(self, "joint_state")
        self.foot_contact_force_port = declare_input(self, "foot_contact_force")
        self._target_index = self.DeclareDiscreteState(self.q_nominal.copy())
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_target", self._target_index)

    def observation(self, context: Context) -> np.ndarray:
        O, T, J = LUA_OBSERVATION, TORSO_STATE, JOINT_STATE
        torso = eval_vector(self.torso_state_port, context)
        joints = eval_vector(self.joint_state_port, context)
        obs = np.empty(O.size)
        obs[O.v_WB] = torso[T.v_WB]
        obs[O.rpy] = quaternion_to_rpy(torso[T.quat_WB])
        obs[O.w_WB] = torso[T.w_WB]
        obs[O.joint_angles] = joints[J.q]
        obs[O.joint_velocities] = joints[J.v] / 10.0
        obs[O.contacts] = eval_vector(self.foot_contact_force_port, context) > self.contact_force
        return self._add_noise(context, obs)

    def reset_targets(self, context: Context) -> None:
        context.SetDiscreteState(self._target_index, self.q_nominal.copy())

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        a = self._forward(context)
        q = self.q_nominal + np.clip(a, -self.lua_range, self.lua_range)
        discrete_state.get_mutable_vector(self._target_index).SetFromVector(np.clip(q, self.lower, self.upper))


#: The networks by the key policies use (hexdrake.control.policies), with the system name the builder gives each.
NETWORK_SYSTEM_NAMES: dict[str, str] = {
    "gp": "gp_network",
    "th": "th_network",
    "lh": "lh_network",
    "lua": "lua_network",
}


def network_sizes(kind: str, config: NetworkConfig) -> list[int]:
    """Layer widths (input first) of network `kind`: what `make_network` builds, without building it."""
    inputs_outputs = {
        "gp": (GP_OBSERVATION.size, 1),
        "th": (TH_OBSERVATION.size, 1),
        "lh": (LH_OBSERVATION.size, 1),
        "lua": (LUA_OBSERVATION.size, 18),
    }
    if kind not in inputs_outputs:
        raise ValueError(f"network: unknown kind {kind!r}; accepted values are {list(NETWORK_SYSTEM_NAMES)}")
    n_in, n_out = inputs_outputs[kind]
    return [n_in, *getattr(config, f"{kind}_hidden"), n_out]


def policy_parameter_count(policy: str, config: NetworkConfig) -> int:
    """The length of `policy`'s parameter vector theta (its networks' weights, hexdrake.control.policies order)."""
    return sum(parameter_count(network_sizes(kind, config)) for kind in policy_spec(policy).networks)


def initial_weights(kind: str, config: NetworkConfig) -> np.ndarray:
    """The weights network `kind` starts from: the tripod-like GP of `tripod_like_gp_weights` for a single-layer
    GP, zeros otherwise (what `make_network` declares)."""
    if kind == "gp" and not config.gp_hidden:
        return tripod_like_gp_weights(config.gp_initial_scale)
    return np.zeros(parameter_count(network_sizes(kind, config)))


def initial_policy_parameters(policy: str, config: NetworkConfig) -> np.ndarray:
    """The parameter vector `policy` starts from (its networks' `initial_weights`, hexdrake.control.policies
    order), without building a diagram."""
    parts = [initial_weights(kind, config) for kind in policy_spec(policy).networks]
    return np.concatenate(parts) if parts else np.zeros(0)


def make_network(kind: str, params: HexapodParams, config: NetworkConfig, period: float) -> PolicyNetwork:
    """The network `kind` ("gp", "th", "lh" or "lua") for a robot, with its configured architecture."""
    noise = config.observation_noise
    if kind == "gp":
        return GaitPhaseNetwork(
            params,
            config.gp_hidden,
            period,
            noise,
            initial=initial_weights("gp", config),
            sequential=config.gp_decisions == "sequential",
        )
    if kind == "th":
        return TorsoHeightNetwork(params, config.th_hidden, period, noise, config.th_range)
    if kind == "lh":
        return LegLiftNetwork(params, config.lh_hidden, period, noise, config.lh_range)
    if kind == "lua":
        q_nominal = analytic_inverse_kinematics(params, params.nominal_feet_B())
        return EndToEndNetwork(params, config.lua_hidden, period, noise, config.lua_range, q_nominal)
    raise ValueError(f"network: unknown kind {kind!r}; accepted values are {list(NETWORK_SYSTEM_NAMES)}")
