"""ROS joint names both ways (mmrbd.joint_states): round trips on TIAGo and a UR5 on a base,
names and values against Pinocchio models of the same URDFs built here, wheel rates against the
rolling kinematics, mimic joints, and refusals."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.paper_robots import urdf_path

from .conftest import random_state

UR5 = "ur_description/urdf/ur5_robot.urdf"
TIAGO = "tiago_description/robots/tiago.urdf"


@pytest.fixture(scope="module")
def ur5(erd) -> mmrbd.Robot:
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=erd / UR5,
                            mount="arm_mount", geometry=False)


@pytest.fixture(scope="module")
def ur5_carlike(erd) -> mmrbd.Robot:
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=erd / UR5, mount="arm_mount",
                            base_model=mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1),
                            geometry=False)


@pytest.fixture(scope="module")
def ur5_holonomic(erd) -> mmrbd.Robot:
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=erd / UR5, mount="arm_mount",
                            base_model=mmrbd.Holonomic(), geometry=False)


@pytest.fixture(scope="module")
def mimic_arm(tmp_path_factory) -> mmrbd.Robot:
    """The Dong–Xu arm with joint3 mimicking joint2 (×−2, +0.1) and joint1 continuous."""
    xml = urdf_path("dongxu_arm.urdf").read_text()
    xml = xml.replace('<joint name="joint1" type="revolute">',
                      '<joint name="joint1" type="continuous">')
    xml = xml.replace('<limit lower="-2.5" upper="2.5" effort="40" velocity="3"/>',
                      '<limit lower="-2.5" upper="2.5" effort="40" velocity="3"/>'
                      '<mimic joint="joint2" multiplier="-2" offset="0.1"/>')
    path = tmp_path_factory.mktemp("mimic") / "arm.urdf"
    path.write_text(xml)
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=path, mount="arm_mount",
                            geometry=False)


@pytest.fixture(scope="module")
def flipped_wheels(erd, tmp_path_factory) -> mmrbd.Robot:
    """A UR5 on the Dong–Xu base with both wheel axes along −y: the left one by its <axis>, the
    right one by its joint origin turned half a turn about x."""
    xml = urdf_path("dongxu_base.urdf").read_text()
    right = '<origin xyz="0 -0.25 0" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>'
    left = '<origin xyz="0 0.25 0" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>'
    assert right in xml and left in xml
    xml = xml.replace(right, '<origin xyz="0 -0.25 0" rpy="3.141592653589793 0 0"/>\n'
                             '    <axis xyz="0 1 0"/>')
    xml = xml.replace(left, '<origin xyz="0 0.25 0" rpy="0 0 0"/>\n    <axis xyz="0 -1 0"/>')
    path = tmp_path_factory.mktemp("flipped") / "base.urdf"
    path.write_text(xml)
    return mmrbd.load_robot(base=path, arm=erd / UR5, mount="arm_mount", geometry=False)


def _moving_joints(path: Path) -> set[str]:
    """Names of the non-fixed joints of a URDF file, read with ElementTree."""
    return {j.get("name") for j in ET.parse(path).getroot().iter("joint")
            if j.get("type") != "fixed"}


def _pin_q(model: pin.Model, values: dict[str, float]) -> np.ndarray:
    """A configuration of a plain Pinocchio model from joint names (continuous: cos, sin)."""
    q = pin.neutral(model)
    for name, x in values.items():
        if not model.existJointName(name):
            continue
        j = model.joints[model.getJointId(name)]
        if j.nq == 2:
            q[j.idx_q: j.idx_q + 2] = np.cos(x), np.sin(x)
        else:
            q[j.idx_q] = x
    return q


def _relative(model: pin.Model, q: np.ndarray, root: str, tip: str) -> pin.SE3:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(root)].actInv(data.oMf[model.getFrameId(tip)])


# ---------------------------------------------------------------------------- positions


@pytest.mark.parametrize("name", ["tiago", "ur5", "ur5_carlike", "ur5_holonomic", "panda_on_base",
                                  "mimic_arm"])
def test_positions_round_trip_exactly(request, name):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, nu = random_state(robot, rng)
        pos = robot.joint_positions(q)
        assert list(pos) == list(robot.arm_joint_names)
        back = robot.q_from_joint_positions(pos, base_pose=q[: robot.n_base])
        assert np.array_equal(back, q)
        vel = robot.joint_velocities(q, nu)
        assert np.array_equal(
            robot.nu_from_joint_velocities(q, vel, base_twist=nu[: robot.base_model.nu]), nu)
        # the base twist as world-frame rates q̇_b
        qd = robot.velocity(q, nu)
        np.testing.assert_allclose(
            robot.nu_from_joint_velocities(q, vel, base_twist=qd[: robot.n_base]), nu,
            rtol=0, atol=1e-12 * (1 + np.abs(nu).max()))


def test_tiago_names_are_the_urdf_joints_and_values_match_pinocchio(erd, tiago):
    """Keys: every moving joint of tiago.urdf except the two (locked) wheels. Values: the arm's
    tool pose relative to the base from these names in a Pinocchio model of the same URDF."""
    assert set(tiago.arm_joint_names) == _moving_joints(erd / TIAGO) - {
        "wheel_right_joint", "wheel_left_joint"}
    ref = pin.buildModelFromUrdf(str(erd / TIAGO))
    rng = np.random.default_rng(2)
    q, _ = random_state(tiago, rng)
    pos = tiago.joint_positions(q)
    for tip in ("arm_tool_link", "head_2_link", "hand_index_flex_3_link"):
        want = _relative(ref, _pin_q(ref, pos), "base_footprint", tip)
        got = _relative(tiago.model, q, "base_footprint", tip)
        np.testing.assert_allclose(got.homogeneous, want.homogeneous, atol=1e-12)
    # and back: names → q gives the same poses
    q2 = tiago.q_from_joint_positions(pos, base_pose=(0.0, 0.0, 0.0))
    got = _relative(tiago.model, q2, "base_footprint", "arm_tool_link")
    np.testing.assert_allclose(got.homogeneous,
                               _relative(ref, _pin_q(ref, pos), "base_footprint",
                                         "arm_tool_link").homogeneous, atol=1e-12)


def test_ur5_names_and_values_match_pinocchio(erd, ur5):
    assert set(ur5.arm_joint_names) == _moving_joints(erd / UR5)
    ref = pin.buildModelFromUrdf(str(erd / UR5))
    q, _ = random_state(ur5, np.random.default_rng(3))
    pos = ur5.joint_positions(q)
    root = ur5.composed.renamed.get("base_link", "base_link")
    want = _relative(ref, _pin_q(ref, pos), "base_link", "tool0")
    np.testing.assert_allclose(_relative(ur5.model, q, root, "tool0").homogeneous,
                               want.homogeneous, atol=1e-12)
    # ordering in the mapping does not matter
    shuffled = dict(reversed(list(pos.items())))
    assert np.array_equal(ur5.q_from_joint_positions(shuffled, base_pose=q[:3]), q)


def test_locked_wheels_accepted_and_ignored_in_positions(tiago):
    q = tiago.neutral()
    pos = tiago.joint_positions(q)
    assert "wheel_right_joint" not in pos
    with_wheels = {**pos, "wheel_right_joint": 12.3, "wheel_left_joint": -4.0}
    assert np.array_equal(tiago.q_from_joint_positions(with_wheels, base_pose=(1, 2, 3)),
                          np.r_[1.0, 2.0, 3.0, q[3:]])


def test_continuous_joint_keeps_the_unwrapped_angle(mimic_arm):
    assert "joint1" in mimic_arm.composed.unbounded_joints
    q = mimic_arm.neutral()
    q[3] = 7.5  # rad, more than a turn
    pos = mimic_arm.joint_positions(q)
    assert pos["joint1"] == 7.5
    assert mimic_arm.q_from_joint_positions(pos, base_pose=(0, 0, 0))[3] == 7.5


def test_mimic_follower_filled_from_its_leader(mimic_arm):
    pos = {"joint1": 0.3, "joint2": 0.4}
    q = mimic_arm.q_from_joint_positions(pos, base_pose=(0, 0, 0))
    assert q[mimic_arm.velocity_names.index("joint3")] == pytest.approx(-2 * 0.4 + 0.1)
    # given, the follower is used as given (it is a coordinate: q round-trips exactly)
    q = mimic_arm.q_from_joint_positions({**pos, "joint3": 1.0}, base_pose=(0, 0, 0))
    assert q[mimic_arm.velocity_names.index("joint3")] == 1.0
    nu = mimic_arm.nu_from_joint_velocities(
        mimic_arm.neutral(), {"joint1": 0.0, "joint2": 0.5}, base_twist=(0.0, 0.0))
    assert nu[mimic_arm.reduced_names.index("joint3")] == pytest.approx(-2 * 0.5)  # no offset


def test_panda_finger_mimic(panda_on_base):
    pos = panda_on_base.joint_positions(panda_on_base.neutral())
    assert "panda_finger_joint2" in pos
    pos["panda_finger_joint1"] = 0.03
    del pos["panda_finger_joint2"]
    q = panda_on_base.q_from_joint_positions(pos, base_pose=(0, 0, 0))
    assert q[panda_on_base.velocity_names.index("panda_finger_joint2")] == 0.03


# ---------------------------------------------------------------------------- wheel rates


@pytest.mark.parametrize("name", ["tiago", "ur5", "flipped_wheels"])
def test_wheel_rates_roll_without_slipping(request, name):
    """Each wheel's rate about its joint axis rolls its centre's velocity (Pinocchio frame
    velocity) over the ground: v_c = R φ̇ (a × z)."""
    robot = request.getfixturevalue(name)
    forward = robot.joint_velocities(robot.neutral(), np.r_[1.0, np.zeros(robot.n_reduced - 1)])
    sign = -1.0 if name == "flipped_wheels" else 1.0
    for w in robot.base_model.wheel_names:
        assert forward[w] == pytest.approx(sign / robot.base_model.wheel_radius)
    joints = {j.name: j for j in robot.composed.robot.joints}
    R = robot.base_model.wheel_radius
    data = robot.model.createData()
    rng = np.random.default_rng(4)
    for _ in range(3):
        q, nu = random_state(robot, rng)
        rates = robot.joint_velocities(q, nu)
        pin.forwardKinematics(robot.model, data, q, robot.velocity(q, nu))
        pin.updateFramePlacements(robot.model, data)
        for w in robot.base_model.wheel_names:
            fid = robot.frame_id(w)
            vc = pin.getFrameVelocity(robot.model, data, fid,
                                      pin.LOCAL_WORLD_ALIGNED).linear
            a = data.oMf[fid].rotation @ np.asarray(joints[w].axis, float)
            rolling = np.cross(a, [0.0, 0.0, 1.0])
            np.testing.assert_allclose(vc, R * rates[w] * rolling, atol=1e-12)
        # and the wheel rates alone give ν back
        arm = {k: v for k, v in rates.items() if k in robot.arm_joint_names}
        wheels = {w: rates[w] for w in robot.base_model.wheel_names}
        np.testing.assert_allclose(robot.nu_from_joint_velocities(q, {**arm, **wheels}), nu,
                                   atol=1e-12)


# ---------------------------------------------------------------------------- refusals


def test_refusals(ur5, ur5_carlike):
    q = ur5.neutral()
    pos = ur5.joint_positions(q)
    with pytest.raises(mmrbd.UnknownNameError, match="unknown joint 'elbow'.*elbow_joint"):
        ur5.q_from_joint_positions({**pos, "elbow": 0.0}, base_pose=(0, 0, 0))
    missing = dict(pos)
    del missing["wrist_2_joint"]
    with pytest.raises(mmrbd.ConfigurationError, match=r"missing for joints \['wrist_2_joint'\]"):
        ur5.q_from_joint_positions(missing, base_pose=(0, 0, 0))
    with pytest.raises(mmrbd.ConfigurationError, match="base_pose is required"):
        ur5.q_from_joint_positions(pos)
    with pytest.raises(mmrbd.ShapeError, match=r"base_pose must have shape \(4,\)"):
        ur5_carlike.q_from_joint_positions(pos, base_pose=(0, 0, 0))
    with pytest.raises(mmrbd.ConfigurationError, match=r"joint positions\['elbow_joint'\] must be"
                                                       " finite"):
        ur5.q_from_joint_positions({**pos, "elbow_joint": float("nan")}, base_pose=(0, 0, 0))
    with pytest.raises(mmrbd.ConfigurationError, match="must be a number, got 'x'"):
        ur5.q_from_joint_positions({**pos, "elbow_joint": "x"}, base_pose=(0, 0, 0))
    with pytest.raises(mmrbd.ConfigurationError, match=r"dict\(zip\(msg.name, msg.position\)\)"):
        ur5.q_from_joint_positions([0.0] * 6, base_pose=(0, 0, 0))

    vel = {k: 0.1 for k in ur5.arm_joint_names}
    with pytest.raises(mmrbd.ConfigurationError, match="base_twist is required.*wheel rates"):
        ur5.nu_from_joint_velocities(q, vel)
    with pytest.raises(mmrbd.ConfigurationError, match="violates the base's rolling constraint"):
        ur5.nu_from_joint_velocities(q, vel, base_twist=(0.0, 1.0, 0.0))  # sideways at θ = 0
    with pytest.raises(mmrbd.ConfigurationError,
                       match=r"base_twist must be \('v', 'omega'\) \(shape \(2,\)\) or the "
                             r"rates of \('x', 'y', 'theta'\) \(shape \(3,\)\), received "
                             r"shape \(1,\)"):
        ur5.nu_from_joint_velocities(q, vel, base_twist=(1.0,))
    with pytest.raises(mmrbd.ConfigurationError, match="base_twist must be an array of numbers"):
        ur5.nu_from_joint_velocities(q, vel, base_twist=("a", "b"))
    with pytest.raises(mmrbd.ConfigurationError, match="disagree"):
        ur5.nu_from_joint_velocities(q, {**vel, "wheel_right": 1.0, "wheel_left": 1.0},
                                     base_twist=(0.0, 0.0))
    with pytest.raises(mmrbd.UnknownNameError, match="unknown joint"):
        ur5.nu_from_joint_velocities(q, {**vel, "x": 1.0}, base_twist=(0.0, 0.0))
