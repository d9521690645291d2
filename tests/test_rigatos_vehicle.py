"""Rigatos' mobile manipulator on a four-wheel steered vehicle (mmrbd.vehicle): the wheel map, the
wheel-level QP allocation under friction-circle polygons, and the rigatos-N-vehicle scenarios."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.optimize import minimize, nnls

from mmrbd.allocation import allocate
from mmrbd.controllers.rigatos import FlatSample, RigatosFlatController
from mmrbd.errors import ConfigurationError, ShapeError
from mmrbd.scenarios.rigatos import load_vehicle_plant, vehicle_config
from mmrbd.scenarios.runner import run_scenario
from mmrbd.vehicle import (
    FourWheelSteered,
    VehicleConfig,
    WheelAllocation,
    friction_polygon,
    wheel_commands,
)

RNG_POSITIONS = ((0.42, 0.25), (0.35, -0.31), (-0.28, -0.22), (-0.4, 0.3))


def _wrench_by_cross_products(positions, w):
    """Σ f_i and Σ r_i × f_i with 3-D numpy cross products (z of the torque)."""
    f = np.asarray(w).reshape(-1, 2)
    F = f.sum(axis=0)
    T = sum(np.cross(np.r_[r, 0.0], np.r_[fi, 0.0])[2] for r, fi in zip(positions, f))
    return np.r_[F, T]


def test_body_wrench_matrix_against_cross_products():
    base = FourWheelSteered(positions=RNG_POSITIONS)
    rng = np.random.default_rng(0)
    for _ in range(20):
        w = rng.normal(0, 50, 8)
        np.testing.assert_allclose(base.body_wrench_matrix() @ w,
                                   _wrench_by_cross_products(RNG_POSITIONS, w), rtol=0, atol=1e-12)


def test_world_input_matrix_by_virtual_work_of_the_contact_points():
    """(B_b(q) w) · q̇ = Σ F_i,world · ṗ_i, p_i(q) = (X, Y) + R(ψ) r_i (central differences)."""
    base = FourWheelSteered(positions=RNG_POSITIONS)
    rng = np.random.default_rng(1)

    def points(q):
        c, s = math.cos(q[2]), math.sin(q[2])
        R = np.array([[c, -s], [s, c]])
        return np.array([q[:2] + R @ np.asarray(r) for r in RNG_POSITIONS])

    for _ in range(10):
        q, qd, w = rng.normal(0, 2, 3), rng.normal(0, 1, 3), rng.normal(0, 40, 8)
        h = 1e-6
        pd = (points(q + h * qd) - points(q - h * qd)) / (2 * h)
        c, s = math.cos(q[2]), math.sin(q[2])
        f_world = (np.array([[c, -s], [s, c]]) @ w.reshape(-1, 2).T).T
        power = float(np.sum(f_world * pd))
        assert base.input_matrix(q) @ w @ qd == pytest.approx(power, rel=1e-8, abs=1e-8)


def test_plant_input_matrix_is_the_wheel_map_and_the_arm_torques():
    plant = load_vehicle_plant()
    q = np.array([0.3, -0.2, 0.7, 0.4, -0.3])
    B = plant.input_matrix(q)
    expect = np.zeros((5, 10))
    expect[:3, :8] = FourWheelSteered().input_matrix(q[:3])
    expect[3, 8] = expect[4, 9] = 1.0
    np.testing.assert_allclose(B, expect, atol=1e-15)


def test_polygon_lies_inside_the_friction_circle_and_touches_it_at_its_vertices():
    fm, K = np.array([50.0, 80.0]), 16
    G, h = friction_polygon(fm, K)
    for i in range(2):
        for k in range(K):  # vertices on the circle: feasible, two facets active
            a = 2 * math.pi * k / K
            x = np.zeros(4)
            x[2 * i:2 * i + 2] = fm[i] * np.array([math.cos(a), math.sin(a)])
            slack = h - G @ x
            assert np.all(slack >= -1e-9) and np.sum(np.abs(slack) < 1e-9) == 2
            # facet midpoints pushed onto the circle lie outside the polygon
            b = a + math.pi / K
            x[2 * i:2 * i + 2] = fm[i] * np.array([math.cos(b), math.sin(b)])
            assert np.any(G @ x > h + 1e-6)
    rng = np.random.default_rng(2)
    x = rng.uniform(-100, 100, (5000, 4))
    inside = np.all(x @ G.T <= h, axis=1)
    assert inside.sum() > 300
    assert np.all(np.hypot(x[inside, 0], x[inside, 1]) <= fm[0] + 1e-9)
    assert np.all(np.hypot(x[inside, 2], x[inside, 3]) <= fm[1] + 1e-9)


def test_wheel_commands_recover_drive_force_and_steering():
    rng = np.random.default_rng(3)
    w = rng.normal(0, 30, 8)
    w[6:] = [-20.0, 0.0]  # pure braking: F < 0, δ = 0
    F, d = wheel_commands(w)
    np.testing.assert_allclose(np.column_stack([F * np.cos(d), F * np.sin(d)]).ravel(), w,
                               rtol=0, atol=1e-12)
    assert np.all((d > -math.pi / 2) & (d <= math.pi / 2))
    assert F[3] == pytest.approx(-20.0) and d[3] == 0.0
    # next to δ = −π/2 (within 1.6e-5 rad, where np.isclose used to snap δ to +π/2 without
    # negating F), straight down, and straight up: the rebuilt force is the input's
    w = np.array([1e-6, -1.0, -1e-6, -1.0, 0.0, -1.0, 0.0, 2.0])
    F, d = wheel_commands(w)
    np.testing.assert_allclose(np.column_stack([F * np.cos(d), F * np.sin(d)]).ravel(), w,
                               rtol=0, atol=1e-15)
    assert np.all((d > -math.pi / 2) & (d <= math.pi / 2))


def _allocator(steer_rate=math.inf):
    return WheelAllocation(lambda t, q, nu: np.zeros(5),
                           VehicleConfig(mass=46.5, steer_rate=steer_rate), 1e-3)


def test_allocation_without_active_limit_reproduces_the_demand():
    al = _allocator()
    # the torque residual is weighed as a force at the wheels' radius of gyration 0.3 √2 m
    assert al.Lam[2, 2] == pytest.approx(1.0 / (0.3 * math.sqrt(2.0)))
    rng = np.random.default_rng(4)
    for _ in range(20):
        psi, demand = rng.uniform(-3, 3), rng.normal(0, [40, 40, 10])
        st = al.step(psi, demand)
        np.testing.assert_allclose(st.realised, demand, rtol=1e-5, atol=1e-6)
        assert not st.saturated.any()
        # the closed-form regularised minimum-norm solution in the body frame
        c, s = math.cos(psi), math.sin(psi)
        tb = np.r_[c * demand[0] + s * demand[1], -s * demand[0] + c * demand[1], demand[2]]
        A, b = al.Lam @ al.Bw, al.Lam @ tb
        # (default rtol 1e-7 kept on purpose: the QP solver's tolerance)
        np.testing.assert_allclose(st.w, np.linalg.solve(A.T @ A + al.eps * np.eye(8),
                                                         A.T @ b), atol=1e-9)


def test_allocation_of_a_pure_push_beyond_the_limits_puts_every_wheel_at_its_vertex():
    """F_X = 1000 N > 4 f_max: each wheel pushes f_max straight ahead (a vertex of its K-gon,
    on the friction circle); the residual is 4 f_max − 1000 N."""
    fmax = VehicleConfig(mass=46.5).force_limits()[0]
    assert fmax == pytest.approx(10.0 / 0.12)  # the motor limit binds: μ m g / 4 = 91 N
    for rate in (math.inf, 5.0):  # straight wheels: the steering limit does not bind
        st = _allocator(rate).step(0.0, np.array([1000.0, 0.0, 0.0]))
        np.testing.assert_allclose(st.w, np.tile([fmax, 0.0], 4), atol=1e-5)
        np.testing.assert_allclose(st.realised, [4 * fmax, 0, 0], atol=1e-4)
        np.testing.assert_allclose(st.force, fmax, rtol=1e-7)
        assert st.saturated.all() and np.all(np.abs(st.steer) < 1e-9)


def test_limited_allocation_satisfies_kkt_and_matches_scipy():
    rng = np.random.default_rng(5)
    for trial in range(16):
        al = _allocator(math.inf if trial % 2 else 5.0)
        al.steer = rng.uniform(-3, 3, 4)  # any current wheel lines
        demand = rng.normal(0, [300, 300, 120])
        A, b = al.Lam @ al.Bw, al.Lam @ demand
        G, h = al.constraints(demand)
        assert len(h) == 64 + (8 if trial % 2 == 0 else 0)
        w = al.step(0.0, demand).w

        def cost(x, A=A, b=b, eps=al.eps):
            return float(np.sum((A @ x - b) ** 2) + eps * x @ x)

        assert np.all(G @ w <= h + 1e-7)
        grad = 2 * (A.T @ (A @ w - b) + al.eps * w)
        act = G @ w >= h - 1e-6 * (np.abs(h) + np.linalg.norm(w))
        # KKT: −∇f = G_aᵀ λ with λ ≥ 0 on the active rows (nnls: λ ≥ 0 by construction)
        _, res = nnls(G[act].T, -grad) if act.any() else (None, np.linalg.norm(grad))
        assert res <= 1e-5 * max(1.0, np.linalg.norm(grad))
        cons = [{"type": "ineq", "fun": lambda x, G=G, h=h: h - G @ x, "jac": lambda x, G=G: -G}]
        ref = minimize(cost, np.zeros(8), method="SLSQP", constraints=cons,
                       jac=lambda x, A=A, b=b, e=al.eps: 2 * (A.T @ (A @ x - b) + e * x),
                       options={"ftol": 1e-12, "maxiter": 500})
        assert cost(w) <= cost(ref.x) * (1 + 1e-7) + 1e-7


def test_steering_turns_at_most_its_rate_and_each_force_lies_along_its_wheel():
    al = _allocator(5.0)
    rng = np.random.default_rng(6)
    prev = al.steer.copy()
    for k in range(300):
        demand = np.array([80 * math.cos(0.02 * k), 80 * math.sin(0.03 * k), 20.0])
        st = al.step(0.1 * k, demand + rng.normal(0, 5, 3))
        assert np.all(np.abs(st.steer - prev) <= 5.0e-3 + 1e-9)
        u = np.column_stack([np.cos(st.steer), np.sin(st.steer)])
        f = st.w.reshape(4, 2)
        np.testing.assert_allclose(f[:, 0] * u[:, 1] - f[:, 1] * u[:, 0], 0.0, atol=1e-7)
        np.testing.assert_allclose(np.sum(f * u, axis=1), st.force, rtol=0, atol=1e-9)
        prev = st.steer


def test_a_sideways_push_waits_for_the_wheels_to_turn():
    """From straight wheels, F_Y = 100 N: at first only ≈ tan(Δ) of the wheel forces is lateral
    (Δ = 5 mrad per step); once the wheels have turned a quarter turn (≥ π/2 / Δ = 315 steps)
    the push is realised exactly."""
    al = _allocator(5.0)
    first = al.step(0.0, np.array([0.0, 100.0, 0.0]))
    assert abs(first.realised[1]) < 4 * math.tan(5e-3) * 83.4 + 1e-9
    assert first.steer_limited.any()
    for _ in range(330):
        st = al.step(0.0, np.array([0.0, 100.0, 0.0]))
    np.testing.assert_allclose(st.realised, [0.0, 100.0, 0.0], atol=1e-4)


def test_turn_weight_keeps_the_wheel_lines_when_the_drive_forces_suffice():
    """Four wheel lines not all parallel: the wrenches of unit drive forces along them, L (3, 4),
    have rank 3, so any (small) demand is met by drive forces alone, F = L⁺ τ_b + null-space; with
    ζ > 0 the QP gives no force across the lines and the wheels do not turn."""
    al = WheelAllocation(lambda t, q, nu: np.zeros(5), VehicleConfig(mass=46.5), 1e-3,
                         turn_weight=0.1)
    lines = np.array([0.3, -0.5, 1.0, 0.2])
    pos = np.array(FourWheelSteered().positions)
    L = np.array([[math.cos(d), math.sin(d), x * math.sin(d) - y * math.cos(d)]
                  for d, (x, y) in zip(lines, pos)]).T
    assert np.linalg.matrix_rank(L) == 3
    rng = np.random.default_rng(7)
    for _ in range(10):
        al.steer = lines.copy()
        demand = rng.normal(0, [30, 30, 8])
        st = al.step(0.0, demand)
        np.testing.assert_allclose(st.realised, demand, rtol=1e-5, atol=1e-5)
        f = st.w.reshape(4, 2)
        across = -np.sin(lines) * f[:, 0] + np.cos(lines) * f[:, 1]
        np.testing.assert_allclose(across, 0.0, atol=0.02)  # ε's trade-off: ≈ 1e-3 of ‖f_i‖
        np.testing.assert_allclose(st.steer, lines, atol=1e-3)  # Δ = 5e-3 per step


def test_allocate_polytope_errors():
    B, w = np.eye(2), np.ones(2)
    with pytest.raises(ConfigurationError, match="G and h"):
        allocate(B, w, np.full(2, np.inf), G=np.eye(2))
    with pytest.raises(ConfigurationError, match="h must be ≥ 0"):
        allocate(B, w, np.full(2, np.inf), G=np.eye(2), h=[-1.0, 1.0])
    with pytest.raises(ShapeError):
        allocate(B, w, np.full(2, np.inf), G=np.eye(3), h=np.ones(3))
    with pytest.raises(ConfigurationError, match="rank"):
        FourWheelSteered(positions=((0.0, 0.0), (0.0, 0.0)), wheel_names=("a", "b"))
    with pytest.raises(ConfigurationError, match="mu"):
        VehicleConfig(mass=40.0, mu=-0.1)
    with pytest.raises(ConfigurationError, match="sides"):
        VehicleConfig(mass=40.0, sides=3)
    with pytest.raises(ConfigurationError, match="steer_rate"):
        VehicleConfig(mass=40.0, steer_rate=0.0)
    with pytest.raises(ConfigurationError, match="period"):
        WheelAllocation(lambda t, q, nu: np.zeros(5), VehicleConfig(mass=40.0), 0.0)


def test_vehicle_limits_come_from_the_plant():
    plant = load_vehicle_plant()
    v = vehicle_config(plant)
    assert v.mass == pytest.approx(40.0 + 4.0 + 2.5)
    np.testing.assert_allclose(v.normal_loads(), 46.5 * 9.81 / 4)


def test_rigatos_1_vehicle_tracks_and_the_plant_gets_only_realisable_forces():
    res = run_scenario("rigatos-1-vehicle", progress=False, duration=7.0)
    rms = res.meta["rms_after_5s"]
    assert max(rms["X"], rms["Y"]) <= 10e-3 and max(rms["psi"], rms["theta1"],
                                                    rms["theta2"]) <= 10e-3
    # the set-point step saturates the wheels at first (so the limits are exercised) …
    assert res.meta["alloc_saturated_fraction"] > 0.005
    assert res.meta["alloc_residual_max_after_5s"] < 1e-3
    # … and every tyre force the plant received lies inside its friction circle
    fmax = vehicle_config(load_vehicle_plant()).force_limits()[0]
    f = res.tau[:, :8].reshape(len(res.t), 4, 2)
    assert np.max(np.linalg.norm(f, axis=2)) <= fmax * (1 + 1e-9)
    assert np.max(np.linalg.norm(f, axis=2)) >= 0.9 * fmax
    # … each along its wheel's line, whose steering turned at most δ̇_max T = 5 mrad per step
    d = res.logs["wheel_steer"]
    assert np.max(np.abs(np.diff(d, axis=0))) <= 5e-3 + 1e-9
    np.testing.assert_allclose(f[:, :, 0] * np.sin(d) - f[:, :, 1] * np.cos(d), 0.0, atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name", [f"rigatos-{n}-vehicle{s}" for n in (1, 2, 3, 4)
                                  for s in ("", "-uncertain")])
def test_rigatos_vehicle_scenarios_meet_the_target(name):
    res = run_scenario(name, progress=False, duration=15.0)
    rms = res.meta["rms_after_5s"]
    assert max(rms["X"], rms["Y"]) <= 10e-3, rms
    assert max(rms["psi"], rms["theta1"], rms["theta2"]) <= 10e-3, rms


def test_input_applied_feeds_the_filter_the_realised_virtual_input(rigatos):
    """After a call with command u, input_applied(u_a) leaves the filter where a filter fed
    v_a = v + G (u_a − u) would be: G's base block diag(1/(M + m1 + m2), 1/(M + m1 + m2), 1/J)
    written out here, the arm torques unchanged."""
    p = rigatos.params

    def ref(t):
        return FlatSample(np.array([1.0, 0.5, 0.3, 0.2, -0.1]), np.zeros(5), np.zeros(5))

    ctrl = RigatosFlatController(p, ref, 1e-3)
    twin = RigatosFlatController(p, ref, 1e-3)
    q = np.array([0.1, -0.2, 0.05, 0.3, 0.2])
    u = ctrl(0.0, q, np.zeros(5))
    v = ctrl.log()["v"]
    ua = u.copy()
    ua[:3] = [10.0, -20.0, 3.0]
    ctrl.input_applied(ua)
    mt = p["M"] + p["m1"] + p["m2"]
    y_hat = ctrl.log()["y_hat"]
    J = (p["Iz"] + p["I1"] + p["I2"] + p["m1"] * p["lc1"] ** 2
         + p["m2"] * (p["l1"] + p["lc2"] * math.cos(y_hat[4])) ** 2)
    va = v + np.r_[(ua[:3] - u[:3]) / np.array([mt, mt, J]), 0.0, 0.0]
    np.testing.assert_allclose(ctrl.log()["v_applied"], va, rtol=1e-12, atol=1e-12)
    twin(0.0, q, np.zeros(5))  # the same correction and prediction with v …
    kf = twin.kf
    x_corr = np.linalg.solve(kf.A, kf.x - kf.B @ v)  # … undone, then predicted with v_a
    np.testing.assert_allclose(ctrl.kf.x, kf.A @ x_corr + kf.B @ va, rtol=0, atol=1e-10)
    same = RigatosFlatController(p, ref, 1e-3)
    u2 = same(0.0, q, np.zeros(5))
    same.input_applied(u2)  # the command itself was applied: nothing changes
    np.testing.assert_allclose(same.kf.x, kf.x, rtol=0, atol=1e-12)


def test_input_applied_before_a_call_is_an_error(rigatos):
    def ref(t):
        return FlatSample(np.zeros(5), np.zeros(5), np.zeros(5))

    with pytest.raises(ConfigurationError, match="follows a call"):
        RigatosFlatController(rigatos.params, ref, 1e-3).input_applied(np.zeros(5))


class _Recorder:
    """A generalised-force controller that records what it is told was applied."""

    def __init__(self, u):
        self.u, self.told = np.asarray(u, float), []

    def __call__(self, t, q, nu):
        return self.u

    def input_applied(self, ua):
        self.told.append(np.array(ua))


def test_wheel_allocation_tells_the_controller_the_realised_inputs():
    rec = _Recorder([1000.0, 0.0, 0.0, 1.5, -0.5])  # beyond the wheels: 4 f_max = 333 N
    al = WheelAllocation(rec, VehicleConfig(mass=46.5), 1e-3)
    out = al(0.0, np.array([0.0, 0.0, 0.4, 0.0, 0.0]), np.zeros(5))
    np.testing.assert_allclose(out[8:], [1.5, -0.5])
    np.testing.assert_allclose(rec.told[0][:3], al.log()["u_realised"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.told[0][3:], [1.5, -0.5])
    assert np.linalg.norm(rec.told[0][:2]) == pytest.approx(4 * 10.0 / 0.12, rel=1e-3)


def test_low_friction_saturates_without_observer_wind_up():
    """μ = 0.3 (wet): f_max = 34 N per wheel; the set-point step saturates the wheels for a few
    tenths of a second, and the filter, told the realised inputs, does not wind up (without it
    the base diverged: 23 m RMS after 5 s of 20 s)."""
    res = run_scenario("rigatos-1-vehicle", progress=False, duration=7.0, mu=0.3)
    assert res.meta["alloc_saturated_fraction"] > 0.02
    rms = res.meta["rms_after_5s"]
    assert max(rms.values()) <= 10e-3, rms


_VEHICLE_BAD_INPUT = [
    (lambda: wheel_commands([1.0, 2.0, 3.0]), ShapeError, "even length"),
    (lambda: wheel_commands("1, 2"), ConfigurationError, "w (tyre forces"),
    (lambda: FourWheelSteered(positions=3), ShapeError, "positions"),
    (lambda: VehicleConfig(mass=46.5, steer_rate=True), ConfigurationError, "steer_rate"),
    (lambda: _allocator().step(0.0, [1.0, 2.0]), ShapeError, "demand"),
    (lambda: _allocator().step(0.0, [1.0, np.nan, 0.0]), ConfigurationError, "demand"),
    (lambda: _allocator().step(np.nan, [1.0, 0.0, 0.0]), ConfigurationError, "psi"),
    (lambda: WheelAllocation(lambda t, q, nu: np.zeros(2), VehicleConfig(mass=46.5), 1e-3)(
        0.0, np.zeros(5), np.zeros(5)), ShapeError, "controller(t, q, nu)"),
    (lambda: _allocator()(0.0, np.r_[0.0, 0.0, np.nan, 0.0, 0.0], np.zeros(5)),
     ConfigurationError, "q[2]"),
]


@pytest.mark.parametrize("make, error, words", _VEHICLE_BAD_INPUT)
def test_vehicle_bad_input_raises_mmrbd_errors_naming_the_argument(make, error, words):
    with pytest.raises(error, match=re.escape(words)):
        make()
