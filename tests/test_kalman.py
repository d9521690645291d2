"""LinearKalmanFilter: the decoupled-channel fast path against the textbook recursion."""

from __future__ import annotations

import numpy as np
import pytest

from mmrbd.controllers.kalman import LinearKalmanFilter, discretize
from mmrbd.errors import ConfigurationError, ControllerError, ShapeError


def _textbook(A, B, C, Q, R, x, P, zs, us):
    """The plain recursion written out (dense, inv, Joseph form): (x, P, K) after each
    correct and after each predict."""
    out = []
    for z, u in zip(zs, us):
        K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        x = x + K @ (z - C @ x)
        IKC = np.eye(len(x)) - K @ C
        P = IKC @ P @ IKC.T + K @ R @ K.T
        out.append((x, P, K))
        x = A @ x + B @ u
        P = A @ P @ A.T + Q
        out.append((x, P, K))
    return out


def _channel_model(rng, k=4, nc=3, shuffle=True, unit=None):
    """k chains of nc states (a double-integrator-like chain per channel, different noise
    per channel), each measured by one row (a random row within its channel, or with
    ``unit=j`` the channel's j-th state (ascending index) exactly), the states of the channels
    interleaved by a random permutation."""
    Ac = np.diag(np.ones(nc - 1), 1)
    Ad, Bd = discretize(Ac, np.eye(nc)[:, [nc - 1]], 0.01)
    n = k * nc
    perm = rng.permutation(n) if shuffle else np.arange(n)
    A, B, C, Q = np.zeros((n, n)), np.zeros((n, k)), np.zeros((k, n)), np.zeros((n, n))
    for i in range(k):
        ix = perm[i * nc:(i + 1) * nc]
        A[np.ix_(ix, ix)] = Ad
        B[ix, i] = Bd[:, 0]
        if unit is None:
            C[i, ix] = rng.normal(size=nc)
        else:
            C[i, np.sort(ix)[unit]] = 1.0
        L = rng.normal(size=(nc, nc))
        Q[np.ix_(ix, ix)] = 1e-3 * (L @ L.T + np.eye(nc))
    R = np.diag(rng.uniform(0.01, 0.1, k))
    P0 = np.zeros((n, n))
    for i in range(k):
        ix = perm[i * nc:(i + 1) * nc]
        L = rng.normal(size=(nc, nc))
        P0[np.ix_(ix, ix)] = L @ L.T + np.eye(nc)
    return A, B, C, Q, R, P0


@pytest.mark.parametrize("shuffle, unit", [(False, None), (True, None), (True, 1), (False, 2)])
def test_channel_path_equals_the_textbook_recursion(shuffle, unit):
    """Random rows c, and unit rows e_j (the path that reads P cᵀ = P[:, j] off P)."""
    rng = np.random.default_rng(3)
    A, B, C, Q, R, P0 = _channel_model(rng, shuffle=shuffle, unit=unit)
    n, k = A.shape[0], C.shape[0]
    x0 = rng.normal(size=n)
    zs, us = rng.normal(size=(60, k)), rng.normal(size=(60, k))
    fast = LinearKalmanFilter(A, B, C, Q, R, x0=x0, P0=P0)
    dense = LinearKalmanFilter(A, B, C, Q, R, x0=x0, P0=P0, channels=False)
    assert fast.channels == k and dense.channels == 0
    for (x, P, K), z, u, i in zip(_textbook(A, B, C, Q, R, x0, P0, zs, us),
                                   np.repeat(zs, 2, axis=0), np.repeat(us, 2, axis=0),
                                   range(120)):
        for f in (fast, dense):
            f.correct(z) if i % 2 == 0 else f.predict(u)
            scale = np.abs(P).max()
            np.testing.assert_allclose(f.x, x, rtol=0, atol=1e-12 * np.abs(x).max())
            np.testing.assert_allclose(f.P, P, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(f.K, K, rtol=0, atol=1e-12 * np.abs(K).max())


def test_rigatos_filter_runs_five_channels_like_the_dense_one():
    from mmrbd.controllers.rigatos import extended_model

    A, B, C = extended_model()
    Ad, Bd = discretize(A, B[:, :5], 1e-3)
    Q, R = np.diag(np.linspace(1e-6, 1e-2, 20)), np.diag(np.full(5, 2.5e-7))
    fast = LinearKalmanFilter(Ad, Bd, C, Q, R)
    dense = LinearKalmanFilter(Ad, Bd, C, Q, R, channels=False)
    assert fast.channels == 5
    rng = np.random.default_rng(0)
    for _ in range(300):
        z, u = rng.normal(size=5), rng.normal(size=5)
        for f in (fast, dense):
            f.correct(z)
            f.predict(u)
    # round-off only: 300 steps with gains up to ~1e3 amplify it to ~1e-12 relative
    for a, b in ((fast.x, dense.x), (fast.P, dense.P), (fast.K, dense.K)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * np.abs(b).max())


def test_coupled_models_and_covariances_use_the_dense_recursion():
    rng = np.random.default_rng(1)
    A, B, C, Q, R, P0 = _channel_model(rng)
    n = A.shape[0]
    coupled_A = A.copy()
    coupled_A[0, n - 1] = 1e-3  # couples the channels of states 0 and n − 1 (shuffled: two)
    assert LinearKalmanFilter(coupled_A, B, C, Q, R, P0=P0).channels == 0
    coupled_Q = Q.copy()
    coupled_Q[0, n - 1] = coupled_Q[n - 1, 0] = 1e-5  # correlated process noise
    assert LinearKalmanFilter(A, B, C, coupled_Q, R, P0=P0).channels == 0
    R2 = R.copy()
    R2[0, 1] = R2[1, 0] = 1e-4
    assert LinearKalmanFilter(A, B, C, Q, R2, P0=P0).channels == 0
    C2 = np.vstack([C, C[0]])  # two rows measuring one channel
    assert LinearKalmanFilter(A, B, C2, Q, np.eye(C2.shape[0]), P0=P0).channels == 0
    # a covariance that couples two channels: the filter goes dense and stays correct
    f = LinearKalmanFilter(A, B, C, Q, R, P0=P0)
    assert f.channels == 4
    P1 = P0 + 1e-3 * np.ones((n, n))
    f.P = P1
    assert f.channels == 0
    z, u = rng.normal(size=4), rng.normal(size=4)
    x, P, _ = _textbook(A, B, C, Q, R, f.x, P1, [z], [u])[-1]
    f.correct(z)
    f.predict(u)
    np.testing.assert_allclose(f.x, x, atol=1e-12)
    np.testing.assert_allclose(f.P, P, atol=1e-12)


def test_singular_innovation_is_a_controller_error():
    rng = np.random.default_rng(2)
    A, B, C, Q, _, _ = _channel_model(rng)
    n = A.shape[0]
    f = LinearKalmanFilter(A, B, C, Q, np.zeros((4, 4)), P0=np.zeros((n, n)))
    assert f.channels == 4
    with pytest.raises(ControllerError, match="singular"):
        f.correct(np.zeros(4))


def test_fast_path_covariance_is_read_only_and_whole_assignment_is_checked():
    """On the batched path kf.P is assembled on every get: an element write would be lost, so
    the array is read-only; assigning a whole matrix works (and is shape-checked)."""
    rng = np.random.default_rng(7)
    A, B, C, Q, R, P0 = _channel_model(rng)
    n = A.shape[0]
    f = LinearKalmanFilter(A, B, C, Q, R, P0=P0)
    assert f.channels == 4
    with pytest.raises(ValueError, match="read-only"):
        f.P[0, 0] = 5.0
    P1 = 2.0 * P0
    f.P = P1
    np.testing.assert_array_equal(f.P, P1)
    assert f.channels == 4
    with pytest.raises(ShapeError, match="P"):
        f.P = np.eye(n + 1)
    with pytest.raises(ConfigurationError, match="P"):
        f.P = np.full((n, n), np.nan)


def test_model_matrices_are_read_only_copies_and_whole_assignment_rebuilds_channels():
    """The channel path copies A's and Q's blocks: an in-place write to kf.A would move x with
    the new A and P with the stale block. So A, B, C, Q, R (and the dense P) are read-only
    copies; assigning a whole new matrix re-splits the channels and keeps fast == dense."""
    rng = np.random.default_rng(11)
    A, B, C, Q, R, P0 = _channel_model(rng)
    n, k = A.shape[0], C.shape[0]
    fast = LinearKalmanFilter(A, B, C, Q, R, P0=P0)
    dense = LinearKalmanFilter(A, B, C, Q, R, P0=P0, channels=False)
    A[0, 0] += 1.0  # the caller's array is not aliased
    np.testing.assert_array_equal(fast.A[0, 0], A[0, 0] - 1.0)
    for f in (fast, dense):
        for name in "ABCQRP":
            with pytest.raises(ValueError, match="read-only"):
                getattr(f, name)[0, 0] = 0.5
    A[0, 0] -= 1.0
    i, j = 0, next(s for s in np.flatnonzero(P0[0]) if s != 0)  # inside state 0's channel
    A2 = A.copy()
    A2[i, j] += 0.5
    for f in (fast, dense):
        f.A = A2
    assert fast.channels == k
    with pytest.raises(ShapeError, match="A"):
        fast.A = np.eye(n + 1)
    for _ in range(5):
        z, u = rng.normal(size=k), rng.normal(size=k)
        for f in (fast, dense):
            f.correct(z)
            f.predict(u)
    np.testing.assert_allclose(fast.x, dense.x, rtol=0, atol=1e-12 * np.abs(dense.x).max())
    np.testing.assert_allclose(fast.P, dense.P, rtol=0, atol=1e-12 * np.abs(dense.P).max())
    # the dense filter's P: a copy on assignment, not the caller's array
    P1 = 2.0 * P0
    dense.P = P1
    P1[0, 0] = -1.0
    assert dense.P[0, 0] == 2.0 * P0[0, 0]


@pytest.mark.parametrize("channels", [True, False])
def test_wrong_measurement_or_input_shape_is_a_shape_error(channels):
    """A scalar or (1,) z would broadcast over the k innovations (a wrong estimate, silently);
    a u of the wrong length would be a raw numpy error."""
    rng = np.random.default_rng(5)
    A, B, C, Q, R, P0 = _channel_model(rng)
    f = LinearKalmanFilter(A, B, C, Q, R, P0=P0, channels=channels)
    for z in (0.3, np.array([0.3]), np.zeros(5), np.zeros((4, 1))):
        with pytest.raises(ShapeError, match=r"z \(the measurement.*\(4,\)"):
            f.correct(z)
    for u in (np.zeros(3), np.zeros((4, 1))):
        with pytest.raises(ShapeError, match=r"u \(the input.*\(4,\)"):
            f.predict(u)
    x0 = f.x.copy()
    f.correct(np.zeros(4))  # the right shapes still work
    f.predict(np.zeros(4))
    assert f.x.shape == x0.shape


@pytest.mark.parametrize("k, nc", [(1, 1), (1, 4), (3, 2), (6, 5)])
def test_channel_kernels_equal_the_textbook_recursion_on_random_sizes(k, nc):
    """The compiled batch (correct, predict) over channel counts and sizes the DKF does not
    use (one state per channel, one channel, six of five states), random dense blocks of A
    (not a chain), random rows c, the states interleaved: x, P and K against the textbook."""
    rng = np.random.default_rng(10 * k + nc)
    n = k * nc
    perm = rng.permutation(n)
    A, B, C, Q = np.zeros((n, n)), rng.normal(size=(n, 2)), np.zeros((k, n)), np.zeros((n, n))
    P0 = np.zeros((n, n))
    for i in range(k):
        ix = np.ix_(perm[i * nc:(i + 1) * nc], perm[i * nc:(i + 1) * nc])
        A[ix] = 0.9 * np.eye(nc) + 0.05 * rng.normal(size=(nc, nc))
        C[i, perm[i * nc:(i + 1) * nc]] = rng.normal(size=nc)
        L = rng.normal(size=(nc, nc))
        Q[ix], P0[ix] = 1e-2 * (L @ L.T + np.eye(nc)), L.T @ L + np.eye(nc)
    R = np.diag(rng.uniform(0.01, 0.1, k))
    x0 = rng.normal(size=n)
    zs, us = rng.normal(size=(40, k)), rng.normal(size=(40, 2))
    f = LinearKalmanFilter(A, B, C, Q, R, x0=x0, P0=P0)
    assert f.channels == k
    for i, (x, P, K) in enumerate(_textbook(A, B, C, Q, R, x0, P0, zs, us)):
        f.correct(zs[i // 2]) if i % 2 == 0 else f.predict(us[i // 2])
        for a, b in ((f.x, x), (f.P, P), (f.K, K)):  # round-off (the textbook inverts S)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * np.abs(b).max())


def test_unit_rows_read_the_gain_off_p_exactly():
    """With c = e_j the kernel's products are exact: K's channel block is P[:, j] / (P[j, j]
    + r), x̂ moves by it times z − x̂_j and P by the Joseph correction, to the last bit
    (the numbers of the elementwise formula written out here)."""
    rng = np.random.default_rng(12)
    A, B, C, Q, R, P0 = _channel_model(rng, unit=1)
    f = LinearKalmanFilter(A, B, C, Q, R, x0=rng.normal(size=A.shape[0]), P0=P0)
    z = rng.normal(size=4)
    x, P = f.x.copy(), f.P.copy()
    f.correct(z)
    for i in range(4):
        ix = np.flatnonzero(np.any(P0[np.flatnonzero(C[i])] != 0, axis=0))  # channel i
        j = np.flatnonzero(C[i])[0]
        Pb, jj = P[np.ix_(ix, ix)], int(np.flatnonzero(ix == j)[0])
        s = Pb[jj, jj] + R[i, i]
        Kb = Pb[:, jj] / s
        assert np.array_equal(f.K[ix, i], Kb)
        assert np.array_equal(f.x[ix], x[ix] + Kb * (z[i] - x[j]))
        M = Kb[:, None] * (Kb * (0.5 * s) - Pb[:, jj])[None, :]
        assert np.array_equal(f.P[np.ix_(ix, ix)], Pb + (M.T + M))


def test_estimates_are_new_arrays_and_assignment_is_checked():
    """correct/predict return a new x̂ each call (a caller keeps views of it: the Rigatos log
    does), the P blocks updated in place stay private; assigning x copies and checks it."""
    rng = np.random.default_rng(13)
    A, B, C, Q, R, P0 = _channel_model(rng)
    n = A.shape[0]
    f = LinearKalmanFilter(A, B, C, Q, R, P0=P0)
    post = f.correct(rng.normal(size=4))
    kept, P_got, K_got = post.copy(), f.P, f.K
    P_kept, K_kept = P_got.copy(), K_got.copy()
    prior = f.predict(rng.normal(size=4))
    f.correct(rng.normal(size=4))
    assert prior is not post and np.array_equal(post, kept)
    again = f.correct(rng.normal(size=4))  # two corrects in a row (no predict between)
    kept = again.copy()
    f.correct(rng.normal(size=4))
    assert np.array_equal(again, kept)
    assert np.array_equal(P_got, P_kept) and np.array_equal(K_got, K_kept)  # snapshots
    assert not np.array_equal(f.P, P_kept) and not np.array_equal(f.K, K_kept)
    x1 = rng.normal(size=n)
    f.x = x1
    x1[0] = 99.0
    assert f.x[0] != 99.0
    with pytest.raises(ShapeError, match="x"):
        f.x = np.zeros(n + 1)
    with pytest.raises(ConfigurationError, match="x"):
        f.x = np.full(n, np.nan)


def test_singular_innovation_leaves_the_filter_unchanged():
    rng = np.random.default_rng(14)
    A, B, C, Q, _, _ = _channel_model(rng)
    n = A.shape[0]
    P = np.diag(np.r_[np.zeros(n - 1), 1.0])  # one channel with variance, the others none
    f = LinearKalmanFilter(A, B, C, Q, np.zeros((4, 4)), P0=P)
    assert f.channels == 4
    x, K = f.x.copy(), f.K.copy()
    with pytest.raises(ControllerError, match=r"singular \(channel variances \["):
        f.correct(np.ones(4))
    assert np.array_equal(f.x, x) and np.array_equal(f.K, K) and np.array_equal(f.P, P)


def test_gain_survives_a_switch_to_the_dense_recursion():
    """K is the gain of the last correct, also after a coupling P sends the filter dense."""
    rng = np.random.default_rng(15)
    A, B, C, Q, R, P0 = _channel_model(rng)
    n = A.shape[0]
    f = LinearKalmanFilter(A, B, C, Q, R, P0=P0)
    assert not np.any(f.K)
    f.correct(rng.normal(size=4))
    K = f.K
    f.P = P0 + 1e-3 * np.ones((n, n))
    assert f.channels == 0
    np.testing.assert_array_equal(f.K, K)


@pytest.mark.parametrize("how", ["copy", "deepcopy", "pickle"])
@pytest.mark.parametrize("channels", [True, False])
def test_copies_share_no_state_and_stay_read_only(how, channels):
    """The channel path updates P's blocks and the kernels' scratch in place: a copy (copy,
    deepcopy or pickle) must own them. Stepping the copy leaves the original's x̂, P and K
    alone, and the copy steps exactly like the original would (the same numbers); the model
    matrices stay read-only in the copy."""
    import copy
    import pickle

    rng = np.random.default_rng(23)
    A, B, C, Q, R, P0 = _channel_model(rng)
    k = C.shape[0]
    f = LinearKalmanFilter(A, B, C, Q, R, P0=P0, channels=channels)
    assert f.channels == (k if channels else 0)
    f.correct(rng.normal(size=k))
    dup = {"copy": copy.copy, "deepcopy": copy.deepcopy,
           "pickle": lambda g: pickle.loads(pickle.dumps(g))}[how](f)
    x0, P0f, K0 = f.x.copy(), f.P.copy(), f.K.copy()
    z, u = rng.normal(size=k), rng.normal(size=k)
    dup.predict(u)
    dup.correct(z)
    np.testing.assert_array_equal(f.x, x0)
    np.testing.assert_array_equal(f.P, P0f)
    np.testing.assert_array_equal(f.K, K0)
    f.predict(u)
    f.correct(z)  # the original now takes the same steps: the same numbers as the copy
    np.testing.assert_array_equal(dup.x, f.x)
    np.testing.assert_array_equal(dup.P, f.P)
    np.testing.assert_array_equal(dup.K, f.K)
    assert dup.channels == f.channels
    for name in "ABCQRP":
        with pytest.raises(ValueError, match="read-only"):
            getattr(dup, name)[0, 0] = 0.5
