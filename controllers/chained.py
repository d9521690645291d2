"""Chained-form transformation of a differential-drive base (Dong–Xu (8)-(10), ERRATA.md).

Base q_I = [x, y, θ] (axle midpoint), ν_I = [v, ω]; one chain of length s = 3:

    ż1 = u1,  ż2 = z3 u1,  ż3 = u2           (the print's ż_{i,j} = z_{i,j} u1 means z_{i+1,j} u1)

Two choices of z1 (``ThetaChain``, ``XChain``):

* z1 = θ:  z = [θ, x sθ − y cθ, x cθ + y sθ],  u = [ω, v − z2 ω];  needs ω* ↛ 0.
* z1 = x:  z = [x, y, tan θ],  u = [v cos θ, ω / cos²θ];  singular at θ = ±π/2.

In both, ν_I = φ2(q_I) u and q̇_I = f(q_I) φ2(q_I) u = Ω_I(q_I) u, with f = S_b the base's
null-space basis. Ω = diag(Ω_I, I) acts on u = [u1, u2, q̇_arm…].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from mmrbd._checks import FloatArray
from mmrbd.errors import ControllerError

__all__ = ["ChainedForm", "ThetaChain", "XChain"]


class ChainedForm(ABC):
    """z = φ1(q_I), u = φ2(q_I)⁻¹ ν_I for a differential drive."""

    name: str = ""

    @abstractmethod
    def z(self, qI: FloatArray) -> FloatArray:
        """φ1(q_I), (3,)."""

    @abstractmethod
    def phi2(self, qI: FloatArray) -> FloatArray:
        """φ2(q_I), (2, 2): ν_I = φ2 u."""

    @abstractmethod
    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """dφ2/dt along the motion, (2, 2)."""

    def check(self, qI: FloatArray, t: float | None = None) -> None:  # noqa: B027
        """Raise ControllerError near the chain's singularity (none by default)."""

    def u(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """u = φ2⁻¹ ν_I, (2,)."""
        return np.asarray(np.linalg.solve(self.phi2(qI), nuI))

    def omega(self, qI: FloatArray) -> FloatArray:
        """Ω_I = f φ2, (3, 2): q̇_I = Ω_I u."""
        c, s = math.cos(qI[2]), math.sin(qI[2])
        f = np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])
        return f @ self.phi2(qI)

    def omega_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """dΩ_I/dt along q̇_I = f ν_I, (3, 2)."""
        c, s = math.cos(qI[2]), math.sin(qI[2])
        w = nuI[1]
        f = np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])
        fd = np.array([[-s * w, 0.0], [c * w, 0.0], [0.0, 0.0]])
        return fd @ self.phi2(qI) + f @ self.phi2_dot(qI, nuI)

    def reference(self, qI: FloatArray, nuI: FloatArray, nuI_dot: FloatArray
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """z*, u*, u̇* of a feasible base reference (q_I*, ν_I*, ν̇_I*).

        u = φ2⁻¹ ν  ⇒  u̇ = φ2⁻¹ (ν̇ − φ̇2 u).
        """
        P = self.phi2(qI)
        u = np.linalg.solve(P, nuI)
        ud = np.linalg.solve(P, nuI_dot - self.phi2_dot(qI, nuI) @ u)
        return self.z(qI), np.asarray(u, dtype=float), np.asarray(ud, dtype=float)


@dataclass(frozen=True)
class ThetaChain(ChainedForm):
    """z1 = θ. ``min_rate``: |u1*| = |ω*| below which the reference is refused."""

    min_rate: float = 1e-3
    name = "theta"

    def z(self, qI: FloatArray) -> FloatArray:
        x, y, th = qI[0], qI[1], qI[2]
        c, s = math.cos(th), math.sin(th)
        return np.array([th, x * s - y * c, x * c + y * s])

    def phi2(self, qI: FloatArray) -> FloatArray:
        z2 = self.z(qI)[1]
        return np.array([[z2, 1.0], [1.0, 0.0]])

    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        z = self.z(qI)
        z2dot = z[2] * nuI[1]  # ż2 = z3 u1, u1 = ω
        return np.array([[z2dot, 0.0], [0.0, 0.0]])


@dataclass(frozen=True)
class XChain(ChainedForm):
    """z1 = x. ``min_cos``: |cos θ| below which the controller stops (θ → ±π/2)."""

    min_cos: float = 0.05
    name = "x"

    def check(self, qI: FloatArray, t: float | None = None) -> None:
        c = math.cos(qI[2])
        if abs(c) < self.min_cos:
            raise ControllerError(
                f"chained form z1 = x is singular: |cos θ| = {abs(c):.3g} < {self.min_cos} "
                f"(θ = {qI[2]:.4g} rad, near ±π/2); use the z1 = θ chain for this motion"
            )

    def z(self, qI: FloatArray) -> FloatArray:
        return np.array([qI[0], qI[1], math.tan(qI[2])])

    def phi2(self, qI: FloatArray) -> FloatArray:
        c = math.cos(qI[2])
        return np.array([[1.0 / c, 0.0], [0.0, c * c]])

    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        c, s = math.cos(qI[2]), math.sin(qI[2])
        w = nuI[1]
        return np.array([[s * w / (c * c), 0.0], [0.0, -2.0 * c * s * w]])
