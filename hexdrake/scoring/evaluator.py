"""The evaluator (thesis Section 2.6): distance D, smoothness S_d and power P_d.

Sampled every `period` s (the simulation iteration of the thesis's
environment: one policy step), j = 1..S. Per episode it accumulates

    d           = x_S - x_1                                     (m, along W's x)
    acc_sum     = sum_{j<S} || (v_{j+1}-v_j)/dt + c (w_{j+1}-w_j)/dt ||^2   (Eq. 2.28)
    power_sum   = sum_{j<S} sum_k |tau_jk| dt                   (Eq. 2.29, N*m*s)

with v, w the torso's linear and angular velocity in W and tau the 18
actuation torques from the physics block. Over E evaluation iterations:

    D   = sum_i d_i / (S E)                                     (Eq. 2.26, m per step)
    S_d = -(1/D) sum_i acc_sum_i / (S E) = -sum_i acc_sum_i / sum_i d_i
    P_d =  (1/D) sum_i power_sum_i / (S E) = sum_i power_sum_i / sum_i d_i

S is the configured number of samples of an episode (`planned_samples`),
not the number an episode that fell early actually took: a fall keeps the
distance it made, over the full S, as Eq. 2.26 divides by S.

The per-distance scores are undefined (NaN) without forward progress
(sum_i d_i <= 0). The constant c = `angular_weight` (m) turns angular
acceleration into the linear acceleration of a point that far from the torso
centre; the default 0.15 m is half the torso's length.

`Evaluator.accumulate` is one sample, run as one numba kernel (`_accumulate`): the power sum adds |tau| in numpy's
pairwise order and the acceleration's squared norm term by term, so the sums are the numpy oracle's
(tests/reference/systems.py) bit for bit (tests/test_system_kernels.py), without numpy's per-call overhead on 3-
and 18-element arrays at every tick.

Ports
  inputs  torso_state (13), joint_torque (18) N*m.
  output  episode_sums (4) `EPISODE_SUMS`: [d (m), acc_sum (m^2/s^4), power_sum (N*m*s), S (samples)].
Discrete state: `ACCUMULATOR`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import EPISODE_SUMS, TORSO_STATE, declare_input, declare_output, eval_vector

ACCUMULATOR = Layout(
    "evaluator_accumulator",
    Field("x_first", 1, "m", "x of the first sample"),
    Field("started", 1, "-", "1 once the first sample is taken"),
    Field("v_prev", 3, "m/s", "previous sample's torso velocity"),
    Field("w_prev", 3, "rad/s", "previous sample's angular velocity"),
    Field("tau_prev", 18, "N*m", "previous sample's torques"),
    Field("acc_sum", 1, "m^2/s^4", "Eq. 2.28's sum so far"),
    Field("power_sum", 1, "N*m*s", "Eq. 2.29's sum so far"),
    Field("samples", 1, "-", "samples taken"),
    Field("x_last", 1, "m", "x of the latest sample"),
)
_X0, _STARTED, _ACC, _POWER, _COUNT, _X_LAST = (
    ACCUMULATOR.index(n) for n in ("x_first", "started", "acc_sum", "power_sum", "samples", "x_last")
)
_V_PREV, _W_PREV, _TAU_PREV = ACCUMULATOR.v_prev, ACCUMULATOR.w_prev, ACCUMULATOR.tau_prev


@dataclass
class Scores:
    """Thesis scores over one or more episodes (see the module docstring)."""

    D: float
    S_d: float
    P_d: float
    distance: float  # mean d_i, m
    steps: int  # S, the configured number of samples per episode

    @staticmethod
    def from_sums(sums: list[np.ndarray] | np.ndarray, planned_samples: int) -> Scores:
        """Scores of E episodes' sums; S is the configured samples per episode (`planned_samples`, Eq. 2.26).

        An episode that ended early (a fall) keeps the distance it made, spread over the full S, so
        falling never raises D: D is distance per *planned* step.
        """
        if planned_samples < 1:
            raise ValueError(f"planned_samples: must be >= 1, got {planned_samples}")
        sums = np.atleast_2d(np.asarray(sums, dtype=float))
        E_ = EPISODE_SUMS
        d, acc, power = (sums[:, E_.index(n)] for n in ("d", "acc_sum", "power_sum"))
        E = len(sums)
        total_d = float(d.sum())
        D = distance_per_planned_step(total_d, planned_samples, E)
        if total_d > 0:
            S_d = -float(acc.sum()) / total_d
            P_d = float(power.sum()) / total_d
        else:
            S_d = P_d = float("nan")
        return Scores(D=D, S_d=S_d, P_d=P_d, distance=total_d / E if E else 0.0, steps=planned_samples)


def distance_per_planned_step(total_d: float, planned_samples: int, episodes: int) -> float:
    """D of Eq. 2.26: the distance `episodes` episodes covered in all, over their S planned samples each (0 for no
    episode)."""
    return total_d / (planned_samples * episodes) if episodes > 0 else 0.0


def planned_samples(seconds: float, period: float) -> int:
    """S of Eq. 2.26: the evaluator samples a full episode of `seconds` takes at one sample per `period`."""
    return max(1, int(round(seconds / period)))


class Evaluator(LeafSystem):
    """Accumulates the Section 2.6 sums; see the module docstring for ports and equations."""

    def __init__(self, period: float, angular_weight: float = 0.15):
        super().__init__()
        if not period > 0:
            raise ValueError(f"evaluator period: must be > 0 s, got {period}")
        self.period = period
        self.angular_weight = angular_weight
        self.torso_state_port = declare_input(self, "torso_state")
        self.joint_torque_port = declare_input(self, "joint_torque")
        self._state_index = self.DeclareDiscreteState(ACCUMULATOR.size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        declare_output(self, "episode_sums", self._calc, {self.xd_ticket()})

    def accumulate(self, x: np.ndarray, torso_state: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """One sample j: the accumulator after it, a pure function of the accumulator and the inputs."""
        return _accumulate(x, torso_state, torque, self.period, self.angular_weight)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._state_index).value()
        torso, torque = eval_vector(self.torso_state_port, context), eval_vector(self.joint_torque_port, context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(self.accumulate(x, torso, torque))

    def _calc(self, context: Context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state_index).value()
        d = x[_X_LAST] - x[_X0] if x[_STARTED] > 0.5 else 0.0
        output.SetFromVector([d, x[_ACC], x[_POWER], x[_COUNT]])


_V_WB, _W_WB, _X_WB = TORSO_STATE.v_WB.start, TORSO_STATE.w_WB.start, TORSO_STATE.p_WB.start
_V0, _W0, _TAU0 = _V_PREV.start, _W_PREV.start, _TAU_PREV.start


@njit(cache=True)
def _pairwise_abs_sum(values):
    """sum |values| in numpy's pairwise order for fewer than 128 elements (8 running sums, then the rest)."""
    n = values.shape[0]
    if n < 8:
        total = 0.0
        for i in range(n):
            total += abs(values[i])
        return total
    r = np.empty(8)
    for j in range(8):
        r[j] = abs(values[j])
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += abs(values[i + j])
        i += 8
    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        total += abs(values[i])
        i += 1
    return total


@njit(cache=True)
def _accumulate(x, torso_state, torque, dt, angular_weight):
    """`Evaluator.accumulate`: the new accumulator."""
    new = x.copy()
    x_now = torso_state[_X_WB]
    if x[_STARTED] < 0.5:
        new[_X0] = x_now
        new[_STARTED] = 1.0
    else:
        squared_norm = 0.0
        for k in range(3):
            a = (torso_state[_V_WB + k] - x[_V0 + k]) / dt + angular_weight * (torso_state[_W_WB + k] - x[_W0 + k]) / dt
            squared_norm += a * a
        new[_ACC] += squared_norm
        new[_POWER] += _pairwise_abs_sum(x[_TAU0 : _TAU0 + 18]) * dt
    for k in range(3):
        new[_V0 + k] = torso_state[_V_WB + k]
        new[_W0 + k] = torso_state[_W_WB + k]
    for k in range(18):
        new[_TAU0 + k] = torque[k]
    new[_COUNT] += 1
    new[_X_LAST] = x_now
    return new
