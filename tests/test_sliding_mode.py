"""Boundary-layer sliding-mode baseline: the s-dynamics against the plant (one step, exact
model), the switching gain as a bound on the model error, the boundary layer's Lipschitz
bound and the sampling guard, bad input, and a short closed-loop run."""

import numpy as np
import pytest
import scipy.linalg

from mmrbd.controllers.dongxu import chained_dynamics
from mmrbd.controllers.gains import rho_bodies
from mmrbd.controllers.sliding_mode import SlidingMode, boundary_layer, sliding_mode_scenario
from mmrbd.errors import ConfigurationError, MmrbdError, ShapeError, UnknownNameError
from mmrbd.reduced import reduced_acceleration
from mmrbd.regressor import (
    inertial_bodies,
    link_bodies,
    parameter_vector,
    slotine_li_regressor,
)
from mmrbd.scenarios.runner import build_setup, run_scenario


@pytest.fixture(scope="module")
def exact():
    """The CT law of ``dongxu-ct`` with the plant equal to the nominal model (no friction)."""
    setup = build_setup("dongxu-ct", duration=0.1, plant_masses={})
    return setup


def _state(setup):
    rng = np.random.default_rng(3)
    q = setup.q0 + 0.05 * rng.standard_normal(setup.q0.size)
    nu = np.array([0.3, 0.2, 0.4, -0.3, 0.5])[: setup.plant.n_reduced]
    return 0.7, q, nu, np.array([0.1])


def _law(setup, phi=0.05, margin=0.0):
    inner = setup.controller
    return SlidingMode(inner, rho_bodies(inner.model, 0.2), c1=0.4, c2=0.3, phi=phi,
                       sampling_margin=margin)


def test_sliding_variable_dynamics_match_the_plant(exact):
    """Exact model, no disturbance: M2 ṡ = −(Kp + C2) s − Λ − k ∘ sat(s/φ), with ṡ from
    central differences of s along the PLANT's motion under the law's τ (held), and M2, C2
    from the projected dynamics of the plant."""
    plant, law = exact.plant, _law(exact, phi=[0.5, 0.5, 1.0, 0.2, 0.2])
    t, q, nu, xc = _state(exact)
    tau, pdot = law.evaluate(t, q, nu, xc)
    lg = law.log()
    s, k, phi = lg["s"], lg["k_switch"], lg["phi"]
    assert np.any(np.abs(s) > phi) and np.any(np.abs(s) < phi)  # both sides of the layer
    nud = reduced_acceleration(plant, q, nu, tau)
    qd = plant.velocity(q, nu)
    h, sh = 1e-6, []
    for sg in (1.0, -1.0):
        law.evaluate(t + sg * h, q + sg * h * qd, nu + sg * h * nud, xc + sg * h * pdot)
        sh.append(law.log()["s"])
    sdot = (sh[0] - sh[1]) / (2 * h)
    M2, C2 = chained_dynamics(plant, law.inner.chain, q, nu)[:2]
    g = law.inner.g
    e1, e2, e3 = lg["e_chain"]
    z3 = law.inner.chain.maps(q[:3], nu[:2])[0][2]
    Lam = np.concatenate(([g.mu1 * e1 + e2 * z3, e3 / g.k1], q[3:] - lg["q_ref"][3:]))
    sw = k * np.clip(s / phi, -1, 1)
    lhs = M2 @ sdot
    rhs = -(np.diag(law.inner.Kp) + C2) @ s - Lam - sw
    assert np.linalg.norm(sw) > 0.1 * np.linalg.norm(rhs)  # the switching term matters
    np.testing.assert_allclose(lhs, rhs, atol=1e-5 * np.linalg.norm(rhs))


def _omega(chain, q, nu):
    Om, Omd = np.zeros((6, 5)), np.zeros((6, 5))
    Om[:3, :2], Omd[:3, :2] = chain.omega(q[:3]), chain.omega_dot(q[:3], nu[:2])
    Om[3:, 2:] = np.eye(3)
    return Om, Omd


def test_switching_gain_is_the_tight_bound_on_the_model_error(exact):
    """k_i = Σ_k ρ_k ‖(Y2k)_i‖ + Σ_j |Ω_ji| (c1 + c2 |q̇_j|), with Y2 = Ωᵀ Y(q, q̇, Ωη, Ω̇η + Ωη̇)
    rebuilt here from the public regressor (Y2 a0 checked against the projected dynamics) and
    ρ_k the stated 20 % of each body's links; and k bounds |Y2 (a − a0)| for plants inside the
    ball (masses and inertias of every body scaled by 0.85 and 1.15, as the difference of two
    models' reduced torques, no regressor)."""
    law = _law(exact)
    t, q, nu, xc = _state(exact)
    law.evaluate(t, q, nu, xc)
    lg = law.log()
    nominal, chain = law.model, law.inner.chain
    Om, Omd = _omega(chain, q, nu)
    qdot = exact.plant.velocity(q, nu)
    eta, eta_dot = lg["eta"], lg["eta_dot"]
    Y2 = Om.T @ slotine_li_regressor(nominal, q, qdot, Om @ eta, Omd @ eta + Om @ eta_dot)
    M2, C2, G2, _ = chained_dynamics(nominal, chain, q, nu)
    a0 = parameter_vector(nominal)
    np.testing.assert_allclose(Y2 @ a0, M2 @ eta_dot + C2 @ eta + G2, rtol=0, atol=1e-9)
    carried, rho = link_bodies(nominal), {}
    for link, r in rho_bodies(nominal, 0.2).items():
        rho[carried[link]] = rho.get(carried[link], 0.0) + r
    bodies = inertial_bodies(nominal)
    k_rho = sum(rho.get(j, 0.0) * np.linalg.norm(Y2[:, 10 * b:10 * b + 10], axis=1)
                for b, j in enumerate(bodies))
    k_fric = np.abs(Om).T @ (0.4 + 0.3 * np.abs(qdot))
    np.testing.assert_allclose(lg["k_switch"], k_rho + k_fric, rtol=1e-10)
    for factor in (1.15, 0.85):
        other = nominal.with_parameters(masses={n: factor for n in
                                                ("base_link", "link1", "link2", "link3")})
        d = []
        for rob in (other, nominal):
            M2, C2, G2, _ = chained_dynamics(rob, chain, q, nu)
            d.append(M2 @ eta_dot + C2 @ eta + G2)
        err = np.abs(d[0] - d[1])
        assert np.all(err <= k_rho * (1 + 1e-9))
        assert err.max() > 0.05 * k_rho.max()


def test_boundary_layer_is_lipschitz_with_k_over_phi():
    rng = np.random.default_rng(0)
    k, phi = np.array([2.0, 0.5, 3.0]), np.array([0.1, 0.02, 1.0])
    for _ in range(200):
        s1, s2 = rng.normal(0, 0.5, 3), rng.normal(0, 0.5, 3)
        d = np.abs(boundary_layer(s1, k, phi) - boundary_layer(s2, k, phi))
        assert np.all(d <= k / phi * np.abs(s1 - s2) * (1 + 1e-12) + 1e-15)
    s = 0.5 * phi  # inside the layer the slope is k/φ exactly
    np.testing.assert_allclose(boundary_layer(s, k, phi), k * 0.5)
    np.testing.assert_allclose(boundary_layer(3 * phi, k, phi), k)       # outside: ±k
    np.testing.assert_allclose(boundary_layer(-3 * phi, k, phi), -k)
    with pytest.raises(ConfigurationError, match="phi"):
        boundary_layer(s, k, [0.1, 0.0, 1.0])


def test_sampling_guard_thickens_the_layer_to_the_margin(exact):
    """With a thin layer the guard sets T λmax(Kp + diag(k/φ), M2)/2 = 1/margin (M2 of the
    plant = the nominal model here), and never thins the layer below ``phi``."""
    margin = 1.25
    law = _law(exact, phi=1e-6, margin=margin)
    t, q, nu, xc = _state(exact)
    law.evaluate(t, q, nu, xc, sampled=True)
    k, phi = law.log()["k_switch"], law.log()["phi"]
    M2 = chained_dynamics(exact.plant, law.inner.chain, q, nu)[0]
    lam = scipy.linalg.eigh(np.diag(law.inner.Kp + k / phi), M2, eigvals_only=True)[-1]
    assert law.inner.dt * lam / 2 == pytest.approx(1 / margin, rel=1e-9)
    assert np.all(phi >= 1e-6)
    thick = _law(exact, phi=10.0, margin=margin)
    thick.evaluate(t, q, nu, xc, sampled=True)
    np.testing.assert_array_equal(thick.log()["phi"], 10.0)


def test_bad_input(exact):
    ct = exact.controller
    robust = build_setup("dongxu", duration=0.01).controller
    with pytest.raises(ConfigurationError, match="rho = 0"):
        SlidingMode(robust)
    with pytest.raises(ConfigurationError, match="DongXuRobust"):
        SlidingMode(object())  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="phi"):
        SlidingMode(ct, phi=0.0)
    with pytest.raises(MmrbdError, match="phi"):
        SlidingMode(ct, phi=[0.1, 0.1])
    with pytest.raises(ConfigurationError, match="c1"):
        SlidingMode(ct, c1=-1.0)
    with pytest.raises(ConfigurationError, match="sampling_margin"):
        SlidingMode(ct, sampling_margin=-1.0)
    with pytest.raises(UnknownNameError, match="no_such_link"):
        SlidingMode(ct, rho_bodies={"no_such_link": 1.0})
    with pytest.raises(ConfigurationError, match="rho_bodies"):
        SlidingMode(ct, rho_bodies={"link1": -1.0})


def test_closed_loop_converges_and_rejects_friction_better_than_ct():
    """``dongxu-friction`` (stated bounds: 20 % of the nominal parameters, friction × 1.2),
    2 s, saturated: the arm error falls below 10 % of its start, and below computed torque's
    at the same Kp (the switching term rejects the friction CT leaves as an offset)."""
    kw = dict(duration=2.0, saturate=True)
    res = sliding_mode_scenario("dongxu-friction", **kw)
    ct = run_scenario("dongxu-friction-ct", progress=False, **kw)
    arm, arm_ct = (np.linalg.norm(r.error[:, 3:], axis=1) for r in (res, ct))
    assert arm[-1] < 0.1 * arm[0]
    assert arm[-200:].max() < 0.7 * arm_ct[-200:].max()
    assert res.meta["controller"] == "sliding-mode" and "saturation" in res.meta


@pytest.mark.parametrize("s, k, phi, error, words", [
    ([1.0, 2.0], [1.0, 2.0, 3.0], 0.1, ShapeError, "boundary layer k"),
    ([1.0, 2.0], 1.0, [0.1, 0.1, 0.1], ShapeError, "boundary layer phi"),
    ("12", 1.0, 0.1, ConfigurationError, "boundary layer s"),
    ([1.0, 2.0], "1", 0.1, ConfigurationError, "boundary layer k"),
    ([1.0, 2.0], 1.0, 0.0, ConfigurationError, "boundary layer phi"),
    ([1.0, np.nan], 1.0, 0.1, ConfigurationError, "boundary layer s"),
])
def test_boundary_layer_bad_input_names_the_argument(s, k, phi, error, words):
    with pytest.raises(error, match=words):
        boundary_layer(s, k, phi)
