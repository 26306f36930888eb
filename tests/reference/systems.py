"""The per-tick systems' rules in numpy: the oracles of the tripod's decision (Algorithm 4), the evaluator's sample
(Eq. 2.26-2.29) and the GP / TH / LH observations (Tables 2.5, 2.7, 2.9). tests/test_system_kernels.py requires
the library's kernels to give their numbers bit for bit at every tick of real episodes; bench/reference_systems.py
runs a diagram on them to time both.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context

from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.contract.signals import GENERATOR_STATE, JOINT_STATE, TORSO_STATE, eval_vector
from hexdrake.control.movement import SWING_PLACE
from hexdrake.control.networks import (
    GP_OBSERVATION,
    LH_OBSERVATION,
    TH_OBSERVATION,
    GaitPhaseNetwork,
    LegLiftNetwork,
    TorsoHeightNetwork,
)
from hexdrake.control.tripod import TripodController
from hexdrake.robot.hexapod import LEG_RELATIVE_ORDER, TRIPOD_GROUPS
from hexdrake.scoring.evaluator import ACCUMULATOR, Evaluator
from hexdrake.world.perception import eval_heightmap

_X0, _STARTED, _ACC, _POWER, _COUNT, _X_LAST = (
    ACCUMULATOR.index(n) for n in ("x_first", "started", "acc_sum", "power_sum", "samples", "x_last")
)
_V_PREV, _W_PREV, _TAU_PREV = ACCUMULATOR.v_prev, ACCUMULATOR.w_prev, ACCUMULATOR.tau_prev


def tripod_decide(controller: TripodController, generator_state: np.ndarray, foot_force: np.ndarray) -> np.ndarray:
    """Algorithm 4's gait phases (6,) from the generator's state and the foot forces (N)."""
    L = GENERATOR_STATE
    swinging = generator_state[L.phase] > 0.5
    phase = swinging.copy()
    stuck = generator_state[L.stuck] > 0.5
    g1, g2 = (np.array(g) for g in TRIPOD_GROUPS)
    if not phase[g1].any() and stuck[g2].any():
        phase[g2] = True
    if not phase[g2].any() and stuck[g1].any():
        phase[g1] = True
    arrived = generator_state[L.distance] < controller.stance_threshold
    landed = (generator_state[L.swing_subphase] == SWING_PLACE) & (foot_force > controller.touchdown_force)
    phase[arrived | (swinging & landed)] = False
    return phase.astype(float)


def evaluator_accumulate(
    evaluator: Evaluator, x: np.ndarray, torso_state: np.ndarray, torque: np.ndarray
) -> np.ndarray:
    """One evaluator sample j: the accumulator after it."""
    x = x.copy()
    v, w = torso_state[TORSO_STATE.v_WB], torso_state[TORSO_STATE.w_WB]
    x_now = torso_state[TORSO_STATE.p_WB.start]
    if x[_STARTED] < 0.5:
        x[_X0] = x_now
        x[_STARTED] = 1.0
    else:
        dt = evaluator.period
        a = (v - x[_V_PREV]) / dt + evaluator.angular_weight * (w - x[_W_PREV]) / dt
        x[_ACC] += float(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])  # in this order, never BLAS's
        x[_POWER] += float(np.abs(x[_TAU_PREV]).sum()) * dt
    x[_V_PREV], x[_W_PREV], x[_TAU_PREV] = v, w, torque
    x[_COUNT] += 1
    x[_X_LAST] = x_now
    return x


def gp_observation(network: GaitPhaseNetwork, context: Context) -> np.ndarray:
    """GP's (6, 25) observations (Table 2.5), noise added."""
    L, O = GENERATOR_STATE, GP_OBSERVATION
    x = eval_vector(network.generator_state_port, context)
    contact = (eval_vector(network.foot_contact_force_port, context) > network.contact_force).astype(float)
    q = eval_vector(network.joint_state_port, context)[JOINT_STATE.q].reshape(6, 3)
    obs = np.empty((6, O.size))
    obs[:, O.phases] = x[L.phase][LEG_RELATIVE_ORDER]
    obs[:, O.stuck] = x[L.stuck][LEG_RELATIVE_ORDER]
    obs[:, O.contacts] = contact[LEG_RELATIVE_ORDER]
    obs[:, O.distance.start] = x[L.distance] / network.radius
    obs[:, O.normal] = x[L.normal]
    obs[:, O.joint_angles] = q
    return network._add_noise(context, obs)


def th_observation(network: TorsoHeightNetwork, context: Context) -> np.ndarray:
    """TH's (25,) observation (Table 2.7), noise added."""
    L, O, T = GENERATOR_STATE, TH_OBSERVATION, TORSO_STATE
    x = eval_vector(network.generator_state_port, context)
    torso = eval_vector(network.torso_state_port, context)
    heightmap = eval_heightmap(network.heightmap_port, context)
    p_WB = torso[T.p_WB]
    obs = np.empty(O.size)
    obs[O.phases] = x[L.phase]
    obs[O.stuck] = x[L.stuck]
    obs[O.contacts] = eval_vector(network.foot_contact_force_port, context) > network.contact_force
    obs[O.normal] = x[L.normal]
    obs[O.rpy] = quaternion_to_rpy(torso[T.quat_WB])
    obs[O.height.start] = (p_WB[2] - heightmap.sample_one(p_WB[0], p_WB[1])) / network.height_scale
    return network._add_noise(context, obs)


def lh_observation(network: LegLiftNetwork, context: Context) -> np.ndarray:
    """LH's (6, 8) observations (Table 2.9), noise added."""
    L, O = GENERATOR_STATE, LH_OBSERVATION
    x = eval_vector(network.generator_state_port, context)
    feet = x[L.feet].reshape(6, 3)
    ground = eval_heightmap(network.heightmap_port, context).sample(feet[:, :2])
    obs = np.empty((6, O.size))
    obs[:, O.normal] = x[L.normal]
    obs[:, O.joint_angles] = eval_vector(network.joint_state_port, context)[JOINT_STATE.q].reshape(6, 3)
    obs[:, O.contact.start] = eval_vector(network.foot_contact_force_port, context) > network.contact_force
    obs[:, O.foot_height.start] = (feet[:, 2] - network.foot_radius - ground) / network.lift_scale
    return network._add_noise(context, obs)


#: The oracle of each network's observation, by class.
OBSERVATIONS = {GaitPhaseNetwork: gp_observation, TorsoHeightNetwork: th_observation, LegLiftNetwork: lh_observation}
