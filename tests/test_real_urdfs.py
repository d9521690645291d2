"""Real URDFs nobody here wrote: TIAGo (a whole mobile manipulator, continuous wheel joints,
package:// meshes) and a Panda mounted on a bundled base."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.paper_robots import urdf_path


def test_tiago_base_recognised_from_wheels(tiago):
    dd = tiago.base_model
    assert isinstance(dd, mmrbd.DifferentialDrive)
    assert dd.wheel_radius == pytest.approx(0.0985)  # wheel collision cylinder
    assert dd.half_track == pytest.approx(0.2022)  # wheel joint origins at y = ±0.2022
    assert dd.wheel_names == ("wheel_right_joint", "wheel_left_joint")
    assert tiago.composed.locked_wheels == ("wheel_right_joint", "wheel_left_joint")
    assert "torso_lift_joint" in tiago.arm_joint_names
    assert tiago.nq == tiago.nv  # continuous joints became one-angle coordinates
    assert sum(tiago.link_masses().values()) == pytest.approx(65.89, abs=0.01)


def test_tiago_geometry_resolves_package_uris(erd):
    r = mmrbd.load_robot(erd / "tiago_description/robots/tiago_no_hand.urdf")
    assert r.visual_model is not None and r.visual_model.ngeoms > 20
    paths = {g.meshPath for g in r.visual_model.geometryObjects}
    meshes = {p for p in paths if p not in ("BOX", "CYLINDER", "SPHERE")}
    assert meshes and all(p.startswith("/") and p.endswith((".stl", ".dae")) for p in meshes)


def test_missing_mesh_is_a_clear_error(tmp_path):
    xml = urdf_path("gpi_base.urdf").read_text().replace(
        '<geometry><box size="0.7 0.34 0.1"/></geometry>',
        '<geometry><mesh filename="package://nopkg/meshes/base.stl"/></geometry>')
    with pytest.raises(mmrbd.URDFError, match="mesh 'package://nopkg/meshes/base.stl' not found"):
        mmrbd.load_robot(base=xml, arm=urdf_path("gpi_arm.urdf"), mount="arm_mount")
    # dynamics only: geometry is not needed
    r = mmrbd.load_robot(base=xml, arm=urdf_path("gpi_arm.urdf"), mount="arm_mount",
                         geometry=False)
    assert r.nv == 5


def test_panda_on_bundled_base(panda_on_base):
    r = panda_on_base
    assert r.velocity_names[:4] == ("x", "y", "theta", "panda_joint1")
    assert r.input_names[:2] == ("wheel_right", "wheel_left")
    # the Panda's effort limits come through as input limits
    i = r.input_names.index("panda_joint1")
    assert r.input_limits[i] == pytest.approx(87.0)
    # the arm's base sits at the mount frame
    p = r.frame_position(r.neutral(), "panda_link0")
    np.testing.assert_allclose(p, [0.2, 0.0, 0.15], atol=1e-12)


def test_mount_pose(erd):
    pose = np.eye(4)
    pose[:3, 3] = [0.0, 0.0, 0.1]
    c, s = np.cos(0.5), np.sin(0.5)
    pose[:2, :2] = [[c, -s], [s, c]]
    r = mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"),
                         arm=erd / "panda_description/urdf/panda.urdf", mount="arm_mount",
                         mount_pose=pose, geometry=False)
    M = r.frame_placement(r.neutral(), "panda_link0")
    np.testing.assert_allclose(M.translation, [0.2, 0.0, 0.25], atol=1e-12)
    np.testing.assert_allclose(M.rotation[:2, :2], pose[:2, :2], atol=1e-12)
    with pytest.raises(mmrbd.ModelError, match="rotation"):
        bad = pose.copy()
        bad[0, 0] = 2.0
        mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"),
                         arm=erd / "panda_description/urdf/panda.urdf", mount="arm_mount",
                         mount_pose=bad, geometry=False)
