"""GPI observer, tracking law, clutch, and the GPI controller on the full plant (issue: GPI)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers.clutch import Clutch
from mmrbd.controllers.gpi_observer import GPIObserver, GPIObserverBank
from mmrbd.controllers.gpi_wmm import GPIFlatController, circle_and_sinusoid
from mmrbd.controllers.polynomials import coefficients_from_roots, repeated_root
from mmrbd.controllers.tracking import ChainTracker
from mmrbd.errors import ConfigurationError, ShapeError


@pytest.mark.parametrize("n,p", [(3, 5), (4, 5), (2, 2)])
def test_observer_error_dynamics_have_the_requested_polynomial(n, p):
    obs = GPIObserver(n, p, dt=1e-3, rate=15.0)
    N = n + p
    # characteristic polynomial of A − L Cᵀ is exactly (s + 15)^N
    char = np.poly(obs.error_matrix)[1:]
    np.testing.assert_allclose(char, [math.comb(N, k) * 15.0**k for k in range(1, N + 1)],
                               rtol=1e-9)
    # and the discrete observer's poles are e^{−15 T} (exact discretisation)
    assert np.allclose(np.linalg.eigvals(obs.Phi), math.exp(-15e-3), atol=2e-3)
    np.testing.assert_allclose(np.poly(obs.Phi)[1:],
                               np.poly(np.full(N, math.exp(-15e-3)))[1:], rtol=1e-6, atol=1e-9)


def test_observer_with_explicit_roots():
    roots = [-2.0, -3.0, -4 + 1j, -4 - 1j]
    obs = GPIObserver(2, 2, dt=1e-2, roots=roots)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(obs.error_matrix)),
                               np.sort_complex(roots), atol=1e-8)
    with pytest.raises(mmrbd.ModelError, match="left half-plane"):
        coefficients_from_roots([1.0, -2.0])


def test_observer_recovers_polynomial_disturbance_on_integrator_chain():
    """y''' = u + ξ(t), ξ a quadratic in t (inside the p = 3 Taylor model): the observer
    recovers y, ẏ, ÿ and ξ, ξ', ξ'' to discretisation accuracy."""
    dt, n, p = 1e-3, 3, 3
    obs = GPIObserver(n, p, dt, rate=20.0)

    def xi(t):
        return np.array([0.5 + 0.2 * t - 0.1 * t**2, 0.2 - 0.2 * t, -0.2])

    def u(t):
        return math.sin(t)

    # exact solution of y''' = sin t + 0.5 + 0.2 t − 0.1 t², y(0) = ẏ(0) = ÿ(0) = 0
    def y(t):
        return (math.cos(t) - 1 + t**2 / 2 + 0.5 * t**3 / 6 + 0.2 * t**4 / 24 - 0.1 * t**5 / 60)

    def yd(t):
        return -math.sin(t) + t + 0.5 * t**2 / 2 + 0.2 * t**3 / 6 - 0.1 * t**4 / 12

    def ydd(t):
        return -math.cos(t) + 1 + 0.5 * t + 0.2 * t**2 / 2 - 0.1 * t**3 / 3

    obs.reset(0.0)
    steps = 6000
    for k in range(1, steps + 1):
        # input held over the period: use its mean, as a ZOH plant would see the held value
        obs.update(y(k * dt), u((k - 0.5) * dt))
    T = steps * dt
    np.testing.assert_allclose(obs.y_hat, [y(T), yd(T), ydd(T)], atol=1e-5)
    np.testing.assert_allclose(obs.disturbance, xi(T), atol=1e-3)
    # and the disturbance being estimated is not trivially small
    assert abs(obs.disturbance[0]) > 0.5


def test_observer_bank_steps_like_its_observers_one_by_one():
    """The bank's block product against each observer stepped alone (separate instances),
    with different inputs and measurements per channel; the channels' y_hat are live views."""
    dt, rng = 1e-3, np.random.default_rng(3)
    make = [lambda: GPIObserver(3, 5, dt, rate=15.0), lambda: GPIObserver(2, 2, dt, rate=9.0),
            lambda: GPIObserver(4, 5, dt, rate=15.0)]
    alone, bank = [m() for m in make], GPIObserverBank([m() for m in make])
    y0, d0 = [1.0, -2.0, 0.5], [[0.3], [0.1], [-0.2]]
    for o, y, d in zip(alone, y0, d0):
        o.reset(y, d)
    bank.reset(y0, d0)
    for k in range(200):
        y = [math.sin(0.01 * k) + 1.0, -2.0 + 0.002 * k, 0.5 * math.cos(0.02 * k)]
        bu = rng.normal(size=3).tolist()
        for o, yi, bi in zip(alone, y, bu):
            o.update(yi, bi)
        bank.update(y, bu)
    for o, b in zip(alone, bank.channels):
        np.testing.assert_allclose(b.z, o.z, rtol=1e-12, atol=1e-12 * np.abs(o.z).max())
        assert np.shares_memory(b.y_hat, bank.z)  # a live view of the bank's state
    assert np.abs(alone[2].disturbance).max() > 1e-3  # the inputs moved the estimates
    with pytest.raises(mmrbd.ConfigurationError, match="one dt"):
        GPIObserverBank([GPIObserver(3, 5, 1e-3, rate=15.0), GPIObserver(3, 5, 2e-3, rate=15.0)])


@pytest.mark.parametrize("n", [3, 4])
def test_tracking_law_closed_loop_poles(n):
    tr = ChainTracker(n, rate=0.5)
    np.testing.assert_allclose(np.linalg.eigvals(tr.closed_loop_matrix), -0.5, atol=2e-3)
    np.testing.assert_allclose(np.poly(tr.closed_loop_matrix)[1:], repeated_root(0.5, n))
    roots = [-1.0, -2.0, -3.0][:n] + [-4.0] * (n - 3)
    tr2 = ChainTracker(n, roots=roots)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(tr2.closed_loop_matrix).real),
                               np.sort(roots), atol=1e-8)


def test_tracking_law_on_exact_chain_converges_with_requested_rate():
    """On y''' = v (no disturbance), e(t) ∝ t² e^{−t}: after 20 s |e| ≤ 20² e^{−20} |e0|·c."""
    tr = ChainTracker(3, rate=1.0)
    dt = 1e-3
    z = np.array([1.0, 0.0, 0.0])
    for _ in range(20000):
        v = tr(z, np.zeros(4))
        z = z + dt * np.array([z[1], z[2], v])
    assert abs(z[0]) < 1e-5


def test_clutch():
    c = Clutch(3.0, 8)
    assert c(0.0) == 0.0 and c(3.0) == 1.0 and c(10.0) == 1.0
    assert c(1.5) == pytest.approx(math.sin(math.pi / 4) ** 8)
    ts = np.linspace(0, 3, 301)
    assert np.all(np.diff([c(t) for t in ts]) >= 0)
    with pytest.raises(ValueError):
        Clutch(3.0, 7)


def test_controller_refuses_standstill(gpi):
    ctrl = GPIFlatController(gpi, circle_and_sinusoid(), 1e-3)
    with pytest.raises(mmrbd.ControllerError, match=r"t = 0 s: GPI flat .* \|v\| = 0 m/s"):
        mmrbd.simulate(gpi, ctrl, np.array([15.0, 0, math.pi / 2, 0, 0]), np.zeros(4), 1.0)


def test_controller_needs_the_spring_joint(dongxu):
    with pytest.raises(mmrbd.ModelError, match="2-joint arm"):
        GPIFlatController(dongxu, circle_and_sinusoid(), 1e-3)


@pytest.mark.parametrize("name", ["gpi", "gpi-output"])
def test_gpi_scenario_converges_on_full_plant(name):
    res = mmrbd.run_scenario(name, duration=40.0)
    assert res.y_names == ("x", "y", "F")
    e = np.abs(res.error)
    assert e[0, 0] == pytest.approx(1.0) and e[0, 2] == pytest.approx(0.5)
    tail = res.t >= 35.0
    assert np.all(e[tail, :2] < 2e-4)   # m
    assert np.all(e[tail, 2] < 1e-3)    # rad
    assert np.abs(res.tau).max() < 2.0  # N m
    assert {"x_hat", "phi_hat", "clutch", "tau_a"} <= set(res.logs)
    assert res.clutch[0] == 0.0 and res.clutch[-1] == 1.0


def _wrapped(a):
    """Angles to (−π, π]."""
    return np.angle(np.exp(1j * np.asarray(a)))


def test_output_feedback_rebuilds_theta_and_v_from_the_observers():
    """feedback="output": the θ, v in Δ are atan2(ẏ̂, ẋ̂), √(ẋ̂² + ẏ̂²) of the observers, and on
    a noise-free run they match the plant's heading and speed (the oracle: the simulated
    state). The start heading π/2 + 0.2 is in the second quadrant, so arctan(ẏ/ẋ) without the
    quadrant, or swapped arguments, miss by ≈ π or ≈ 0.4 rad."""
    res = mmrbd.run_scenario("gpi-output", duration=4.0, record_every=20, progress=False)
    k = slice(0, len(res.t) - 1)  # the last row's log is the previous period's
    L = {key: np.asarray(val)[k] for key, val in res.logs.items()}
    th, v = L["theta_used"], L["v_used"]
    # the controller's θ, v are the observers' (logged at the same step)
    # (rtol=0: the measured q[2] differs from atan2(ẏ̂, ẋ̂) by only ≈ 1e-7 rad here)
    xd, yd = L["x_hat"][:, 1], L["y_hat"][:, 1]
    np.testing.assert_allclose(th, np.arctan2(yd, xd), rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, np.hypot(yd, xd), rtol=0, atol=1e-12)
    # ... and they converge to the plant's (heading in the second quadrant: ẋ < 0 < ẏ)
    assert np.all((res.q[k, 2] > math.pi / 2 + 0.1) & (res.q[k, 2] < math.pi)) and np.all(v > 0.9)
    assert np.abs(_wrapped(th - res.q[k, 2])).max() < 1e-5      # rad
    assert np.abs(v - res.nu[k, 0]).max() < 1e-5                 # m/s
    # and it is a different controller from the state-feedback one (same start, same plant)
    state = mmrbd.run_scenario("gpi", duration=4.0, record_every=20, progress=False)
    assert not np.array_equal(state.tau, res.tau)
    assert np.abs(state.tau - res.tau).max() < 1e-3  # N m: both see the same θ, v to 1e-5
    np.testing.assert_array_equal(np.asarray(state.logs["theta_used"])[k], state.q[k, 2])


@pytest.mark.parametrize("name", ["gpi", "gpi-output"])
def test_noise_reaches_every_measured_quantity_including_v(name):
    """noise=σ: the controller's v (and θ) differ from the plant's by seeded white noise of
    std σ (state feedback: σ on v itself; the run repeats to the digit); velocity_noise=0
    leaves v exact."""
    sigma = 1e-3
    res = mmrbd.run_scenario(name, duration=0.5, noise=sigma, record_every=1, progress=False)
    k = slice(1, len(res.t) - 1)
    seen_v, seen_th = (np.asarray(res.logs[key])[k] for key in ("v_used", "theta_used"))
    dv, dth = seen_v - res.nu[k, 0], _wrapped(seen_th - res.q[k, 2])
    if name == "gpi":   # the measured v, θ: σ each (a priori band for 499 draws: ±15 %)
        assert 0.85 * sigma < dv.std() < 1.15 * sigma and abs(dv.mean()) < 0.2 * sigma
        assert 0.85 * sigma < dth.std() < 1.15 * sigma
    else:               # through the observers: filtered, but not exact
        assert np.abs(dv).max() > 1e-6 and np.abs(dth).max() > 1e-6
    again = mmrbd.run_scenario(name, duration=0.5, noise=sigma, record_every=1, progress=False)
    np.testing.assert_array_equal(again.tau, res.tau)
    if name == "gpi":
        exact_v = mmrbd.run_scenario(name, duration=0.5, noise=sigma, velocity_noise=0.0,
                                     record_every=1, progress=False)
        np.testing.assert_array_equal(np.asarray(exact_v.logs["v_used"])[k], exact_v.nu[k, 0])


def test_feedback_option_is_checked(gpi):
    with pytest.raises(mmrbd.UnknownNameError, match="feedback"):
        GPIFlatController(gpi, circle_and_sinusoid(), 1e-3, feedback="observer")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_torques_realise_the_virtual_inputs_on_the_nominal_model(gpi, seed):
    """(43): applied to the nominal model, the controller's τ gives ν̇[:3] = [τa, τb, τc] (the
    oracle: mmrbd's forward dynamics, CRBA + Cholesky, not the controller's RNEA path)."""
    rng = np.random.default_rng(seed)
    ctrl = GPIFlatController(gpi, circle_and_sinusoid(), 1e-3)
    q = np.array([14.0, -0.5, 0.0, 0.0, 0.0]) + rng.normal(0.0, 0.3, 5)
    nu = np.array([1.2, 0.1, 0.0, 0.0]) + rng.normal(0.0, 0.3, 4)
    ctrl(0.0, q, nu)
    ctrl.tau_a = rng.normal()  # the integrated τ̇a state, set so that τa ≠ 0
    tau = ctrl(1e-3, q, nu)
    virtual = ctrl.log()["virtual"]
    assert np.abs(virtual).min() > 1e-3
    nud = mmrbd.reduced_acceleration(gpi, q, nu, tau)
    np.testing.assert_allclose(nud[:3], virtual, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("y0, derivatives, words", [
    ([0.0], [[0.0, 0.0], [0.0, 0.0]], "y0"),
    ([0.0, 0.0], [[0.0, 0.0]], "derivatives"),
    ([0.0, 0.0, 0.0], [[0.0, 0.0]] * 3, "y0"),
])
def test_observer_bank_reset_refuses_a_wrong_number_of_channels(y0, derivatives, words):
    bank = GPIObserverBank([GPIObserver(3, 5, 1e-3, rate=15.0) for _ in range(2)])
    with pytest.raises(ShapeError, match=words):
        bank.reset(y0, derivatives)


@pytest.mark.parametrize("kwargs, words", [({"noise": -0.01}, "noise"),
                                           ({"velocity_noise": -0.01}, "velocity_noise"),
                                           ({"noise": "0.1"}, "noise")])
def test_negative_noise_is_refused_by_name(kwargs, words):
    with pytest.raises(ConfigurationError, match=f"^{words} "):
        mmrbd.run_scenario("gpi", duration=0.01, progress=False, **kwargs)
