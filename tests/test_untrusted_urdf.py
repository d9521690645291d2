"""Untrusted URDFs: entity bombs, external entities, escaping mesh paths, absurd sizes, and
random malformed files — always an MmrbdError, never a crash or a silent load."""

from __future__ import annotations

import resource
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mmrbd
from mmrbd.paper_robots import urdf_path

BASE = urdf_path("gpi_base.urdf").read_text()


def test_billion_laughs_fails_fast_in_bounded_memory():
    levels = "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
    bomb = (f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY l0 "ha">{levels}]>'
            '<robot name="&l9;"><link name="a"/></robot>')
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(mmrbd.URDFError, match="entities are not allowed"):
        mmrbd.load_robot(bomb)
    assert time.perf_counter() - t0 < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 50_000  # < 50 MB


def test_external_entity_refused(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("password")
    xml = (f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY x SYSTEM "file://{secret}">]>'
           '<robot name="&x;"><link name="a"/></robot>')
    with pytest.raises(mmrbd.URDFError, match="entities are not allowed"):
        mmrbd.load_robot(xml)


def test_mesh_paths_may_not_escape(tmp_path):
    pkg = tmp_path / "mypkg"
    (pkg / "urdf").mkdir(parents=True)
    (tmp_path / "outside.stl").write_text("solid x\nendsolid x\n")
    for uri in ("package://mypkg/../outside.stl", "../../outside.stl"):
        xml = BASE.replace('<geometry><box size="0.7 0.34 0.1"/></geometry>',
                           f'<geometry><mesh filename="{uri}"/></geometry>')
        f = pkg / "urdf" / "base.urdf"
        f.write_text(xml)
        with pytest.raises(mmrbd.URDFError, match="escapes"):
            mmrbd.load_robot(base=f, arm=urdf_path("gpi_arm.urdf"), mount="arm_mount",
                             package_dirs=[tmp_path])


def test_absurd_sizes_refused(tmp_path, monkeypatch):
    links = "".join(f'<link name="l{i}"/>' for i in range(6000))
    with pytest.raises(mmrbd.URDFError, match="over the limit"):
        mmrbd.load_robot(f'<robot name="big">{links}</robot>')
    import mmrbd.urdf_io as uio

    monkeypatch.setattr(uio, "MAX_URDF_BYTES", 1000)
    big = tmp_path / "big.urdf"
    big.write_text(BASE)
    with pytest.raises(mmrbd.URDFError, match="over the limit"):
        mmrbd.load_robot(big)


# ------------------------------------------------------------------ random malformed files

MUTATIONS = st.sampled_from([
    ("value=\"10.0\"", "value=\"nan\""), ("value=\"10.0\"", "value=\"-3\""),
    ("value=\"10.0\"", "value=\"abc\""), ("value=\"10.0\"", "value=\"1e400\""),
    ("izz=\"0.5\"", "izz=\"inf\""), ("izz=\"0.5\"", "izz=\"50\""),
    ("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 0 0\"/>"),
    ("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"1 nan 0\"/>"),
    ("<parent link=\"base_link\"/>", "<parent link=\"nowhere\"/>"),
    ("<child link=\"wheel_left_link\"/>", "<child link=\"wheel_right_link\"/>"),
    ("type=\"continuous\"", "type=\"spherical\""), ("type=\"fixed\"", "type=\"floating\""),
    ("xyz=\"0 -0.2 0\"", "xyz=\"0 -0.2\""), ("xyz=\"0 -0.2 0\"", "xyz=\"a b c\""),
    ("</robot>", ""), ("<link name=\"arm_mount\"/>", "<link name=\"base_link\"/>"),
    ("<robot name=\"gpi_base\">", "<robot name=\"gpi_base\"><joint name=\"j\"/>"),
    ("name=\"wheel_left\"", "name=\"wheel_right\""), ("<inertial>", ""),
])


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(MUTATIONS, min_size=1, max_size=3), st.integers(0, 3000))
def test_random_malformed_urdfs_raise_mmrbd_errors(mutations, cut):
    xml = BASE
    for old, new in mutations:
        xml = xml.replace(old, new, 1)
    if cut % 7 == 0:  # sometimes truncate the file too
        xml = xml[: max(10, cut)]
    try:
        robot = mmrbd.load_robot(base=xml, arm=urdf_path("gpi_arm.urdf"), mount="arm_mount",
                                 geometry=False)
    except mmrbd.MmrbdError:
        return
    # whatever loads must be a usable model
    M = robot.mass_matrix(robot.neutral())
    assert M.shape == (robot.nv, robot.nv)
