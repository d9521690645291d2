"""Slotine–Li adaptive baseline: tracking with exact parameters, the Lyapunov function
V_a = V + ½ ãᵀ Γ⁻¹ ã non-increasing (recomputed with the PLANT's M2 and true parameters, not
the controller's), the estimate error bounded by V_a(0), projection, bad input."""

import numpy as np
import pytest

from mmrbd.controllers.adaptive import SlotineLiAdaptive, adaptation_gain, adaptive_scenario
from mmrbd.controllers.dongxu import chained_dynamics
from mmrbd.errors import ConfigurationError
from mmrbd.regressor import parameter_vector
from mmrbd.scenarios.runner import build_setup, run_scenario


def _lyapunov(res, law, plant):
    """V_a(t_k) from the recorded state: the controller's logged V with its nominal ½ ũᵀ M2 ũ
    replaced by the plant's, plus ½ ãᵀ Γ⁻¹ ã with ã = â − a_true."""
    a = parameter_vector(plant, law.inner.bodies)
    chain, out, par = law.inner.chain, [], []
    for k in range(len(res.t)):
        q, nu, ut = res.q[k], res.nu[k], res.logs["u_tilde"][k]
        M2p = chained_dynamics(plant, chain, q, nu)[0]
        M2n = chained_dynamics(law.model, chain, q, nu)[0]
        at = res.logs["a_hat"][k] - a
        par.append(0.5 * at @ (at / law.Gamma))
        out.append(res.logs["V"][k] + 0.5 * ut @ (M2p - M2n) @ ut + par[-1])
    return np.array(out), np.array(par)


@pytest.fixture(scope="module")
def continuous_run():
    """1 s, continuous mode (the law's state [p, â] integrated by RK4 with the plant), the
    scenario's 15–20 % mass errors, no friction or disturbance, â(0) = a0 ≠ a."""
    setup = build_setup("dongxu-ct", duration=1.0, continuous=True)
    law = SlotineLiAdaptive(setup.controller, gamma=1.0)
    setup.controller = law
    return run_scenario(setup), law, setup.plant


def test_lyapunov_function_does_not_increase(continuous_run):
    res, law, plant = continuous_run
    V, par = _lyapunov(res, law, plant)
    assert np.diff(V).max() <= 1e-9 * V[0]
    assert V[-1] < 0.8 * V[0]
    # the adaptation does something: the parameter term grows from its start value
    assert par[-1] > 10 * par[0]


def test_parameter_error_bounded_by_the_initial_lyapunov_value(continuous_run):
    res, law, plant = continuous_run
    V, par = _lyapunov(res, law, plant)
    assert np.all(par <= V[0] * (1 + 1e-9))


def test_tracks_with_exact_initial_parameters():
    """Plant = nominal, â(0) = a, no disturbance: the arm joints (K_II = 5/s) converge, and
    the whole error (the chained base converges slowly, in ≫ 4 s) stays within 10 % of the
    exact computed torque's at every sample: the adaptation (driven by the transient ũ) does
    not spoil what the exact model achieves."""
    kw = dict(duration=4.0, plant_masses={})
    res = adaptive_scenario("dongxu-ct", 0.1, **kw)
    ct = run_scenario("dongxu-ct", **kw)
    arm = np.linalg.norm(res.error[:, 3:], axis=1)
    assert arm[-1] < 0.02 * arm[0]
    e, e_ct = np.linalg.norm(res.error, axis=1), np.linalg.norm(ct.error, axis=1)
    assert np.all(e <= 1.1 * e_ct + 1e-3)


def test_projection_keeps_the_estimate_in_the_ball():
    setup = build_setup("dongxu-ct", duration=0.3)
    radius = 0.05
    ball = {n: radius for n in ("base_link", "link1", "link2", "link3")}
    law = SlotineLiAdaptive(setup.controller, gamma=10.0, ball=ball)
    setup.controller = law
    res = run_scenario(setup)
    d = (res.logs["a_hat"] - law.a0).reshape(len(res.t), -1, 10)
    n = np.linalg.norm(d, axis=2)
    # the chassis' ball also holds the wheels' radius if named; here only base_link: 0.05
    assert n.max() <= radius * (1 + 1e-9)
    assert n.max() >= 0.9 * radius  # the projection was active


def test_bad_input():
    setup = build_setup("dongxu", duration=0.01)  # a robust inner law
    with pytest.raises(ConfigurationError, match="rho = 0"):
        SlotineLiAdaptive(setup.controller, 1.0)
    ct = build_setup("dongxu-ct", duration=0.01).controller
    with pytest.raises(ConfigurationError, match="gamma"):
        SlotineLiAdaptive(ct, -1.0)
    with pytest.raises(ConfigurationError, match="a_init"):
        SlotineLiAdaptive(ct, 1.0, a_init=[1.0, 2.0])
    with pytest.raises(ConfigurationError, match="DongXuRobust"):
        SlotineLiAdaptive(object(), 1.0)  # type: ignore[arg-type]
    g = adaptation_gain(np.arange(20.0), 2.0)
    np.testing.assert_allclose(g[:10], 2.0 * np.sum(np.arange(10.0) ** 2))
    np.testing.assert_allclose(g[10:], 2.0 * np.sum(np.arange(10.0, 20.0) ** 2))
