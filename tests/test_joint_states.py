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
from .helpers import edit_joint, h0_modern_robotics, oracle_wheel_rates, panda_xml, urdf_mimic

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


def _flipped_base_xml() -> str:
    """The Dong–Xu base with both wheel axes along −y: the left one by its <axis>, the right one
    by its joint origin turned half a turn about x."""
    xml = urdf_path("dongxu_base.urdf").read_text()
    right = '<origin xyz="0 -0.25 0" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>'
    left = '<origin xyz="0 0.25 0" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>'
    assert right in xml and left in xml
    xml = xml.replace(right, '<origin xyz="0 -0.25 0" rpy="3.141592653589793 0 0"/>\n'
                             '    <axis xyz="0 1 0"/>')
    return xml.replace(left, '<origin xyz="0 0.25 0" rpy="0 0 0"/>\n    <axis xyz="0 -1 0"/>')


@pytest.fixture(scope="module")
def flipped_wheels(erd) -> mmrbd.Robot:
    """A UR5 on the flipped base (:func:`_flipped_base_xml`), wheels locked."""
    return mmrbd.load_robot(base=_flipped_base_xml(), arm=erd / UR5, mount="arm_mount",
                            geometry=False)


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


# ---------------------------------------------------------------- wheels="coordinates"


@pytest.fixture(scope="module")
def ur5_coords(erd) -> mmrbd.Robot:
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=erd / UR5,
                            mount="arm_mount", geometry=False, wheels="coordinates")


@pytest.fixture(scope="module")
def flipped_coords(erd) -> mmrbd.Robot:
    return mmrbd.load_robot(base=_flipped_base_xml(), arm=erd / UR5, mount="arm_mount",
                            geometry=False, wheels="coordinates")


def _urdf_wheels(path: Path) -> list[str]:
    """The continuous joints whose parent is base_link (the wheels), by ElementTree."""
    return sorted(j.get("name") for j in ET.parse(path).getroot().iter("joint")
                  if j.get("type") == "continuous" and j.find("parent").get("link") == "base_link")


@pytest.mark.parametrize("name", ["ur5_coords", "flipped_coords"])
def test_wheel_coordinates_round_trip_and_name_the_urdf_wheels(request, name):
    robot = request.getfixturevalue(name)
    wheels = _urdf_wheels(urdf_path("dongxu_base.urdf"))
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, nu = random_state(robot, rng)
        pos = robot.joint_positions(q)
        assert sorted(list(pos)[:2]) == wheels
        assert list(pos)[2:] == list(robot.arm_joint_names)
        for i, w in enumerate(robot.base_model.wheel_names):
            assert pos[w] == q[3 + i]  # the wheel angle, as a coordinate of q
        back = robot.q_from_joint_positions(pos, base_pose=q[:3])
        assert np.array_equal(back, q)
        vel = robot.joint_velocities(q, nu)
        assert set(vel) == set(pos)
        np.testing.assert_array_equal(
            robot.nu_from_joint_velocities(q, vel, base_twist=nu[:2]), nu)
        # from the wheel rates alone, and from (ẋ, ẏ, θ̇) or all five base rates
        np.testing.assert_allclose(robot.nu_from_joint_velocities(q, vel), nu, atol=1e-12)
        qd = robot.velocity(q, nu)
        arm = {k: v for k, v in vel.items() if k in robot.arm_joint_names}
        for n in (3, 5):
            np.testing.assert_allclose(
                robot.nu_from_joint_velocities(q, arm, base_twist=qd[:n]), nu, atol=1e-12)


def test_wheel_coordinate_rates_equal_the_locked_models_and_roll(ur5, ur5_coords,
                                                                flipped_wheels, flipped_coords):
    """The same pose, arm and ν: the wheel-coordinate robot reports the same wheel rates as
    the locked one (those are checked against rolling in test_wheel_rates_roll_without_slipping),
    and forward driving turns each wheel at ±1/R, the sign of its URDF axis along y."""
    rng = np.random.default_rng(6)
    for locked, coords, sign in ((ur5, ur5_coords, 1.0), (flipped_wheels, flipped_coords, -1.0)):
        R = coords.base_model.wheel_radius
        fwd = coords.joint_velocities(coords.neutral(), np.r_[1.0, np.zeros(coords.n_reduced - 1)])
        for w in coords.base_model.wheel_names:
            assert fwd[w] == pytest.approx(sign / R, rel=1e-14)
        for _ in range(3):
            qL, nu = random_state(locked, rng)
            qC = np.concatenate((qL[:3], rng.uniform(-3, 3, 2), qL[3:]))
            a, b = locked.joint_velocities(qL, nu), coords.joint_velocities(qC, nu)
            assert set(a) == set(b)
            for k in a:
                assert b[k] == pytest.approx(a[k], rel=1e-13, abs=1e-13)


def test_wheel_coordinates_refusals(ur5_coords):
    robot = ur5_coords
    q = robot.neutral()
    pos = robot.joint_positions(q)
    del pos["wheel_left"]
    with pytest.raises(mmrbd.ConfigurationError, match=r"missing for joints \['wheel_left'\]"):
        robot.q_from_joint_positions(pos, base_pose=(0, 0, 0))
    pos["wheel_left"] = 0.0
    with pytest.raises(mmrbd.ShapeError, match=r"base_pose must have shape \(3,\)"):
        robot.q_from_joint_positions(pos, base_pose=(0, 0, 0, 0, 0))
    with pytest.raises(mmrbd.ConfigurationError, match=r"base_pose is required: \('x', 'y', "
                                                       r"'theta'\)"):
        robot.q_from_joint_positions(pos)
    vel = {k: 0.0 for k in robot.arm_joint_names}
    with pytest.raises(mmrbd.ConfigurationError, match="disagree"):
        robot.nu_from_joint_velocities(q, {**vel, "wheel_right": 1.0, "wheel_left": 1.0},
                                       base_twist=(0.0, 0.0))
    with pytest.raises(mmrbd.ConfigurationError,
                       match=r"\(shape \(3,\)\) or of \('x', 'y', 'theta', 'wheel_right', "
                             r"'wheel_left'\) \(shape \(5,\)\), received shape \(4,\)"):
        robot.nu_from_joint_velocities(q, vel, base_twist=(0.0, 0.0, 0.0, 0.0))


# ---------------------------------------------------------------- enforced mimic joints


@pytest.fixture(scope="module")
def panda_mimic(erd) -> tuple[mmrbd.Robot, str]:
    """Panda on the Dong–Xu base, finger 2 mimicking finger 1 with ×0.5 + 0.01, enforced."""
    xml = panda_xml(erd, 0.5, 0.01)
    robot = mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=xml, mount="arm_mount",
                             geometry=False, mimic=True)
    return robot, xml


def test_enforced_mimic_follower_from_its_leader(panda_mimic):
    robot, xml = panda_mimic
    ((follower, (leader, mult, offset)),) = urdf_mimic(xml).items()
    assert (follower, leader, mult, offset) == ("panda_finger_joint2", "panda_finger_joint1",
                                                0.5, 0.01)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, nu = random_state(robot, rng)
        q = robot.apply_mimic(q)
        pos = robot.joint_positions(q)
        assert pos[follower] == pytest.approx(mult * pos[leader] + offset, rel=1e-15)
        assert np.array_equal(robot.q_from_joint_positions(pos, base_pose=q[:3]), q)
        del pos[follower]  # left out: from the leader
        assert np.array_equal(robot.q_from_joint_positions(pos, base_pose=q[:3]), q)
        vel = robot.joint_velocities(q, nu)
        assert vel[follower] == pytest.approx(mult * vel[leader], rel=1e-15)
        assert follower not in robot.reduced_names
        np.testing.assert_array_equal(
            robot.nu_from_joint_velocities(q, vel, base_twist=nu[:2]), nu)
    # a q off the constraint reports the follower the constraint gives
    q = robot.neutral()
    q[robot.velocity_names.index(follower)] = 0.03
    assert robot.joint_positions(q)[follower] == pytest.approx(mult * q[robot.velocity_names.index(
        leader)] + offset)


def test_enforced_mimic_refuses_a_follower_off_its_leader(panda_mimic):
    robot, _ = panda_mimic
    q = robot.apply_mimic(robot.neutral())
    pos = robot.joint_positions(q)
    pos["panda_finger_joint2"] += 1e-3
    with pytest.raises(mmrbd.ConfigurationError,
                       match=r"panda_finger_joint2.*disagrees with its enforced mimic rule "
                             r"panda_finger_joint2 = 0.5 × panda_finger_joint1 \+ 0.01"):
        robot.q_from_joint_positions(pos, base_pose=(0, 0, 0))
    vel = robot.joint_velocities(q, np.zeros(robot.n_reduced))
    vel["panda_finger_joint2"] = 0.1
    with pytest.raises(mmrbd.ConfigurationError, match="joint velocities.*disagrees"):
        robot.nu_from_joint_velocities(q, vel, base_twist=(0.0, 0.0))


# ---------------------------------------------------------------- mecanum wheel rates


@pytest.fixture(scope="module")
def mecanum() -> mmrbd.Robot:
    from mmrbd.scenarios.mecanum import MECANUM_URDF, mecanum_base_model

    return mmrbd.load_robot(base=MECANUM_URDF, base_model=mecanum_base_model(), geometry=False)


def test_mecanum_wheel_rates_are_modern_robotics_and_give_the_twist_back(mecanum):
    """φ̇ = H(0) (ω, v_x, v_y) (Modern Robotics (13.10), typed in test_mecanum) with the body
    twist from the world rates; the URDF's axes are +y, so the joint rates are φ̇ as they are."""
    H0 = h0_modern_robotics(0.1, 0.25, 0.25)
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, nu = random_state(mecanum, rng)
        th = q[2]
        body = np.array([nu[2], np.cos(th) * nu[0] + np.sin(th) * nu[1],
                         -np.sin(th) * nu[0] + np.cos(th) * nu[1]])
        vel = mecanum.joint_velocities(q, nu)
        assert list(vel) == list(mecanum.base_model.wheel_names)
        np.testing.assert_allclose([vel[w] for w in mecanum.base_model.wheel_names], H0 @ body,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(mecanum.nu_from_joint_velocities(q, vel), nu, atol=1e-12)
    bad = dict(vel)
    bad["wheel_front_left"] += 1.0  # 4 rates, 3 DoF: one roller would have to slip
    with pytest.raises(mmrbd.ConfigurationError, match="no rigid motion of the base"):
        mecanum.nu_from_joint_velocities(q, bad)


def test_flipped_mecanum_axle_rates_are_pinocchios_wheel_spin():
    """The rear-left joint's axis along −y (recognised as heading π): every wheel's reported rate
    about its own URDF axis is the spin that rolls its centre as Pinocchio moves it
    (oracle_wheel_rates: R φ̇ = v·d + tan γ v·(z × d), d = axis × z), so the flipped wheel's
    rate has the opposite sign of the standard layout's, and the rates give ν back."""
    xml = edit_joint("wheel_rear_left", '<axis xyz="0 1 0"/>', '<axis xyz="0 -1 0"/>')
    robot = mmrbd.load_robot(base=xml, base_model=mmrbd.mecanum_from_urdf(xml), geometry=False)
    assert [w.heading for w in robot.base_model.wheels] == [0.0, 0.0, 0.0, np.pi]
    names = robot.base_model.wheel_names
    rng = np.random.default_rng(9)
    for _ in range(4):
        q, nu = random_state(robot, rng)
        vel = robot.joint_velocities(q, nu)
        np.testing.assert_allclose([vel[w] for w in names],
                                   oracle_wheel_rates(robot, q, robot.velocity(q, nu)),
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.nu_from_joint_velocities(q, vel), nu, atol=1e-12)
