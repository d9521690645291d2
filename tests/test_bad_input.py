"""Bad input gets an mmrbd error that names the problem and the file or argument."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.paper_robots import urdf_path

CYL = '<visual><geometry><cylinder radius="0.1" length="0.03"/></geometry></visual>'
WHEELS = f"""
  <link name="wl">{CYL}</link>
  <link name="wr">{CYL}</link>
  <joint name="jl" type="continuous"><parent link="base"/><child link="wl"/>
    <origin xyz="0 0.2 0"/><axis xyz="0 1 0"/></joint>
  <joint name="jr" type="continuous"><parent link="base"/><child link="wr"/>
    <origin xyz="0 -0.2 0"/><axis xyz="0 1 0"/></joint>
"""


def urdf(body: str = "", base_inertial: str | None = None, wheels: bool = True) -> str:
    inertial = base_inertial if base_inertial is not None else (
        '<inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" '
        'iyz="0"/></inertial>')
    return (f'<robot name="t"><link name="base">{inertial}</link>'
            f'{WHEELS if wheels else ""}{body}</robot>')


LINK = ('<link name="l1"><inertial><mass value="{m}"/><inertia ixx="{ixx}" iyy="{iyy}" '
        'izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>')
JOINT = ('<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
         '<axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')


def arm(m="1", ixx="0.01", iyy="0.01", izz="0.01", axis="0 0 1") -> str:
    return LINK.format(m=m, ixx=ixx, iyy=iyy, izz=izz) + JOINT.format(axis=axis)


def test_valid_minimal_robot_loads():
    r = mmrbd.load_robot(urdf(arm()))
    assert r.velocity_names == ("x", "y", "theta", "j1")
    assert r.base_model.wheel_radius == pytest.approx(0.1)
    assert r.base_model.half_track == pytest.approx(0.2)
    assert r.input_names == ("jr", "jl", "j1")


def test_missing_file(tmp_path):
    with pytest.raises(mmrbd.URDFError, match="file not found") as info:
        mmrbd.load_robot(tmp_path / "nope.urdf")
    assert "nope.urdf" in str(info.value)
    assert isinstance(info.value, mmrbd.MmrbdError)


def test_malformed_xml(tmp_path):
    f = tmp_path / "bad.urdf"
    f.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(mmrbd.URDFError, match="malformed XML") as info:
        mmrbd.load_robot(f)
    assert "bad.urdf" in str(info.value)


def test_not_a_robot():
    with pytest.raises(mmrbd.URDFError, match="root element must be <robot>"):
        mmrbd.load_robot("<sdf></sdf>")


def test_entities_refused():
    bomb = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><robot name="&b;"/>')
    with pytest.raises(mmrbd.URDFError, match="entities"):
        mmrbd.load_robot(bomb)


def test_moving_link_without_inertia():
    body = '<link name="l1"/>' + JOINT.format(axis="0 0 1")
    with pytest.raises(mmrbd.URDFError, match="moving link 'l1'.*no inertia"):
        mmrbd.load_robot(urdf(body))


def test_negative_mass():
    with pytest.raises(mmrbd.URDFError, match="link 'l1': negative mass -1"):
        mmrbd.load_robot(urdf(arm(m="-1")))


def test_non_finite_mass():
    with pytest.raises(mmrbd.URDFError, match="mass is not finite"):
        mmrbd.load_robot(urdf(arm(m="nan")))


def test_inertia_triangle_inequality():
    with pytest.raises(mmrbd.URDFError, match="triangle inequality"):
        mmrbd.load_robot(urdf(arm(ixx="0.01", iyy="0.01", izz="0.5")))


def test_inertia_not_positive():
    with pytest.raises(mmrbd.URDFError, match="not positive semi-definite"):
        mmrbd.load_robot(urdf(arm(ixx="-0.01")))


def test_zero_axis():
    with pytest.raises(mmrbd.URDFError, match="joint 'j1': axis has zero length"):
        mmrbd.load_robot(urdf(arm(axis="0 0 0")))


def test_floating_joint_refused():
    body = LINK.format(m=1, ixx=0.1, iyy=0.1, izz=0.1) + (
        '<joint name="j1" type="floating"><parent link="base"/><child link="l1"/></joint>')
    with pytest.raises(mmrbd.URDFError, match="mmrbd adds the planar base pose"):
        mmrbd.load_robot(urdf(body))


def test_two_roots():
    with pytest.raises(mmrbd.URDFError, match="exactly one root"):
        mmrbd.load_robot(urdf(LINK.format(m=1, ixx=0.1, iyy=0.1, izz=0.1)))


def test_base_not_recognised_says_what_to_pass():
    with pytest.raises(mmrbd.ModelError, match="base_model=mmrbd.DifferentialDrive"):
        mmrbd.load_robot(urdf(arm(), wheels=False))
    r = mmrbd.load_robot(urdf(arm(), wheels=False), base_model=mmrbd.Holonomic())
    assert r.input_names == ("F_X", "F_Y", "T_Z", "j1")


def test_unknown_mount_frame_lists_frames():
    with pytest.raises(mmrbd.UnknownNameError) as info:
        mmrbd.load_robot(base=urdf_path("gpi_base.urdf"), arm=urdf_path("gpi_arm.urdf"),
                         mount="shoulder")
    msg = str(info.value)
    assert "'shoulder'" in msg and "arm_mount" in msg and "base_link" in msg
    assert isinstance(info.value, KeyError) and isinstance(info.value, mmrbd.MmrbdError)


def test_name_clash_is_prefixed():
    """Mounting the GPI arm on a base that already has a link 'link1' renames the arm's."""
    base = urdf_path("gpi_base.urdf").read_text().replace(
        '<link name="arm_mount"/>', '<link name="arm_mount"/><link name="link1"/>'
        '<joint name="extra" type="fixed"><parent link="base_link"/><child link="link1"/>'
        '</joint>')
    r = mmrbd.load_robot(base=base, arm=urdf_path("gpi_arm.urdf"), mount="arm_mount",
                         geometry=False)
    assert r.composed.renamed == {"link1": "arm_link1"}
    assert r.model.existFrame("arm_link1") and r.model.existFrame("link1")


def test_wrong_shapes_say_expected_and_received(gpi):
    with pytest.raises(mmrbd.ShapeError) as info:
        gpi.mass_matrix(np.zeros(4))
    assert "q must have shape (5,), received shape (4,)" in str(info.value)
    with pytest.raises(mmrbd.ShapeError, match=r"nu must have shape \(4,\)"):
        gpi.reduced(np.zeros(5), np.zeros(5))
    with pytest.raises(mmrbd.ShapeError, match=r"tau must have shape \(3,\)"):
        mmrbd.reduced_acceleration(gpi, np.zeros(5), np.zeros(4), np.zeros(2))


def test_nan_in_configuration(gpi):
    q = np.zeros(5)
    q[3] = np.nan
    with pytest.raises(mmrbd.ConfigurationError, match=r"q contains non-finite values .* \[3\]"):
        gpi.gravity(q)


def test_unknown_names():
    with pytest.raises(mmrbd.UnknownNameError, match="valid paper robots are: dongxu, gpi"):
        mmrbd.load_paper_robot("husky")
    with pytest.raises(mmrbd.UnknownNameError, match="valid scenarios are"):
        mmrbd.run_scenario("nope")
    with pytest.raises(mmrbd.ConfigurationError, match="has no option 'speed'"):
        mmrbd.run_scenario("dongxu-ct-nominal", speed=2)


def test_unknown_frame_and_passive_joint(gpi):
    with pytest.raises(mmrbd.UnknownNameError, match="unknown frame 'hand'.*tool"):
        gpi.frame_position(gpi.neutral(), "hand")
    with pytest.raises(mmrbd.UnknownNameError, match="unknown passive joint 'elbow'"):
        gpi.with_passive({"elbow": mmrbd.PassiveJoint(stiffness=1.0)})
    with pytest.raises(mmrbd.ModelError, match="stiffness must be ≥ 0"):
        mmrbd.PassiveJoint(stiffness=-1.0)
    with pytest.raises(mmrbd.UnknownNameError, match="unknown link 'linkX'"):
        gpi.with_parameters(masses={"linkX": 1.1})


def test_bad_base_parameters():
    with pytest.raises(mmrbd.ConfigurationError, match="wheel_radius must be finite and > 0"):
        mmrbd.DifferentialDrive(wheel_radius=0.0, half_track=0.2)
