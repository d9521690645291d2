"""MCAP export of a GPI run, read back with the mcap reader and its ROS 2 decoder: message counts,
time stamps, the recorded arrays, the URDF, and the tool's world pose (the chain of /tf_static
and /tf transforms) against an independent computation: the base pose in closed form times a
Pinocchio model of the arm URDF alone."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import mmrbd
from mmrbd.paper_robots import urdf_path

PER_SAMPLE = ("/tf", "/joint_states", "/mmrbd/torques", "/mmrbd/output", "/mmrbd/reference")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    robot = mmrbd.load_paper_robot("gpi")
    result = mmrbd.run_scenario("gpi", duration=1.0, progress=False)
    path = mmrbd.export_mcap(robot, result, tmp_path_factory.mktemp("mcap") / "gpi.mcap",
                             start_time=100.0)
    msgs = defaultdict(list)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            msgs[channel.topic].append((schema.name, message.log_time, decoded))
    return robot, result, summary, msgs


def _se3(tf) -> pin.SE3:
    t, r = tf.transform.translation, tf.transform.rotation
    return pin.SE3(pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix(),
                   np.array([t.x, t.y, t.z]))


def test_message_counts_types_and_timestamps(run):
    _, result, summary, msgs = run
    n = len(result)
    assert n == 101
    counts = {c.topic: summary.statistics.channel_message_counts[i]
              for i, c in summary.channels.items()}
    assert counts == {"/robot_description": 1, "/tf_static": 1, **dict.fromkeys(PER_SAMPLE, n)}
    assert msgs["/tf"][0][0] == "tf2_msgs/msg/TFMessage"
    assert msgs["/joint_states"][0][0] == "sensor_msgs/msg/JointState"
    assert msgs["/robot_description"][0][0] == "std_msgs/msg/String"
    expected_ns = [round((100.0 + t) * 1e9) for t in result.t]
    for topic in PER_SAMPLE:
        assert [m[1] for m in msgs[topic]] == expected_ns, topic
        stamps = [(m[2].header.stamp.sec if topic != "/tf" else
                   m[2].transforms[0].header.stamp.sec) * 10**9
                  + (m[2].header.stamp.nanosec if topic != "/tf" else
                     m[2].transforms[0].header.stamp.nanosec) for m in msgs[topic]]
        assert stamps == expected_ns, topic
    assert msgs["/robot_description"][0][1] == msgs["/tf_static"][0][1] == expected_ns[0]


def test_recorded_arrays(run):
    _, result, _, msgs = run
    k = 57
    js = msgs["/joint_states"][k][2]
    assert js.name == ["theta1", "theta2"]
    np.testing.assert_allclose(js.position, result.q[k, 3:], rtol=0, atol=0)
    # q̇ of the arm joints is ν's arm part (ν = [v, ω, θ̇1, θ̇2] on a differential drive)
    np.testing.assert_allclose(js.velocity, result.nu[k, 2:], rtol=0, atol=1e-15)
    assert js.effort == [result.tau[k, 2], 0.0]  # theta1 actuated, theta2 passive (spring)
    tq = msgs["/mmrbd/torques"][k][2]
    assert tq.name == ["wheel_right", "wheel_left", "theta1"]
    np.testing.assert_array_equal(tq.effort, result.tau[k])
    ref = msgs["/mmrbd/reference"][k][2]
    assert ref.name == ["x", "y", "F"]
    np.testing.assert_array_equal(ref.position, result.y_ref[k])
    np.testing.assert_array_equal(msgs["/mmrbd/output"][k][2].position, result.y[k])


def test_tool_pose_from_tf_matches_independent_kinematics(run):
    _, result, _, msgs = run
    parent_of = {}
    static = {}
    for tf in msgs["/tf_static"][0][2].transforms:
        parent_of[tf.child_frame_id] = tf.header.frame_id
        static[tf.child_frame_id] = _se3(tf)
    # independent: planar base pose (closed form) · mount (gpi_base.urdf: xyz 0.4 0 0.15) ·
    # Pinocchio FK of gpi_arm.urdf alone (its continuous theta1 is (cos, sin) there)
    arm = pin.buildModelFromUrdf(str(urdf_path("gpi_arm.urdf")))
    data = arm.createData()
    tool = arm.getFrameId("tool")
    for k in (0, 50, 100):
        frames = dict(static)
        for tf in msgs["/tf"][k][2].transforms:
            parent_of[tf.child_frame_id] = tf.header.frame_id
            frames[tf.child_frame_id] = _se3(tf)
        pose, link = pin.SE3.Identity(), "tool"
        while link != "world":
            pose = frames[link] * pose
            link = parent_of[link]
        x, y, th, th1, th2 = result.q[k]
        base = pin.SE3(pin.rpy.rpyToMatrix(0, 0, th), np.array([x, y, 0.0]))
        mount = pin.SE3(np.eye(3), np.array([0.4, 0.0, 0.15]))
        pin.framesForwardKinematics(arm, data, np.array([np.cos(th1), np.sin(th1), th2]))
        expected = base * mount * data.oMf[tool]
        assert np.abs(th1) + np.abs(th2) > 0 or k == 0
        np.testing.assert_allclose(pose.homogeneous, expected.homogeneous, rtol=0, atol=1e-12)


def test_robot_description_is_the_robot_without_the_planar_chain(run):
    robot, _, _, msgs = run
    root = etree.fromstring(msgs["/robot_description"][0][2].data.encode())
    links = {el.get("name") for el in root.findall("link")}
    assert links == {"base_link", "wheel_right_link", "wheel_left_link", "arm_mount",
                     "arm_base", "link1", "link2", "tool"}
    tf_frames = {tf.child_frame_id for m in (msgs["/tf_static"][0], msgs["/tf"][0])
                 for tf in m[2].transforms}
    assert tf_frames == links  # every link of the URDF has a transform, and no other frame
    # it loads as the same robot (the locked wheel joints are fixed in it: give the base model)
    again = mmrbd.load_robot(etree.tostring(root, encoding="unicode"), base_model=robot.base_model)
    q = np.array([0.3, -1.0, 0.7, 0.4, -0.2])
    np.testing.assert_allclose(again.mass_matrix(q), robot.mass_matrix(q), rtol=0, atol=1e-12)


def test_result_of_another_robot_is_refused(tmp_path):
    robot = mmrbd.load_paper_robot("dongxu")
    result = mmrbd.simulate(mmrbd.load_paper_robot("gpi"), lambda t, q, nu: np.zeros(3),
                            np.zeros(5), np.zeros(4), duration=0.01, dt=1e-3)
    with pytest.raises(mmrbd.ShapeError, match=r"result.q \(was the result simulated with"):
        mmrbd.export_mcap(robot, result, tmp_path / "x.mcap")


def test_cli_run_mcap_writes_a_readable_recording(tmp_path):
    from mmrbd.cli import main

    assert main(["run", "gpi", "--duration", "0.2", "--out", str(tmp_path), "--no-progress",
                 "--no-plots", "--no-html", "--mcap"]) == 0
    result = mmrbd.SimulationResult.load(tmp_path / "result.npz")
    with open(tmp_path / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {c.topic: summary.statistics.channel_message_counts[i]
              for i, c in summary.channels.items()}
    assert counts["/joint_states"] == len(result) == 21
    assert counts["/robot_description"] == 1
