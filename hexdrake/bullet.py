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
from a clean clone, a new context), Bullet is first restored from it, so
episodes restart cleanly like Drake's.

Ports (as hexdrake.plant):
  input  joint_position_target (18) rad
  output torso_state (13), joint_state (36), foot_contact_force (6) N, joint_torque (18) N*m
Discrete state: [torso_state (13), joint_state (36), foot_contact_force (6), joint_torque (18)].
"""

from __future__ import annotations

import ctypes
import os
import tempfile
from pathlib import Path

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hexdrake.hexapod import LEG_NAMES, HexapodParams, joint_names
from hexdrake.kinematics import analytic_inverse_kinematics
from hexdrake.terrain import Terrain

def _import_pybullet():
    """Imports pybullet without its build banner on stdout (which would corrupt --json output)."""
    import sys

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


_TORSO, _JOINTS, _CONTACT, _TORQUE = slice(0, 13), slice(13, 49), slice(49, 55), slice(55, 73)
_SIZE = 73


class BulletPhysics(LeafSystem):
    """See the module docstring."""

    def __init__(self, params: HexapodParams, terrain: Terrain, time_step: float = 1 / 240,
                 terrain_friction: float = 0.9, position_gain: float = 0.3, velocity_gain: float = 0.3):
        super().__init__()
        pybullet = _import_pybullet()
        self.params = params
        self.time_step = time_step
        self.position_gain, self.velocity_gain = position_gain, velocity_gain
        self._pb = pybullet
        self._client = pybullet.connect(pybullet.DIRECT)
        self._files = tempfile.TemporaryDirectory(prefix="hexdrake_bullet_")
        folder = Path(self._files.name)
        (folder / "hexapod.urdf").write_text(params.to_urdf())
        terrain.save_obj(folder / "terrain.obj")
        c = self._client
        pybullet.setGravity(0, 0, -9.81, physicsClientId=c)
        pybullet.setTimeStep(time_step, physicsClientId=c)
        shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=str(folder / "terrain.obj"),
                                              flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c)
        self._terrain = pybullet.createMultiBody(0, shape, physicsClientId=c)
        pybullet.changeDynamics(self._terrain, -1, lateralFriction=terrain_friction, physicsClientId=c)
        self._robot = pybullet.loadURDF(str(folder / "hexapod.urdf"), [0, 0, 1],
                                        flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        names = {pybullet.getJointInfo(self._robot, j, physicsClientId=c)[1].decode(): j
                 for j in range(pybullet.getNumJoints(self._robot, physicsClientId=c))}
        self._joints = [names[n] for n in joint_names()]
        self._feet = [names[f"{leg}_foot_joint"] for leg in LEG_NAMES]  # a fixed joint's child link = foot
        for link in range(-1, pybullet.getNumJoints(self._robot, physicsClientId=c)):
            pybullet.changeDynamics(self._robot, link, lateralFriction=params.friction, physicsClientId=c)
        for j in self._joints:  # free joints: no default velocity motor or damping
            pybullet.setJointMotorControl2(self._robot, j, pybullet.VELOCITY_CONTROL, force=0, physicsClientId=c)
            pybullet.changeDynamics(self._robot, j, linearDamping=0, angularDamping=0, physicsClientId=c)
        self._effort = [params.effort_limit] * 18

        self.joint_target_port = self.DeclareVectorInputPort("joint_position_target", 18)
        self._state_index = self.DeclareDiscreteState(self.standing_state(0.0))
        self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._update)
        for name, where in (("torso_state", _TORSO), ("joint_state", _JOINTS), ("foot_contact_force", _CONTACT),
                            ("joint_torque", _TORQUE)):
            self._slice_output(name, where)
        self._last_written: np.ndarray | None = None

    def _slice_output(self, name: str, where: slice) -> None:
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(context.get_discrete_state(self._state_index).value()[where])

        self.DeclareVectorOutputPort(name, where.stop - where.start, calc, prerequisites_of_calc={self.xd_ticket()})

    def __del__(self) -> None:
        try:
            self._pb.disconnect(self._client)
        except Exception:  # already disconnected or interpreter shutting down
            pass

    # ------------------------------------------------------------ state
    def standing_state(self, ground: float, drop: float = 0.003) -> np.ndarray:
        p = self.params
        x = np.zeros(_SIZE)
        x[0:3] = [0.0, 0.0, ground + drop + p.default_torso_height]
        x[3] = 1.0
        x[13:31] = analytic_inverse_kinematics(p, p.nominal_feet_B()).ravel()
        return x

    def set_standing_state(self, root_context, terrain_height: float = 0.0) -> None:
        self.GetMyMutableContextFromRoot(root_context).SetDiscreteState(self._state_index,
                                                                        self.standing_state(terrain_height))

    def _restore(self, x: np.ndarray) -> None:
        pb, c = self._pb, self._client
        w, qx, qy, qz = x[3:7]
        pb.resetBasePositionAndOrientation(self._robot, x[0:3].tolist(), [qx, qy, qz, w], physicsClientId=c)
        pb.resetBaseVelocity(self._robot, x[7:10].tolist(), x[10:13].tolist(), physicsClientId=c)
        for k, j in enumerate(self._joints):
            pb.resetJointState(self._robot, j, float(x[13 + k]), float(x[31 + k]), physicsClientId=c)

    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state_index).value()
        if self._last_written is None or not np.array_equal(x, self._last_written):
            self._restore(x)
        pb, c, robot = self._pb, self._client, self._robot
        pb.setJointMotorControlArray(robot, self._joints, pb.POSITION_CONTROL,
                                     targetPositions=self.joint_target_port.Eval(context).tolist(),
                                     targetVelocities=[0.0] * 18, forces=self._effort,
                                     positionGains=[self.position_gain] * 18,
                                     velocityGains=[self.velocity_gain] * 18, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
        new = np.empty(_SIZE)
        pos, orn = pb.getBasePositionAndOrientation(robot, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(robot, physicsClientId=c)
        new[0:3] = pos
        new[3:7] = (orn[3], orn[0], orn[1], orn[2])
        new[7:10] = lin
        new[10:13] = ang
        states = pb.getJointStates(robot, self._joints, physicsClientId=c)
        new[13:31] = [s[0] for s in states]
        new[31:49] = [s[1] for s in states]
        new[55:73] = [s[3] for s in states]
        force = np.zeros(6)
        for point in pb.getContactPoints(bodyA=robot, bodyB=self._terrain, physicsClientId=c):
            link = point[3]
            if link in self._feet:
                normal = point[9]
                f1, f2 = point[10], point[12]
                force[self._feet.index(link)] += (normal * normal + f1 * f1 + f2 * f2) ** 0.5
        new[49:55] = force
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(new)
        self._last_written = new
