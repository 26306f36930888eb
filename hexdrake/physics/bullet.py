"""Bullet (pybullet) as a second physics backend, with the Drake physics block's ports.

`BulletPhysics` is a LeafSystem that owns one pybullet client in DIRECT mode
(nothing shared between instances, so several Bullet-backed diagrams can live
in one process). It loads the same generated URDF and the same terrain mesh
(as a concave triangle mesh, `GEOM_FORCE_CONCAVE_TRIMESH`), and position-
controls the joints with Bullet's motor constraints (`POSITION_CONTROL`)
capped at the servos' effort limit.

Every `time_step` (default 1/240 s, the thesis's PyBullet rate) a discrete
update applies the joint targets, steps Bullet once and stores what the rest
of the diagram reads in the discrete state, so the outputs are ordinary state
outputs. If the context's state is not what this system last wrote (a reset
from a clean clone, a new context), Bullet is first restored from it -- into a
freshly loaded robot body, which carries none of the contact points and
constraint impulses Bullet caches between steps -- so episodes restart cleanly
like Drake's.

Ports (as hexdrake.physics.drake_plant):
  input  joint_position_target (18) rad
  output torso_state (13), joint_state (36), foot_contact_force (6) N, joint_torque (18) N*m
Discrete state: `BULLET_STATE`, the four outputs stacked.
"""

from __future__ import annotations

import ctypes
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from hexdrake.contract.layout import Field, Layout
from hexdrake.contract.signals import (
    JOINT_STATE,
    PHYSICS_OUTPUTS,
    SIGNALS,
    TORSO_STATE,
    declare_input,
    declare_output,
    eval_vector,
)
from hexdrake.physics.config import BulletPhysicsConfig
from hexdrake.robot.hexapod import LEG_NAMES, HexapodParams, joint_names
from hexdrake.robot.kinematics import analytic_inverse_kinematics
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


#: The discrete state: the physics outputs of the contract, in PHYSICS_OUTPUTS order.
BULLET_STATE = Layout("bullet_state", *(Field(name, int(SIGNALS[name].size or 0), SIGNALS[name].unit)
                                        for name in PHYSICS_OUTPUTS))


class BulletPhysics(LeafSystem):
    """See the module docstring."""

    def __init__(self, params: HexapodParams, terrain: Terrain, config: BulletPhysicsConfig | None = None):
        super().__init__()
        pybullet = _import_pybullet()
        config = BulletPhysicsConfig() if config is None else config
        self.params = params
        self.config = config
        time_step = config.time_step
        self.position_gain, self.velocity_gain = config.position_gain, config.velocity_gain
        self._pb = pybullet
        self._client = pybullet.connect(pybullet.DIRECT)
        c = self._client
        pybullet.setGravity(0, 0, -9.81, physicsClientId=c)
        pybullet.setTimeStep(time_step, physicsClientId=c)
        # pybullet reads models from files only; each file lives just while pybullet loads it, so that no process
        # (a pool worker ends without running finalizers) leaves one behind.
        with tempfile.TemporaryDirectory(prefix="hexdrake_bullet_") as folder:
            terrain.save_obj(Path(folder) / "terrain.obj")
            shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=str(Path(folder) / "terrain.obj"),
                                                  flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c)
        self._terrain = pybullet.createMultiBody(0, shape, physicsClientId=c)
        pybullet.changeDynamics(self._terrain, -1, lateralFriction=config.terrain_friction, physicsClientId=c)
        self._urdf_text = params.to_urdf()
        self._robot = self._load_robot()
        names = {pybullet.getJointInfo(self._robot, j, physicsClientId=c)[1].decode(): j
                 for j in range(pybullet.getNumJoints(self._robot, physicsClientId=c))}
        self._joints = [names[n] for n in joint_names()]
        self._feet = [names[f"{leg}_foot_joint"] for leg in LEG_NAMES]  # a fixed joint's child link = foot
        self._effort = [params.effort_limit] * 18

        self.joint_target_port = declare_input(self, "joint_position_target")
        self._state_index = self.DeclareDiscreteState(self.standing_state(0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        for name in PHYSICS_OUTPUTS:
            self._slice_output(name, BULLET_STATE.slice(name))
        self._last_written: np.ndarray | None = None

    @property
    def system(self) -> BulletPhysics:
        return self

    @property
    def has_scene_graph(self) -> bool:
        return False

    def _slice_output(self, name: str, where: slice) -> None:
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(context.get_discrete_state(self._state_index).value()[where])

        declare_output(self, name, calc, {self.xd_ticket()})

    def __del__(self) -> None:
        try:
            self._pb.disconnect(self._client)
        except Exception:  # already disconnected or interpreter shutting down
            pass

    # ------------------------------------------------------------ state
    def standing_state(self, ground: float, drop: float = 0.003) -> np.ndarray:
        p = self.params
        x = np.zeros(BULLET_STATE.size)
        torso, joints = x[BULLET_STATE.torso_state], x[BULLET_STATE.joint_state]
        torso[TORSO_STATE.p_WB] = [0.0, 0.0, ground + drop + p.default_torso_height]
        torso[TORSO_STATE.quat_WB.start] = 1.0
        joints[JOINT_STATE.q] = analytic_inverse_kinematics(p, p.nominal_feet_B()).ravel()
        return x

    def set_standing_state(self, root_context: Context, terrain_height: float = 0.0) -> None:
        self.GetMyMutableContextFromRoot(root_context).SetDiscreteState(self._state_index,
                                                                        self.standing_state(terrain_height))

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

    def _restore(self, x: np.ndarray) -> None:
        pb, c = self._pb, self._client
        # A fresh robot body: Bullet keeps contact points and constraint impulses between steps (its warm start),
        # and a body that touched the ground at the end of one episode would carry them into the next.
        pb.removeBody(self._robot, physicsClientId=c)
        self._robot = self._load_robot()
        torso, joints = x[BULLET_STATE.torso_state], x[BULLET_STATE.joint_state]
        w, qx, qy, qz = torso[TORSO_STATE.quat_WB]
        pb.resetBasePositionAndOrientation(self._robot, torso[TORSO_STATE.p_WB].tolist(), [qx, qy, qz, w],
                                           physicsClientId=c)
        pb.resetBaseVelocity(self._robot, torso[TORSO_STATE.v_WB].tolist(), torso[TORSO_STATE.w_WB].tolist(),
                             physicsClientId=c)
        q, v = joints[JOINT_STATE.q], joints[JOINT_STATE.v]
        for k, j in enumerate(self._joints):
            pb.resetJointState(self._robot, j, float(q[k]), float(v[k]), physicsClientId=c)

    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state_index).value()
        if self._last_written is None or not np.array_equal(x, self._last_written):
            self._restore(x)
        pb, c, robot = self._pb, self._client, self._robot
        pb.setJointMotorControlArray(robot, self._joints, pb.POSITION_CONTROL,
                                     targetPositions=eval_vector(self.joint_target_port, context).tolist(),
                                     targetVelocities=[0.0] * 18, forces=self._effort,
                                     positionGains=[self.position_gain] * 18,
                                     velocityGains=[self.velocity_gain] * 18, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
        new = np.empty(BULLET_STATE.size)
        torso, joints = new[BULLET_STATE.torso_state], new[BULLET_STATE.joint_state]
        pos, orn = pb.getBasePositionAndOrientation(robot, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(robot, physicsClientId=c)
        torso[TORSO_STATE.p_WB] = pos
        torso[TORSO_STATE.quat_WB] = (orn[3], orn[0], orn[1], orn[2])
        torso[TORSO_STATE.v_WB] = lin
        torso[TORSO_STATE.w_WB] = ang
        states = pb.getJointStates(robot, self._joints, physicsClientId=c)
        joints[JOINT_STATE.q] = [s[0] for s in states]
        joints[JOINT_STATE.v] = [s[1] for s in states]
        new[BULLET_STATE.joint_torque] = [s[3] for s in states]
        force = np.zeros(6)
        for point in pb.getContactPoints(bodyA=robot, bodyB=self._terrain, physicsClientId=c):
            link = point[3]
            if link in self._feet:
                normal = point[9]
                f1, f2 = point[10], point[12]
                force[self._feet.index(link)] += (normal * normal + f1 * f1 + f2 * f2) ** 0.5
        new[BULLET_STATE.foot_contact_force] = force
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)
        self._last_written = new
