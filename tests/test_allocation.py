"""QP input allocation under effort limits, and the simulator's saturation report."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import lsq_linear

import mmrbd
import mmrbd.allocation
from mmrbd.allocation import InputAllocator, allocate


def test_unbounded_allocation_is_the_regularised_pseudo_inverse():
    rng = np.random.default_rng(40)
    B = rng.standard_normal((4, 5))
    w = rng.standard_normal(4)
    eps = 1e-3
    a = allocate(B, w, np.full(5, np.inf), eps)
    np.testing.assert_allclose(a.tau, np.linalg.solve(B.T @ B + eps * np.eye(5), B.T @ w),
                               atol=1e-12)
    assert not a.any_saturated


def test_bounded_allocation_against_bounded_least_squares_and_brute_force():
    rng = np.random.default_rng(41)
    eps = 1e-4
    for _ in range(30):
        B = rng.standard_normal((3, 3))
        w = 5.0 * rng.standard_normal(3)
        lim = rng.uniform(0.2, 1.5, 3)
        a = allocate(B, w, lim, eps)
        assert np.all(np.abs(a.tau) <= lim + 1e-12)
        # independent solver: scipy's bounded least squares on [B; √ε I] τ ≈ [w; 0]
        ref = lsq_linear(np.vstack([B, np.sqrt(eps) * np.eye(3)]), np.r_[w, np.zeros(3)],
                         bounds=(-lim, lim), method="bvls", tol=1e-12).x
        np.testing.assert_allclose(a.tau, ref, atol=1e-6)

        # brute force: the optimum over every face of the box (free coordinates solved exactly)
        def cost(tau, B=B, w=w):
            return np.sum((B @ tau - w) ** 2) + eps * tau @ tau

        best = np.inf
        for pattern in itertools.product((-1, 0, 1), repeat=3):
            fixed = np.array(pattern)
            tau = fixed * lim
            free = fixed == 0
            if free.any():
                Bf, r = B[:, free], w - B[:, ~free] @ tau[~free]
                tau[free] = np.linalg.solve(Bf.T @ Bf + eps * np.eye(free.sum()), Bf.T @ r)
                if np.any(np.abs(tau[free]) > lim[free]):
                    continue
            best = min(best, cost(tau))
        assert cost(a.tau) <= best + 1e-9


def test_allocator_uses_urdf_effort_limits(dongxu):
    alloc = InputAllocator(dongxu)
    np.testing.assert_array_equal(alloc.limits, [40, 40, 50, 80, 40])
    q = dongxu.neutral()
    big = np.array([1000.0, 0, 0, 0, 0])  # more forward force than 2 × 40 N m / R can give
    a = alloc(q, big)
    assert a.saturated[:2].all() and abs(a.tau[0]) == pytest.approx(40.0)
    with pytest.raises(mmrbd.UnknownNameError, match="unknown input 'elbow'"):
        InputAllocator(dongxu, limits={"elbow": 3.0})
    with pytest.raises(mmrbd.ConfigurationError, match="limits must be > 0"):
        allocate(np.eye(2), np.zeros(2), np.array([1.0, 0.0]))


def test_simulator_reports_saturation_without_clamping(dongxu):
    tau = np.array([45.0, 10.0, 0.0, 0.0, 0.0])  # wheel_right over its 40 N m limit
    res = mmrbd.simulate(dongxu, lambda t, q, nu: tau, dongxu.neutral(), np.zeros(5), 0.2, 1e-3)
    rep = res.meta["input_saturation"]["wheel_right"]
    assert rep["fraction_over_limit"] == 1.0 and rep["limit"] == 40.0
    assert res.meta["inputs_over_limit"] == ["wheel_right"]
    assert np.all(res.tau[:, 0] == 45.0)  # the plant got what was asked: nothing clamped


def test_residual_and_saturation_flags_against_the_reference_solution():
    """residual = B̄ τ − w computed here; saturated = exactly the inputs the independent
    bounded least squares puts on a bound (the others strictly inside)."""
    rng = np.random.default_rng(42)
    eps = 1e-4
    n_mixed = 0
    for _ in range(20):
        B = rng.standard_normal((3, 3))
        w = 3.0 * rng.standard_normal(3)
        lim = rng.uniform(0.5, 1.5, 3)
        a = allocate(B, w, lim, eps)
        np.testing.assert_allclose(a.residual, B @ a.tau - w, atol=1e-12)
        ref = lsq_linear(np.vstack([B, np.sqrt(eps) * np.eye(3)]), np.r_[w, np.zeros(3)],
                         bounds=(-lim, lim), method="bvls", tol=1e-12).x
        at_bound = np.abs(ref) >= lim * (1 - 1e-7)
        assert a.saturated.dtype == bool
        np.testing.assert_array_equal(a.saturated, at_bound)
        assert a.any_saturated == bool(at_bound.any())
        n_mixed += bool(at_bound.any() and not at_bound.all())
    assert n_mixed >= 3  # the draws do exercise "some saturated, some not"
    # the unbounded path too: residual, no flags (a bool array)
    a = allocate(B, w, np.full(3, np.inf), eps)
    np.testing.assert_allclose(a.residual, B @ a.tau - w, atol=1e-12)
    assert a.saturated.dtype == bool and not a.saturated.any()


def test_eps_zero_is_the_minimum_norm_least_squares_solution():
    """Rank-deficient B̄ (3 × 5), ε = 0, no limits: τ = B̄⁺ w (Moore–Penrose, numpy's pinv)."""
    rng = np.random.default_rng(43)
    B = rng.standard_normal((3, 5))
    w = rng.standard_normal(3)
    a = allocate(B, w, np.full(5, np.inf), eps=0.0)
    np.testing.assert_allclose(a.tau, np.linalg.pinv(B) @ w, atol=1e-12)
    np.testing.assert_allclose(a.residual, 0.0, atol=1e-12)  # full row rank: exact


def test_default_regularisation_is_small():
    """allocate's and InputAllocator's default ε = 1e-6: an achievable force is produced to
    within ε-sized error (ε = 1 would leave a residual of order |w|)."""
    rng = np.random.default_rng(44)
    B = rng.standard_normal((4, 4))
    w = rng.standard_normal(4)
    a = allocate(B, w, np.full(4, np.inf))
    ref = np.linalg.solve(B.T @ B + 1e-6 * np.eye(4), B.T @ w)
    np.testing.assert_allclose(a.tau, ref, atol=1e-12)


def test_allocator_produces_an_achievable_force_and_takes_infinite_limits(dongxu):
    q = dongxu.neutral() + np.array([0.3, -0.2, 0.4, 0.1, 0.2, -0.3])
    Bbar = dongxu.null_space(q).T @ dongxu.input_matrix(q)
    tau_ok = np.array([3.0, -2.0, 1.0, 0.5, -0.5])  # well inside the limits
    a = InputAllocator(dongxu)(q, Bbar @ tau_ok)
    np.testing.assert_allclose(a.tau, tau_ok, atol=1e-5)
    assert not a.any_saturated
    free = InputAllocator(dongxu, limits={"joint3": np.inf})
    assert free.limits[4] == np.inf and free.limits[3] == 80.0
    big = InputAllocator(dongxu, limits=[40.0, 40.0, np.inf, np.inf, np.inf])
    np.testing.assert_array_equal(big.limits, [40, 40, np.inf, np.inf, np.inf])
    with pytest.raises(mmrbd.ShapeError, match=r"limits must have shape \(2,\), received"):
        allocate(np.eye(2), np.zeros(2), [1.0, 1.0, 1.0])


def test_solver_failure_and_overshoot_are_handled(monkeypatch):
    import qpsolvers

    B, w, lim = np.eye(2), np.array([5.0, -5.0]), np.array([1.0, 2.0])
    monkeypatch.setattr(qpsolvers, "solve_qp", lambda *a, **k: np.array([1.0 + 1e-7, -2 - 1e-7]))
    a = allocate(B, w, lim)  # the solver's tolerance-sized overshoot is clipped to the box
    np.testing.assert_array_equal(a.tau, [1.0, -2.0])
    assert a.saturated.all()
    for bad in (None, np.array([np.nan, 0.0])):
        monkeypatch.setattr(qpsolvers, "solve_qp", lambda *a, bad=bad, **k: bad)
        with pytest.raises(mmrbd.allocation.AllocationError,
                           match=r"the daqp QP solver found no solution \(w = \[5.0, -5.0\]\)"):
            allocate(B, w, lim)


def test_missing_qpsolvers_says_how_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "qpsolvers", None)  # import fails
    with pytest.raises(mmrbd.allocation.AllocationError,
                       match=r"qpsolvers is not installed: pip install 'qpsolvers\[daqp\]'"):
        allocate(np.eye(2), np.zeros(2), np.ones(2))
