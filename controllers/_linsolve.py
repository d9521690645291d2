"""A small dense solve for the controllers' compiled kernels (numba-callable, no allocation).

:func:`lu_solve` is Gaussian elimination with partial pivoting (LAPACK dgesv's algorithm, the
row with the largest |pivot| first), for the square input maps of a step (B̄ = SᵀB, m ≤ ~10).
"""

from __future__ import annotations

from mmrbd._checks import FloatArray
from mmrbd._jit import jit

__all__ = ["lu_solve"]


@jit
def lu_solve(A: FloatArray, b: FloatArray, out: FloatArray) -> int:
    """Solve A x = b for x into ``out`` (n,), A (n, n) and b (n,) overwritten (scratch).
    Returns 0, or j + 1 when the pivot of column j is exactly zero (A singular)."""
    n = A.shape[0]
    for j in range(n):
        p, best = j, abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > best:
                p, best = i, abs(A[i, j])
        if best == 0.0:
            return j + 1
        if p != j:
            for k in range(j, n):
                A[j, k], A[p, k] = A[p, k], A[j, k]
            b[j], b[p] = b[p], b[j]
        for i in range(j + 1, n):
            f = A[i, j] / A[j, j]
            for k in range(j + 1, n):
                A[i, k] -= f * A[j, k]
            b[i] -= f * b[j]
    for j in range(n - 1, -1, -1):
        s = b[j]
        for k in range(j + 1, n):
            s -= A[j, k] * out[k]
        out[j] = s / A[j, j]
    return 0
