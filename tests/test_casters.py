"""Swivel casters in a base URDF (a continuous swivel on the root body, a continuous wheel below
it).

Default (``casters="locked"``): both are locked with the drive wheels, so the caster is rigid with
the base (not an actuated coordinate). Oracles: the same URDF with the caster's joints made
``fixed`` by text edit (Pinocchio merges the links the same way), and the total mass read with
ElementTree.

``casters="kinematic"`` (:class:`mmrbd.DifferentialDriveCasters`): the swivel and wheel angles are
coordinates whose rates follow from ν = [v, ω]. Oracles: Pinocchio's velocity of each caster
wheel's material contact point (radius read from the URDF with ElementTree) is zero under
q̇ = S ν and its longitudinal/lateral components are the model's J rows; Ṡ against central
differences of S; energy of an unforced run; the physics of a trailing caster (it turns to trail
behind the motion: β → 0 driving forward, β → π backwards, and in a steady turn its axle points
at the instantaneous centre of rotation); the exported animation's keyframes show the swivel."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mmrbd

MY_BASE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "my_base.urdf"
CASTER_BASE = MY_BASE.with_name("caster_base.urdf")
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


# --------------------------------------------------------------------------------------------
# casters="kinematic"


@pytest.fixture(scope="module")
def kin() -> mmrbd.Robot:
    return mmrbd.load_robot(base=CASTER_BASE, geometry=False, casters="kinematic")


@pytest.fixture(scope="module", params=["base", "with_arm"])
def kin_any(request, kin) -> mmrbd.Robot:
    """The caster base alone, and with the Dong–Xu arm on its arm_mount (ν = [v, ω, arm…])."""
    if request.param == "base":
        return kin
    return mmrbd.load_robot(base=CASTER_BASE, arm=mmrbd.paper_robots.urdf_path("dongxu_arm.urdf"),
                            mount="arm_mount", geometry=False, casters="kinematic")


def _urdf_casters() -> list[tuple[str, str, float]]:
    """(swivel joint, wheel joint, wheel radius [m]) read from caster_base.urdf with ElementTree."""
    root = ET.parse(CASTER_BASE).getroot()
    radius = {link.get("name"): float(link.find("collision/geometry/cylinder").get("radius"))
              for link in root.iter("link") if link.find("collision/geometry/cylinder") is not None}
    joints = {j.get("name"): j for j in root.iter("joint")}
    out = []
    for side in ("left", "right"):
        wheel = joints[f"caster_{side}_wheel"]
        out.append((f"caster_{side}_swivel", wheel.get("name"),
                    radius[wheel.find("child").get("link")]))
    return out


def _states(robot, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-3, 3, robot.nq), rng.normal(size=robot.n_reduced)


def _contact_jacobian(robot, data, q, wheel, r):
    """(3, nv) world velocity of the wheel's material contact point, r below its centre:
    v_centre + ω × (0, 0, −r), from Pinocchio's wheel-joint frame Jacobian."""
    J = pin.getFrameJacobian(robot.model, data, robot.frame_id(wheel), pin.LOCAL_WORLD_ALIGNED)
    return J[:3] - pin.skew(np.array([0.0, 0.0, -r])) @ J[3:]


def test_kinematic_casters_are_coordinates_with_their_masses(kin, kin_any):
    names = [n for c in _urdf_casters() for n in c[:2]]
    arm = kin_any.velocity_names[7:]
    assert kin_any.velocity_names == ("x", "y", "theta", *names, *arm)
    assert kin_any.reduced_names == ("v", "omega", *arm)
    assert kin_any.input_names == ("wheel_right", "wheel_left", *arm)
    assert set(kin_any.composed.locked_wheels) == {"wheel_right", "wheel_left"}
    m = kin.model
    for sw, wh, _ in _urdf_casters():  # fork 0.2 kg, wheel 0.3 kg, on their own bodies
        assert m.inertias[m.getJointId(sw)].mass == pytest.approx(0.2, abs=1e-12)
        assert m.inertias[m.getJointId(wh)].mass == pytest.approx(0.3, abs=1e-12)
    assert kin.mass_matrix(kin.neutral())[0, 0] == pytest.approx(
        _total_mass(CASTER_BASE.read_text()), rel=1e-12)
    assert mmrbd.check_robot(kin_any, samples=2).ok  # KKT, Ṁ − 2C, energy, drive wheels


def test_caster_contact_points_do_not_slip(kin_any):
    """Pinocchio oracle: under q̇ = S ν each caster wheel's contact point has zero velocity
    (longitudinal and lateral), while the casters do swivel and spin; and the model's J rows are
    that velocity's components along the wheel's rolling direction (the fork's x axis) and
    lateral (the fork's y axis)."""
    data = kin_any.model.createData()
    casters = _urdf_casters()
    worst, swivel_rate = 0.0, 0.0
    for q, nu in _states(kin_any, 20, 3):
        qd = kin_any.velocity(q, nu)
        pin.computeJointJacobians(kin_any.model, data, q)
        pin.updateFramePlacements(kin_any.model, data)
        J = kin_any.constraint_jacobian(q)
        for i, (sw, wh, r) in enumerate(casters):
            Jc = _contact_jacobian(kin_any, data, q, wh, r)
            R = data.oMf[kin_any.frame_id(sw)].rotation
            e, n = R[:, 0], R[:, 1]  # rolling and lateral directions, horizontal
            assert abs(e[2]) < 1e-12 and abs(n[2]) < 1e-12
            vc = Jc @ qd
            worst = max(worst, abs(e @ vc), abs(n @ vc), abs(vc[2]))
            np.testing.assert_allclose(J[1 + 2 * i], n @ Jc, rtol=0, atol=1e-12)
            np.testing.assert_allclose(J[2 + 2 * i], e @ Jc, rtol=0, atol=1e-12)
            swivel_rate = max(swivel_rate, abs(qd[kin_any.velocity_names.index(sw)]))
    assert worst < 1e-12
    assert swivel_rate > 1.0  # the casters do turn in these states
    np.testing.assert_allclose(J @ kin_any.null_space(q), 0, atol=1e-12)


def test_caster_null_space_dot_is_the_derivative_of_s(kin_any):
    h = 1e-6
    for q, nu in _states(kin_any, 10, 4):
        qd = kin_any.velocity(q, nu)
        fd = (kin_any.null_space(q + h * qd) - kin_any.null_space(q - h * qd)) / (2 * h)
        Sd = kin_any.null_space_dot(q, nu)
        assert np.abs(Sd[3:]).max() > 0.1  # the caster rows are not trivially zero
        np.testing.assert_allclose(Sd, fd, rtol=0, atol=1e-7 * max(1.0, np.abs(fd).max()))


def test_unforced_run_conserves_energy_and_moves_the_casters(kin):
    q0 = np.zeros(kin.nq)
    q0[3], q0[5] = 2.0, -1.0  # casters far from trailing: they swing round
    res = mmrbd.simulate(kin, lambda t, q, nu: np.zeros(2), q0, [0.4, 1.5], 2.0, dt=1e-3)
    E = np.array([kin.energy(q, kin.velocity(q, nu)) for q, nu in zip(res.q, res.nu)])
    assert np.ptp(E) < 1e-10 * E[0]
    assert np.ptp(res.q[:, 3]) > 1.0 and np.ptp(res.q[:, 4]) > 1.0  # swivel and spin
    # kinetic energy moved between chassis and casters: v is not constant (the casters have mass)
    assert np.ptp(res.nu[:, 0]) > 1e-3


def _velocity_controller(robot, nu_ref, gain=200.0):
    """τ = (Sᵀ B)⁻¹ k (ν_ref(t) − ν): a velocity loop on [v, ω]."""
    def law(t, q, nu):
        SB = robot.null_space(q).T @ robot.input_matrix(q)
        return np.linalg.solve(SB, gain * (nu_ref(t) - nu))
    return law


def _wrapped(a):
    return math.remainder(float(a), 2 * math.pi)


@pytest.mark.parametrize("v", [0.4, -0.4])
def test_casters_turn_to_trail_behind_the_motion(kin, v):
    """Physical oracle: from far off, a caster swings round to trail behind its pivot: β → 0
    driving forward, β → π backwards; in a steady turn (v, ω) its wheel's axle points at the
    instantaneous centre of rotation (0, v/ω) (base frame), the rolling direction ⟂ to it."""
    q0 = np.zeros(kin.nq)
    q0[3], q0[5] = 2.5, -2.5

    def nu_ref(t):
        return np.array([v, 0.0 if t < 1.5 else 1.0])
    res = mmrbd.simulate(kin, _velocity_controller(kin, nu_ref), q0, [v, 0.0], 4.0, dt=1e-3)
    straight = res.q[np.searchsorted(res.t, 1.5) - 1]
    want = 0.0 if v > 0 else math.pi
    for k in (3, 5):
        assert abs(_wrapped(straight[k] - want)) < 5e-3
    # steady turn: every caster's contact point moves on a circle about the ICR
    q, nu = res.q[-1], res.nu[-1]
    assert nu == pytest.approx([v, 1.0], abs=1e-2)
    icr = np.array([0.0, nu[0] / nu[1]])
    for i, (sw, _, _) in enumerate(_urdf_casters()):
        c = kin.base_model.casters[i]
        beta = q[3 + 2 * i]
        e = np.array([math.cos(beta), math.sin(beta)])
        contact = np.array(c.pivot) - c.trail * e
        arm = contact - icr
        assert abs(e @ arm) < 1e-4 * np.linalg.norm(arm), sw  # rolling direction ⟂ radius
        pivot_vel = nu[1] * np.array([-(c.pivot[1] - icr[1]), c.pivot[0] - icr[0]])
        assert e @ pivot_vel > 0.5 * np.linalg.norm(pivot_vel)  # the wheel behind the pivot


def _rot(quat_xyzw):
    return pin.Quaternion(quat_xyzw[3], *quat_xyzw[:3]).toRotationMatrix()


def test_exported_animation_shows_the_casters_moving(tmp_path):
    """mmrbd.viz.export_html of a run: the keyframes of each caster's fork turn by β relative to
    the chassis, and its wheel by ψ about the (±y) axle, frame by frame; and β sweeps > 1 rad."""
    from mmrbd.viz import export_html, frame_indices

    from .test_viz_browser import keyframes, scene_commands

    robot = mmrbd.load_robot(base=CASTER_BASE, casters="kinematic")
    q0 = np.zeros(robot.nq)
    q0[3], q0[5] = 2.5, -2.5
    res = mmrbd.simulate(robot, lambda t, q, nu: np.zeros(2), q0, [0.4, 0.5], 1.0, dt=2e-3)
    page = export_html(robot, res, tmp_path / "casters.html", fps=10)
    keys = keyframes(scene_commands(page.read_text()))
    q = res.q[frame_indices(res, 10, 1000)]
    node = f"/meshcat/{robot.name}/visuals/"
    chassis = [_rot(x) for x in keys[node + "base_link_0"][2]]
    axle_up = pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0)  # the wheel cylinder's visual origin
    for side, sign in (("left", 1.0), ("right", -1.0)):
        k = robot.velocity_names.index(f"caster_{side}_swivel")
        fork = [_rot(x) for x in keys[node + f"caster_{side}_fork_0"][2]]
        wheel = [_rot(x) for x in keys[node + f"caster_{side}_wheel_link_0"][2]]
        assert len(fork) == len(q) > 5
        for j in range(len(q)):
            np.testing.assert_allclose(chassis[j].T @ fork[j], pin.rpy.rpyToMatrix(0, 0, q[j, k]),
                                       atol=1e-5)
            spin = pin.rpy.rpyToMatrix(0.0, sign * q[j, k + 1], 0.0)
            np.testing.assert_allclose(fork[j].T @ wheel[j], spin @ axle_up, atol=1e-5)
        assert np.ptp(q[:, k]) > 1.0


def _edited(old: str, new: str) -> str:
    xml = CASTER_BASE.read_text()
    assert xml.count(old) >= 1
    return xml.replace(old, new, 1)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"casters": "free"}, mmrbd.UnknownNameError, "kinematic"),
    ({"casters": "kinematic", "wheels": "coordinates"}, mmrbd.ModelError, "wheels='locked'"),
    ({"casters": "kinematic", "base_model": mmrbd.Holonomic()}, mmrbd.ModelError,
     "differential drive"),
])
def test_kinematic_casters_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        mmrbd.load_robot(base=CASTER_BASE, geometry=False, **kwargs)


@pytest.mark.parametrize(("xml", "match"), [
    (MY_BASE.read_text(), "found no swivel caster"),
    (_edited('<origin xyz="-0.04 0 -0.05"', '<origin xyz="0.04 0 -0.05"'),
     "trailing behind the pivot"),
    (_edited('<axis xyz="0 0 1"/>', '<axis xyz="0 0 -1"/>'), "−z"),
    (_edited('<origin xyz="-0.04 0 -0.05" rpy="0 0 0"/><axis xyz="0 1 0"/>',
             '<origin xyz="-0.04 0 -0.05" rpy="0 0 0"/><axis xyz="1 0 0"/>'), "axle"),
])
def test_kinematic_casters_bad_urdf(xml, match):
    with pytest.raises(mmrbd.ModelError, match=match):
        mmrbd.load_robot(base=xml, geometry=False, casters="kinematic")


def test_an_explicit_caster_model_is_checked_against_the_urdf(kin):
    model = kin.base_model
    again = mmrbd.load_robot(base=CASTER_BASE, geometry=False, casters="kinematic",
                             base_model=model)
    assert again.velocity_names == kin.velocity_names
    with pytest.raises(mmrbd.ModelError, match="casters='kinematic'"):
        mmrbd.load_robot(base=CASTER_BASE, geometry=False, base_model=model)
    wrong = mmrbd.DifferentialDriveCasters(
        wheel_radius=0.1, half_track=0.25,
        casters=(mmrbd.SwivelCaster((-0.2, 0.0), 0.04, 0.05, "caster_swivel", "caster_wheel"),))
    with pytest.raises(mmrbd.UnknownNameError, match="caster_swivel"):
        mmrbd.load_robot(base=CASTER_BASE, geometry=False, casters="kinematic", base_model=wrong)
    leading = mmrbd.SwivelCaster((0.0, 0.0), -0.04, 0.05)  # a negative trail
    with pytest.raises(mmrbd.ConfigurationError, match="trail"):
        mmrbd.DifferentialDriveCasters(0.1, 0.25, casters=(leading,))
    with pytest.raises(mmrbd.ConfigurationError, match="SwivelCaster"):
        mmrbd.DifferentialDriveCasters(0.1, 0.25)


def test_default_keeps_the_casters_locked():
    robot = mmrbd.load_robot(base=CASTER_BASE, geometry=False)
    assert robot.velocity_names == ("x", "y", "theta")
    assert type(robot.base_model) is mmrbd.DifferentialDrive


# --------------------------------------------------------------------------------------------
# ROS joint names (mmrbd.joint_states) with casters="kinematic"


def _urdf_axes() -> dict[str, np.ndarray]:
    """{joint: <axis>} of caster_base.urdf, read with ElementTree."""
    return {j.get("name"): np.array([float(x) for x in j.find("axis").get("xyz").split()])
            for j in ET.parse(CASTER_BASE).getroot().iter("joint") if j.find("axis") is not None}


def _independent_qd(robot, data, q, nu):
    """q̇ (nv,) without S: the unicycle rows (ẋ, ẏ, θ̇) = (v cos θ, v sin θ, ω), the arm's rates
    from ν, and the four caster rates solved (least squares, 6 equations) from Pinocchio's
    contact-point velocities being zero; returns q̇ and the residual of that solve."""
    names = robot.velocity_names
    casters = [n for c in _urdf_casters() for n in c[:2]]
    free = [names.index(n) for n in casters]
    qd = np.zeros(robot.nv)
    qd[:3] = nu[0] * math.cos(q[2]), nu[0] * math.sin(q[2]), nu[1]
    qd[7:] = nu[2:]
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    Jc = np.vstack([_contact_jacobian(robot, data, q, wh, r) for _, wh, r in _urdf_casters()])
    sol, *_ = np.linalg.lstsq(Jc[:, free], -Jc @ qd, rcond=None)
    qd[free] = sol
    return qd, float(np.linalg.norm(Jc @ qd))


def _relative_rates(robot, data, q, qd, axes):
    """{joint: rate} of the caster joints from Pinocchio: the child's spatial velocity minus the
    parent's (moved to the child's frame), its angular part along the URDF axis."""
    m = robot.model
    pin.forwardKinematics(m, data, q, qd)
    out = {}
    for name, axis in axes.items():
        j = m.getJointId(name)
        rel = data.v[j] - data.liMi[j].actInv(data.v[m.parents[j]])
        out[name] = float(axis @ rel.angular)
    return out


def _relative_angles(robot, data, q, axes):
    """{joint: angle} of the caster joints from Pinocchio's placements: the rotation from the
    joint's zero placement to the child's, log3 along the URDF axis."""
    m = robot.model
    pin.forwardKinematics(m, data, q)
    return {name: float(axis @ pin.log3(m.jointPlacements[m.getJointId(name)].rotation.T
                                        @ data.liMi[m.getJointId(name)].rotation))
            for name, axis in axes.items()}


def test_caster_joint_names_positions_and_rates(kin_any):
    """The four caster joints are JointState names: positions both ways (Pinocchio's relative
    joint angles, wrapped), rates = Pinocchio's relative joint velocities under a q̇ built without
    S (unicycle + contact points at rest); round trips of q and of ν (ν from the drive wheels'
    rates alone, and with the caster rates given, which agree)."""
    axes = {n: _urdf_axes()[n] for c in _urdf_casters() for n in c[:2]}
    data = kin_any.model.createData()
    for q, nu in _states(kin_any, 10, 7):
        pos = kin_any.joint_positions(q)
        assert set(axes) <= set(pos)
        for name, angle in _relative_angles(kin_any, data, q, axes).items():
            assert math.remainder(pos[name] - angle, 2 * math.pi) == pytest.approx(0, abs=1e-12)
        back = kin_any.q_from_joint_positions(pos, base_pose=q[:3])
        np.testing.assert_array_equal(back, q)
        qd, resid = _independent_qd(kin_any, data, q, nu)
        assert resid < 1e-12
        rates = kin_any.joint_velocities(q, nu)
        want = _relative_rates(kin_any, data, q, qd, axes)
        for name in axes:
            assert rates[name] == pytest.approx(want[name], rel=1e-9, abs=1e-12), name
        np.testing.assert_allclose(kin_any.nu_from_joint_velocities(q, rates), nu, rtol=0,
                                   atol=1e-12)
        drive_only = {k: v for k, v in rates.items() if k not in axes}
        np.testing.assert_allclose(kin_any.nu_from_joint_velocities(q, drive_only), nu,
                                   rtol=0, atol=1e-12)


def test_caster_rates_that_disagree_with_nu_are_refused(kin):
    q = np.array([0.1, -0.2, 0.3, 1.0, 0.5, -2.0, 0.2])
    nu = np.array([0.4, 0.7])
    rates = kin.joint_velocities(q, nu)
    bad = dict(rates, caster_right_swivel=rates["caster_right_swivel"] + 1e-3)
    with pytest.raises(mmrbd.ConfigurationError, match="caster_right_swivel.*by -?0.001"):
        kin.nu_from_joint_velocities(q, bad)
    with pytest.raises(mmrbd.ConfigurationError, match="caster_left_wheel"):
        kin.nu_from_joint_velocities(q, {"caster_left_wheel": 0.0}, base_twist=nu)
    assert kin.nu_from_joint_velocities(
        q, {"caster_left_wheel": rates["caster_left_wheel"]}, base_twist=nu) == pytest.approx(nu)
    with pytest.raises(mmrbd.ConfigurationError, match="caster_left_swivel"):
        kin.q_from_joint_positions({"caster_right_swivel": 0.0, "caster_right_wheel": 0.0,
                                    "caster_left_wheel": 0.0}, base_pose=[0, 0, 0])
    with pytest.raises(mmrbd.ShapeError):  # the base pose stays (x, y, θ)
        kin.q_from_joint_positions(kin.joint_positions(q), base_pose=q[:7])
