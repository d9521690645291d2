"""A reusable linear discrete-time Kalman filter, and exact discretisation helpers.

Model:  x_{k+1} = A x_k + B u_k + w_k,  z_k = C x_k + r_k,  w ~ N(0, Q), r ~ N(0, R).

Recursion (Rigatos (49)-(50)):
    measurement update:  K = P⁻ Cᵀ (C P⁻ Cᵀ + R)⁻¹,  x̂ = x̂⁻ + K (z − C x̂⁻),  P = (I − K C) P⁻
    time update:         P⁻ ← A P Aᵀ + Q,  x̂⁻ ← A x̂ + B u
(the covariance update is written in Joseph form for numerical symmetry).

Decoupled channels (the fast path, chosen automatically): when the states split into k
channels of equal size n_c that A, Q and P do not couple, each measured by its own row of C
with R diagonal (the derivative-free Kalman filter's five (y, ẏ, d, ḋ) chains), the
covariance is kept as k blocks (k, n_c, n_c) and updated as one batch. Each channel has a
scalar innovation variance s = c P cᵀ + r, so K = P cᵀ / s and the Joseph form expands to

    P ← P − K (P cᵀ)ᵀ − (P cᵀ) Kᵀ + s K Kᵀ = P + (Mᵀ + M),  M = K (½ s K − P cᵀ)ᵀ

(the correction Mᵀ + M exactly symmetric). The same filter as the dense recursion, to
round-off (tested against it).

The channel batch and the state's time update are compiled kernels (:func:`mmrbd._jit.jit`):
one call per :meth:`~LinearKalmanFilter.correct` / :meth:`~LinearKalmanFilter.predict`
instead of ≈ 20 small numpy calls (correct + predict ≈ 14 → ≈ 4 µs on the DKF's five 4 × 4
channels, most of it the calls' dispatch).
The blocks of P are updated in place; x̂ is a new array after each call (a caller may keep it).
With a unit row c = e_j the kernel's products are exact (P cᵀ = P[:, j], c P cᵀ = P[j, j]); the
time update sums in index order without FMA, so it may differ from a BLAS product in the last
digit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.sparse.csgraph import connected_components

from mmrbd._checks import FloatArray, as_array, as_matrix
from mmrbd._jit import jit
from mmrbd.errors import ControllerError, ShapeError

__all__ = ["LinearKalmanFilter", "discretize", "discretize_noise"]


def _frozen(a: FloatArray) -> FloatArray:
    """A read-only float copy of a (never aliasing the caller's array)."""
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


def discretize(A: FloatArray, B: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretisation: A_d = e^{A T}, B_d = ∫₀ᵀ e^{A s} ds B."""
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    E = expm(aug * dt)
    return E[:n, :n], E[:n, n:]


def discretize_noise(A: FloatArray, Qc: FloatArray, dt: float) -> FloatArray:
    """Q_d = ∫₀ᵀ e^{A s} Q_c e^{Aᵀ s} ds for continuous white noise of intensity Q_c (Van Loan)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, Qc, A.T
    E = expm(M * dt)
    Ad_T = E[n:, n:]
    Qd = Ad_T.T @ E[:n, n:]
    return np.asarray(0.5 * (Qd + Qd.T))


@dataclass(frozen=True)
class _Channels:
    """k decoupled channels: ``states`` (k, n_c) their state indices (ascending), channel i
    measured by row i of C; the blocks of A and Q (k, n_c, n_c), the rows c (k, n_c) and r (k,);
    ``k_rows``, ``k_cols`` scatter the blocks' gains into the (n, m) K. Work arrays of the
    kernels: ``Kb`` (k, n_c) the gains of the last correct, ``Pc`` (k, n_c), ``s`` (k,) the
    innovation variances, ``T`` (n_c, n_c)."""

    states: np.ndarray
    A: FloatArray
    Q: FloatArray
    c: FloatArray
    r: FloatArray
    k_rows: np.ndarray
    k_cols: np.ndarray
    Kb: FloatArray
    Pc: FloatArray
    s: FloatArray
    T: FloatArray

    def with_own_scratch(self) -> _Channels:
        """The same channels with copies of the kernels' work arrays (Kb keeps its gains)."""
        return replace(self, Kb=self.Kb.copy(), Pc=self.Pc.copy(), s=self.s.copy(),
                       T=self.T.copy())

    @classmethod
    def find(cls, A: FloatArray, C: FloatArray, Q: FloatArray, R: FloatArray
             ) -> _Channels | None:
        """The channels of (A, C, Q, R), or None when the model does not split into channels
        of equal size with one measurement each and R diagonal."""
        m = C.shape[0]
        if m == 0 or np.any(R - np.diag(np.diag(R))):
            return None
        # undirected graph of the states: A, Q or a shared measurement row couples two
        coupled = (A != 0) | (Q != 0) | (C != 0).T.dot(C != 0)
        k, label = connected_components(coupled, directed=False)
        comp = [np.unique(label[np.flatnonzero(C[i])]) for i in range(m)]
        if k != m or any(c.size != 1 for c in comp) or len({int(c[0]) for c in comp}) != m:
            return None  # a channel without (or with two) measurements, or a row across two
        states = [np.flatnonzero(label == int(c[0])) for c in comp]  # channel i ↔ row i
        if len({s.size for s in states}) != 1:
            return None
        ix = np.array(states)
        blk = (ix[:, :, None], ix[:, None, :])
        rows = np.arange(m)
        nc = ix.shape[1]
        return cls(states=ix, A=A[blk], Q=Q[blk], c=C[rows[:, None], ix], r=R[rows, rows].copy(),
                   k_rows=ix.ravel(), k_cols=np.repeat(rows, nc), Kb=np.zeros((m, nc)),
                   Pc=np.zeros((m, nc)), s=np.zeros(m), T=np.zeros((nc, nc)))

    def blocks(self, P: FloatArray) -> FloatArray | None:
        """P's diagonal blocks (k, n_c, n_c), or None if P couples two channels."""
        ix = self.states
        Pb = P[ix[:, :, None], ix[:, None, :]]
        off = np.array(P, dtype=float, copy=True)
        off[ix[:, :, None], ix[:, None, :]] = 0.0
        return None if np.any(off) else Pb

    def full(self, Pb: FloatArray, n: int) -> FloatArray:
        """The (n, n) matrix with diagonal blocks Pb."""
        P = np.zeros((n, n))
        ix = self.states
        P[ix[:, :, None], ix[:, None, :]] = Pb
        return P


@jit
def _correct_blocks(P: FloatArray, x: FloatArray, z: FloatArray, states: np.ndarray,
                    c: FloatArray, r: FloatArray, Kb: FloatArray, Pc: FloatArray,
                    s: FloatArray, x_out: FloatArray) -> bool:
    """The channels' measurement update (module docstring): P (k, n_c, n_c) in place, Kb the
    gains, x_out = x̂ + K (z − C x̂); False (nothing updated, s filled) if a variance s is 0."""
    k, nc = c.shape
    for i in range(k):  # P cᵀ and s = c P cᵀ + r of every channel first
        si = 0.0
        for a in range(nc):
            pc = 0.0
            for j in range(nc):
                pc += P[i, a, j] * c[i, j]
            Pc[i, a] = pc
            si += c[i, a] * pc
        s[i] = si + r[i]
    for i in range(k):
        if s[i] == 0.0:
            return False
    for i in range(k):
        si, cx = s[i], 0.0
        for a in range(nc):
            cx += c[i, a] * x[states[i, a]]
        e = z[i] - cx  # the innovation z − c x̂ (exact products for a unit row)
        for a in range(nc):
            Kb[i, a] = Pc[i, a] / si
            x_out[states[i, a]] = x[states[i, a]] + Kb[i, a] * e
        half = 0.5 * si
        for a in range(nc):  # P += Mᵀ + M, M[a, b] = K_a (½ s K_b − (P cᵀ)_b)
            for b in range(nc):
                P[i, a, b] += (Kb[i, b] * (Kb[i, a] * half - Pc[i, a])
                               + Kb[i, a] * (Kb[i, b] * half - Pc[i, b]))
    return True


@jit
def _predict_blocks(A: FloatArray, P: FloatArray, Q: FloatArray, T: FloatArray) -> None:
    """P ← A P Aᵀ + Q per channel, in place (A, P, Q (k, n_c, n_c); T (n_c, n_c) scratch)."""
    k, nc = P.shape[0], P.shape[1]
    for i in range(k):
        for a in range(nc):
            for b in range(nc):
                acc = 0.0
                for j in range(nc):
                    acc += A[i, a, j] * P[i, j, b]
                T[a, b] = acc
        for a in range(nc):
            for b in range(nc):
                acc = 0.0
                for j in range(nc):
                    acc += T[a, j] * A[i, b, j]
                P[i, a, b] = acc + Q[i, a, b]


@jit
def _predict_channels(A: FloatArray, x: FloatArray, B: FloatArray, u: FloatArray,
                      Ab: FloatArray, P: FloatArray, Q: FloatArray, T: FloatArray,
                      out: FloatArray) -> None:
    """The time update on the channels in one call: out = A x̂ + B u, and the blocks
    P ← Ab P Abᵀ + Q in place."""
    _predict_blocks(Ab, P, Q, T)
    _affine(A, x, B, u, out)


@jit
def _affine(A: FloatArray, x: FloatArray, B: FloatArray, u: FloatArray, out: FloatArray
            ) -> None:
    """out = A x + B u (n,), each row summed in index order (out must not alias x)."""
    n, m = B.shape
    for i in range(n):
        ax = 0.0
        for j in range(n):
            ax += A[i, j] * x[j]
        bu = 0.0
        for j in range(m):
            bu += B[i, j] * u[j]
        out[i] = ax + bu


class LinearKalmanFilter:
    """Kalman filter on (A, B, C, Q, R); ``x``, ``P`` hold the current (posterior or prior)
    estimate. Call :meth:`correct` with each measurement, then :meth:`predict` with the input
    applied over the next period.

    ``channels=True`` (default) runs decoupled channels as one batch when the model has them
    (module docstring); setting a ``P`` that couples them falls back to the dense recursion.
    """

    def __init__(self, A: FloatArray, B: FloatArray, C: FloatArray, Q: FloatArray,
                 R: FloatArray, x0: FloatArray | None = None,
                 P0: FloatArray | None = None, channels: bool = True) -> None:
        n = as_matrix("A", A).shape[0]
        self._A = _frozen(as_array("A", A, (n, n)))
        self._B = _frozen(as_matrix("B", B, n))
        self._C = _frozen(as_matrix("C", C, None, n))
        k = self._C.shape[0]
        self._Q = _frozen(as_array("Q", Q, (n, n)))
        self._R = _frozen(as_array("R", R, (k, k)))
        self._u_shape = (self._B.shape[1],)
        self._z_shape = (k,)
        self._x = np.zeros(n) if x0 is None else as_array("x0", x0, (n,)).copy()
        self._want_channels = channels
        self._ch = _Channels.find(self._A, self._C, self._Q, self._R) if channels else None
        self._Pb: FloatArray | None = None
        self._K = np.zeros((n, k))  # the gain of the last dense correct (or a snapshot)
        self._fresh_Kb = False  # the last correct ran on the channels: K is in self._ch.Kb
        self.P = np.eye(n) if P0 is None else P0
        self._I = np.eye(n)

    def __copy__(self) -> LinearKalmanFilter:
        """A filter that shares nothing mutable with this one: P's channel blocks and the
        kernels' scratch are updated in place, so they are copied (the read-only model
        matrices and x̂, replaced on every update, are shared)."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        if self._Pb is not None:
            new._Pb = self._Pb.copy()
        if self._ch is not None:
            new._ch = self._ch.with_own_scratch()
        return new

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling and deepcopy: the model matrices and the dense P read-only again."""
        self.__dict__.update(state)
        for name in ("_A", "_B", "_C", "_Q", "_R", "_P"):
            getattr(self, name).setflags(write=False)

    @property
    def x(self) -> FloatArray:
        """The current estimate (n,): posterior after :meth:`correct`, prior after
        :meth:`predict` (each call makes a new array). Assigning copies (shape-checked)."""
        return self._x

    @x.setter
    def x(self, x: FloatArray) -> None:
        self._x = as_array("x (the state estimate)", x, self._x.shape).copy()

    @property
    def K(self) -> FloatArray:
        """The gain (n, k) of the last :meth:`correct` (zeros before the first), a new array
        on each get on the batched path."""
        ch = self._ch
        if self._fresh_Kb and ch is not None:
            K = np.zeros(self._K.shape)
            K[ch.k_rows, ch.k_cols] = ch.Kb.ravel()
            return K
        return self._K

    # The model matrices are private read-only copies (an in-place write raises: the channel
    # blocks are copies of A and Q, a silent edit would desynchronise them). Assigning a
    # whole new matrix of the same shape re-validates it and rebuilds the channel structure.
    @property
    def A(self) -> FloatArray:
        """The state transition (n, n), read-only."""
        return self._A

    @A.setter
    def A(self, A: FloatArray) -> None:
        self._A = _frozen(as_array("A", A, self._A.shape))
        self._rebuild()

    @property
    def B(self) -> FloatArray:
        """The input matrix (n, m), read-only."""
        return self._B

    @B.setter
    def B(self, B: FloatArray) -> None:
        self._B = _frozen(as_array("B", B, self._B.shape))

    @property
    def C(self) -> FloatArray:
        """The measurement matrix (k, n), read-only."""
        return self._C

    @C.setter
    def C(self, C: FloatArray) -> None:
        self._C = _frozen(as_array("C", C, self._C.shape))
        self._rebuild()

    @property
    def Q(self) -> FloatArray:
        """The process noise covariance (n, n), read-only."""
        return self._Q

    @Q.setter
    def Q(self, Q: FloatArray) -> None:
        self._Q = _frozen(as_array("Q", Q, self._Q.shape))
        self._rebuild()

    @property
    def R(self) -> FloatArray:
        """The measurement noise covariance (k, k), read-only."""
        return self._R

    @R.setter
    def R(self, R: FloatArray) -> None:
        self._R = _frozen(as_array("R", R, self._R.shape))
        self._rebuild()

    def _rebuild(self) -> None:
        """Find the channels of the current model again and re-split P over them."""
        P = self.P
        self._K, self._fresh_Kb = self.K, False
        self._ch = (_Channels.find(self._A, self._C, self._Q, self._R)
                    if self._want_channels else None)
        self.P = P

    @property
    def P(self) -> FloatArray:
        """The covariance (n, n), read-only (on the batched fast path it is assembled from
        the channels' blocks on each get; an element write would be lost). Assign a whole
        new matrix, ``kf.P = P``, instead: it is copied."""
        if self._Pb is not None:
            assert self._ch is not None
            full = self._ch.full(self._Pb, self._A.shape[0])
            full.setflags(write=False)
            return full
        return self._P

    @P.setter
    def P(self, P: FloatArray) -> None:
        n = self._A.shape[0]
        P = _frozen(as_array("P (the covariance)", P, (n, n)))
        self._K, self._fresh_Kb = self.K, False
        self._Pb = None if self._ch is None else self._ch.blocks(P)
        if self._Pb is None:
            self._ch = None  # P couples the channels: the dense recursion from now on
        self._P = P

    @property
    def channels(self) -> int:
        """How many decoupled channels the filter runs as a batch (0: the dense recursion)."""
        return 0 if self._ch is None else int(self._ch.states.shape[0])

    def correct(self, z: FloatArray) -> FloatArray:
        """Measurement update with z (k,); returns the posterior x̂.

        Raises:
            ShapeError: z is not of shape (k,) (a scalar or (1,) would broadcast silently).
        """
        z = np.asarray(z, float)
        if z.shape != self._z_shape:  # a tuple compare per call; the error only when wrong
            raise ShapeError("z (the measurement, one per row of C)", self._z_shape, z.shape)
        if self._Pb is not None:
            return self._correct_channels(z)
        C, P = self.C, self.P
        CP = C @ P
        S = CP @ C.T + self.R
        _, _, Kt, info = _dgesv(S, CP)  # K = (S⁻¹ C P)ᵀ, S = C P Cᵀ + R ≻ 0
        if info != 0:
            raise ControllerError(f"Kalman innovation covariance C P Cᵀ + R is singular "
                                  f"(LAPACK dgesv info {info})")
        K = Kt.T
        self._x = self._x + K @ (z - C @ self._x)
        IKC = self._I - K @ C
        Pn = IKC @ P @ IKC.T + K @ self.R @ K.T
        Pn.setflags(write=False)
        self._P = Pn  # dense path (self._ch is None): no re-split
        self._K = K
        return self.x

    def _correct_channels(self, z: FloatArray) -> FloatArray:
        """:meth:`correct` on the channels' blocks (module docstring), one kernel call."""
        ch, P = self._ch, self._Pb
        assert ch is not None and P is not None
        x = np.empty(self._x.shape)
        if not _correct_blocks(P, self._x, z, ch.states, ch.c, ch.r, ch.Kb, ch.Pc, ch.s, x):
            raise ControllerError("Kalman innovation covariance C P Cᵀ + R is singular "
                                  f"(channel variances {ch.s.tolist()})")
        self._x, self._fresh_Kb = x, True
        return x

    def predict(self, u: FloatArray) -> FloatArray:
        """Time update with the input u (m,) applied over the next period; returns the prior
        x̂⁻.

        Raises:
            ShapeError: u is not of shape (m,), m the columns of B.
        """
        u = np.asarray(u, float)
        if u.shape != self._u_shape:
            raise ShapeError("u (the input, one per column of B)", self._u_shape, u.shape)
        ch, x = self._ch, np.empty(self._x.shape)
        if self._Pb is not None:
            assert ch is not None
            _predict_channels(self._A, self._x, self._B, u, ch.A, self._Pb, ch.Q, ch.T, x)
        else:
            _affine(self._A, self._x, self._B, u, x)
            Pn = self._A @ self._P @ self._A.T + self._Q
            Pn.setflags(write=False)
            self._P = Pn
        self._x = x
        return x
