"""Default gains from the robot's inertia, robust bounds in physical terms, build_controller
(issue 12, item 2): the rules against closed forms, the options' errors, short closed loops."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers import CirclePath, SinusoidJoints, UnicycleReference
from mmrbd.controllers.chained import ThetaChain
from mmrbd.controllers.dongxu import chained_dynamics
from mmrbd.controllers.gains import (
    build_controller,
    computed_torque_gains,
    controller_options,
    dongxu_gains,
    friction_bounds,
    link_parameters,
    osculating_centre,
    reference_heading_rate,
    rho_bodies,
    sampled_loop_number,
)
from mmrbd.regressor import inertial_bodies, link_bodies

MY_BASE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "my_base.urdf"

#: one revolute joint about the base's x axis, centre of mass on the axis, inertia diagonal:
#: its kinetic energy ½ Ixx q̇² does not couple with the base's (v, ω), so M2's arm entry is Ixx
IXX = 0.05
ONE_JOINT_ARM = f"""<?xml version="1.0"?>
<robot name="one_joint">
  <link name="root"/>
  <link name="rod">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/>
      <inertia ixx="{IXX}" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/></inertial>
  </link>
  <joint name="roll" type="revolute">
    <parent link="root"/><child link="rod"/><origin xyz="0 0 0.2"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
</robot>"""


def circle(n2: int, offset: float = 0.0) -> UnicycleReference:
    return UnicycleReference(CirclePath(radius=2.0, rate=0.15),
                             SinusoidJoints(np.full(n2, offset), np.full(n2, 0.3),
                                            np.full(n2, 2 * math.pi / 10)))


@pytest.fixture(scope="module")
def one_joint() -> mmrbd.Robot:
    return mmrbd.load_robot(base=MY_BASE, arm=ONE_JOINT_ARM, mount="arm_mount", geometry=False)


@pytest.fixture(scope="module")
def ur5(erd) -> mmrbd.Robot:
    return mmrbd.load_robot(base=MY_BASE, arm=erd / "ur_description/urdf/ur5_robot.urdf",
                            mount="arm_mount", geometry=False)


def test_my_base_is_a_differential_drive(ur5, erd):
    dd = ur5.base_model
    assert isinstance(dd, mmrbd.DifferentialDrive)
    assert (dd.wheel_radius, dd.half_track) == pytest.approx((0.1, 0.25))
    assert ur5.input_limits[:2] == pytest.approx([40.0, 40.0])
    # chassis 20 + wheels 2 × 1.5 + caster 0.3 + the UR5's links, read from its file
    root = ET.parse(erd / "ur_description/urdf/ur5_robot.urdf").getroot()
    ur5_mass = sum(float(m.attrib["value"]) for m in root.iter("mass"))
    assert sum(ur5.link_masses().values()) == pytest.approx(23.3 + ur5_mass, abs=1e-9)


# ------------------------------------------------------------------------------ rules
def test_sampled_loop_number_closed_form():
    T = 2e-3
    # decoupled: T max(k_i/m_i)/2
    assert sampled_loop_number(np.diag([3.0, 40.0]), np.diag([2.0, 0.5]), T) == pytest.approx(
        T * 80.0 / 2)
    # coupled: the larger root of det(K − λ M) = 0, a quadratic
    K, M = np.diag([5.0, 1.0]), np.array([[2.0, 0.9], [0.9, 0.5]])
    a = np.linalg.det(M)
    b = -(K[0, 0] * M[1, 1] + K[1, 1] * M[0, 0])
    c = K[0, 0] * K[1, 1]
    lam = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert sampled_loop_number(K, M, T) == pytest.approx(T * lam / 2, rel=1e-12)


def test_dongxu_kp_is_rate_times_inertia_on_a_decoupled_joint(one_joint):
    ref = circle(1)
    q0 = ref(0.0).q
    chain = ThetaChain(origin=osculating_centre(ref))
    T, r, w = 1e-3, 50.0, 7.0
    g = dongxu_gains(one_joint, chain, ref, q0, T, bandwidth=w, inner_rate=r,
                     base_bandwidth=0.8, heading_bandwidth=1.5, loop_budget=0.5)
    kp = np.asarray(g.Kp)
    assert kp[2] == pytest.approx(r * IXX, rel=1e-9)  # Kp = rate × M on the arm joint
    assert g.K_II == w
    # base block: Kp_i = r / (M2⁻¹)_ii of the 2×2 base block (the arm decouples)
    M2 = chained_dynamics(one_joint, chain, q0, np.zeros(3))[0]
    assert M2[2, :2] == pytest.approx([0.0, 0.0], abs=1e-12)
    Mb = M2[:2, :2]
    inv_diag = np.array([Mb[1, 1], Mb[0, 0]]) / np.linalg.det(Mb)
    np.testing.assert_allclose(kp[:2], r / inv_diag, rtol=1e-9)
    # the chain's loops: double roots at −ω_h and −ω_b (ω* = 0.15 rad/s on this circle)
    assert (g.mu1, g.mu2) == pytest.approx((1.5**2, 3.0))
    assert (g.mu3, g.k1) == pytest.approx((1.6, 0.8**2 / 0.15**2))
    assert reference_heading_rate(chain, ref) == pytest.approx(0.15)


def test_dongxu_kp_capped_by_the_sampled_loop(one_joint):
    ref = circle(1)
    q0 = ref(0.0).q
    chain = ThetaChain(origin=osculating_centre(ref))
    T, budget = 1e-2, 0.2
    g = dongxu_gains(one_joint, chain, ref, q0, T, inner_rate=500.0, loop_budget=budget)
    M2 = chained_dynamics(one_joint, chain, q0, np.zeros(3))[0]
    kp = np.asarray(g.Kp)
    assert sampled_loop_number(np.diag(kp), M2, T) == pytest.approx(budget, rel=1e-9)
    # scaled uniformly: the arm keeps its share r·Ixx, times the common factor
    free = dongxu_gains(one_joint, chain, ref, q0, T, inner_rate=500.0, loop_budget=1e9)
    np.testing.assert_allclose(kp / np.asarray(free.Kp), kp[2] / (500.0 * IXX), rtol=1e-9)
    assert kp[2] < 500.0 * IXX


def test_osculating_centre_of_a_circle():
    ref = UnicycleReference(CirclePath(radius=1.7, rate=-0.4, start=(0.5, -1.0)),
                            SinusoidJoints([0.0], [0.1], [1.0]))
    assert osculating_centre(ref, 0.0) == pytest.approx((0.5, -1.0 + 1.7))
    assert osculating_centre(ref, 3.0) == pytest.approx((0.5, -1.0 + 1.7))


def test_computed_torque_gains_closed_form(one_joint):
    q0 = circle(1)(0.0).q
    g = computed_torque_gains(one_joint, q0, 1e-3, bandwidth=12.0, base_bandwidth=1.5,
                              damping=0.8)
    np.testing.assert_allclose(g.kp, [1.5**2, 1.5**2, 144.0])
    np.testing.assert_allclose(g.kd, [2 * 0.8 * 1.5] * 2 + [2 * 0.8 * 12.0])
    assert g.lookahead == pytest.approx(0.25)  # the half track
    # sampled loop: σ(kd M̄, M̄) = T kd / 2 ≤ budget ⇒ ω ≤ budget / (ζ T)
    g = computed_torque_gains(one_joint, q0, 0.02, bandwidth=12.0, loop_budget=0.2)
    assert g.kp[2] == pytest.approx((0.2 / 0.02) ** 2)
    M = one_joint.reduced(q0, np.zeros(3)).M
    assert sampled_loop_number(np.diag(g.kd) @ M, M, 0.02) == pytest.approx(0.2, rel=1e-9)


def test_computed_torque_base_gain_capped_by_wheel_force(tmp_path):
    weak = tmp_path / "weak_base.urdf"
    weak.write_text(MY_BASE.read_text().replace('effort="40"', 'effort="1"'))
    robot = mmrbd.load_robot(base=weak, arm=ONE_JOINT_ARM, mount="arm_mount", geometry=False)
    q0 = circle(1)(0.0).q
    g = computed_torque_gains(robot, q0, 1e-3, base_bandwidth=10.0)
    # F_max = 2 τ_max / R = 20 N; m_a ω_b² · 0.1 m ≤ F_max / 2
    m = sum(robot.link_masses().values())
    assert g.kp[0] == pytest.approx(0.5 * 20.0 / (m * 0.1), rel=1e-9)


# ------------------------------------------------------------------------------ bounds
def test_link_parameters_add_up_to_each_body(ur5):
    a = link_parameters(ur5)
    carried = link_bodies(ur5)
    assert {"base_link", "caster_link", "wheel_left_link", "upper_arm_link"} <= set(a)
    for j in inertial_bodies(ur5):
        total = sum(v for n, v in a.items() if carried[n] == j)
        np.testing.assert_allclose(total, ur5.model.inertias[j].toDynamicParameters(),
                                   atol=1e-12)
    # the caster: 0.3 kg at (−0.2, 0, −0.05) in the base frame, I = 3e-4 about its centre
    c = np.array([-0.2, 0.0, -0.05])
    expect = np.r_[0.3, 0.3 * c, 3e-4 + 0.3 * (c[1] ** 2 + c[2] ** 2), -0.3 * c[0] * c[1],
                   3e-4 + 0.3 * (c[0] ** 2 + c[2] ** 2), -0.3 * c[0] * c[2], -0.3 * c[1] * c[2],
                   3e-4 + 0.3 * (c[0] ** 2 + c[1] ** 2)]
    np.testing.assert_allclose(a["caster_link"], expect, atol=1e-12)


def test_rho_bodies_and_friction_from_physical_terms(ur5):
    a = link_parameters(ur5)
    rb = rho_bodies(ur5, {"default": 0.1, "upper_arm_link": 0.3, "base_link": 0.0})
    assert rb["upper_arm_link"] == pytest.approx(0.3 * np.linalg.norm(a["upper_arm_link"]))
    assert rb["forearm_link"] == pytest.approx(0.1 * np.linalg.norm(a["forearm_link"]))
    assert "base_link" not in rb and rb["caster_link"] > 0
    assert rho_bodies(ur5, 0.2)["wrist_3_link"] == pytest.approx(
        0.2 * np.linalg.norm(a["wrist_3_link"]))
    with pytest.raises(mmrbd.UnknownNameError, match="upper_arm_link"):
        rho_bodies(ur5, {"upperarm": 0.1})
    with pytest.raises(mmrbd.ConfigurationError, match="≥ 0"):
        rho_bodies(ur5, -0.1)
    c = friction_bounds(ur5, {"default": 0.5, "elbow_joint": 2.0})
    assert c[ur5.velocity_names.index("elbow_joint")] == 2.0 and c[0] == 0.5
    with pytest.raises(mmrbd.UnknownNameError, match="shoulder_pan_joint"):
        friction_bounds(ur5, {"elbow": 1.0})


# ------------------------------------------------------------------------------ factory
def test_controller_options_and_errors(ur5):
    ref = circle(6)
    q0 = ref(0.0).q
    assert {"bandwidth", "kp_scale", "rho_fraction", "c1", "c2"} <= set(
        controller_options("dongxu"))
    assert "lookahead" in controller_options("computed-torque")
    with pytest.raises(mmrbd.UnknownNameError, match="computed-torque") as e:
        build_controller("pid", ur5, ref, control_period=1e-3, q0=q0)
    assert e.value.valid == ["computed-torque", "dongxu"]
    with pytest.raises(mmrbd.UnknownNameError, match="rho_fraction") as e:
        build_controller("dongxu", ur5, ref, control_period=1e-3, q0=q0,
                         options={"rho": 0.1})
    assert set(e.value.valid) == set(controller_options("dongxu"))
    with pytest.raises(mmrbd.ConfigurationError, match="'bandwidth' must be finite and > 0"):
        build_controller("computed-torque", ur5, ref, control_period=1e-3, q0=q0,
                         options={"bandwidth": -1})
    with pytest.raises(mmrbd.ConfigurationError, match="'kp' must be a number or 8"):
        build_controller("computed-torque", ur5, ref, control_period=1e-3, q0=q0,
                         options={"kp": [1.0, 2.0]})
    with pytest.raises(mmrbd.ConfigurationError, match="control_period"):
        build_controller("dongxu", ur5, ref, control_period=0.0, q0=q0)
    with pytest.raises(mmrbd.ShapeError):
        build_controller("dongxu", ur5, ref, control_period=1e-3, q0=q0[:4])
    holo = mmrbd.load_paper_robot("rigatos", geometry=False)
    with pytest.raises(mmrbd.ModelError, match="computed-torque"):
        build_controller("dongxu", holo, ref, control_period=1e-3, q0=holo.neutral())


def test_options_reach_the_controller(ur5):
    ref = circle(6)
    q0 = ref(0.0).q
    base = build_controller("dongxu", ur5, ref, control_period=1e-3, q0=q0)
    scaled = build_controller("dongxu", ur5, ref, control_period=1e-3, q0=q0,
                              options={"kp_scale": 0.5, "c1": {"x": 2.0}})
    np.testing.assert_allclose(scaled.Kp, 0.5 * base.Kp)
    assert scaled.c1[0] == 2.0 and scaled.c1[1:].max() == 0.0
    assert base.chain.origin == pytest.approx((0.0, 2.0))  # the circle's centre
    ct = build_controller("computed-torque", ur5, ref, control_period=1e-3, q0=q0,
                          options={"kp_scale": 4.0, "lookahead": 0.4})
    assert ct.kp[2] == pytest.approx(4 * 15.0**2) and ct.kd[2] == pytest.approx(2 * 30.0)
    assert ct.L == 0.4


# ------------------------------------------------------------------------------ closed loop
@pytest.mark.parametrize("kind", ["dongxu", "computed-torque"])
def test_ur5_on_my_base_tracks_with_default_gains(ur5, kind):
    """4 s of the README's case (plant arm masses +15 %, start off the reference): the error
    falls below half the start's within 3.5 s and still falls, and no input passes its effort
    limit (the 30 s targets: bench/track_your_arm.py)."""
    arm_links = [n for n, j in link_bodies(ur5).items() if j >= 4]
    plant = ur5.with_parameters(masses=dict.fromkeys(arm_links, 1.15))
    ref = circle(6)
    s0 = ref(0.0)
    q0 = s0.q + 0.05
    ctrl = build_controller(kind, ur5, ref, control_period=1e-3, q0=q0)
    res = mmrbd.simulate(plant, ctrl, q0, s0.nu, 4.0, 1e-3, control_period=1e-3,
                         outputs=lambda t, q, nu: (q, ref(t).q), progress=False)
    e = np.linalg.norm(res.y - res.y_ref, axis=1)
    assert e[-500:].max() < e[0] / 2
    assert e[-1] < e[-1000]
    assert res.meta["inputs_over_limit"] == []


@pytest.mark.parametrize("f, ratio", [(0.25, 0.8), (0.1, 2.0)])
def test_dongxu_scenario_with_a_priori_bounds(f, ratio):
    """ρ_l = f ‖a0_l‖ set without the plant: the plant's links are 15–20 % off (mass and inertia
    scaled together, so Δa = 0.2 a0 on link3, the worst body), so the true error lies inside the
    ball at f = 0.25 (ratio 0.2/0.25) and outside it at f = 0.1 (0.2/0.1)."""
    from mmrbd.regressor import parameter_vector
    from mmrbd.scenarios.registry import scenario

    setup = scenario("dongxu").build(duration=1.0, rho_fraction=f)
    nominal = setup.controller.model
    assert setup.controller.parameter_bound_ratio(
        parameter_vector(setup.plant, inertial_bodies(nominal))) == pytest.approx(ratio)
    assert setup.meta["parameter_bound_ratio"] == pytest.approx(ratio)
    a = link_parameters(nominal)
    assert setup.controller.rho == pytest.approx(sum(f * np.linalg.norm(v) for v in a.values()))


def test_computed_torque_on_a_holonomic_base(rigatos):
    """The same rule on a holonomic base: (x, y, θ) get ω_b, the arm ω; 3 s from an offset."""
    from mmrbd.controllers import RefSample

    amp, w = np.array([1.0, 0.5, 0.3, 0.4, 0.3]), np.array([0.3, 0.3, 0.2, 0.5, 0.7])

    def ref(t: float) -> RefSample:
        return RefSample(amp * np.sin(w * t), amp * w * np.cos(w * t),
                         -amp * w * w * np.sin(w * t))

    q0 = ref(0.0).q + 0.1
    ctrl = build_controller("computed-torque", rigatos, ref, control_period=1e-3, q0=q0)
    n_arm = len(rigatos.arm_joint_names)
    np.testing.assert_allclose(ctrl.kp, [4.0] * 3 + [225.0] * n_arm)
    res = mmrbd.simulate(rigatos, ctrl, q0, ref(0.0).nu, 3.0, 1e-3,
                         outputs=lambda t, q, nu: (q, ref(t).q), progress=False)
    e = np.linalg.norm(res.y - res.y_ref, axis=1)
    assert e[-1] < 0.1 * e[0]
