"""Swivel casters in a base URDF (a continuous swivel on the root body, a continuous wheel below
it): both are locked with the drive wheels, so the caster is rigid with the base (not an
actuated coordinate). Oracles: the same URDF with the caster's joints made ``fixed`` by text
edit (Pinocchio merges the links the same way), and the total mass read with ElementTree."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import mmrbd

MY_BASE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "my_base.urdf"
CASTER = """  <link name="caster_swivel_link">
    <inertial><origin xyz="-0.03 0 -0.03"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
  <joint name="caster_swivel_joint" type="continuous">
    <parent link="base_link"/><child link="caster_swivel_link"/>
    <origin xyz="-0.2 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="caster_wheel_link">
    <inertial><mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial>
    <collision><origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="caster_wheel_joint" type="continuous">
    <parent link="caster_swivel_link"/><child link="caster_wheel_link"/>
    <origin xyz="-0.04 0 -0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>
  </joint>
"""
CASTER_JOINTS = ("caster_swivel_joint", "caster_wheel_joint")


def _caster_base() -> str:
    """my_base.urdf with its fixed ball caster replaced by a swivel caster (0.5 kg)."""
    xml = MY_BASE.read_text()
    start, end = xml.index('  <link name="caster_link">'), xml.index('  <link name="arm_mount"/>')
    return xml[:start] + CASTER + xml[end:]


def _total_mass(xml: str) -> float:
    return sum(float(m.get("value")) for m in ET.fromstring(xml).iter("mass"))


@pytest.mark.parametrize("wheels", ["locked", "coordinates"])
def test_a_swivel_caster_is_locked_with_its_wheel(wheels):
    xml = _caster_base()
    robot = mmrbd.load_robot(base=xml, geometry=False, wheels=wheels)
    drive = ("wheel_right", "wheel_left")
    assert robot.input_names == drive  # the caster's wheel is no input
    assert not set(CASTER_JOINTS) & set(robot.velocity_names)
    assert set(CASTER_JOINTS) <= set(robot.composed.locked_wheels)
    fixed = xml
    for j in CASTER_JOINTS:
        fixed = fixed.replace(f'<joint name="{j}" type="continuous">',
                              f'<joint name="{j}" type="fixed">')
    ref = mmrbd.load_robot(base=fixed, geometry=False, wheels=wheels)
    assert ref.velocity_names == robot.velocity_names
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = rng.uniform(-2, 2, robot.nq)
        np.testing.assert_allclose(robot.mass_matrix(q), ref.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.gravity(q), ref.gravity(q), rtol=0, atol=1e-12)
    m = _total_mass(xml)
    assert robot.mass_matrix(robot.neutral())[0, 0] == pytest.approx(m, rel=1e-12)
    assert mmrbd.check_robot(robot, samples=2).ok
