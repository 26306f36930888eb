"""Bullet (pybullet) as a second physics backend, with the Drake physics block's ports.

`BulletPhysics` is a LeafSystem that owns one pybullet client in DIRECT mode
(nothing shared between instances, so several Bullet-backed diagrams can live
in one process). It loads the same generated URDF and the same terrain (its
closed mesh as a concave triangle mesh, `GEOM_FORCE_CONCAVE_TRIMESH`, or with
`terrain_shape: heightfield` Bullet's height field where the terrain is a
height function), and position-controls the joints with Bullet's motor
constraints (`POSITION_CONTROL`) capped at the servos' effort limit -- or, with
`servo: pd_torque`, applies Drake's PD law as joint torques (`TORQUE_CONTROL`).

It is stepped by hexdrake.physics.stepped.SteppedPhysics, one Bullet step per
`time_step` (default 1/240 s, the thesis's PyBullet rate). A restore loads a
fresh robot body, which carries none of the contact points and constraint
impulses Bullet caches between steps.

Ports (as hexdrake.physics.drake_plant):
  input  joint_position_target (18) rad
  output torso_state (13), joint_state (36), foot_contact_force (6) N, joint_torque (18) N*m
Discrete state: hexdrake.physics.stepped.STEPPED_STATE, the four outputs stacked.
"""

from __future__ import annotations

import ctypes
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from hexdrake.contract.signals import JOINT_STATE, TORSO_STATE
from hexdrake.physics.config import BulletPhysicsConfig
from hexdrake.physics.stepped import STEPPED_STATE, SteppedPhysics
from hexdrake.robot.hexapod import LEG_NAMES, HexapodParams, joint_names
from hexdrake.world.course import Course, terrain_parts
from hexdrake.world.terrain import Terrain


def _import_pybullet():
    """Imports pybullet without its build banner on stdout (which would corrupt --json output)."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            import pybullet

            # The banner sits in C's stdout buffer: flush it into /dev/null before restoring fd 1.
            ctypes.CDLL(None).fflush(None)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet


class BulletPhysics(SteppedPhysics):
    """See the module docstring."""

    def __init__(self, params: HexapodParams, terrain: Terrain | Course, config: BulletPhysicsConfig | None = None):
        pybullet = _import_pybullet()
        config = BulletPhysicsConfig() if config is None else config
        time_step = config.time_step
        super().__init__(params, time_step)
        self.config = config
        self.position_gain, self.velocity_gain = config.position_gain, config.velocity_gain
        self._pb = pybullet
        self._client = pybullet.connect(pybullet.DIRECT)
        c = self._client
        pybullet.setGravity(0, 0, -9.81, physicsClientId=c)
        pybullet.setTimeStep(time_step, physicsClientId=c)
        # One static body per terrain part (a course's segments, each its preset's own shape).
        self._terrain_bodies = [self._add_terrain(part, config.terrain_shape) for part in terrain_parts(terrain)]
        for body in self._terrain_bodies:
            pybullet.changeDynamics(body, -1, lateralFriction=config.terrain_friction, physicsClientId=c)
        self._urdf_text = params.to_urdf()
        self._robot = self._load_robot()
        names = {
            pybullet.getJointInfo(self._robot, j, physicsClientId=c)[1].decode(): j
            for j in range(pybullet.getNumJoints(self._robot, physicsClientId=c))
        }
        self._joints = [names[n] for n in joint_names()]
        self._feet = [names[f"{leg}_foot_joint"] for leg in LEG_NAMES]  # a fixed joint's child link = foot
        self._effort = [params.effort_limit] * 18

    def __del__(self) -> None:
        try:
            self._pb.disconnect(self._client)
        except Exception:  # already disconnected or interpreter shutting down
            pass

    def _add_terrain(self, terrain: Terrain, shape_kind: str) -> int:
        """The terrain as one static body: Bullet's height field on the vertex grid, or the closed mesh."""
        pb, c = self._pb, self._client
        H = terrain.vertex_heights
        if shape_kind == "heightfield" and H is not None:
            xs, ys = terrain.xs, terrain.ys
            # Bullet's rows run along x (x fastest in the data); it centres the field on its height range.
            shape = pb.createCollisionShape(
                pb.GEOM_HEIGHTFIELD,
                meshScale=[xs[1] - xs[0], ys[1] - ys[0], 1.0],
                heightfieldData=H.ravel(order="F").tolist(),
                numHeightfieldRows=H.shape[0],
                numHeightfieldColumns=H.shape[1],
                physicsClientId=c,
            )
            centre = [0.5 * (xs[0] + xs[-1]), 0.5 * (ys[0] + ys[-1]), 0.5 * (float(H.min()) + float(H.max()))]
            return pb.createMultiBody(0, shape, basePosition=centre, physicsClientId=c)
        # pybullet reads models from files only; each file lives just while pybullet loads it, so that no process
        # (a pool worker ends without running finalizers) leaves one behind.
        with tempfile.TemporaryDirectory(prefix="hexdrake_bullet_") as folder:
            terrain.save_obj(Path(folder) / "terrain.obj")
            shape = pb.createCollisionShape(
                pb.GEOM_MESH,
                fileName=str(Path(folder) / "terrain.obj"),
                flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=c,
            )
        return pb.createMultiBody(0, shape, physicsClientId=c)

    def _load_robot(self) -> int:
        """Loads the robot into the world: its links' friction, its joints free (no default motor, no damping)."""
        pb, c = self._pb, self._client
        with tempfile.TemporaryDirectory(prefix="hexdrake_bullet_") as folder:
            urdf = Path(folder) / "hexapod.urdf"
            urdf.write_text(self._urdf_text)
            robot = pb.loadURDF(str(urdf), [0, 0, 1], flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        for link in range(-1, pb.getNumJoints(robot, physicsClientId=c)):
            pb.changeDynamics(robot, link, lateralFriction=self.params.friction, physicsClientId=c)
        for j in range(pb.getNumJoints(robot, physicsClientId=c)):
            if pb.getJointInfo(robot, j, physicsClientId=c)[2] != pb.JOINT_FIXED:
                pb.setJointMotorControl2(robot, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=c)
                pb.changeDynamics(robot, j, linearDamping=0, angularDamping=0, physicsClientId=c)
        return robot

    def _restore(self, torso: np.ndarray, joints: np.ndarray) -> None:
        pb, c = self._pb, self._client
        # A fresh robot body: Bullet keeps contact points and constraint impulses between steps (its warm start),
        # and a body that touched the ground at the end of one episode would carry them into the next.
        pb.removeBody(self._robot, physicsClientId=c)
        self._robot = self._load_robot()
        w, qx, qy, qz = torso[TORSO_STATE.quat_WB]
        pb.resetBasePositionAndOrientation(
            self._robot, torso[TORSO_STATE.p_WB].tolist(), [qx, qy, qz, w], physicsClientId=c
        )
        pb.resetBaseVelocity(
            self._robot, torso[TORSO_STATE.v_WB].tolist(), torso[TORSO_STATE.w_WB].tolist(), physicsClientId=c
        )
        q, v = joints[JOINT_STATE.q], joints[JOINT_STATE.v]
        for k, j in enumerate(self._joints):
            pb.resetJointState(self._robot, j, float(q[k]), float(v[k]), physicsClientId=c)

    def _step(self, joint_position_target: np.ndarray, new: np.ndarray) -> None:
        pb, c, robot = self._pb, self._client, self._robot
        pd_torque = None
        if self.config.servo == "pd_torque":
            # Drake's servo law, explicit: tau = kp (q_d - q) - kd v within the effort limit, from this step's state.
            p = self.params
            before = pb.getJointStates(robot, self._joints, physicsClientId=c)
            q, v = np.array([s[0] for s in before]), np.array([s[1] for s in before])
            pd_torque = np.clip(p.kp * (joint_position_target - q) - p.kd * v, -p.effort_limit, p.effort_limit)
            pb.setJointMotorControlArray(
                robot, self._joints, pb.TORQUE_CONTROL, forces=pd_torque.tolist(), physicsClientId=c
            )
        else:
            pb.setJointMotorControlArray(
                robot,
                self._joints,
                pb.POSITION_CONTROL,
                targetPositions=joint_position_target.tolist(),
                targetVelocities=[0.0] * 18,
                forces=self._effort,
                positionGains=[self.position_gain] * 18,
                velocityGains=[self.velocity_gain] * 18,
                physicsClientId=c,
            )
        pb.stepSimulation(physicsClientId=c)
        torso, joints = new[STEPPED_STATE.torso_state], new[STEPPED_STATE.joint_state]
        pos, orn = pb.getBasePositionAndOrientation(robot, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(robot, physicsClientId=c)
        torso[TORSO_STATE.p_WB] = pos
        torso[TORSO_STATE.quat_WB] = (orn[3], orn[0], orn[1], orn[2])
        torso[TORSO_STATE.v_WB] = lin
        torso[TORSO_STATE.w_WB] = ang
        states = pb.getJointStates(robot, self._joints, physicsClientId=c)
        joints[JOINT_STATE.q] = [s[0] for s in states]
        joints[JOINT_STATE.v] = [s[1] for s in states]
        new[STEPPED_STATE.joint_torque] = [s[3] for s in states] if pd_torque is None else pd_torque
        force = np.zeros(6)
        for body in self._terrain_bodies:
            for point in pb.getContactPoints(bodyA=robot, bodyB=body, physicsClientId=c):
                link = point[3]
                if link in self._feet:
                    normal = point[9]
                    f1, f2 = point[10], point[12]
                    force[self._feet.index(link)] += (normal * normal + f1 * f1 + f2 * f2) ** 0.5
        new[STEPPED_STATE.foot_contact_force] = force
