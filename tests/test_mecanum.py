"""Mecanum / omni bases: wheel-rate map W against Modern Robotics' closed form and against
Pinocchio's wheel-centre velocities, B = Wᵀ by virtual work, known motions (kinematic and
dynamic, from the URDF's own numbers), the energy balance of a forced run, the input allocator
with four wheels on three DoF, and a holonomic reference tracked through the wheel torques."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import mmrbd
from mmrbd.allocation import InputAllocator
from mmrbd.joint_states import locked_axis
from mmrbd.scenarios.mecanum import MECANUM_URDF, mecanum_base_model

from .helpers import edit_joint, h0_modern_robotics, oracle_wheel_rates

ROOT = Path(__file__).resolve().parents[1]
URDF = MECANUM_URDF
ARM = ROOT / "urdf" / "dongxu_arm.urdf"
R, A, B_HALF = 0.1, 0.25, 0.25  # the URDF's wheel radius, half length, half width [m]
M_TOTAL = 30.0 + 4 * 2.0  # chassis + four wheels [kg] (URDF masses)
# about the vertical through the centre: chassis m(L²+W²)/12 + 4 (wheel I_other + m (a²+b²))
IZZ_TOTAL = 30.0 * (0.6**2 + 0.4**2) / 12 + 4 * (2.0 * (3 * R**2 + 0.06**2) / 12
                                                 + 2.0 * (A**2 + B_HALF**2))


def _base() -> mmrbd.Mecanum:
    base = mecanum_base_model()  # the scenario's, checked here against the URDF's numbers
    assert (base.wheel_radius, base.half_length, base.half_width) == (R, A, B_HALF)
    return base


@pytest.fixture(scope="module")
def mec() -> mmrbd.Robot:
    return mmrbd.load_robot(base=URDF, base_model=_base(), geometry=False)


@pytest.fixture(scope="module")
def mec_arm() -> mmrbd.Robot:
    return mmrbd.load_robot(base=URDF, arm=ARM, mount="arm_mount", base_model=_base(),
                            geometry=False)


def test_wheel_rates_at_zero_heading_are_modern_robotics_h0():
    W = _base().wheel_rate_matrix(np.zeros(3))  # columns (ẋ, ẏ, θ̇) = (v_x, v_y, ω) at θ = 0
    np.testing.assert_allclose(W, h0_modern_robotics(R, A, B_HALF)[:, [1, 2, 0]], atol=1e-14)


def test_wheel_rates_turn_with_the_heading():
    rng = np.random.default_rng(1)
    base = _base()
    H0 = h0_modern_robotics(R, A, B_HALF)
    for th in rng.uniform(-np.pi, np.pi, 5):
        c, s = math.cos(th), math.sin(th)
        rot = np.array([[1, 0, 0], [0, c, s], [0, -s, c]])  # (θ̇, ẋ, ẏ) → (ω, v_x, v_y)
        np.testing.assert_allclose(base.wheel_rate_matrix(np.array([0.3, -1.0, th])),
                                   (H0 @ rot)[:, [1, 2, 0]], atol=1e-13)


def test_input_matrix_is_the_transpose_by_virtual_work():
    rng = np.random.default_rng(2)
    base = _base()
    for _ in range(10):
        qb = rng.uniform(-3, 3, 3)
        tau, qd = rng.standard_normal(4), rng.standard_normal(3)
        # power at the wheels τ·φ̇ = power on the chassis (B τ)·q̇
        phid = h0_modern_robotics(R, A, B_HALF) @ np.array([
            qd[2], math.cos(qb[2]) * qd[0] + math.sin(qb[2]) * qd[1],
            -math.sin(qb[2]) * qd[0] + math.cos(qb[2]) * qd[1]])
        assert tau @ phid == pytest.approx((base.input_matrix(qb) @ tau) @ qd, rel=1e-12)
        assert np.linalg.matrix_rank(base.input_matrix(qb)) == 3


@pytest.mark.parametrize(("pattern", "expected"), [
    ((1, 1, 1, 1), (R, 0.0, 0.0)),                      # all forward: pure forward, v = R φ̇
    ((-1, 1, -1, 1), (0.0, R, 0.0)),                    # FL, RR back: pure left, v = R φ̇
    ((-1, 1, 1, -1), (0.0, 0.0, R / (A + B_HALF))),     # left side back: spin, ω = R φ̇/(a+b)
])
def test_known_wheel_patterns_give_pure_motions(pattern, expected):
    th = 0.7
    c, s = math.cos(th), math.sin(th)
    W = _base().wheel_rate_matrix(np.array([0.0, 0.0, th]))
    qd = np.linalg.lstsq(W, np.array(pattern, float), rcond=None)[0]
    vx, vy, w = expected  # body frame, per unit wheel rate
    np.testing.assert_allclose(qd, [c * vx - s * vy, s * vx + c * vy, w], atol=1e-13)
    np.testing.assert_allclose(W @ qd, pattern, atol=1e-13)  # consistent: no roller slip
    np.testing.assert_allclose(_base().wheel_rates(np.array([0.0, 0.0, th]), qd), pattern,
                               atol=1e-13)


def test_input_matrix_matches_the_urdf_wheels(mec):
    """The base model's geometry against the URDF: B's columns are the wheel rates Pinocchio's
    kinematics gives at each URDF wheel centre (checks positions, signs and axes)."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 3), rng.standard_normal(3)
        np.testing.assert_allclose(mec.input_matrix(q).T @ qd, oracle_wheel_rates(mec, q, qd),
                                   atol=1e-12)


@pytest.mark.parametrize(("pattern", "axis", "gain"), [
    ((1, 1, 1, 1), 0, 4.0 / (R * M_TOTAL)),                         # ẍ = 4τ/(R m)
    ((-1, 1, -1, 1), 1, 4.0 / (R * M_TOTAL)),                       # ÿ = 4τ/(R m)
    ((-1, 1, 1, -1), 2, 4.0 * (A + B_HALF) / (R * IZZ_TOTAL)),     # θ̈ = 4(a+b)τ/(R Izz)
])
def test_torque_patterns_accelerate_along_one_axis(mec, pattern, axis, gain):
    """From rest at θ = 0, with the URDF's masses (the centre of mass is on the centre)."""
    tau = 2.0 * np.array(pattern, float)
    nud = mmrbd.reduced_acceleration(mec, np.zeros(3), np.zeros(3), tau)
    expected = np.zeros(3)
    expected[axis] = 2.0 * gain
    np.testing.assert_allclose(nud, expected, atol=1e-12)


def test_forced_run_energy_equals_wheel_work(mec_arm):
    """ΔE = ∫ τ·φ̇ dt with φ̇ from Pinocchio's wheel-centre velocities (not the model's W)."""
    robot = mec_arm
    n = robot.n_inputs

    def tau(t, q, nu):
        return np.array([2 * math.sin(t), 1.5, -1 + math.cos(2 * t), 0.5 * t, 0, 0, 0])[:n]

    q0 = robot.neutral()
    q0[3:] = [0.2, -0.5, 0.8]
    res = mmrbd.simulate(robot, tau, q0, np.zeros(robot.n_reduced), duration=1.0, dt=1e-3,
                         progress=False)

    def energy(q, nu):
        qd = robot.velocity(q, nu)
        return 0.5 * qd @ robot.mass_matrix(q) @ qd + robot.potential_energy(q)

    rates = np.array([oracle_wheel_rates(robot, qk, robot.velocity(qk, nuk))
                      for qk, nuk in zip(res.q, res.nu)])
    # τ is held over each step: the trapezoid on a step takes that step's τ at both ends
    work = float(np.sum(0.5 * np.diff(res.t) * np.einsum(
        "ki,ki->k", res.tau[:-1, :4], rates[:-1] + rates[1:])))
    dE = energy(res.q[-1], res.nu[-1]) - energy(res.q[0], res.nu[0])
    assert abs(work) > 1.0  # [J] the wheels did work
    assert dE == pytest.approx(work, rel=1e-5)


def test_check_robot_passes(mec, mec_arm):
    for robot in (mec, mec_arm):
        report = mmrbd.check_robot(robot, samples=3)
        assert report.ok, report.format()


def test_allocator_spreads_a_wrench_over_four_wheels(mec):
    q = np.array([0.0, 0.0, 0.4])
    alloc = InputAllocator(mec)
    np.testing.assert_array_equal(alloc.limits, [20, 20, 20, 20])  # URDF effort limits
    Bbar = mec.reduced(q, np.zeros(3)).B
    w = np.array([300.0, -200.0, 50.0])  # [N, N, N m], inside the limits (max |τ| 15 N m)
    a = alloc(q, w)
    assert not a.any_saturated
    np.testing.assert_allclose(Bbar @ a.tau, w, atol=1e-3)
    np.testing.assert_allclose(a.tau, np.linalg.pinv(Bbar) @ w, atol=1e-4)  # least-norm
    big = alloc(q, 3 * w)  # beyond the wheels: saturates, residual left
    assert big.any_saturated and np.all(np.abs(big.tau) <= 20 + 1e-9)
    assert np.linalg.norm(big.residual) > 1.0


def test_computed_torque_tracks_a_holonomic_reference_through_the_wheels():
    """Scenario mecanum-ct: the base translates while it spins, plant link 2 15 % heavier than
    the controller's model, start 5 cm / 0.05 rad off; targets fixed beforehand."""
    res = mmrbd.run_scenario("mecanum-ct", duration=8.0)
    assert res.input_names[:4] == _base().wheel_names   # the inputs are the wheel torques
    err = res.y - res.y_ref
    last = res.t >= res.t[-1] - 3.0
    assert np.max(np.abs(err[last, :3])) < 1e-2     # base [m, rad]
    assert np.max(np.abs(err[last, 3:])) < 5e-2     # arm [rad]: computed torque's ΔG error
    assert np.max(np.abs(err[0, :3])) > 4e-2        # it started off
    assert np.ptp(res.y_ref[:, 2]) > 3.0 and np.ptp(res.y_ref[:, 0]) > 0.8  # spun, moved
    limits = np.array([20, 20, 20, 20, 50, 80, 40], float)  # the URDFs' effort limits
    peak = np.max(np.abs(res.tau), axis=0) / limits
    assert np.all(peak < 1.0), dict(zip(res.input_names, peak))


def test_bad_geometry_is_refused():
    with pytest.raises(mmrbd.ConfigurationError, match="half_width"):
        mmrbd.Mecanum(wheel_radius=0.1, half_length=0.2, half_width=0.0)
    with pytest.raises(mmrbd.ConfigurationError, match="85"):
        mmrbd.Mecanum(wheel_radius=0.1, half_length=0.2, half_width=0.2, roller_angle=1.5)
    # four ordinary wheels (γ = 0, all heading forward) cannot move sideways
    plain = tuple(mmrbd.OmniWheel((x, y), 0.0, 0.0, f"w{i}")
                  for i, (x, y) in enumerate(((1, 1), (1, -1), (-1, -1), (-1, 1))))
    with pytest.raises(mmrbd.ConfigurationError, match="rank W = 2"):
        mmrbd.Mecanum(wheel_radius=0.1, wheels=plain)
    with pytest.raises(mmrbd.ConfigurationError, match="wheel_names"):
        mmrbd.Mecanum(wheel_radius=0.1, half_length=0.2, half_width=0.2, wheel_names=("a", "b"))


def test_kiwi_omni_drive_against_its_closed_form():
    """Three omni wheels (γ = 0) at radius L, headings 90° past their angle: φ̇_i =
    (−sin α_i v_x + cos α_i v_y + L ω)/R with α_i the wheel's polar angle (the classic
    three-wheel omni kinematics; body frame at θ = 0)."""
    L, r = 0.2, 0.05
    alphas = (0.0, 2 * math.pi / 3, 4 * math.pi / 3)
    wheels = tuple(mmrbd.OmniWheel((L * math.cos(al), L * math.sin(al)), 0.0,
                                   al + math.pi / 2, f"w{i}") for i, al in enumerate(alphas))
    W = mmrbd.Mecanum(wheel_radius=r, wheels=wheels).wheel_rate_matrix(np.zeros(3))
    ref = np.array([[-math.sin(al), math.cos(al), L] for al in alphas]) / r
    np.testing.assert_allclose(W, ref, atol=1e-14)


def test_scenario_file_and_cli_name_the_mecanum_base(tmp_path):
    from mmrbd.cli import parse_base_model

    assert parse_base_model("mecanum:0.1,0.25,0.25") == _base()
    setup = mmrbd.load_scenario(ROOT / "examples" / "mecanum.toml")
    assert setup.plant.base_model == _base()
    setup.duration = 1.0
    res = mmrbd.run_scenario(setup)
    assert res.input_names[:4] == _base().wheel_names
    assert np.all(np.isfinite(res.tau)) and np.max(np.abs(res.y - res.y_ref)[-1]) < 0.1


# ---------------------------------------------------------------- recognised from the URDF


def _urdf_geometry(xml: str) -> tuple[float, dict[str, tuple[float, float]]]:
    """R and {wheel joint: (x, y)} from the URDF text (ElementTree)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    links = {lk.get("name"): lk for lk in root.iter("link")}
    radii, centres = set(), {}
    for j in root.iter("joint"):
        if j.get("type") == "continuous":
            x, y, _ = (float(v) for v in j.find("origin").get("xyz").split())
            centres[j.get("name")] = (x, y)
            cyl = links[j.find("child").get("link")].find("collision/geometry/cylinder")
            radii.add(float(cyl.get("radius")))
    (r,) = radii
    return r, centres


def test_mecanum_recognised_from_the_urdf_equals_the_hand_built_one():
    r, centres = _urdf_geometry(URDF.read_text())
    a = {abs(x) for x, _ in centres.values()}
    b = {abs(y) for _, y in centres.values()}
    assert (r, a, b) == (R, {A}, {B_HALF})  # the constants above are the URDF's
    hand = _base()
    got = mmrbd.mecanum_from_urdf(URDF)
    assert got == hand  # the standard layout: same radius, a, b, 45°, wheel order
    auto = mmrbd.load_robot(base=URDF, geometry=False)  # robot name "mecanum_base": the hint
    assert auto.base_model == hand and auto.input_names == hand.wheel_names
    rng = np.random.default_rng(11)
    for _ in range(5):
        qb = rng.uniform(-3, 3, 3)
        np.testing.assert_allclose(got.input_matrix(qb), hand.input_matrix(qb), rtol=0,
                                   atol=1e-12)
    steep = mmrbd.mecanum_from_urdf(URDF, roller_angle=math.radians(30))
    assert steep.roller_angle == pytest.approx(math.radians(30))


def test_a_wheel_axis_along_minus_y_turns_its_column():
    """The rear-left joint's axis flipped: a positive joint rate now rolls backwards, so its
    column of B is the standard one negated (the others unchanged), and B still matches the
    wheel rates from Pinocchio's wheel-centre velocities about the URDF axes."""
    xml = edit_joint("wheel_rear_left", '<axis xyz="0 1 0"/>', '<axis xyz="0 -1 0"/>')
    base = mmrbd.mecanum_from_urdf(xml)
    robot = mmrbd.load_robot(base=xml, base_model=base, geometry=False)
    sign = np.array([1.0, 1.0, 1.0, -1.0])
    rng = np.random.default_rng(12)
    for _ in range(4):
        q, qd = rng.uniform(-3, 3, 3), rng.standard_normal(3)
        np.testing.assert_allclose(base.input_matrix(q), _base().input_matrix(q) * sign,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.input_matrix(q).T @ qd,
                                   oracle_wheel_rates(robot, q, qd), atol=1e-12)


@pytest.mark.parametrize(("edit", "match"), [
    (("wheel_front_left", 'xyz="0.25 0.25 0"', 'xyz="0.3 0.25 0"'),
     r"wheel centres \{.*'wheel_front_left': \(0.3, 0.25\).*\} \(m, frame of 'base_link'\) "
     r"are not a rectangle \(±a, ±b\)"),
    (("wheel_front_left", 'xyz="0.25 0.25 0"', 'xyz="0.25 -0.25 0"'),
     "one wheel in each quadrant"),
    (("wheel_rear_left", '<axis xyz="0 1 0"/>', '<axis xyz="1 0 0"/>'),
     r"'wheel_rear_left' has axle direction \[1. 0. 0.\]"),
    (("wheel_rear_left", 'type="continuous"', 'type="fixed"'),
     r"needs 4 continuous wheel joints on the root body 'base_link', found 3: "
     r"\['wheel_front_left', 'wheel_front_right', 'wheel_rear_right'\]"),
])
def test_mecanum_recognition_refuses_other_geometry(edit, match):
    with pytest.raises(mmrbd.ModelError, match=match):
        mmrbd.mecanum_from_urdf(edit_joint(*edit))


def test_different_radii_and_no_hint_are_refused():
    xml = URDF.read_text()
    link = xml.index('<link name="wheel_rear_left_link">')
    end = xml.index("</link>", link)
    body = xml[link:end].replace('radius="0.1"', 'radius="0.12"')
    with pytest.raises(mmrbd.ModelError, match=r"different radii \[0.1, 0.1, 0.1, 0.12\]"):
        mmrbd.mecanum_from_urdf(xml[:link] + body + xml[end:])
    plain = xml.replace('<robot name="mecanum_base">', '<robot name="four_wheels">')
    with pytest.raises(mmrbd.ModelError, match=r"found 2 pairs.*mecanum_from_urdf\(urdf\)"):
        mmrbd.load_robot(base=plain, geometry=False)


def test_scenario_file_recognises_the_mecanum_base(tmp_path):
    from mmrbd.scenarios.files import load_scenario_robot

    body = f'[robot]\nbase = "{URDF}"\nbase_model = {{ kind = "mecanum" }}\n'
    path = tmp_path / "m.toml"
    path.write_text(body)
    assert load_scenario_robot(path, geometry=False).base_model == _base()
    path.write_text(body.replace('"mecanum" }', '"mecanum", wheel_radius = 0.1 }'))
    with pytest.raises(mmrbd.ConfigurationError, match=r"all of \['wheel_radius', "
                                                       r"'half_length', 'half_width'\] \[m\] "
                                                       r"or none"):
        load_scenario_robot(path, geometry=False)
    from mmrbd.scenarios.files import base_model_from_spec

    with pytest.raises(mmrbd.ConfigurationError, match=r"no base URDF to recognise it from"):
        base_model_from_spec({"kind": "mecanum"})  # called without a URDF


def _axis(deg: float) -> str:
    """An <axis> in the base's xy plane, ``deg`` degrees off +y towards +x."""
    return f'<axis xyz="{math.sin(math.radians(deg))!r} {math.cos(math.radians(deg))!r} 0"/>'


@pytest.mark.parametrize("deg", [5.0, 0.2])
def test_an_axle_visibly_off_y_is_refused_naming_the_wheel_and_the_angle(deg):
    """An axle 5° off ±y was taken as ±y (0.99 on the cosine: up to 8°), and check_robot then
    failed the model at ~1e8 × its limit; now one 0.2° (3.5e-3 rad) off is refused by name."""
    xml = edit_joint("wheel_rear_left", '<axis xyz="0 1 0"/>', _axis(deg))
    match = (rf"wheel joint 'wheel_rear_left' has axle direction .* {math.radians(deg):.3g} rad "
             rf"\({deg:.3g}°\) off ±y; a mecanum wheel needs the axle along the base's y axis")
    with pytest.raises(mmrbd.ModelError, match=match):
        mmrbd.mecanum_from_urdf(xml)


def test_an_axle_within_the_tolerance_is_the_model_axle():
    """1e-11 rad off: taken as ±y silently, and check_robot's wheel check passes; 8e-4 rad off
    (π/2 written as 1.57) loads as ±y with a warning naming the wheel, and the same check,
    which measures ≈ the angle, then fails."""
    from mmrbd.compose import AXLE_TOLERANCE, axle_misalignment

    xml = edit_joint("wheel_rear_left", '<axis xyz="0 1 0"/>', _axis(math.degrees(1e-11)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = mmrbd.load_robot(base=xml, geometry=False)
    assert robot.base_model == _base()
    assert axle_misalignment(locked_axis(robot, "wheel_rear_left")) < AXLE_TOLERANCE
    (wheels,) = [c for c in mmrbd.check_robot(robot).checks if c.name.startswith("base model")]
    assert wheels.passed, wheels
    xml = edit_joint("wheel_rear_left", '<axis xyz="0 1 0"/>', _axis(math.degrees(8e-4)))
    with pytest.warns(UserWarning, match=r"'wheel_rear_left' .* 0.0008 rad .* modelled as "
                                         r"exactly along ±y"):
        robot = mmrbd.load_robot(base=xml, geometry=False)
    assert robot.base_model == _base()
    (wheels,) = [c for c in mmrbd.check_robot(robot).checks if c.name.startswith("base model")]
    assert not wheels.passed and wheels.value > 1e-5, wheels
    assert axle_misalignment([1.0, -1.0, 0.0]) == pytest.approx(math.pi / 4, rel=1e-15)
    assert axle_misalignment([0.0, -2.0, 0.0]) == 0.0
