"""The compiled kernels of the simulator's hot path against numpy oracles written here.

``reduced._project_solve``: (TᵀMT + E) ẇ = Tᵀ(gen − h) by Cholesky, E added to the leading
block, [head, ẇ] written out, LAPACK's info for a matrix that is not positive definite.
``reduced._motion``: S ν, Ṫ w, B τ. ``simulate.rk4_step`` (and the simulator's unchecked
``_rk4_step``): the classical RK4 formulas, bit for bit the numpy expression they replaced (the
same operations in the same order, no fastmath).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmrbd
from mmrbd.reduced import ProjectedDynamics, _motion, _project_solve
from mmrbd.simulate import PlantRHS, _rk4_step, rk4_step

RNG = np.random.default_rng(7)


def _spd(n):
    A = RNG.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


def _basis(nv, m, sparse):
    """A full-rank (nv, m) basis: dense, or shaped like S = blkdiag(S_b, I) (mostly zeros)."""
    if not sparse:
        return RNG.standard_normal((nv, m))
    T = np.zeros((nv, m))
    nb, mb = nv - m + 1, 1  # a base block (nb, 1) and an identity for the rest
    T[:nb, :mb] = RNG.standard_normal((nb, mb))
    T[nb:, mb:] = np.eye(m - mb)
    return T


@pytest.mark.parametrize("sparse", [False, True])
@pytest.mark.parametrize("nv, m, k", [(5, 4, 0), (6, 5, 2), (9, 6, 3), (3, 3, 3), (4, 1, 1),
                                      (49, 48, 5)])
def test_project_solve_is_the_projected_linear_solve(nv, m, k, sparse):
    for _ in range(5):
        M, T = _spd(nv), _basis(nv, m, sparse)
        h, gen, v = RNG.standard_normal(nv), RNG.standard_normal(nv), RNG.standard_normal(nv)
        E = _spd(k) if k else np.zeros((0, 0))
        A = T.T @ M @ T
        A[:k, :k] += E
        wd = np.linalg.solve(A, T.T @ (gen - h))
        out = np.full(nv + m + 2, 7.0)
        assert _project_solve(M, T, h, gen, E, v, out) == 0
        np.testing.assert_allclose(out[nv:nv + m], wd, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(out[:nv], v)
        np.testing.assert_array_equal(out[nv + m:], 7.0)  # nothing written beyond
        alone = np.empty(m)
        assert _project_solve(M, T, h, gen, E, np.zeros(0), alone) == 0
        np.testing.assert_array_equal(alone, out[nv:nv + m])


def test_project_solve_reports_the_first_non_positive_minor():
    T = np.eye(4)
    for order in (1, 2, 4):
        M = np.diag([2.0, 3.0, 4.0, 5.0])
        M[order - 1, order - 1] = -1.0 if order == 1 else 0.0
        if order == 2:  # [[4, 2], [2, 1]] is singular: its minor of order 2 is 0 exactly
            M[:2, :2] = [[4.0, 2.0], [2.0, 1.0]]
        out = np.zeros(4)
        assert _project_solve(M, T, np.zeros(4), np.ones(4), np.zeros((0, 0)), np.zeros(0),
                              out) == order
    # a NaN force passes through to ẇ (as LAPACK's dposv does), it is not an error
    out = np.zeros(4)
    gen = np.array([1.0, math.nan, 0.0, 0.0])
    assert _project_solve(np.eye(4), T, np.zeros(4), gen, np.zeros((0, 0)), np.zeros(0),
                          out) == 0
    assert np.isnan(out[1])


def test_a_mass_matrix_not_positive_definite_is_a_simulation_error():
    robot = mmrbd.load_paper_robot("gpi", geometry=False)
    ev = ProjectedDynamics(robot)
    q, nu = robot.neutral(), np.array([0.1, 0.2, 0.3, 0.4])
    v, gen = ev.applied(q, nu, np.zeros(3))
    with pytest.raises(mmrbd.SimulationError) as info:
        ev.acceleration(q, v, gen, 0.25, extra_mass=-1e6 * np.eye(2))
    assert str(info.value) == ("at t = 0.25 s: reduced mass matrix TᵀMT is not positive "
                               "definite (its leading minor of order 1 is ≤ 0)")
    assert info.value.quantity == "M"


def test_motion_is_the_three_products():
    S, Td, B = RNG.standard_normal((6, 5)), RNG.standard_normal((6, 4)), RNG.standard_normal((6, 3))
    nu, w, tau = RNG.standard_normal(5), RNG.standard_normal(4), RNG.standard_normal(3)
    v, a0, gen = np.empty(6), np.empty(6), np.empty(6)
    _motion(S, Td, B, nu, w, tau, v, a0, gen)
    np.testing.assert_allclose(v, S @ nu, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(a0, Td @ w, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(gen, B @ tau, rtol=1e-14, atol=1e-14)


def _rk4_numpy(f, t, x, h):
    h2 = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + h2, x + h2 * k1)
    k3 = f(t + h2, x + h2 * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6.0 * (k1 + k4 + 2.0 * (k2 + k3))


def test_rk4_step_is_the_numpy_formula_bit_for_bit():
    def f(t, x):
        return np.sin(3.0 * x[::-1]) * np.cos(t) + 0.1 * x * x

    for n in (1, 4, 11):
        x = RNG.standard_normal(n)
        for h in (1e-3, 0.37, 2.5):
            expected = _rk4_numpy(f, 0.3, x, h)
            got = rk4_step(f, 0.3, x, h)
            np.testing.assert_array_equal(got, expected)
            np.testing.assert_array_equal(rk4_step(f, 0.3, x, h, f(0.3, x)), expected)
            np.testing.assert_array_equal(_rk4_step(f, 0.3, x, h), expected)  # the simulator's
    assert rk4_step(f, 0.3, x, 0.1) is not x


def test_the_plant_gives_hooks_fresh_velocities():
    """Each right-hand side evaluation hands the force hooks a new q̇ array (kept arrays stay
    as they were), and its value is the state's S(q) ν."""
    robot = mmrbd.load_paper_robot("gpi", geometry=False)
    kept = []

    def hook(t, q, v):
        kept.append((v, v.copy(), robot.null_space(q) @ x[robot.nq:]))
        return np.zeros(robot.nv)

    plant = PlantRHS(robot, forces=(("friction", hook),))
    for x in (np.r_[robot.neutral(), 0.1, 0.2, 0.3, 0.4], np.r_[robot.neutral() + 0.5, 1, 2, 3, 4]):
        plant(0.0, x)
    assert len(kept) == 2 and kept[0][0] is not kept[1][0]
    for v, copy, expected in kept:
        np.testing.assert_array_equal(v, copy)
        np.testing.assert_allclose(v, expected, atol=1e-15)


def test_rigatos_disturbance_constants_are_read_only():
    """_AMP, _W, _PH are frozen into the compiled _disturbance: an in-place edit would be
    silently ignored by the kernel, so it must raise instead."""
    from mmrbd.scenarios import rigatos as rig

    for const in (rig._AMP, rig._W, rig._PH):
        assert not const.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            const[0] = 1.0
    t = 0.7
    np.testing.assert_allclose(rig.disturbance_force(t),
                               [a * math.sin(w * t + p) for a, w, p in
                                zip([20.0, 15.0, 2.0, 3.0, 1.5], [0.5, 0.4, 0.3, 0.7, 0.6],
                                    [0.0, 1.0 + math.pi / 2, 0.0, 0.0, math.pi / 2])],
                               rtol=1e-15, atol=0)


def test_extra_mass_of_the_wrong_shape_is_a_shape_error():
    """extra_mass is added to the leading (k, k) block of TᵀMT, k ≤ m: a larger or non-square
    matrix is a ShapeError naming it (the kernel would write past its (m, m) scratch); the
    accepted shapes give the projected solve with the block added (numpy oracle)."""
    robot = mmrbd.load_paper_robot("gpi", geometry=False)
    ev = ProjectedDynamics(robot)
    m = robot.n_reduced
    q, nu = robot.neutral(), np.array([0.1, 0.2, 0.3, 0.4])
    v, gen = ev.applied(q, nu, np.array([0.5, -0.2, 0.1]))
    for bad in (np.eye(m + 8), np.eye(m + 1), np.ones((2, 3)), np.ones(m), np.ones((1, 2, 2))):
        with pytest.raises(mmrbd.ShapeError, match="extra_mass") as info:
            ev.acceleration(q, v, gen, extra_mass=bad)
        assert info.value.received == bad.shape
        assert info.value.expected == ((m, m) if bad.ndim == 2 else (-1, -1))
    rd = robot.reduced(q, nu)
    rhs = rd.B @ np.array([0.5, -0.2, 0.1]) - rd.C @ nu - rd.G
    for k in (0, 2, m):
        E = np.zeros((m, m))
        E[:k, :k] = _spd(k) if k else 0.0
        want = np.linalg.solve(rd.M + E, rhs)
        got = ev.acceleration(q, v, gen, extra_mass=[list(r) for r in E[:k, :k]] if k else None)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # the kernel itself never reads or writes past TᵀMT's (m, m) block
    out, out_big = np.zeros(m), np.zeros(m)
    E = _spd(m + 3)
    T = RNG.standard_normal((m + 2, m))
    M, h, g = _spd(m + 2), RNG.standard_normal(m + 2), RNG.standard_normal(m + 2)
    assert _project_solve(M, T, h, g, E[:m, :m].copy(), np.zeros(0), out) == 0
    assert _project_solve(M, T, h, g, E, np.zeros(0), out_big) == 0
    np.testing.assert_array_equal(out_big, out)


def test_the_grounds_extra_mass_is_checked_on_its_first_call(monkeypatch):
    """The simulator takes the linearly implicit mass term from the base's ground_forces hook:
    a wrong shape is a ShapeError on the first call, not a write past TᵀMT."""
    robot = mmrbd.load_paper_robot("gpi", geometry=False)
    calls = []

    def ground(self, q, v, gen):
        calls.append(1)
        return np.eye(robot.n_reduced + 5)

    monkeypatch.setattr(type(robot.base_model), "ground_forces", ground, raising=False)
    rhs = PlantRHS(robot)
    x = np.concatenate([robot.neutral(), np.zeros(robot.n_reduced)])
    with pytest.raises(mmrbd.ShapeError, match="ground's extra mass"):
        rhs(0.0, x)
    assert calls == [1]
