"""xacro files and robot_description strings: the same robot as the plain URDF (M(q) to 1e-12
at random configurations, the same base model), xacro args, and the untrusted-input rules on
the expanded XML (entities, sizes, meshes confined to their package, xacro's own restrictions).

The reference is the hand-written URDF (mmrbd/urdf/gpi_base.urdf), loaded through the plain-URDF
path that test_real_urdfs.py and test_properties.py check against independent models.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import mmrbd
from mmrbd.paper_robots import urdf_path

DATA = Path(__file__).parent / "data"
XACRO_BASE = DATA / "xacro_pkg" / "urdf" / "base.urdf.xacro"
ARM = urdf_path("gpi_arm.urdf")
XMLNS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


def _same_dynamics(a: mmrbd.Robot, b: mmrbd.Robot, n: int = 20) -> None:
    assert a.model.names.tolist() == b.model.names.tolist()
    rng = np.random.default_rng(16)
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, a.nq)
        np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.gravity(q), b.gravity(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.input_matrix(q), b.input_matrix(q), rtol=0, atol=1e-12)


def _plain(half_track: float = 0.2) -> mmrbd.Robot:
    xml = urdf_path("gpi_base.urdf").read_text()
    xml = xml.replace('xyz="0 -0.2 0"', f'xyz="0 {-half_track} 0"')
    xml = xml.replace('xyz="0 0.2 0"', f'xyz="0 {half_track} 0"')
    return mmrbd.load_robot(base=xml, arm=ARM, mount="arm_mount")


def test_xacro_base_equals_the_plain_urdf():
    r = mmrbd.load_robot(base=XACRO_BASE, arm=ARM, mount="arm_mount")
    ref = _plain()
    assert r.base_model == ref.base_model
    _same_dynamics(r, ref)
    # the mesh given by package:// in the xacro was found inside its package
    meshes = [g.meshPath for g in r.visual_model.geometryObjects if g.meshPath.endswith(".stl")]
    assert meshes == [str((DATA / "xacro_pkg" / "meshes" / "marker.stl").resolve())]


def test_xacro_arg_changes_the_robot():
    r = mmrbd.load_robot(base=XACRO_BASE, arm=ARM, mount="arm_mount",
                         xacro_args={"half_track": 0.25})
    assert r.base_model.half_track == pytest.approx(0.25, abs=1e-15)
    _same_dynamics(r, _plain(0.25))
    default = mmrbd.load_robot(base=XACRO_BASE, arm=ARM, mount="arm_mount")
    q = np.full(r.nq, 0.3)
    assert np.abs(r.input_matrix(q) - default.input_matrix(q)).max() > 1e-3


def test_robot_description_strings_load():
    """A ROS robot_description (URDF XML text), and xacro text with package_dirs for $(find)."""
    ref = _plain()
    from_text = mmrbd.load_robot(base=urdf_path("gpi_base.urdf").read_text(),
                                 arm=ARM.read_text(), mount="arm_mount")
    _same_dynamics(from_text, ref, n=5)
    xacro_text = XACRO_BASE.read_text()
    r = mmrbd.load_robot(base=xacro_text, arm=ARM, mount="arm_mount", package_dirs=[DATA])
    _same_dynamics(r, ref, n=5)
    with pytest.raises(mmrbd.URDFError, match="xacro_pkg"):  # $(find) has nowhere to look
        mmrbd.load_robot(base=xacro_text, arm=ARM, mount="arm_mount")


def _body(urdf: str) -> str:
    """The children of a URDF's <robot> element, as text."""
    return re.split(r"<robot[^>]*>", urdf, maxsplit=1)[1].rsplit("</robot>", 1)[0]


def test_whole_robot_xacro(tmp_path):
    """One xacro for the whole robot (the base xacro and the plain arm URDF, joined by a joint)
    equals the same robot written as one plain URDF."""
    arm = ARM.read_text()
    (tmp_path / "arm.xacro").write_text(f"<robot {XMLNS}>{_body(arm)}</robot>")
    mount = ('<joint name="mount" type="fixed"><parent link="arm_mount"/>'
             '<child link="arm_base"/></joint>')
    whole = tmp_path / "whole.urdf.xacro"
    whole.write_text(
        f'<robot name="whole" {XMLNS}><xacro:include filename="{XACRO_BASE}"/>'
        f'<xacro:include filename="arm.xacro"/>{mount}</robot>'
    )
    plain = (f'<robot name="whole">{_body(urdf_path("gpi_base.urdf").read_text())}'
             f"{_body(arm)}{mount}</robot>")
    r = mmrbd.load_robot(whole, package_dirs=[DATA])
    assert r.base_model == mmrbd.load_robot(plain).base_model
    _same_dynamics(r, mmrbd.load_robot(plain), n=5)


def _bomb_doc(extra: str = "") -> str:
    levels = "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
    return (f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY l0 "ha">{levels}]>'
            f'<robot name="b" {XMLNS}><link name="&l9;"/>{extra}</robot>')


def test_entity_bomb_in_a_xacro_is_refused(tmp_path):
    top = tmp_path / "bomb.urdf.xacro"
    top.write_text(_bomb_doc())
    with pytest.raises(mmrbd.URDFError, match="entities are not allowed"):
        mmrbd.load_robot(top)
    # in an included file, expat's amplification limit stops it
    (tmp_path / "inc.xacro").write_text(_bomb_doc())
    top.write_text(f'<robot name="t" {XMLNS}><xacro:include filename="inc.xacro"/></robot>')
    with pytest.raises(mmrbd.URDFError, match="xacro expansion failed.*amplification"):
        mmrbd.load_robot(top)


def test_expanded_xml_meets_the_size_limits(tmp_path, monkeypatch):
    import mmrbd.urdf_io as uio

    # a macro that makes 3^6 = 729 links (+ the root) from a 1 kB file
    f = tmp_path / "many.urdf.xacro"
    f.write_text(
        f'<robot name="many" {XMLNS}><link name="root"/>'
        '<xacro:macro name="tree" params="p d">'
        '<xacro:if value="${d > 0}">'
        '<xacro:tree p="${p}a" d="${d-1}"/><xacro:tree p="${p}b" d="${d-1}"/>'
        '<xacro:tree p="${p}c" d="${d-1}"/></xacro:if>'
        '<xacro:if value="${d == 0}"><link name="l${p}"/></xacro:if>'
        '</xacro:macro><xacro:tree p="" d="6"/></robot>'
    )
    monkeypatch.setattr(uio, "MAX_ELEMENTS", 500)
    with pytest.raises(mmrbd.URDFError, match="730 links and joints, over the limit of 500"):
        mmrbd.load_robot(f)
    monkeypatch.setattr(uio, "MAX_ELEMENTS", 5000)
    monkeypatch.setattr(uio, "MAX_URDF_BYTES", 5000)
    with pytest.raises(mmrbd.URDFError, match="expanded xacro is .* bytes, over the limit"):
        mmrbd.load_robot(f)


def test_mesh_from_a_xacro_may_not_escape(tmp_path):
    pkg = tmp_path / "mypkg"
    (pkg / "urdf").mkdir(parents=True)
    (tmp_path / "outside.stl").write_text((DATA / "xacro_pkg/meshes/marker.stl").read_text())
    text = XACRO_BASE.read_text().replace(
        "package://xacro_pkg/meshes/marker.stl", "package://mypkg/${'..'}/outside.stl")
    f = pkg / "urdf" / "base.urdf.xacro"
    f.write_text(text)
    with pytest.raises(mmrbd.URDFError, match="escapes its package directory"):
        mmrbd.load_robot(base=f, arm=ARM, mount="arm_mount", package_dirs=[tmp_path, DATA])


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ('<link name="${__import__(\'os\').getcwd()}"/>', "invalid name"),
        ('<link name="${undefined_property}"/>', "undefined_property"),
        ('<link name="$(arg missing)"/>', "missing"),
        ('<xacro:include filename="$(find no_such_pkg)/x.xacro"/>', "no_such_pkg"),
        ('<xacro:property name="p" value="1"/><link name="a"', "xacro expansion failed"),
    ],
)
def test_bad_xacro_is_a_clear_error(body, match):
    with pytest.raises(mmrbd.URDFError, match=match):
        mmrbd.load_robot(f'<robot name="x" {XMLNS}>{body}</robot>', geometry=False)


def test_unknown_xacro_arg_is_refused_with_the_valid_ones(tmp_path):
    with pytest.raises(mmrbd.UnknownNameError, match="unknown xacro arg 'half_trak'; valid "
                       "xacro args are: half_track"):
        mmrbd.load_robot(base=XACRO_BASE, arm=ARM, mount="arm_mount",
                         xacro_args={"half_trak": 0.3})
    # an arg declared in an included file counts
    wrapper = tmp_path / "wrapper.urdf.xacro"
    wrapper.write_text(f'<robot name="w" {XMLNS}><xacro:include filename="{XACRO_BASE}"/></robot>')
    r = mmrbd.load_robot(base=wrapper, arm=ARM, mount="arm_mount", package_dirs=[DATA],
                         xacro_args={"half_track": 0.25})
    assert r.base_model.half_track == pytest.approx(0.25, abs=1e-15)


def test_xacro_args_must_be_a_mapping():
    with pytest.raises(mmrbd.URDFError, match="xacro_args must be a mapping"):
        mmrbd.load_robot(base=XACRO_BASE, arm=ARM, mount="arm_mount",
                         xacro_args=["half_track:=0.3"])  # type: ignore[arg-type]
