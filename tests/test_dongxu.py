"""Slotine–Li regressor, chained form, and the Dong–Xu robust controller (issue: Dong–Xu)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers.chained import CarLikeChain, ThetaChain, XChain
from mmrbd.controllers.dongxu import (
    ChainedBasis,
    DongXuGains,
    DongXuRobust,
    RobustnessBound,
    chained_dynamics,
)
from mmrbd.controllers.references import CirclePath, RefSample, SinusoidJoints, UnicycleReference
from mmrbd.controllers.robust_terms import (
    AxisDisturbanceTerms,
    NormDisturbanceTerm,
    ParameterGroup,
    ParameterTerms,
    RobustTerms,
)
from mmrbd.paper_robots import urdf_path
from mmrbd.regressor import inertial_bodies, parameter_vector, slotine_li_regressor

from .conftest import random_state


@pytest.mark.parametrize("name", ["dongxu", "panda_on_base", "gpi"])
def test_regressor_reproduces_dynamics(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(30)
    a = parameter_vector(robot)
    assert a.size == 10 * len(inertial_bodies(robot)) and a.size < 10 * robot.nv
    for _ in range(10):
        q, _ = random_state(robot, rng)
        v, xi, xid = (rng.standard_normal(robot.nv) for _ in range(3))
        Y = slotine_li_regressor(robot, q, v, xi, xid)
        ref = robot.mass_matrix(q) @ xid + robot.coriolis_matrix(q, v) @ xi + robot.gravity(q)
        np.testing.assert_allclose(Y @ a, ref, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_regressor_parameter_error_of_a_perturbed_plant(dongxu):
    plant = dongxu.with_parameters(masses={"link2": 1.2})
    bodies = inertial_bodies(dongxu)
    da = parameter_vector(plant, bodies) - parameter_vector(dongxu, bodies)
    assert np.count_nonzero(np.abs(da) > 1e-12) > 0
    assert da[10 * bodies.index(5)] == pytest.approx(0.2 * 2.5)  # link2's mass, joint 5


@pytest.mark.parametrize("chain", [ThetaChain(), ThetaChain(origin=(0.3, -1.2)), XChain()],
                         ids=["theta", "theta-shifted", "x"])
def test_chained_form_kinematics(chain):
    rng = np.random.default_rng(31)
    for _ in range(20):
        qI = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-1.2, 1.2)])
        nuI = rng.standard_normal(2)
        u = chain.u(qI, nuI)
        qdot = np.array([nuI[0] * math.cos(qI[2]), nuI[0] * math.sin(qI[2]), nuI[1]])
        np.testing.assert_allclose(chain.omega(qI) @ u, qdot, atol=1e-12)  # q̇ = Ω u
        eps = 1e-6
        zd = (chain.z(qI + eps * qdot) - chain.z(qI - eps * qdot)) / (2 * eps)
        z = chain.z(qI)
        np.testing.assert_allclose(zd, [u[0], z[2] * u[0], u[1]], atol=1e-7)  # (10)
        Od = (chain.omega(qI + eps * qdot) - chain.omega(qI - eps * qdot)) / (2 * eps)
        np.testing.assert_allclose(chain.omega_dot(qI, nuI), Od, atol=1e-7)


def test_chained_forms_invert():
    """φ1⁻¹(φ1(q_I)) = q_I and φ2 φ2⁻¹ = I for every chain."""
    rng = np.random.default_rng(33)
    for chain in (ThetaChain(), ThetaChain(origin=(0.3, -1.2)), XChain(),
                  CarLikeChain(mmrbd.CarLike(wheelbase=0.6, wheel_radius=0.1))):
        for _ in range(10):
            qI = np.array([*rng.uniform(-2, 2, 2), *rng.uniform(-1.2, 1.2, chain.n_base - 2)])
            nuI = rng.standard_normal(2)
            np.testing.assert_allclose(chain.pose(chain.z(qI)), qI, atol=1e-12)
            np.testing.assert_allclose(chain.nu(qI, chain.u(qI, nuI)), nuI, atol=1e-12)


def test_car_like_chain_kinematics():
    """s1 = 4 on mmrbd's CarLike base: q̇_I = S_b ν = Ω u and ż = [u1, z3 u1, z4 u1, u2]."""
    base = mmrbd.CarLike(wheelbase=0.6, wheel_radius=0.1)
    chain = CarLikeChain(base)
    rng = np.random.default_rng(34)
    for _ in range(20):
        qI = np.array([*rng.uniform(-2, 2, 2), *rng.uniform(-1.2, 1.2, 2)])
        nuI = rng.standard_normal(2)
        qdot = base.null_space(qI) @ nuI
        np.testing.assert_allclose(chain.f(qI), base.null_space(qI), atol=1e-14)
        np.testing.assert_allclose(chain.f_dot(qI, nuI), base.null_space_dot(qI, nuI),
                                   atol=1e-12)
        u = chain.u(qI, nuI)
        np.testing.assert_allclose(chain.omega(qI) @ u, qdot, atol=1e-12)
        eps = 1e-6
        z = chain.z(qI)
        zd = (chain.z(qI + eps * qdot) - chain.z(qI - eps * qdot)) / (2 * eps)
        np.testing.assert_allclose(zd, [u[0], z[2] * u[0], z[3] * u[0], u[1]],
                                   atol=1e-6 * max(1.0, np.abs(zd).max()))
        Od = (chain.omega(qI + eps * qdot) - chain.omega(qI - eps * qdot)) / (2 * eps)
        np.testing.assert_allclose(chain.omega_dot(qI, nuI), Od,
                                   atol=1e-6 * max(1.0, np.abs(Od).max()))
    q = np.array([0.0, 0.0, 0.2, math.pi / 2 - 0.01])
    with pytest.raises(mmrbd.ControllerError, match="cos φ"):
        chain.check(q)
    with pytest.raises(mmrbd.ModelError, match="s = 3 chain"):
        DongXuRobust(mmrbd.load_paper_robot("dongxu", geometry=False), _ref(), 1e-3, chain=chain)


def test_chain_reference_derivative():
    ref = UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints([0.0], [0.1], [1.0]))
    for chain in (ThetaChain(), XChain()):
        t, eps = 0.7, 1e-6
        _, _, ud = chain.reference(ref(t).q[:3], ref(t).nu[:2], ref(t).nudot[:2])
        up = chain.reference(ref(t + eps).q[:3], ref(t + eps).nu[:2], ref(t + eps).nudot[:2])[1]
        um = chain.reference(ref(t - eps).q[:3], ref(t - eps).nu[:2], ref(t - eps).nudot[:2])[1]
        np.testing.assert_allclose(ud, (up - um) / (2 * eps), atol=1e-6)


def test_reduced_chained_model_skew(dongxu):
    rng = np.random.default_rng(32)
    chain = ThetaChain()
    for _ in range(10):
        q, nu = random_state(dongxu, rng)
        M2, C2, _, _ = chained_dynamics(dongxu, chain, q, nu)
        qdot = dongxu.velocity(q, nu)
        eps = 1e-6

        def m2(x, nu=nu):
            return chained_dynamics(dongxu, chain, x, nu)[0]

        N = (m2(q + eps * qdot) - m2(q - eps * qdot)) / (2 * eps) - 2 * C2
        np.testing.assert_allclose(N + N.T, 0, atol=1e-6 * max(1.0, np.abs(M2).max()))


def _ref():
    return UnicycleReference(CirclePath(1.5, 0.3),
                             SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6]))


def test_lyapunov_function_decreases_with_exact_parameters(dongxu):
    """ρ = χ1 = 0, exact model, continuous evaluation: V̇ ≤ −μ2 p² − … ≤ 0."""
    ref = _ref()
    ctrl = DongXuRobust(dongxu, ref, 1e-3,
                        gains=DongXuGains(mu1=4.0, mu2=4.0, mu3=2.0, k1=10.0, K_II=5.0, Kp=25.0))
    q0 = ref(0.0).q + np.array([-0.2, 0.2, 0.15, 0.2, 0.1, -0.1])
    res = mmrbd.simulate(dongxu, ctrl, q0, np.zeros(5), 6.0, 1e-3, continuous=True)
    V = res.V
    assert V[-1] < 0.2 * V[0]
    assert np.all(np.diff(V) <= 1e-9 * V[0])


def test_shortened_dongxu_run_converges():
    res = mmrbd.run_scenario("dongxu", duration=15.0)
    e = res.error.copy()
    e[:, 2] = mmrbd.wrap_angle(e[:, 2])
    n = np.linalg.norm(e, axis=1)
    assert n[0] > 0.3
    assert n[res.t >= 13.0].max() < 0.1
    assert res.meta["rho"] > 0 and "V" in res.logs
    tail = res.t >= 10.0
    assert np.abs(np.diff(res.tau[tail], axis=0)).mean() < 0.1  # no chattering


def test_chattering_below_the_sampling_threshold(dongxu):
    """ERRATA: held over T, δ < δ_c makes the robust torques chatter; the guard prevents it."""
    plant = dongxu.with_parameters(masses={"base_link": 1.2, "link2": 1.15, "link3": 1.2})
    bodies = inertial_bodies(dongxu)
    rho = 1.1 * np.linalg.norm(parameter_vector(plant, bodies) - parameter_vector(dongxu, bodies))
    ref = _ref()
    q0 = ref(0.0).q
    runs = {}
    for margin in (0.0, 2.0):
        ctrl = DongXuRobust(dongxu, ref, 1e-3, rho=rho,
                            delta=RobustnessBound(delta0=0.01, alpha=1.0, floor=0.01),
                            sampling_margin=margin)
        res = mmrbd.simulate(plant, ctrl, q0, ref(0.0).nu, 1.5, 1e-3, control_period=1e-3)
        runs[margin] = np.abs(np.diff(res.tau[res.t >= 1.0], axis=0)).mean()
        if margin:
            assert np.all(res.delta > res.delta_c)
    assert runs[0.0] > 1.0      # N m per sample: chattering
    assert runs[2.0] < 0.05


def test_failure_modes_are_reported(dongxu):
    still = UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints([0, 0, 0], [0, 0, 0], [0, 0, 0]))

    def straight(t):  # ω* = 0: the z1 = θ chain is not controllable along it
        return RefSample(np.array([0.45 * t, 0, 0, 0, 0, 0]), np.array([0.45, 0, 0, 0, 0]),
                         np.zeros(5))

    ctrl = DongXuRobust(dongxu, straight, 1e-3)
    with pytest.raises(mmrbd.ControllerError, match=r"t = 0 s: reference u1\* = 0 .*chain"):
        mmrbd.simulate(dongxu, ctrl, dongxu.neutral(), np.zeros(5), 0.1)
    ctrl = DongXuRobust(dongxu, still, 1e-3, chain=XChain())
    q0 = dongxu.neutral()
    q0[2] = math.pi / 2 - 0.01
    with pytest.raises(mmrbd.ControllerError, match="z1 = x is singular"):
        mmrbd.simulate(dongxu, ctrl, q0, np.zeros(5), 0.1)


def test_robustness_bound_forms():
    assert RobustnessBound(2.0, 0.5, "exp")(2.0) == pytest.approx(2.0 * math.exp(-1.0))
    assert RobustnessBound(2.0, 2.0, "power")(1.0) == pytest.approx(0.5)
    assert RobustnessBound(2.0, 0.5, "exp", floor=0.1)(100.0) == 0.1
    with pytest.raises(mmrbd.ModelError, match="alpha > 1"):
        RobustnessBound(1.0, 1.0, "power")


def test_needs_differential_drive(rigatos):
    with pytest.raises(mmrbd.ModelError, match="differential-drive"):
        DongXuRobust(rigatos, _ref(), 1e-3)


@pytest.mark.parametrize(("load", "mode"), [
    (dict(base=urdf_path("dongxu_base.urdf"), wheels="coordinates"), "wheels='coordinates'"),
    (dict(base=urdf_path("dongxu_base.urdf"), wheels="contact"), "wheels='contact'"),
    (dict(base=Path(__file__).resolve().parents[1] / "examples/robots/caster_base.urdf",
          casters="kinematic"), "casters='kinematic'"),
])
def test_moving_wheel_or_caster_coordinates_are_refused_naming_the_locked_model(load, mode):
    """The controller's model is the rolling one with q = [x, y, θ, arm…]: a base whose wheels or
    casters are coordinates is refused by name, saying to load the model with them locked (not
    "the s = 3 chain … got ThetaChain with 5 base coordinates")."""
    robot = mmrbd.load_robot(geometry=False, **load)
    with pytest.raises(mmrbd.ModelError, match=rf"got a {type(robot.base_model).__name__} base "
                                              rf"\({mode}\): load the controller's model "
                                              r"with wheels='locked', casters='locked'"):
        DongXuRobust(robot, _ref(), 1e-3)


def test_theta_chain_origin_is_a_translation():
    """z about (x0, y0) is z of the translated pose; z2*, z3* are R, 0 about a circle's centre."""
    shifted = ThetaChain(origin=(0.7, -0.4))
    rng = np.random.default_rng(35)
    for _ in range(5):
        qI = rng.uniform(-2, 2, 3)
        np.testing.assert_allclose(shifted.z(qI), ThetaChain().z(qI - [0.7, -0.4, 0.0]))
    ref = UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints([0.0], [0.0], [0.0]))
    about_centre = ThetaChain(origin=(0.0, 1.5))
    for t in np.linspace(0.0, 20.0, 7):
        np.testing.assert_allclose(about_centre.z(ref(t).q[:3])[1:], [1.5, 0.0], atol=1e-12)


def _split_controller(robot, plant, c1=0.0, c2=0.0, dt=1e-3, **kw):
    from mmrbd.regressor import link_bodies

    bodies = inertial_bodies(robot)
    da = parameter_vector(plant, bodies) - parameter_vector(robot, bodies)
    carried = link_bodies(robot)  # the first link carried by each body names it
    names = [next(n for n, j in carried.items() if j == b) for b in bodies]
    rho_bodies = {n: float(np.linalg.norm(da[10 * k:10 * k + 10])) for k, n in enumerate(names)}
    return DongXuRobust(robot, _ref(), dt, form="split", rho_bodies=rho_bodies, c1=c1, c2=c2,
                        **kw), rho_bodies


_PLANT_MASSES = {"base_link": 1.2, "link1": 0.85, "link2": 1.15, "link3": 1.2}


def _controller(robot, form, c1, c2, **kw):
    """(controller, [(columns, ρ_k)] of its parameter terms, as this test file computes them).
    "mixed": the split form's parameter terms with the paper's χ1-term, a δ per term."""
    plant = robot.with_parameters(masses=_PLANT_MASSES)
    bodies = inertial_bodies(robot)
    da = parameter_vector(plant, bodies) - parameter_vector(robot, bodies)
    per_body = [(np.arange(10 * k, 10 * k + 10), float(np.linalg.norm(da[10 * k:10 * k + 10])))
                for k in range(len(bodies))]
    if form == "mixed":
        p = da.size
        terms = RobustTerms(ParameterTerms([ParameterGroup(str(k), c[0], c[-1] + 1, r)
                                            for k, (c, r) in enumerate(per_body)], p),
                            NormDisturbanceTerm(c1, c2), 5, shared_delta=False)
        return DongXuRobust(robot, _ref(), 1e-3, terms=terms, **kw), per_body
    if form == "paper":
        rho = float(np.linalg.norm(da))
        return (DongXuRobust(robot, _ref(), 1e-3, rho=rho, c1=c1, c2=c2, **kw),
                [(np.arange(da.size), rho)])
    ctrl, _ = _split_controller(robot, plant, c1=c1, c2=c2, **kw)
    return ctrl, per_body


def _chained_sample(robot, ctrl, rng):
    """A random state's Ω (nv, m), q̇ = Ω u, and Y2 = Ωᵀ Y (random ξ, ξ̇), M2 = Ωᵀ M Ω."""
    q, nu = random_state(robot, rng)
    basis = ChainedBasis(ctrl.chain, robot.nv)
    Om, Omd = np.zeros((robot.nv, ctrl.m)), np.zeros((robot.nv, ctrl.m))
    basis.fill(q, nu, Om, Omd)
    qdot = Om @ basis.coordinates(q, nu)
    xi, xid = rng.standard_normal(robot.nv), rng.standard_normal(robot.nv)
    Y2 = Om.T @ slotine_li_regressor(robot, q, qdot, xi, xid)
    M2 = Om.T @ robot.mass_matrix(q) @ Om
    return Om, qdot, Y2, M2


def _direct_terms(form, groups, Om, qdot, Y2, c1, c2):
    """Each live term as (G_k, r_k(ũ, δ), worst case ũ ↦ max ũᵀ(uncertainty), V̇ share δ ↦ ·),
    written out from the formulas (module docstring of controllers.robust_terms), not from
    the code: ρ-terms per group, then the χ-terms."""
    m = Y2.shape[0]
    out = []
    for cols, r in groups:
        Yk = Y2[:, cols]
        out.append((r * Yk @ Yk.T,
                    lambda ut, d, Yk=Yk, r=r: r * Yk @ (Yk.T @ ut) / (
                        np.linalg.norm(Yk.T @ ut) + d),
                    lambda ut, Yk=Yk, r=r: r * np.linalg.norm(Yk.T @ ut),
                    lambda d, r=r: r * d))
    if form in ("paper", "mixed"):  # χ1 = ‖Ω‖₂ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)] on all axes
        chi = np.linalg.norm(Om, 2) * (c1 + c2 * (np.linalg.norm(qdot[:3])
                                                  + np.linalg.norm(qdot[3:])))
        out.append((chi**2 * np.eye(m),
                    lambda ut, d: chi**2 * ut / (chi * np.linalg.norm(ut) + d),
                    lambda ut: chi * np.linalg.norm(ut), lambda d: d))
        return out, np.array([chi])
    chi = np.abs(Om).T @ (c1 + c2 * np.abs(qdot))  # χ_i = Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|)
    for i in range(m):
        e = np.eye(m)[i]
        out.append((chi[i] ** 2 * np.outer(e, e),
                    lambda ut, d, i=i, e=e: chi[i] ** 2 * ut[i] / (chi[i] * abs(ut[i]) + d) * e,
                    lambda ut, i=i: chi[i] * abs(ut[i]), lambda d: d))
    return out, chi


@pytest.mark.parametrize("form", ["paper", "split"])
def test_robust_terms_against_their_formulas(dongxu, form):
    """Each term's contribution r_k, gain G_k, worst case and V̇ share against the formulas;
    G_k/δ_k is the linearisation of r_k at ũ = 0 (finite differences); a δ per term (split)
    or one shared δ (the paper)."""
    c1, c2 = (math.sqrt(6) * 0.8, 0.5) if form == "paper" else (0.8, 0.5)
    ctrl, groups = _controller(dongxu, form, c1, c2)
    terms = ctrl.terms
    rng = np.random.default_rng(40)
    for _ in range(10):
        Om, qdot, Y2, _ = _chained_sample(dongxu, ctrl, rng)
        terms.bind(Y2, Om, qdot)
        direct, chi = _direct_terms(form, groups, Om, qdot, Y2, c1, c2)
        assert terms.live == len(direct) == (2 if form == "paper" else 9)
        deltas = 10.0 ** rng.uniform(-3, 0, terms.n_deltas)
        d = np.full(len(direct), deltas[0]) if form == "paper" else deltas
        ut = rng.standard_normal(5) * 10.0 ** rng.uniform(-2, 0)
        want = sum(r(ut, dk) for (_, r, _, _), dk in zip(direct, d, strict=True))
        np.testing.assert_allclose(terms.rhs(ut, deltas), want, rtol=1e-12, atol=1e-12)
        G = terms.gains()
        for Gk, (Gd, _, _, _) in zip(G, direct, strict=True):
            np.testing.assert_allclose(Gk, Gd, rtol=1e-12, atol=1e-12 * np.abs(Gd).max())
        # r(ε ũ)/ε → Σ G_k/δ_k ũ as ε → 0, at relative error ε ‖Y2ᵀ ũ‖/δ (resp. ε χ ‖ũ‖/δ)
        eps = 1e-8 * d.min() / (np.linalg.norm(ut) * (np.abs(Y2).max() + chi.max()))
        lin = sum(Gk / dk for Gk, dk in zip(G, d, strict=True)) @ ut
        np.testing.assert_allclose(terms.rhs(eps * ut, deltas) / eps, lin, rtol=1e-5,
                                   atol=1e-5 * np.abs(lin).max())
        np.testing.assert_allclose(terms.worst_case(ut), [w(ut) for _, _, w, _ in direct],
                                   rtol=1e-12)
        np.testing.assert_allclose(terms.vdot_bound(deltas),
                                   [v(dk) for (_, _, _, v), dk in zip(direct, d, strict=True)],
                                   rtol=1e-14)
        np.testing.assert_allclose(terms.disturbance.chi_norm(), np.linalg.norm(chi), rtol=1e-12)


@pytest.mark.parametrize("subset", [None, (0, 2), (3, 1)])
def test_parameter_terms_rhs_and_trace_on_any_groups(dongxu, subset):
    """ParameterTerms' rhs and trace (the held guard's trigger) against the formulas per
    group, Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k) and Σ_k ρ_k ‖Y2k‖_F², for groups that tile Y2's
    columns (the paper's one group, every body: the whole-Y2 fast path) and groups that do
    not (a subset of the bodies, in and out of order: the per-group views)."""
    ctrl, _ = _controller(dongxu, "split", 0.0, 0.0)
    p = ctrl.a0.size
    rng = np.random.default_rng(41)
    bodies = range(p // 10) if subset is None else subset
    rhos = rng.uniform(0.1, 2.0, len(bodies))
    cases = [[(np.arange(10 * b, 10 * b + 10), float(r)) for b, r in zip(bodies, rhos)]]
    if subset is None:
        cases.append([(np.arange(p), float(rhos[0]))])
    for groups in cases:
        P = ParameterTerms([ParameterGroup(str(k), int(c[0]), int(c[-1]) + 1, r)
                            for k, (c, r) in enumerate(groups)], p)
        for _ in range(5):
            _, _, Y2, _ = _chained_sample(dongxu, ctrl, rng)
            P.bind(Y2)
            ut = rng.standard_normal(ctrl.m) * 10.0 ** rng.uniform(-2, 0)
            d = 10.0 ** rng.uniform(-3, 0, len(groups))
            want = sum(r * Y2[:, c] @ (Y2[:, c].T @ ut) / (np.linalg.norm(Y2[:, c].T @ ut) + dk)
                       for (c, r), dk in zip(groups, d, strict=True))
            np.testing.assert_allclose(P.rhs(ut, d), want, rtol=1e-12,
                                       atol=1e-13 * np.abs(want).max())
            tr = sum(r * float(np.sum(Y2[:, c] ** 2)) for c, r in groups)
            np.testing.assert_allclose(P.trace(), tr, rtol=1e-12)
            w = rng.uniform(0.1, 10.0, ctrl.m)  # the M2-weighted trace: Σ ρ_k Σ_i w_i Y2k_ij²
            tr_w = sum(r * float(np.sum(w[:, None] * Y2[:, c] ** 2)) for c, r in groups)
            np.testing.assert_allclose(P.trace(w), tr_w, rtol=1e-12)


@pytest.mark.parametrize("form", ["paper", "split"])
def test_robust_terms_bound_the_lyapunov_derivative(dongxu, form):
    """The step of the proof: for every a with ‖a_k − a0_k‖ ≤ ρ_k and every disturbance with
    |F_j + D_j| ≤ c1_j + c2_j |q̇_j|, ũᵀ [Y2 (a − a0) + Ωᵀ (F + D)] − ũᵀ Σ r_k ≤ the δ budget
    — (ρ + 1) δ in the paper's form, Σ ρ_k δ_k + Σ δ_i in the split form. The worst a and
    disturbance are taken in closed form, and, as a check of χ, on the box's vertices."""
    c1, c2 = 0.8, 0.5
    ctrl, groups = _controller(dongxu, form, math.sqrt(6) * c1 if form == "paper" else c1, c2)
    terms = ctrl.terms
    rng = np.random.default_rng(36)
    vertices = np.array(np.meshgrid(*[[-1.0, 1.0]] * 6)).reshape(6, -1).T
    exceeded = 0
    for _ in range(40):
        Om, qdot, Y2, _ = _chained_sample(dongxu, ctrl, rng)
        terms.bind(Y2, Om, qdot)
        ut = rng.standard_normal(5) * 10.0 ** rng.uniform(-4, 0)
        delta = 10.0 ** rng.uniform(-2, 0)
        worst = sum(r * np.linalg.norm(Y2[:, cols].T @ ut) for cols, r in groups)
        dist = Om.T @ (vertices * (c1 + c2 * np.abs(qdot))).T  # Ωᵀ (F + D) on the vertices
        if form == "paper":
            chi1 = (np.linalg.norm(Om, 2) * math.sqrt(6) * c1
                    + np.linalg.norm(Om, 2) * c2 * (np.linalg.norm(qdot[:3])
                                                    + np.linalg.norm(qdot[3:])))
            worst += chi1 * np.linalg.norm(ut)
            budget = (ctrl.rho + 1.0) * delta
            assert np.linalg.norm(dist, axis=0).max() <= chi1 * (1 + 1e-12)
        else:
            chi = np.abs(Om).T @ (c1 + c2 * np.abs(qdot))
            worst += float(chi @ np.abs(ut))
            budget = sum(r for _, r in groups) * delta + 5 * delta
            assert np.all(np.abs(dist).max(axis=1) <= chi * (1 + 1e-12))
            assert np.all(np.isclose(np.abs(dist).max(axis=1), chi))  # χ_i is attained
        deltas = np.full(terms.n_deltas, delta)
        assert terms.vdot_bound(deltas).sum() == pytest.approx(budget, rel=1e-12)
        assert worst - ut @ terms.rhs(ut, deltas) <= budget * (1 + 1e-9)
        exceeded += worst > budget  # without the robust terms the bound would not hold
    assert exceeded >= 10


def _held_gain(G, d):
    return sum(Gk / dk for Gk, dk in zip(G, d, strict=True))


@pytest.mark.parametrize("form", ["paper", "split", "mixed"])
def test_sampling_guard_holds_the_held_loop_at_the_margin(dongxu, form):
    """Sampled: δ (each δ_k = s λ_k in the split form, one s) puts the held loop, Kp plus the
    robust terms' gain G/δ, at T λmax(Kp + Σ G/δ, M2)/2 = 1/margin; δ_c puts it at 1
    (scipy.linalg.eigh, with G_k from the formulas)."""
    from scipy.linalg import eigh

    gains = DongXuGains(Kp=[25.0, 25.0, 25.0, 25.0, 6.0])
    c1, c2 = (0.8, 0.5) if form == "split" else (2.0, 0.5)
    ctrl, groups = _controller(dongxu, form, c1, c2, gains=gains,
                               delta=RobustnessBound(1e-6, 1.0, floor=1e-6))
    Kp = np.diag([25.0, 25.0, 25.0, 25.0, 6.0])
    rng = np.random.default_rng(37)
    for _ in range(5):
        Om, qdot, Y2, M2 = _chained_sample(dongxu, ctrl, rng)
        ctrl.terms.bind(Y2, Om, qdot)
        deltas, delta_c = ctrl.guard.deltas(ctrl.terms, M2, 1e-6, True, None)
        G = [Gk for Gk, _, _, _ in _direct_terms(form, groups, Om, qdot, Y2, c1, c2)[0]]
        if form != "paper":
            lam_k = np.array([eigh(Gk, M2, eigvals_only=True)[-1] for Gk in G])
            np.testing.assert_allclose(deltas / lam_k, deltas[0] / lam_k[0])
            assert deltas.min() > 1e-6  # every term guarded, none left at δ(t)
            held, at_limit = _held_gain(G, deltas), _held_gain(G, deltas * delta_c / deltas.max())
        else:
            assert deltas.size == 1 and deltas[0] > delta_c > 1e-6
            held, at_limit = sum(G) / deltas[0], sum(G) / delta_c
        lam = eigh(Kp + held, M2, eigvals_only=True)[-1]
        assert ctrl.dt * lam / 2 == pytest.approx(1.0 / ctrl.sampling_margin, rel=1e-5)
        lam_c = eigh(Kp + at_limit, M2, eigvals_only=True)[-1]
        assert ctrl.dt * lam_c / 2 == pytest.approx(1.0, rel=1e-5)
        # unguarded: δ(t) as given, δ_c the same
        free, dc = ctrl.guard.deltas(ctrl.terms, M2, 1e-6, False, None)
        np.testing.assert_array_equal(free, 1e-6)
        assert dc == pytest.approx(delta_c, rel=1e-12)


def test_errata_guard_is_errata_bound(dongxu):
    """guard="errata": δ_c = λmax(G)/λmin(M2) T/2 (G = ρ Y2 Y2ᵀ + χ1² I), δ = margin δ_c
    (numpy eigvalsh of the formulas); split: δ_k ∝ λmax(G_k) (the same normalisation)."""
    for form in ("paper", "split"):
        c1, c2 = (2.0, 0.5) if form == "paper" else (0.8, 0.5)
        ctrl, groups = _controller(dongxu, form, c1, c2, guard="errata", sampling_margin=2.0)
        rng = np.random.default_rng(42)
        for _ in range(3):
            Om, qdot, Y2, M2 = _chained_sample(dongxu, ctrl, rng)
            ctrl.terms.bind(Y2, Om, qdot)
            deltas, delta_c = ctrl.guard.deltas(ctrl.terms, M2, 1e-9, True, None)
            G = [Gk for Gk, _, _, _ in _direct_terms(form, groups, Om, qdot, Y2, c1, c2)[0]]
            lmin = np.linalg.eigvalsh(M2)[0]
            if form == "paper":
                want = np.linalg.eigvalsh(sum(G))[-1] / lmin * 1e-3 / 2
                assert delta_c == pytest.approx(want, rel=1e-12)
                np.testing.assert_allclose(deltas, [2.0 * want], rtol=1e-12)
            else:
                lam_k = np.array([np.linalg.eigvalsh(Gk)[-1] for Gk in G]) / lmin
                np.testing.assert_allclose(deltas / lam_k, deltas[0] / lam_k[0], rtol=1e-10)
                A = _held_gain(G, lam_k)  # Σ G_k/λ_k: s_c = λmax(A)/λmin(M2) T/2
                s_c = np.linalg.eigvalsh(A)[-1] / lmin * 1e-3 / 2
                np.testing.assert_allclose(deltas, 2.0 * s_c * lam_k, rtol=1e-10)
                assert delta_c == pytest.approx(s_c * lam_k.max(), rel=1e-10)


def test_sampling_guard_is_held_and_reevaluated_on_its_triggers(dongxu):
    """The held result is returned within guard_period while the M2-weighted trace of ΣG and
    min diag M2 stay within 5 %; past the period, a 10 % larger trace or a 10 % lighter M2 it
    is the fresh evaluation of a new guard."""
    from mmrbd.controllers.sampling_guard import make_guard

    ctrl, _ = _controller(dongxu, "split", 0.8, 0.5)
    guard, terms = ctrl.guard, ctrl.terms
    rng = np.random.default_rng(43)
    Om, qdot, Y2, M2 = _chained_sample(dongxu, ctrl, rng)

    def fresh(Y, M):
        terms.bind(Y, Om, qdot)
        return make_guard("generalized", ctrl.dt, ctrl.sampling_margin, 0.01,
                          ctrl.Kp).deltas(terms, M, 1e-9, True, None)[0]

    terms.bind(Y2, Om, qdot)
    first, _ = guard.deltas(terms, M2, 1e-9, True, 0.0)
    np.testing.assert_array_equal(first, fresh(Y2, M2))
    terms.bind(1.01 * Y2, Om, qdot)  # trace + 2 %, M2 + 3 %: held
    np.testing.assert_array_equal(guard.deltas(terms, 1.03 * M2, 1e-9, True, 0.005)[0], first)
    assert not np.allclose(fresh(1.01 * Y2, 1.03 * M2), first, rtol=1e-3)
    for t, Y, M in ((0.0101, Y2, 1.03 * M2), (0.005, 1.05 * Y2, M2), (0.005, Y2, 0.9 * M2)):
        guard.reset()
        terms.bind(Y2, Om, qdot)
        guard.deltas(terms, M2, 1e-9, True, 0.0)
        terms.bind(Y, Om, qdot)
        got, _ = guard.deltas(terms, M, 1e-9, True, t)
        np.testing.assert_allclose(got, fresh(Y, M), rtol=1e-14)
        assert not np.allclose(got, first, rtol=1e-3)


def test_held_guard_reevaluates_when_the_live_set_changes_at_equal_count(dongxu):
    """Within guard_period and the 5 % triggers, a change of which terms are live is a
    re-evaluation: paper form, the χ1-term coming alive (one shared δ either way, weighted
    trace + 4 %); split form, the one live χ-axis moving from one arm joint to another (same
    count, same weighted trace). The δ used is then a fresh evaluation's (guard_period = 0)."""
    from mmrbd.controllers.sampling_guard import make_guard

    rng = np.random.default_rng(47)
    for form, c2 in (("paper", 0.5), ("split", np.array([0.0, 0.0, 0.0, 0.5, 0.5, 0.0]))):
        ctrl, _ = _controller(dongxu, form, 0.0, c2)
        guard, terms = ctrl.guard, ctrl.terms
        Om, qdot, Y2, M2 = _chained_sample(dongxu, ctrl, rng)
        w = 1.0 / np.diag(M2)  # the trigger's weights
        fresh = make_guard("generalized", ctrl.dt, ctrl.sampling_margin, 0.0, ctrl.Kp)
        if form == "paper":  # at rest χ1 = 0; then χ1 with Σ w χ1² = 4 % of the weighted trace
            terms.bind(Y2, Om, np.zeros_like(qdot))
            tr = terms.trace(w)
            terms.bind(Y2, Om, qdot)  # the χ1-part of the trace is quadratic in q̇
            before, after = np.zeros_like(qdot), qdot * math.sqrt(0.04 * tr /
                                                                   (terms.trace(w) - tr))
        else:  # χ on u-axis 2 only, then on u-axis 3 only, the same χ_i²/(M2)_ii
            before, after = np.zeros_like(qdot), np.zeros_like(qdot)
            before[3], after[4] = 0.3, 0.3 * math.sqrt(M2[3, 3] / M2[2, 2])
        guard.reset()
        terms.bind(Y2, Om, before)
        first, _ = guard.deltas(terms, M2, 1e-9, True, 0.0)
        tr0, n0 = terms.trace(w), terms.n_deltas
        terms.bind(Y2, Om, after)
        assert terms.n_deltas == n0 and terms.trace(w) <= 1.05 * tr0  # no other trigger
        want, _ = fresh.deltas(terms, M2, 1e-9, True, None)
        got, _ = guard.deltas(terms, M2, 1e-9, True, 0.005)
        np.testing.assert_allclose(got, want, rtol=1e-14)
        assert not np.allclose(want, first, rtol=1e-3)  # the old hold: off


def test_held_guard_reevaluates_when_gain_moves_onto_a_light_axis(dongxu):
    """The trigger is the M2-weighted trace Σ_i (ΣG)_ii/(M2)_ii: the ρ-gain moved from the
    heavy axis 0 to the light wrist axis 4 at the same plain trace is a re-evaluation, and
    the δ used is a fresh evaluation's (guard_period = 0)."""
    from mmrbd.controllers.sampling_guard import make_guard

    ctrl, _ = _controller(dongxu, "split", 0.0, 0.0)
    guard, terms = ctrl.guard, ctrl.terms
    Om, qdot, Y2, M2 = _chained_sample(dongxu, ctrl, np.random.default_rng(53))
    heavy, light = np.zeros_like(Y2), np.zeros_like(Y2)
    heavy[0], light[4] = Y2[0], Y2[0]
    assert M2[4, 4] < 0.01 * M2[0, 0]
    terms.bind(heavy, Om, qdot)
    first, _ = guard.deltas(terms, M2, 1e-9, True, 0.0)
    tr0 = terms.trace()
    terms.bind(light, Om, qdot)
    assert terms.trace() == pytest.approx(tr0, rel=1e-12)  # the plain trace: no change
    want, _ = make_guard("generalized", ctrl.dt, ctrl.sampling_margin, 0.0,
                         ctrl.Kp).deltas(terms, M2, 1e-9, True, None)
    got, _ = guard.deltas(terms, M2, 1e-9, True, 0.005)
    np.testing.assert_allclose(got, want, rtol=1e-14)
    assert not np.allclose(want, first, rtol=0.5)


def test_split_form_with_one_group_equals_the_paper_form(dongxu):
    """One parameter group over all of a, no χ-terms, a δ of its own: the split form's
    per-term guard (δ = s λ, s from A = G/λ) and terms give the paper's law (one δ, the
    guard on G) to round-off, over a sampled run where the guard sets δ."""
    plant = dongxu.with_parameters(masses=_PLANT_MASSES)
    bodies = inertial_bodies(dongxu)
    rho = float(np.linalg.norm(parameter_vector(plant, bodies) - parameter_vector(dongxu,
                                                                                  bodies)))
    p, ref = 10 * len(bodies), _ref()
    one = RobustTerms(ParameterTerms([ParameterGroup("all", 0, p, rho)], p),
                      AxisDisturbanceTerms(np.zeros(6), np.zeros(6), 5), 5, shared_delta=False)
    kw = dict(delta=RobustnessBound(1.0, 0.5, floor=5e-4), guard_period=0.0)
    runs = [mmrbd.simulate(plant, DongXuRobust(dongxu, ref, 1e-3, **k, **kw), ref(0.0).q
                           + np.array([-0.2, 0.2, 0.15, 0.2, 0.1, -0.1]), ref(0.0).nu, 0.5,
                           1e-3, control_period=1e-3)
            for k in ({"rho": rho}, {"terms": one})]
    assert np.all(runs[0].delta[-100:] > 5e-3)  # the guard, not δ(t), sets δ
    for key in ("tau", "delta", "delta_c"):
        np.testing.assert_allclose(getattr(runs[1], key), getattr(runs[0], key), rtol=1e-9,
                                   atol=1e-12)


def test_sampling_guard_refuses_a_kp_too_stiff_for_the_rate(dongxu):
    """Kp alone past the margin (the Dong–Xu wrist at 200 Hz): a ControllerError, not chatter."""
    plant = dongxu.with_parameters(masses={"link2": 1.15})
    ctrl, _ = _split_controller(dongxu, plant, gains=DongXuGains(Kp=25.0), dt=5e-3)
    ref = _ref()
    with pytest.raises(mmrbd.ControllerError, match=r"t = 0 s: Kp is too stiff for the period "
                                                    r"T = 0.005 s"):
        mmrbd.simulate(plant, ctrl, ref(0.0).q, ref(0.0).nu, 0.1, 1e-3, control_period=5e-3)


def test_options_and_config(dongxu):
    """A DongXuConfig and the same keywords build the same law; unknown options and terms
    given twice are refused."""
    from mmrbd.controllers.dongxu import DongXuConfig

    ref, q, nu = _ref(), _ref()(0.3).q + 0.05, np.full(5, 0.1)
    cfg = DongXuConfig(form="split", rho_bodies={"link2": 0.5}, c1=0.3, c2=0.2)
    a = DongXuRobust(dongxu, ref, 1e-3, cfg)
    b = DongXuRobust(dongxu, ref, 1e-3, form="split", rho_bodies={"link2": 0.5}, c1=0.3, c2=0.2)
    c = DongXuRobust(dongxu, ref, 1e-3, cfg, rho_bodies={"link2": 1.0})  # keyword overrides
    xc = np.zeros(1)
    ta, tb, tc = (x.evaluate(0.3, q, nu, xc, sampled=True)[0] for x in (a, b, c))
    np.testing.assert_array_equal(ta, tb)
    assert not np.allclose(ta, tc)
    assert c.rho == 1.0 and a.terms.parameters.groups[0].name == "link2"
    with pytest.raises(mmrbd.ConfigurationError, match=r"unknown option\(s\) \['kp'\].*'rho'"):
        DongXuRobust(dongxu, ref, 1e-3, kp=3.0)
    with pytest.raises(mmrbd.ModelError, match="either terms="):
        DongXuRobust(dongxu, ref, 1e-3, terms=a.terms, rho=1.0)
    a.dt = 2e-3  # the period is the guard's T too
    assert a.guard.dt == 2e-3 and a.dt == 2e-3
    with pytest.raises(mmrbd.ConfigurationError, match="dt must be finite and > 0"):
        a.dt = 0.0


def test_call_checks_q_and_nu(dongxu):
    """__call__ takes q, ν as lists (the same τ as arrays) and refuses a wrong shape with a
    ShapeError naming the argument (evaluate is the unchecked hot path)."""
    ref = _ref()
    q, nu = ref(0.3).q + 0.05, np.full(5, 0.1)
    a, b = (DongXuRobust(dongxu, ref, 1e-3, rho=0.5, c1=0.3) for _ in range(2))
    np.testing.assert_array_equal(a(0.3, q.tolist(), nu.tolist()), b(0.3, q, nu))
    with pytest.raises(mmrbd.ShapeError, match=r"q.*\(6,\)"):
        a(0.3, q[:5], nu)
    with pytest.raises(mmrbd.ShapeError, match=r"nu.*\(5,\)"):
        a(0.3, q, np.zeros(6))


def test_changing_dt_drops_the_held_guard_result(dongxu):
    """dt changed within guard_period: the next δ is the new T's fresh guard value (a law
    built with that dt and no hold), not the one held for the old T."""
    ref = _ref()
    q, nu, xc = ref(0.3).q + 0.05, np.full(5, 0.1), np.zeros(1)
    kw = dict(form="split", rho_bodies={"link2": 0.5}, c1=0.3, c2=0.2,
              delta=RobustnessBound(1e-9, 1.0, floor=1e-9))
    held = DongXuRobust(dongxu, ref, 1e-3, guard_period=0.01, **kw)
    held.evaluate(0.3, q, nu, xc, sampled=True)
    old = held.log()["delta"]
    held.dt = 2e-3
    tau = held.evaluate(0.301, q, nu, xc, sampled=True)[0]
    fresh = DongXuRobust(dongxu, ref, 2e-3, guard_period=0.0, **kw)
    want = fresh.evaluate(0.301, q, nu, xc, sampled=True)[0]
    assert held.log()["delta"] == fresh.log()["delta"] != pytest.approx(old, rel=0.1)
    np.testing.assert_array_equal(tau, want)


def test_terms_built_for_another_model_are_refused(dongxu):
    """terms= checked against the model: m, the parameter columns p, the split form's c1, c2
    entries (nv) and the χ1-term's n_base, each named in a ModelError."""
    ref, p = _ref(), 10 * len(inertial_bodies(dongxu))

    def terms(m=5, cols=p, dist=None):
        groups = [ParameterGroup("all", 0, cols, 0.5)]
        return RobustTerms(ParameterTerms(groups, cols),
                           dist or NormDisturbanceTerm(0.3, 0.1), m, shared_delta=True)

    DongXuRobust(dongxu, ref, 1e-3, terms=terms())  # the right ones: accepted
    for bad, what in ((terms(m=4), r"m \(axes of u\): 4 \(this model: 5\)"),
                      (terms(cols=p - 10), rf"parameter columns p: {p - 10} \(this model: {p}\)"),
                      (terms(dist=NormDisturbanceTerm(0.3, 0.1, n_base=4)),
                       r"n_base of the χ1-term: 4 \(this model: 3\)"),
                      (terms(dist=AxisDisturbanceTerms(np.ones(5), np.ones(5), 5)),
                       r"c1, c2 entries \(nv\): 5 \(this model: 6\)"),
                      (terms(dist=AxisDisturbanceTerms(np.ones(6), np.ones(6), 4)),
                       r"disturbance axes m: 4 \(this model: 5\)")):
        with pytest.raises(mmrbd.ModelError, match="built for another model.*" + what):
            DongXuRobust(dongxu, ref, 1e-3, terms=bad)


def test_robust_term_inputs_are_checked():
    """ParameterGroup's start/stop/ρ and the disturbance bounds c1, c2: mmrbd errors naming
    the argument, not raw TypeErrors or silently negative bounds."""
    for kw, what in (({"rho": "x"}, "ParameterGroup.rho"), ({"rho": -1.0}, "ParameterGroup.rho"),
                     ({"start": "a"}, "ParameterGroup.start"), ({"stop": 0}, "ParameterGroup.stop"),
                     ({"start": 5, "stop": 5}, "start < stop")):
        with pytest.raises(mmrbd.MmrbdError, match=what):
            ParameterGroup(**{"name": "g", "start": 0, "stop": 10, "rho": 1.0, **kw})
    for c1, c2, what in ((-1.0, 0.0, "c1"), (0.0, -0.5, "c2"), ("x", 0.0, "c1")):
        with pytest.raises(mmrbd.ConfigurationError, match=what):
            NormDisturbanceTerm(c1, c2)
    with pytest.raises(mmrbd.ConfigurationError, match="n_base"):
        NormDisturbanceTerm(0.1, 0.1, n_base=2)
    for c1, c2, what in ((-np.ones(6), np.ones(6), "c1"), (np.ones(6), [0, 0, -1, 0, 0, 0], "c2"),
                         (1.0, np.ones(6), "c1"), (np.ones(6), "x", "c2"),
                         (np.ones(6), np.ones(5), "c2")):
        with pytest.raises((mmrbd.ConfigurationError, mmrbd.ShapeError), match=what):
            AxisDisturbanceTerms(c1, c2, 5)


def test_split_form_input_errors(dongxu):
    with pytest.raises(mmrbd.UnknownNameError, match="link2"):
        DongXuRobust(dongxu, _ref(), 1e-3, form="split", rho_bodies={"elbow": 0.1})
    with pytest.raises(mmrbd.ModelError, match="rho_bodies"):
        DongXuRobust(dongxu, _ref(), 1e-3, form="split", rho=1.0)
    with pytest.raises(mmrbd.ModelError, match="form='split'"):
        DongXuRobust(dongxu, _ref(), 1e-3, rho_bodies={"link2": 0.1})
    with pytest.raises(mmrbd.ModelError, match="per-coordinate"):
        DongXuRobust(dongxu, _ref(), 1e-3, c1=np.ones(6))
    with pytest.raises(mmrbd.ModelError, match="'paper' or 'split'"):
        DongXuRobust(dongxu, _ref(), 1e-3, form="matrix")
    with pytest.raises(mmrbd.ConfigurationError, match="chain_origin"):
        mmrbd.run_scenario("dongxu", duration=0.01, chain_origin="middle")


@pytest.mark.parametrize(("robust", "baseline", "limit", "factor"),
                         [("dongxu", "dongxu-ct", 1e-2, 5.0),
                          ("dongxu-friction", "dongxu-friction-ct", 5e-2, 2.0)])
def test_robust_law_beats_computed_torque_by_the_required_factor(robust, baseline, limit,
                                                                  factor):
    """The issue's targets, 30 s at 1 kHz: max ‖q − q*‖ over the last 2 s."""
    tails = {}
    for name in (robust, baseline):
        res = mmrbd.run_scenario(name)
        n = np.linalg.norm(mmrbd.metrics.tracking_error(res), axis=1)
        tails[name] = n[res.t >= res.t[-1] - 2.0].max()
        assert np.abs(np.diff(res.tau[res.t >= res.t[-1] - 5.0], axis=0)).mean() < 0.1
    assert tails[robust] <= limit
    assert tails[baseline] >= factor * tails[robust]


def test_parameter_bound_ratio(dongxu):
    plant = dongxu.with_parameters(masses={"link2": 1.15, "link3": 1.2})
    a = parameter_vector(plant, inertial_bodies(dongxu))
    ctrl, rho_bodies = _split_controller(dongxu, plant)
    assert set(k for k, r in rho_bodies.items() if r > 0) == {"link2", "link3"}
    assert ctrl.parameter_bound_ratio(a) == pytest.approx(1.0)  # ρ_k = ‖a_k − a0_k‖ exactly
    heavier = parameter_vector(dongxu.with_parameters(masses={"link2": 1.3}), inertial_bodies(
        dongxu))
    assert ctrl.parameter_bound_ratio(heavier) == pytest.approx(2.0)  # 30 % against 15 %
    base_off = parameter_vector(dongxu.with_parameters(masses={"base_link": 1.01}),
                                inertial_bodies(dongxu))
    assert ctrl.parameter_bound_ratio(base_off) == math.inf  # no ρ_k for the chassis
    paper = DongXuRobust(dongxu, _ref(), 1e-3, rho=2.0 * float(np.linalg.norm(a - ctrl.a0)))
    assert paper.parameter_bound_ratio(a) == pytest.approx(0.5)


def test_dongxu_figures_show_velocity_errors_and_v(tmp_path):
    """Figs. 2-3 of the paper plot q − q* and q̇ − q̇*: the logged q̇ is the plant's S(q) ν and
    q̇* the derivative of q*; plot_result writes them and V(t)."""
    from mmrbd.plots import plot_result

    res = mmrbd.run_scenario("dongxu", duration=1.0)
    robot = mmrbd.load_paper_robot("dongxu", geometry=False)
    qd, qd_ref = np.asarray(res.logs["qdot"]), np.asarray(res.logs["qdot_ref"])
    for k in (0, 250, 999):
        np.testing.assert_allclose(qd[k], robot.velocity(res.q[k], res.nu[k]), atol=1e-12)
    fd = np.gradient(res.y_ref, res.t, axis=0)
    np.testing.assert_allclose(qd_ref[5:-5], fd[5:-5], atol=1e-5)
    names = {p.name for p in plot_result(res, tmp_path)}
    assert {"errors.png", "velocity_errors.png", "lyapunov.png", "inputs.png"} <= names


@pytest.mark.parametrize("chain", [ThetaChain(), ThetaChain(origin=(0.3, -1.2))],
                         ids=["theta", "theta-shifted"])
def test_theta_chain_closed_forms_equal_the_generic_maps(chain):
    """ThetaChain's closed-form maps and reference against ChainedForm's generic path
    (φ2, f, ḟ, φ̇2 and a 2 × 2 solve), which the kinematics tests check by finite differences."""
    from mmrbd.controllers.chained import ChainedForm

    rng = np.random.default_rng(38)
    for _ in range(50):
        qI, nuI, nud = rng.uniform(-3, 3, 3), rng.standard_normal(2), rng.standard_normal(2)
        for fast, generic in ((chain.maps(qI, nuI), ChainedForm.maps(chain, qI, nuI)),
                              (chain.reference(qI, nuI, nud),
                               ChainedForm.reference(chain, qI, nuI, nud))):
            for a, b in zip(fast, generic, strict=True):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
        _, u, Om, Omd = chain.maps(qI, nuI)
        np.testing.assert_allclose(Om, chain.omega(qI), atol=1e-13)
        np.testing.assert_allclose(Omd, chain.omega_dot(qI, nuI), atol=1e-13)
        np.testing.assert_allclose(u, np.linalg.solve(chain.phi2(qI), nuI), atol=1e-13)


def test_nominal_torque_from_two_rnea(dongxu):
    """SlotineLiRegressor.torque = M ξ̇ + C(q, q̇) ξ + G (Pinocchio's M, Christoffel C, G) and
    = Y a0: the certainty-equivalence path that skips the regressor."""
    from mmrbd.regressor import SlotineLiRegressor

    reg = SlotineLiRegressor(dongxu)
    a0 = parameter_vector(dongxu)
    rng = np.random.default_rng(39)
    for _ in range(10):
        q, _ = random_state(dongxu, rng)
        v, xi, xid = (rng.standard_normal(dongxu.nv) for _ in range(3))
        ref = dongxu.mass_matrix(q) @ xid + dongxu.coriolis_matrix(q, v) @ xi + dongxu.gravity(q)
        tol = 1e-10 * max(1.0, np.abs(ref).max())
        np.testing.assert_allclose(reg.torque(q, v, xi, xid), ref, atol=tol)
        np.testing.assert_allclose(reg(q, v, xi, xid) @ a0, ref, atol=tol)


def test_held_guard_stays_near_the_per_step_guard():
    """guard_period = 10 ms against the guard evaluated every step (guard_period = 0): the
    same run to 1e-4, δ within 15 % and above 1.2 δ_c at every step; a bad period is
    refused."""
    from mmrbd.faults import simulate_with_faults
    from mmrbd.scenarios import scenario

    runs = {}
    for period in (0.0, 0.01):
        setup = scenario("dongxu-friction").build(duration=1.5)
        setup.controller.guard_period = period
        runs[period] = simulate_with_faults(setup, progress=False)
    exact, held = runs[0.0], runs[0.01]
    assert np.abs(exact.q - held.q).max() < 1e-4
    np.testing.assert_allclose(held.delta, exact.delta, rtol=0.15)
    # the held δ never came near the held loop's stability limit δ_c of the current state
    # (evaluated every step in the other run, 1e-4 away): 1.25 at each evaluation
    assert np.all(held.delta > 1.2 * exact.delta_c)
    with pytest.raises(mmrbd.ModelError, match="guard_period"):
        DongXuRobust(mmrbd.load_paper_robot("dongxu", geometry=False), _ref(), 1e-3,
                     guard_period=-1.0)


def test_computed_torque_against_its_formula(dongxu):
    """ComputedTorque on the differential drive: τ = B̄⁻¹ (M̄ ν̇_d + C̄ ν + Ḡ) with ν̇_d from the
    look-ahead point, rebuilt here from robot.reduced and a numpy solve of T."""
    from mmrbd.controllers.computed_torque import ComputedTorque

    ref = _ref()
    L, kp, kd = 0.2, np.array([4.0, 5.0, 6.0, 7.0, 8.0]), np.array([3.0, 2.0, 1.0, 2.0, 3.0])
    ctrl = ComputedTorque(dongxu, ref, kp=kp, kd=kd, lookahead=L)
    rng = np.random.default_rng(41)

    def point(q, nu):
        c, s = math.cos(q[2]), math.sin(q[2])
        T = np.array([[c, -L * s], [s, L * c]])
        Td = nu[1] * np.array([[-s, -L * c], [c, -L * s]])
        return np.array([q[0] + L * c, q[1] + L * s]), T, Td

    for k in range(5):
        t = 0.7 * k
        q, nu = random_state(dongxu, rng)
        r = ref(t)
        p, T, Td = point(q, nu)
        ps, Ts, Tds = point(r.q, r.nu)
        acc = (Ts @ r.nudot[:2] + Tds @ r.nu[:2] + kd[:2] * (Ts @ r.nu[:2] - T @ nu[:2])
               + kp[:2] * (ps - p))
        nud = np.concatenate((np.linalg.solve(T, acc - Td @ nu[:2]),
                              r.nudot[2:] + kd[2:] * (r.nu[2:] - nu[2:])
                              + kp[2:] * (r.q[3:] - q[3:])))
        red = dongxu.reduced(q, nu)
        want = np.linalg.solve(red.B, red.M @ nud + red.C @ nu + red.G)
        np.testing.assert_allclose(ctrl(t, q, nu), want, rtol=1e-10, atol=1e-10)


def test_lyapunov_bound_along_a_run():
    """Dong–Xu's V̇ ≤ −μ2 p² − (μ3/k1) e3² − e_IIᵀ K_II e_II − ũᵀ Kp ũ + (ρ + 1) δ along a
    continuous run of the paper's form on the friction scenario (plant masses and friction
    inside ρ, c1, c2): V's finite difference over each 1 ms step against the bound's mean.
    Unguarded (δ(t) = e^{−t/2} as printed, the RK4 step small enough for it), so the budget
    (ρ + 1) δ is tight enough that the run breaks the bound without the robust terms."""
    from mmrbd.faults import simulate_with_faults
    from mmrbd.scenarios import scenario

    setup = scenario("dongxu-friction").build(duration=2.0, form="paper", continuous=True)
    c = setup.controller
    c.step_guard = False
    res = simulate_with_faults(setup, progress=False)
    assert setup.meta["param_error_norm"] * 1.1 == pytest.approx(c.rho)
    V, t = np.asarray(res.logs["V"]), res.t
    p, e, ut = (np.asarray(res.logs[k]) for k in ("p", "e_chain", "u_tilde"))
    eII = res.q[:, 3:] - np.asarray(res.logs["q_ref"])[:, 3:]
    g = c.g
    bound = (-g.mu2 * p**2 - g.mu3 / g.k1 * e[:, 2] ** 2 - (c.K_II * eII**2).sum(axis=1)
             - (c.Kp * ut**2).sum(axis=1) + (c.rho + 1.0) * np.asarray(res.logs["delta"]))
    vdot = np.diff(V) / np.diff(t)
    assert np.all(vdot <= 0.5 * (bound[:-1] + bound[1:]))
    assert V[-1] < 0.1 * V[0]
