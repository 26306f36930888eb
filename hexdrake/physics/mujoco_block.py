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
        self._joint_q = np.array([m.jnt_qposadr[j] for j in ids])
        self._joint_v = np.array([m.jnt_dofadr[j] for j in ids])
        self._actuators = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_servo")
                                    for name in joint_names()])
        self._foot_of_geom = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name): leg
                              for leg, name in enumerate(foot_geom_names())}
        self._wrench = np.zeros(6)
        self._w_W = np.zeros(3)

    def _restore(self, torso: np.ndarray, joints: np.ndarray) -> None:
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        fq, fv = self._free_q, self._free_v
        d.qpos[fq:fq + 3] = torso[TORSO_STATE.p_WB]
        d.qpos[fq + 3:fq + 7] = torso[TORSO_STATE.quat_WB]
        d.qvel[fv:fv + 3] = torso[TORSO_STATE.v_WB]
        # MuJoCo's free-joint angular velocity is in the body frame: w_B = R_WB^T w_W.
        w_B = np.zeros(3)
        quat_inverse = np.zeros(4)
        mj.mju_negQuat(quat_inverse, np.ascontiguousarray(torso[TORSO_STATE.quat_WB]))
        mj.mju_rotVecQuat(w_B, np.ascontiguousarray(torso[TORSO_STATE.w_WB]), quat_inverse)
        d.qvel[fv + 3:fv + 6] = w_B
        d.qpos[self._joint_q] = joints[JOINT_STATE.q]
        d.qvel[self._joint_v] = joints[JOINT_STATE.v]
        d.ctrl[self._actuators] = joints[JOINT_STATE.q]
        mj.mj_forward(m, d)

    def _step(self, joint_position_target: np.ndarray, new: np.ndarray) -> None:
        mj, m, d = self._mj, self.model, self.data
        d.ctrl[self._actuators] = joint_position_target
        # The contacts and actuator forces mj_step leaves are those it applied over the step just taken, as
        # Drake's discrete contact results are the step's: no second mj_forward at the new state.
        mj.mj_step(m, d)
        torso, joints = new[STEPPED_STATE.torso_state], new[STEPPED_STATE.joint_state]
        fq, fv = self._free_q, self._free_v
        torso[TORSO_STATE.p_WB] = d.qpos[fq:fq + 3]
        torso[TORSO_STATE.quat_WB] = d.qpos[fq + 3:fq + 7]
        torso[TORSO_STATE.v_WB] = d.qvel[fv:fv + 3]
        mj.mju_rotVecQuat(self._w_W, d.qvel[fv + 3:fv + 6].copy(), d.qpos[fq + 3:fq + 7].copy())
        torso[TORSO_STATE.w_WB] = self._w_W
        joints[JOINT_STATE.q] = d.qpos[self._joint_q]
        joints[JOINT_STATE.v] = d.qvel[self._joint_v]
        new[STEPPED_STATE.joint_torque] = d.actuator_force[self._actuators]
        force = np.zeros(6)
        feet, wrench = self._foot_of_geom, self._wrench
        for i in range(d.ncon):
            contact = d.contact[i]
            leg = feet.get(int(contact.geom1), feet.get(int(contact.geom2)))
            if leg is not None:
                mj.mj_contactForce(m, d, i, wrench)
                force[leg] += math.sqrt(wrench[0] * wrench[0] + wrench[1] * wrench[1] + wrench[2] * wrench[2])
        new[STEPPED_STATE.foot_contact_force] = force
