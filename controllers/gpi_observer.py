"""Linear GPI (extended-state) observer for a chain of integrators with a Taylor-polynomial
model of the lumped disturbance (Morales et al. (52)-(53), (62)-(64); Sira-Ramírez's GPI).

Plant (one output channel):  y⁽ⁿ⁾ = b u + ξ(t),  ξ modelled as a (p−1)-degree time polynomial
(ξ⁽ᵖ⁾ ≈ 0). Observer state ẑ = [ŷ, ŷ', …, ŷ⁽ⁿ⁻¹⁾, ξ̂, ξ̂', …, ξ̂⁽ᵖ⁻¹⁾]  (N = n + p):

    ẑ' = A ẑ + e_{n−1} (b u) + L (y − ŷ),     A = upper shift (ones on the superdiagonal)

and the estimation error obeys  e⁽ᴺ⁾ + λ_{N−1} e⁽ᴺ⁻¹⁾ + … + λ_0 e = ξ⁽ᵖ⁾ with L = [λ_{N−1}, …, λ_0],
so the characteristic polynomial of A − L e_0ᵀ is exactly the requested one, e.g. (s + r)^N.

Sampling: the input term (b u) is held over each period T and the measurement is interpolated
linearly between samples (first-order hold), and the observer is discretised exactly for that
(matrix exponential), so its discrete poles are e^{root·T} and a ramp in y causes no lag. (A
zero-order hold of y would bias ŷ by about ẏ T / 2 at these gains: 0.75 mm at 1.5 m/s, 1 kHz.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import expm

from mmrbd._checks import FloatArray, as_array, as_positive, as_positive_int
from mmrbd._jit import jit
from mmrbd.errors import ConfigurationError, ShapeError

from .polynomials import coefficients_from_roots, repeated_root

__all__ = ["GPIObserver", "GPIObserverBank", "bank_update"]


class GPIObserver:
    """GPI observer of order N = n + p for y⁽ⁿ⁾ = b u + ξ.

    Args:
        n: length of the integrator chain (relative degree).
        p: number of Taylor-polynomial states of the disturbance (degree p − 1).
        dt: sample period T [s] (input and measurement held over it).
        rate: place all N roots at −rate [1/s]  (exclusive with ``roots``).
        roots: the N roots of the error dynamics (open left half-plane).
    """

    def __init__(self, n: int, p: int, dt: float, rate: float | None = None,
                 roots: Sequence[complex] | None = None) -> None:
        n, p = as_positive_int("n", n), as_positive_int("p", p, minimum=0)
        self.n, self.p, self.N = int(n), int(p), int(n + p)
        self.dt = as_positive("dt", dt)
        if (rate is None) == (roots is None):
            raise ConfigurationError("give exactly one of rate= or roots=")
        coeffs = (repeated_root(rate, self.N) if rate is not None
                  else coefficients_from_roots(list(roots or [])))
        if coeffs.shape != (self.N,):
            raise ConfigurationError(f"need {self.N} roots, got {coeffs.shape[0]}")
        self.L = coeffs.copy()  # [λ_{N−1}, …, λ_0]
        N = self.N
        self.A = np.eye(N, k=1)
        self.B = np.zeros(N)
        self.B[n - 1] = 1.0
        self.C = np.zeros(N)
        self.C[0] = 1.0
        F = self.A - np.outer(self.L, self.C)
        # exact discretisation of ż = F z + B bu + L (c0 + c1 s) over one period, with
        # augmented states bu (held), c0 (ċ0 = c1) and c1 (held): y ramps from y_prev to y_new
        aug = np.zeros((N + 3, N + 3))
        aug[:N, :N] = F
        aug[:N, N] = self.B
        aug[:N, N + 1] = self.L
        aug[N + 1, N + 2] = 1.0
        E = expm(aug * self.dt)
        self.Phi = E[:N, :N]
        self._g_bu, self._g_c0, self._g_c1 = E[:N, N], E[:N, N + 1], E[:N, N + 2]
        # one matrix-vector product per update: z⁺ = [Φ, g_bu, g_c0, g_c1] [z, bu, y⁻, ẏ]
        self._step = np.ascontiguousarray(E[:N, : N + 3])
        self._x = np.zeros(N + 3)
        self.z = np.zeros(N)
        self._y_prev = 0.0

    @property
    def step_matrix(self) -> FloatArray:
        """[Φ, g_bu, g_y⁻, g_ẏ], (N, N + 3): z⁺ = Φ z + g_bu bu + g_y⁻ y⁻ + g_ẏ (y − y⁻)/T."""
        return self._step

    @property
    def error_matrix(self) -> FloatArray:
        """A − L Cᵀ, (N, N): the continuous estimation-error dynamics."""
        return np.asarray(self.A - np.outer(self.L, self.C))

    def reset(self, y0: float, derivatives: Sequence[float] = (),
              disturbance: Sequence[float] = ()) -> None:
        """Start at the measured output (and any known derivatives / disturbance states)."""
        self.z = np.zeros(self.N)  # a new array: updates then overwrite it in place
        self.z[0] = float(y0)
        d = np.asarray(derivatives, dtype=float)[: self.n - 1]
        self.z[1 : 1 + d.size] = d
        w = np.asarray(disturbance, dtype=float)[: self.p]
        self.z[self.n : self.n + w.size] = w
        self._y_prev = float(y0)

    def update(self, y: float, bu: float) -> FloatArray:
        """Advance one period to the new measurement ``y``; ``bu`` is the known input term b·u
        that was held over that period. Returns the estimate at the new sample time (the
        observer's state array ``z`` itself, overwritten by the next update)."""
        y = float(y)
        x, N, z = self._x, self.N, self.z
        x[:N] = z
        x[N], x[N + 1], x[N + 2] = bu, self._y_prev, (y - self._y_prev) / self.dt
        np.dot(self._step, x, out=z)  # in place: z is the observer's one state array
        self._y_prev = y
        return z

    @property
    def y_hat(self) -> FloatArray:
        """[ŷ, ŷ', …, ŷ⁽ⁿ⁻¹⁾], (n,)."""
        return self.z[: self.n]

    @property
    def disturbance(self) -> FloatArray:
        """[ξ̂, ξ̂', …, ξ̂⁽ᵖ⁻¹⁾], (p,)."""
        return self.z[self.n :]

    def set_state(self, z: Sequence[float]) -> None:
        self.z = as_array("z", z, (self.N,)).copy()


class GPIObserverBank:
    """Observers of one sample period advanced together: one block matrix-vector product per
    period, ẑ⁺ = S [ẑ, bu, y⁻, (y − y⁻)/T] with S = blocks of each ``step_matrix``.

    The state is one preallocated array ``z`` (ΣN,), updated in place; each channel's
    ``GPIObserver.z`` is a view of its block, so ``y_hat`` / ``disturbance`` stay current.
    Reset and step the channels through the bank only (a channel's own ``reset`` or
    ``set_state`` gives it a new array, detached from the bank).
    """

    def __init__(self, observers: Sequence[GPIObserver]) -> None:
        self.channels = list(observers)
        if not self.channels or len({o.dt for o in self.channels}) != 1:
            raise ConfigurationError("a GPIObserverBank needs one or more observers of one dt")
        self.dt = self.channels[0].dt
        k, n_total = len(self.channels), sum(o.N for o in self.channels)
        self._step = np.zeros((n_total, n_total + 3 * k))
        self._blocks: list[slice] = []
        row = 0
        for i, o in enumerate(self.channels):
            rows = slice(row, row + o.N)
            step = o.step_matrix
            self._step[rows, rows] = step[:, : o.N]
            for j in range(3):  # bu, y⁻, ẏ columns of channel i
                self._step[rows, n_total + j * k + i] = step[:, o.N + j]
            self._blocks.append(rows)
            row += o.N
        self._n, self._k = n_total, k
        self._x = np.zeros(n_total + 3 * k)
        self._y_prev = np.zeros(k)
        self.z = np.zeros(n_total)
        self._share()

    def _share(self) -> None:
        for o, rows in zip(self.channels, self._blocks):
            o.z = self.z[rows]

    def reset(self, y0: Sequence[float] | FloatArray,
              derivatives: Sequence[Sequence[float]]) -> None:
        """Start channel i at output y0[i] with known derivatives[i] (see GPIObserver.reset)."""
        k = len(self.channels)
        y = as_array(f"y0 (one output per channel, {k})", y0, (k,))
        try:
            nd = -1 if isinstance(derivatives, (str, bytes)) else len(derivatives)
        except TypeError:
            nd = -1
        if nd != k:
            raise ShapeError(f"derivatives (one sequence of derivatives per channel, {k})",
                             (k,), (nd,))
        for o, rows, yi, d in zip(self.channels, self._blocks, y, derivatives, strict=True):
            o.reset(yi, d)
            self.z[rows] = o.z
        self._y_prev[:] = y
        self._share()

    def update(self, y: Sequence[float] | FloatArray, bu: Sequence[float] | FloatArray
               ) -> FloatArray:
        """Advance every channel one period to the measurements ``y`` (k,) with the held input
        terms ``bu`` (k,); returns ``z`` (updated in place, by :func:`bank_update`)."""
        k = self._k
        ya, ba = np.asarray(y, dtype=float), np.asarray(bu, dtype=float)
        if ya.shape != (k,) or ba.shape != (k,):
            bad = ("y", ya) if ya.shape != (k,) else ("bu", ba)
            raise ShapeError(f"{bad[0]} (one value per channel, {k})", (k,), bad[1].shape)
        bank_update(self._step, self.z, self._x, ya, ba, self._y_prev, self.dt)
        return self.z


@jit
def bank_update(step: FloatArray, z: FloatArray, x: FloatArray, y: FloatArray,
                bu: FloatArray, y_prev: FloatArray, dt: float) -> None:
    """One period of a bank: z ← S [z, bu, y⁻, (y − y⁻)/T] (S = ``step`` (n, n + 3k)), then
    y⁻ ← y; ``x`` (n + 3k,) is scratch. Unchecked (:meth:`GPIObserverBank.update` checks)."""
    n, k = z.shape[0], y.shape[0]
    for i in range(n):
        x[i] = z[i]
    for i in range(k):
        x[n + i] = bu[i]
        x[n + k + i] = y_prev[i]
        x[n + 2 * k + i] = (y[i] - y_prev[i]) / dt
        y_prev[i] = y[i]
    for i in range(n):
        s = 0.0
        for j in range(x.shape[0]):
            s += step[i, j] * x[j]
        z[i] = s
