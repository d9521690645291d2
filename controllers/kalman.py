"""A reusable linear discrete-time Kalman filter, and exact discretisation helpers.

Model:  x_{k+1} = A x_k + B u_k + w_k,  z_k = C x_k + r_k,  w ~ N(0, Q), r ~ N(0, R).

Recursion (Rigatos (49)-(50)):
    measurement update:  K = P⁻ Cᵀ (C P⁻ Cᵀ + R)⁻¹,  x̂ = x̂⁻ + K (z − C x̂⁻),  P = (I − K C) P⁻
    time update:         P⁻ ← A P Aᵀ + Q,  x̂⁻ ← A x̂ + B u
(the covariance update is written in Joseph form for numerical symmetry).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm
from scipy.linalg.lapack import dgesv as _dgesv

from mmrbd._checks import FloatArray, as_array, as_matrix
from mmrbd.errors import ControllerError

__all__ = ["LinearKalmanFilter", "discretize", "discretize_noise"]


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


class LinearKalmanFilter:
    """Kalman filter on (A, B, C, Q, R); ``x``, ``P`` hold the current (posterior or prior)
    estimate. Call :meth:`correct` with each measurement, then :meth:`predict` with the input
    applied over the next period."""

    def __init__(self, A: FloatArray, B: FloatArray, C: FloatArray, Q: FloatArray,
                 R: FloatArray, x0: FloatArray | None = None,
                 P0: FloatArray | None = None) -> None:
        n = as_matrix("A", A).shape[0]
        self.A = as_array("A", A, (n, n))
        self.B = as_matrix("B", B, n)
        self.C = as_matrix("C", C, None, n)
        k = self.C.shape[0]
        self.Q = as_array("Q", Q, (n, n))
        self.R = as_array("R", R, (k, k))
        self.x = np.zeros(n) if x0 is None else as_array("x0", x0, (n,)).copy()
        self.P = np.eye(n) if P0 is None else as_array("P0", P0, (n, n)).copy()
        self.K = np.zeros((n, k))
        self._I = np.eye(n)

    def correct(self, z: FloatArray) -> FloatArray:
        """Measurement update with z (k,); returns the posterior x̂."""
        C, P = self.C, self.P
        CP = C @ P
        S = CP @ C.T + self.R
        _, _, Kt, info = _dgesv(S, CP)  # K = (S⁻¹ C P)ᵀ, S = C P Cᵀ + R ≻ 0
        if info != 0:
            raise ControllerError(f"Kalman innovation covariance C P Cᵀ + R is singular "
                                  f"(LAPACK dgesv info {info})")
        K = Kt.T
        self.x = self.x + K @ (np.asarray(z, float) - C @ self.x)
        IKC = self._I - K @ C
        self.P = IKC @ P @ IKC.T + K @ self.R @ K.T
        self.K = K
        return self.x

    def predict(self, u: FloatArray) -> FloatArray:
        """Time update with the input u applied over the next period; returns the prior x̂⁻."""
        self.x = self.A @ self.x + self.B @ np.asarray(u, float)
        self.P = self.A @ self.P @ self.A.T + self.Q
        return self.x
