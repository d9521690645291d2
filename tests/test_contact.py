"""``load_robot(..., wheels="contact")``: slipping wheels with regularised Coulomb friction.

Independent oracles: the slip velocities against the velocity of each wheel's material point
at its contact point from Pinocchio's frame velocities; the rolling plant of
``wheels="coordinates"`` (the high-friction limit, on the same inputs); the energy balance
E(T) − E(0) = ∫ Σ F·s dt of an unforced sliding run; the slip integral against the wheel
centres' displacement from Pinocchio's forward kinematics on a low-μ turn; plain RK4 at a
step 40× smaller (the integrator); the static normal loads against the masses in the URDF.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.contact import (
    ContactDrive,
    ContactParameters,
    contact_base,
    contact_report,
    contact_state,
    rolling_state,
    with_friction,
)
from mmrbd.errors import ConfigurationError, ModelError, ShapeError
from mmrbd.paper_robots import urdf_path

BASE: dict[str, Any] = dict(base=urdf_path("dongxu_base.urdf"), geometry=False)
ARM: dict[str, Any] = dict(BASE, arm=urdf_path("dongxu_arm.urdf"), mount="arm_mount")
R, B_HALF = 0.1, 0.25  # the Dong–Xu base's wheel radius and half track [m] (its URDF)
_cache: dict[tuple[str, str], mmrbd.Robot] = {}


def _load(which: str, wheels: str) -> mmrbd.Robot:
    key = (which, wheels)
    if key not in _cache:
        _cache[key] = mmrbd.load_robot(**(ARM if which == "arm" else BASE), wheels=wheels)
    return _cache[key]


def test_normal_loads_are_the_weight_from_the_urdf() -> None:
    # 30 kg chassis + two 1 kg wheels (URDF), arm 2 + 2.5 + 1.5 kg; symmetric: equal halves
    g = 9.81
    assert contact_base(_load("base", "contact")).normal_loads == pytest.approx((16 * g, 16 * g))
    assert contact_base(_load("arm", "contact")).normal_loads == pytest.approx((19 * g, 19 * g))
    half = mmrbd.load_robot(**BASE, wheels="contact", contact={"drive_load": 0.5})
    assert sum(contact_base(half).normal_loads) == pytest.approx(16 * g)
    # the 6 kg arm mounted 0.1 m to the left (its links' centres of mass in the mount's x-z
    # plane at q = 0): y_G = 6 · 0.1 / 38 m; lever rule N_l − N_r = W y_G / b
    side = mmrbd.load_robot(**ARM, wheels="contact", mount_pose=pin.SE3(
        np.eye(3), np.array([0.0, 0.1, 0.0])).homogeneous)
    n_r, n_l = contact_base(side).normal_loads
    assert n_r + n_l == pytest.approx(38 * g)
    assert n_l - n_r == pytest.approx(38 * g * (6 * 0.1 / 38) / B_HALF)


def test_rolling_state_is_the_ideal_models_state() -> None:
    rolling, robot = _load("arm", "coordinates"), _load("arm", "contact")
    rng = np.random.default_rng(2)
    q, nu = rng.normal(size=rolling.nq), rng.normal(size=rolling.n_reduced)
    q_i, nu_i = rolling_state(robot, q, rolling.velocity(q, nu))  # a rolling motion
    np.testing.assert_allclose(q_i, np.r_[q[:3], q[5:]])
    np.testing.assert_allclose(nu_i, nu, rtol=0, atol=1e-12)


def test_layout_is_free_base_plus_wheel_coordinates() -> None:
    robot, rolling = _load("arm", "contact"), _load("arm", "coordinates")
    assert robot.velocity_names == rolling.velocity_names
    assert robot.input_names == rolling.input_names
    assert robot.n_reduced == robot.nv and robot.constraint_jacobian(robot.neutral()).shape[0] == 0
    np.testing.assert_array_equal(robot.null_space(robot.neutral()), np.eye(robot.nv))
    # the same bodies: M is the rolling plant's unconstrained M
    q = np.random.default_rng(0).normal(size=robot.nq)
    np.testing.assert_allclose(robot.mass_matrix(q), rolling.mass_matrix(q), rtol=0, atol=1e-12)


def test_slip_is_the_contact_point_velocity_from_pinocchio() -> None:
    robot = _load("arm", "contact")
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, v = rng.normal(size=robot.nq), rng.normal(size=robot.nv)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        th = q[2]
        t, n = np.array([math.cos(th), math.sin(th), 0]), np.array([-math.sin(th), math.cos(th), 0])
        state = contact_state(robot, q, v)
        for i, link in enumerate(("wheel_right_link", "wheel_left_link")):
            vel = pin.getFrameVelocity(model, data, model.getFrameId(link),
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            contact = vel.linear + np.cross(vel.angular, [0.0, 0.0, -R])
            assert state["slip_longitudinal"][i] == pytest.approx(contact @ t, abs=1e-12)
            assert state["slip_lateral"][i] == pytest.approx(contact @ n, abs=1e-12)


def test_simulator_hook_is_the_friction_law_and_its_finite_difference_jacobian() -> None:
    robot = _load("base", "contact")
    drive = contact_base(robot)
    h = drive.params.implicit_horizon
    rng = np.random.default_rng(3)
    for scale in (0.003, 1.0):  # near rolling (stiff) and sliding
        q, v = rng.normal(size=5), scale * rng.normal(size=5)
        J, slip, force = drive.contact(q, v)
        gen = np.zeros(5)
        H = drive.ground_forces(q, v, gen)

        def f_of(s_vec: np.ndarray, i: int) -> np.ndarray:
            a = drive.params.mu * drive.normal_loads[i] / math.sqrt(
                s_vec @ s_vec + drive.params.epsilon ** 2)
            return -a * s_vec

        # K_i = −∂F_i/∂s_i by central differences of the friction law
        K = np.zeros((4, 4))
        for i in range(2):
            for k in range(2):
                d = np.zeros(2)
                d[k] = 1e-7
                K[2 * i:2 * i + 2, 2 * i + k] = -(f_of(slip[i] + d, i)
                                                  - f_of(slip[i] - d, i)) / 2e-7
        np.testing.assert_allclose(force[0], f_of(slip[0], 0))
        np.testing.assert_allclose(H, h * J.T @ K @ J, rtol=1e-5, atol=1e-6)
        # J̇ q̇ by central differences of J along θ̇
        dJ = (drive.slip_jacobians(q + 1e-7 * v) - drive.slip_jacobians(q - 1e-7 * v)) / 2e-7
        expected = J.T @ (force.ravel() - h * K @ (dJ @ v))
        np.testing.assert_allclose(gen, expected, rtol=1e-5, atol=1e-6)


def _drive_and_hold_arm(t: float, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Wheel torques open loop (a turning, accelerating run), the arm on a PD about a pose
    (the same law on both plants; PD on the arm keeps its motion non-chaotic)."""
    ref = np.array([0.5 * math.sin(t), -0.5, 0.8])
    arm = 100.0 * (ref - q[-3:]) - 20.0 * nu[-3:]
    return np.concatenate(([2.0 + math.sin(t), 1.0 - 0.5 * math.cos(2 * t)], arm))


def test_high_friction_converges_to_the_rolling_plant() -> None:
    rolling, robot = _load("arm", "coordinates"), _load("arm", "contact")
    q0 = rolling.neutral()
    q0[-3:] = [0.0, -0.5, 0.8]
    ref = mmrbd.simulate(rolling, _drive_and_hold_arm, q0, np.zeros(rolling.n_reduced), 2.0)
    errs = []
    for mu in (1.0, 10.0, 100.0):
        res = mmrbd.simulate(with_friction(robot, mu=mu), _drive_and_hold_arm, q0,
                             np.zeros(robot.n_reduced), 2.0)
        errs.append(float(np.max(np.abs(res.q[:, :3] - ref.q[:, :3]))))
    # slip ≈ ε F/(μ N): the pose error falls ∝ 1/μ
    assert errs[0] > 8 * errs[1] > 64 * errs[2]
    assert errs[2] < 5e-5 and errs[0] > 1e-4


def test_unforced_sliding_dissipates_exactly_the_friction_work() -> None:
    robot = with_friction(_load("base", "contact"), mu=0.3)
    nu0 = np.array([0.5, 1.0, 1.5, 20.0, -10.0])  # sliding sideways, wheels spinning
    res = mmrbd.simulate(robot, lambda t, q, nu: np.zeros(2), robot.neutral(), nu0, 1.0)
    energy = np.array([robot.energy(q, nu) for q, nu in zip(res.q, res.nu)])
    assert np.all(np.diff(energy) <= 1e-5)  # non-increasing, to the integration error
    rep = contact_report(robot, res)
    power = (rep["force_longitudinal"] * rep["slip_longitudinal"]
             + rep["force_lateral"] * rep["slip_lateral"]).sum(axis=1)
    work = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t)))
    assert energy[0] - energy[-1] > 5.0  # until the wheels roll (then E stays)
    assert energy[-1] - energy[0] == pytest.approx(work, rel=2e-3)


def test_low_friction_turn_slips_and_the_slip_matches_the_trajectory() -> None:
    from mmrbd.scenarios import run_scenario

    res = run_scenario("slip-turn", mu=0.1)
    check = res.meta["slip_check"]
    for i in range(2):
        # the slip integrals (trapezoid) against the wheel centres' displacement from FK
        assert abs(check["lateral_displacement"][i]) > 0.5  # visible: half a metre sideways
        assert check["lateral_slip_integral"][i] == pytest.approx(
            check["lateral_displacement"][i], rel=1e-3)
        assert abs(check["longitudinal_displacement"][i]) > 0.1
        assert check["longitudinal_slip_integral"][i] == pytest.approx(
            check["longitudinal_displacement"][i], rel=1e-3)
    assert np.hypot(*(np.array(res.meta["pose"][:2]) - res.meta["rolling_pose"][:2])) > 0.5
    f = np.hypot(res.logs["force_longitudinal"], res.logs["force_lateral"])
    assert f.max() > 0.95 * 0.1 * 8 * 9.81  # friction saturated: |F| reaches ≈ μ N
    # at μ = 1 the same torques roll: pose within 5 mm of the rolling plant
    grip = run_scenario("slip-turn", mu=1.0)
    assert np.hypot(*(np.array(grip.meta["pose"][:2]) - grip.meta["rolling_pose"][:2])) < 5e-3


def _tight_turn(t: float, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Torques beyond the grip at low μ (6 N m > μ N R) on the right wheel."""
    return np.array([6.0, -4.0]) if t < 1.5 else np.array([6.0, 6.0])


def _run(robot: mmrbd.Robot, h_c: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Pose (x, y, θ) and longitudinal slips at every 1 ms of a 0.5 s tight turn."""
    every = round(1e-3 / dt)
    res = mmrbd.simulate(with_friction(robot, implicit_horizon=h_c), _tight_turn,
                         robot.neutral(), np.zeros(5), 0.5, dt=dt, control_period=1e-3,
                         record_every=every)
    return res.q[:, :3], contact_report(robot, res)["slip_longitudinal"]


def test_implicit_1khz_matches_fine_plain_rk4_when_rolling() -> None:
    # μ = 1: the wheels grip (slip ≈ 7 mm/s), the slip mode is stiff (≈ 4·10⁴ s⁻¹)
    robot = with_friction(_load("base", "contact"), mu=1.0)
    q_ref, s_ref = _run(robot, 0.0, 5e-5)  # plain RK4, 20 steps per ms: stable and exact
    q_imp, s_imp = _run(robot, 1e-3, 1e-3)
    _, s_plain = _run(robot, 0.0, 1e-3)
    err_imp = np.max(np.abs(s_imp[100:] - s_ref[100:]))
    assert np.max(np.abs(q_imp - q_ref)) < 1e-4
    assert err_imp < 0.02 * np.max(np.abs(s_ref[100:]))
    assert np.max(np.abs(s_plain[100:] - s_ref[100:])) > 100 * err_imp  # plain 1 ms chatters


@pytest.mark.slow
def test_implicit_is_first_order_in_h_c_when_sliding() -> None:
    # μ = 0.2: 6 N m exceeds the grip μ N R ≈ 3.1 N m, the right wheel spins up
    robot = with_friction(_load("base", "contact"), mu=0.2)
    q_ref, _ = _run(robot, 0.0, 5e-5)
    e1 = np.max(np.abs(_run(robot, 1e-3, 1e-3)[0] - q_ref))
    e2 = np.max(np.abs(_run(robot, 5e-4, 5e-4)[0] - q_ref))
    assert e1 < 5e-3 and 1.6 < e1 / e2 < 2.4


def test_bad_input() -> None:
    with pytest.raises(mmrbd.UnknownNameError, match="'slippy'; valid wheels modes are: "
                                                     "contact, coordinates, locked"):
        mmrbd.load_robot(**BASE, wheels="slippy")
    with pytest.raises(ModelError, match="'locked', 'coordinates', 'contact'"):
        mmrbd.load_robot(**BASE, wheels=1)
    with pytest.raises(ConfigurationError, match="mu must be finite and > 0"):
        mmrbd.load_robot(**BASE, wheels="contact", contact={"mu": 0.0})
    with pytest.raises(ConfigurationError, match="epsilon must be finite and > 0"):
        ContactParameters(epsilon=-1e-3)
    with pytest.raises(ConfigurationError, match="drive_load"):
        ContactParameters(drive_load=1.5)
    with pytest.raises(ModelError, match="keys"):
        mmrbd.load_robot(**BASE, wheels="contact", contact={"friction": 1.0})
    with pytest.raises(ModelError, match="goes with wheels='contact'"):
        mmrbd.load_robot(**BASE, contact={"mu": 0.5})
    with pytest.raises(ModelError, match="differential drive"):
        mmrbd.load_robot(base=urdf_path("rigatos_base.urdf"), base_model=mmrbd.Holonomic(),
                         geometry=False, wheels="contact")
    with pytest.raises(ModelError, match="wheels='contact'"):
        contact_state(_load("base", "coordinates"), np.zeros(5), np.zeros(2))
    with pytest.raises(ConfigurationError, match="valid"):
        with_friction(_load("base", "contact"), friction=0.5)


def test_paper_scenarios_run_on_slipping_wheels() -> None:
    from mmrbd.scenarios import run_scenario

    for name, n_y in (("dongxu-slip", 6), ("gpi-slip", 3)):
        res = run_scenario(name, mu=0.5, duration=0.3)
        assert res.y.shape == (len(res.t), n_y)  # the ideal scenario's outputs
        assert res.logs["slip_lateral"].shape == (len(res.t), 2)
        assert np.all(np.isfinite(res.y)) and res.meta["mu"] == 0.5


@pytest.mark.parametrize("mode", ["contact", "coordinates"])
def test_a_recognised_non_differential_base_names_the_wheels_mode_asked_for(mode: str) -> None:
    """The mecanum URDF is recognised as a Mecanum base (no base_model=): the refusal names the
    mode the user gave (contact composes as coordinates, but the user did not ask for that)."""
    from mmrbd.scenarios.mecanum import MECANUM_URDF

    with pytest.raises(ModelError, match=rf"wheels='{mode}' needs a differential drive base, "
                                         r"got Mecanum; use wheels='locked'"):
        mmrbd.load_robot(base=MECANUM_URDF, geometry=False, wheels=mode)


@pytest.mark.parametrize("kwargs, error, words", [
    ({"normal_loads": 5.0}, ShapeError, "normal_loads"),
    ({"normal_loads": (5.0, -1.0)}, ModelError, "normal loads > 0"),
    ({"wheel_signs": ("a", "b")}, ConfigurationError, "wheel_signs"),
    ({"wheel_signs": (1.0, 0.5)}, ModelError, "wheel signs ±1"),
    ({"wheel_names": ("r", "l", "c")}, ModelError, "two wheel_names"),
    ({"wheel_names": "rl"}, ModelError, "two wheel_names"),
])
def test_contact_drive_bad_input_names_the_argument(kwargs, error, words):
    args = {"wheel_radius": 0.1, "half_track": 0.2, "normal_loads": (50.0, 50.0), **kwargs}
    with pytest.raises(error, match=re.escape(words)):
        ContactDrive(**args)


def test_implicit_horizon_takes_any_real_number_type():
    assert ContactParameters(implicit_horizon=np.float32(1e-3)).implicit_horizon == \
        pytest.approx(1e-3, rel=1e-7)
    for bad in (-1e-3, math.nan, True, "1e-3"):
        with pytest.raises(ConfigurationError, match="implicit_horizon"):
            ContactParameters(implicit_horizon=bad)


def test_check_robot_says_the_ground_friction_is_left_out() -> None:
    """check_robot's model checks see a frictionless base (only simulate applies the friction):
    the KKT check says so, the energy check (friction dissipates by design) is skipped with a
    note instead of failing."""
    report = mmrbd.check_robot(_load("dongxu", "contact"), samples=2)
    assert report.ok, report.format()
    checks = {c.name: c for c in report.checks}
    assert "without the ground friction" in checks["reduced ν̇ = KKT solution"].detail
    assert checks["energy conserved, unforced"].detail.startswith("not checked: wheels=")
