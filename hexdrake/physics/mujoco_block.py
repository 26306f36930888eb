"""MuJoCo as a third physics backend, with the Drake physics block's ports.

`MujocoPhysics` owns one `MjModel`/`MjData` pair (nothing shared between
instances, so several MuJoCo-backed diagrams can live in one process), built
by hexdrake.physics.mjcf from the same robot parameters and terrain object as
Drake's and Bullet's. It is stepped by hexdrake.physics.stepped.SteppedPhysics,
one `mj_step` per `time_step` (default 2 ms). The servos are MuJoCo position
actuators with the robot's kp, kd and effort limit, so the joint torque is
Drake's implicit PD law; the controls are the joint targets.

A restore resets the data (`mj_resetData`: no warm start, no contacts carried
over) and writes the torso and joint state, so an episode replayed from the
same state gives the same numbers.

Signals, from MuJoCo's state:
  torso_state   qpos/qvel of the free joint; MuJoCo's angular velocity is in
                the body frame B, the contract's in W: w_W = R_WB w_B.
  joint_state   the 18 hinge joints' qpos/qvel, in joint_names() order.
  foot_contact_force  N, per foot the sum over its contacts of the magnitude
                of the contact force (normal and friction), `mj_contactForce`,
                of the contacts the last step applied.
  joint_torque  N*m, the actuators' forces after the effort clamp, as the
                last step applied them.

Ports (as hexdrake.physics.drake_plant):
  input  joint_position_target (18) rad
  output torso_state (13), joint_state (36), foot_contact_force (6) N, joint_torque (18) N*m
Discrete state: hexdrake.physics.stepped.STEPPED_STATE, the four outputs stacked.
"""

from __future__ import annotations

import math

import numpy as np

from hexdrake.contract.signals import JOINT_STATE, TORSO_STATE
from hexdrake.physics.config import MujocoPhysicsConfig
from hexdrake.physics.mjcf import foot_geom_names, import_mujoco, mujoco_model_spec
from hexdrake.physics.stepped import STEPPED_STATE, SteppedPhysics
from hexdrake.robot.hexapod import HexapodParams, joint_names
from hexdrake.world.terrain import Terrain


class MujocoPhysics(SteppedPhysics):
    """See the module docstring."""

    def __init__(self, params: HexapodParams, terrain: Terrain, config: MujocoPhysicsConfig | None = None):
        mujoco = import_mujoco()
        config = MujocoPhysicsConfig() if config is None else config
        super().__init__(params, config.time_step)
        self.config = config
        self._mj = mujoco
        self.model = mujoco_model_spec(params, terrain, config).compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        joint = mujoco.mjtObj.mjOBJ_JOINT
        free = m.joint("torso_free")
        self._free_q, self._free_v = int(free.qposadr[0]), int(free.dofadr[0])
        ids = [mujoco.mj_name2id(m, joint, name) for name in joint_names()]
        actuators = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_servo") for name in joint_names()]
        # Where each signal sits, resolved once: a slice where the addresses run in order (as they do for the
        # URDF's joints), else the index array.
        self._q, self._v, self._u = (
            _as_slice(np.array(a)) for a in ([m.jnt_qposadr[j] for j in ids], [m.jnt_dofadr[j] for j in ids], actuators)
        )
        # geom id -> leg (or -1), to pick the feet's contacts out of MuJoCo's contact arrays at once.
        self._leg_of_geom = np.full(m.ngeom, -1)
        for leg, name in enumerate(foot_geom_names()):
            self._leg_of_geom[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)] = leg
        self._wrench = np.zeros(6)
        self._w_W = np.zeros(3)
        T, J, S = TORSO_STATE, JOINT_STATE, STEPPED_STATE
        self._out = {
            name: S.slice(name) for name in ("torso_state", "joint_state", "joint_torque", "foot_contact_force")
        }
        torso, joints = self._out["torso_state"].start, self._out["joint_state"].start
        self._p_WB, self._quat_WB, self._v_WB, self._w_WB = (
            _shifted(T.slice(name), torso) for name in ("p_WB", "quat_WB", "v_WB", "w_WB")
        )
        self._out_q, self._out_v = _shifted(J.slice("q"), joints), _shifted(J.slice("v"), joints)

    def _restore(self, torso: np.ndarray, joints: np.ndarray) -> None:
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        fq, fv = self._free_q, self._free_v
        d.qpos[fq : fq + 3] = torso[TORSO_STATE.p_WB]
        d.qpos[fq + 3 : fq + 7] = torso[TORSO_STATE.quat_WB]
        d.qvel[fv : fv + 3] = torso[TORSO_STATE.v_WB]
        # MuJoCo's free-joint angular velocity is in the body frame: w_B = R_WB^T w_W.
        w_B = np.zeros(3)
        quat_inverse = np.zeros(4)
        mj.mju_negQuat(quat_inverse, np.ascontiguousarray(torso[TORSO_STATE.quat_WB]))
        mj.mju_rotVecQuat(w_B, np.ascontiguousarray(torso[TORSO_STATE.w_WB]), quat_inverse)
        d.qvel[fv + 3 : fv + 6] = w_B
        d.qpos[self._q] = joints[JOINT_STATE.q]
        d.qvel[self._v] = joints[JOINT_STATE.v]
        d.ctrl[self._u] = joints[JOINT_STATE.q]
        mj.mj_forward(m, d)

    def _step(self, joint_position_target: np.ndarray, new: np.ndarray) -> None:
        mj, m, d = self._mj, self.model, self.data
        d.ctrl[self._u] = joint_position_target
        # The contacts and actuator forces mj_step leaves are those it applied over the step just taken, as
        # Drake's discrete contact results are the step's: no second mj_forward at the new state.
        mj.mj_step(m, d)
        fq, fv = self._free_q, self._free_v
        qpos, qvel = d.qpos, d.qvel
        new[self._p_WB] = qpos[fq : fq + 3]
        new[self._quat_WB] = qpos[fq + 3 : fq + 7]
        new[self._v_WB] = qvel[fv : fv + 3]
        mj.mju_rotVecQuat(self._w_W, qvel[fv + 3 : fv + 6], qpos[fq + 3 : fq + 7])
        new[self._w_WB] = self._w_W
        new[self._out_q] = qpos[self._q]
        new[self._out_v] = qvel[self._v]
        new[self._out["joint_torque"]] = d.actuator_force[self._u]
        force = np.zeros(6)
        if d.ncon:
            legs = self._leg_of_geom[d.contact.geom]  # (ncon, 2): each side's leg, -1 for a non-foot geom
            wrench = self._wrench
            for i in np.flatnonzero((legs >= 0).any(axis=1)).tolist():
                mj.mj_contactForce(m, d, i, wrench)
                force[max(legs[i, 0], legs[i, 1])] += math.sqrt(
                    wrench[0] * wrench[0] + wrench[1] * wrench[1] + wrench[2] * wrench[2]
                )
        new[self._out["foot_contact_force"]] = force


def _as_slice(addresses: np.ndarray) -> slice | np.ndarray:
    """`addresses` as the slice they span when they run one by one upward, else unchanged."""
    first = int(addresses[0])
    if np.array_equal(addresses, np.arange(first, first + len(addresses))):
        return slice(first, first + len(addresses))
    return addresses


def _shifted(where: slice, offset: int) -> slice:
    return slice(where.start + offset, where.stop + offset)
