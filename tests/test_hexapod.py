"""The parametric robot: its URDF is the robot the kinematics describe."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from hexdrake.robot.hexapod import LEG_NAMES, HexapodParams, joint_names
from hexdrake.robot.kinematics import forward_kinematics

ROOT = Path(__file__).resolve().parents[1]


def test_committed_urdf_is_what_the_defaults_generate():
    assert (ROOT / "models" / "hexapod.urdf").read_text() == HexapodParams().to_urdf()


def _drake_feet(params: HexapodParams, q: np.ndarray) -> np.ndarray:
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(params.to_urdf(), "urdf")
    plant.Finalize()
    context = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(n) for n in joint_names()]
    torso = plant.GetBodyByName("torso").body_frame()
    feet = [plant.GetBodyByName(f"{leg}_foot").body_frame() for leg in LEG_NAMES]
    out = np.zeros(q.shape)
    for n in range(len(q)):
        for joint, angle in zip(joints, q[n].ravel()):
            joint.set_angle(context, angle)
        for i, foot in enumerate(feet):
            out[n, i] = plant.CalcRelativeTransform(context, torso, foot).translation()
    return out


@pytest.mark.parametrize("robot", ["params", "other_params"])
def test_drake_forward_kinematics_matches_dh_chain(robot, request):
    params = request.getfixturevalue(robot)
    q = np.random.default_rng(5).uniform(params.joint_lower, params.joint_upper, (1000, 6, 3))
    np.testing.assert_allclose(_drake_feet(params, q), forward_kinematics(params, q), atol=1e-9, rtol=0)


def test_urdf_carries_servo_limits_gains_and_hydroelastic_shapes(params):
    plant = MultibodyPlant(0.001)
    Parser(plant).AddModelsFromString(params.to_urdf(), "urdf")
    plant.Finalize()
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    assert [a.joint().name() for a in actuators] == joint_names()
    for a in actuators:
        assert a.effort_limit() == pytest.approx(params.effort_limit)
        assert a.has_controller()
        assert a.get_controller_gains().p == pytest.approx(params.kp)
        assert a.get_controller_gains().d == pytest.approx(params.kd)
    text = params.to_urdf()
    # Torso, 2 leg links and a foot per leg collide; every one is compliant hydroelastic.
    assert text.count("<collision") == 1 + 6 * 3
    assert text.count("<drake:compliant_hydroelastic/>") == 1 + 6 * 3
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(params.total_mass)


def test_pybullet_loads_the_same_urdf(params, tmp_path):
    pybullet = pytest.importorskip("pybullet")
    path = tmp_path / "hexapod.urdf"
    path.write_text(params.to_urdf())
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(path), physicsClientId=client)
        names = [
            pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode()
            for j in range(pybullet.getNumJoints(body, physicsClientId=client))
        ]
        assert [n for n in names if not n.endswith("foot_joint")] == joint_names()
    finally:
        pybullet.disconnect(client)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("dh_a", [0.063, -0.1, 0.16], "dh_a"),
        ("dh_a", [0.02, 0.03, 0.03], "cannot reach"),
        ("coxa_positions", [[0, 0, 0]] * 5, "coxa_positions: expected shape (6, 3)"),
        ("foot_radius", 0.0, "foot_radius: must be > 0"),
        ("joint_lower", [0.0, 2.0, 0.0], "joint_lower must be < joint_upper"),
        ("effort_limit", -1.0, "effort_limit"),
    ],
)
def test_bad_parameters_are_refused_with_the_field_named(field, value, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        HexapodParams(**{field: value})
