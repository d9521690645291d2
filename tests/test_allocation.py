"""QP input allocation under effort limits, and the simulator's saturation report."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import lsq_linear

import mmrbd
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
