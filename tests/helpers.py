"""Oracles and URDF edits shared by several test modules (a test module imports these, never
another test module's private helpers).

* :func:`h0_modern_robotics`: Modern Robotics (13.10), the four-mecanum-wheel H(0), typed from
  the book; :func:`oracle_wheel_rates`: mecanum wheel rates from Pinocchio's wheel-centre
  velocities and the URDF axes; :func:`edit_joint`: one joint of the mecanum URDF rewritten.
* :func:`panda_xml`: example-robot-data's Panda with its finger ``<mimic>`` tag rewritten;
  :func:`urdf_mimic`: follower → (leader, multiplier, offset) read from URDF text.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

import mmrbd
from mmrbd.joint_states import locked_axis
from mmrbd.scenarios.mecanum import MECANUM_URDF


# ---------------------------------------------------------------- mecanum
def h0_modern_robotics(r: float, ell: float, w: float) -> np.ndarray:
    """Modern Robotics (13.10): u = H(0) [ω_bz, v_bx, v_by] for wheels 1..4 at (ℓ, w), (ℓ, −w),
    (−ℓ, −w), (−ℓ, w) with γ = −45°, 45°, −45°, 45° (typed from the book)."""
    s = ell + w
    return np.array([[-s, 1, -1], [s, 1, 1], [s, 1, -1], [-s, 1, 1]], dtype=float) / r


def oracle_wheel_rates(robot: mmrbd.Robot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """φ̇_i from Pinocchio's wheel-centre velocities and the URDF wheel axes: the contact rolls
    along d = axis × z at speed R φ̇ and slides freely along the rollers, so
    R φ̇ = v·d + tan γ v·(z × d) (Modern Robotics (13.5) in the wheel's own frame)."""
    base = robot.base_model
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, qd)
    pin.updateFramePlacements(robot.model, data)
    c, s = math.cos(q[2]), math.sin(q[2])
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    out = []
    for w in base.wheels:
        fid = robot.frame_id(w.name)
        v = pin.getFrameVelocity(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
        d = rot @ np.cross(locked_axis(robot, w.name), [0.0, 0.0, 1.0])
        n = np.cross([0.0, 0.0, 1.0], d)
        out.append((v @ d + math.tan(w.roller_angle) * (v @ n)) / base.wheel_radius)
    return np.array(out)


def _joint_block(xml: str, name: str) -> str:
    start = xml.index(f'<joint name="{name}"')
    return xml[start: xml.index("</joint>", start) + len("</joint>")]


def edit_joint(name: str, old: str, new: str, urdf: Path = MECANUM_URDF) -> str:
    """``urdf``'s text (default the mecanum base) with ``old`` → ``new`` inside joint ``name``
    (``old`` must occur there exactly once)."""
    xml = urdf.read_text()
    block = _joint_block(xml, name)
    assert block.count(old) == 1
    return xml.replace(block, block.replace(old, new))


# ---------------------------------------------------------------- mimic
def panda_xml(erd: Path, multiplier: float | None = None, offset: float | None = None) -> str:
    """example-robot-data's Panda URDF (finger 2 mimics finger 1), or with the tag rewritten to
    ``multiplier`` and ``offset``."""
    xml = (erd / "panda_description/urdf/panda.urdf").read_text()
    if multiplier is None:
        return xml
    old = '<mimic joint="panda_finger_joint1"/>'
    assert xml.count(old) == 1
    return xml.replace(old, f'<mimic joint="panda_finger_joint1" multiplier="{multiplier}" '
                            f'offset="{offset}"/>')


def urdf_mimic(xml: str) -> dict[str, tuple[str, float, float]]:
    """follower → (leader, multiplier, offset), read from the URDF text (ElementTree)."""
    out = {}
    for j in ET.fromstring(xml).iter("joint"):
        m = j.find("mimic")
        if m is not None:
            out[str(j.get("name"))] = (str(m.get("joint")), float(m.get("multiplier", "1")),
                                       float(m.get("offset", "0")))
    return out
