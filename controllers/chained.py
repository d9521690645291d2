"""Chained-form transformation of a differential-drive base (Dong–Xu (8)-(10), ERRATA.md).

Base q_I = [x, y, θ] (axle midpoint), ν_I = [v, ω]; one chain of length s = 3:

    ż1 = u1,  ż2 = z3 u1,  ż3 = u2           (the print's ż_{i,j} = z_{i,j} u1 means z_{i+1,j} u1)

Two choices of z1 (``ThetaChain``, ``XChain``):

* z1 = θ:  z = [θ, x sθ − y cθ, x cθ + y sθ],  u = [ω, v − z2 ω];  needs ω* ↛ 0
  ((x, y) relative to a chosen ``origin``).
* z1 = x:  z = [x, y, tan θ],  u = [v cos θ, ω / cos²θ];  singular at θ = ±π/2.

In both, ν_I = φ2(q_I) u and q̇_I = f(q_I) φ2(q_I) u = Ω_I(q_I) u, with f = S_b the base's
null-space basis. Ω = diag(Ω_I, I) acts on u = [u1, u2, q̇_arm…].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from mmrbd._checks import FloatArray, as_array, as_nonnegative, as_vector
from mmrbd.bases import CarLike, unicycle_null_space, unicycle_null_space_dot
from mmrbd.errors import ControllerError, ModelError

from .dongxu_kernels import theta_maps, theta_reference, theta_z

__all__ = ["CarLikeChain", "ChainedForm", "ThetaChain", "XChain", "solve2"]


def solve2(A: FloatArray, b: FloatArray) -> FloatArray:
    """x (2,) with A x = b for a nonsingular (2, 2) A: Gaussian elimination with partial
    pivoting, written out (np.linalg.solve costs several µs of dispatch on 2 × 2)."""
    a11, a12, a21, a22 = float(A[0, 0]), float(A[0, 1]), float(A[1, 0]), float(A[1, 1])
    b1, b2 = float(b[0]), float(b[1])
    if abs(a21) > abs(a11):
        a11, a12, a21, a22, b1, b2 = a21, a22, a11, a12, b2, b1
    if a11 == 0.0:
        raise ControllerError("singular chained-form map φ2 (zero column)")
    piv = a21 / a11
    u22 = a22 - piv * a12
    if u22 == 0.0:
        raise ControllerError("singular chained-form map φ2 (det φ2 = 0)")
    x2 = (b2 - piv * b1) / u22
    return np.array([(b1 - a12 * x2) / a11, x2])


def _nu(name: str, nuI: FloatArray) -> FloatArray:
    """ν_I (or ν̇_I) as a float64 (2,) array, or a ShapeError / ConfigurationError."""
    return as_vector(name, nuI, 2)


class ChainedForm(ABC):
    """z = φ1(q_I), u = φ2(q_I)⁻¹ ν_I, for a base with q̇_I = f(q_I) ν_I (f = S_b, the base's
    null-space basis). The default f is the differential drive's; :class:`CarLikeChain`
    overrides it."""

    name: str = ""
    #: length of q_I (3: x, y, θ; 4 with a steering angle)
    n_base: int = 3

    @abstractmethod
    def z(self, qI: FloatArray) -> FloatArray:
        """φ1(q_I), (n_base,)."""

    @abstractmethod
    def pose(self, z: FloatArray) -> FloatArray:
        """φ1⁻¹(z) = q_I, (n_base,) (the inverse map; θ in the chain's branch)."""

    @abstractmethod
    def phi2(self, qI: FloatArray) -> FloatArray:
        """φ2(q_I), (2, 2): ν_I = φ2 u."""

    @abstractmethod
    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """dφ2/dt along the motion, (2, 2)."""

    def check(self, qI: FloatArray, t: float | None = None) -> None:  # noqa: B027
        """Raise ControllerError near the chain's singularity (none by default)."""

    def _q(self, qI: FloatArray) -> FloatArray:
        """q_I as a float64 (n_base,) array, or a ShapeError / ConfigurationError (what the
        public maps take: the compiled ones read n_base entries unchecked)."""
        return as_vector("q_I", qI, self.n_base)

    def f(self, qI: FloatArray) -> FloatArray:
        """f(q_I) = S_b, (n_base, 2): q̇_I = f ν_I (differential drive: ν_I = [v, ω])."""
        return unicycle_null_space(qI)

    def f_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """df/dt along q̇_I = f ν_I, (n_base, 2)."""
        return unicycle_null_space_dot(qI, nuI)

    def u(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """u = φ2⁻¹ ν_I, (2,)."""
        return solve2(self.phi2(qI), nuI)

    def nu(self, qI: FloatArray, u: FloatArray) -> FloatArray:
        """ν_I = φ2 u, (2,) (the inverse of :meth:`u`)."""
        return np.asarray(self.phi2(qI) @ u)

    def omega(self, qI: FloatArray) -> FloatArray:
        """Ω_I = f φ2, (n_base, 2): q̇_I = Ω_I u."""
        return np.asarray(self.f(qI) @ self.phi2(qI))

    def omega_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        """dΩ_I/dt along q̇_I = f ν_I, (n_base, 2)."""
        return self._omega_dot(qI, nuI, self.phi2(qI), self.f(qI))

    def _omega_dot(self, qI: FloatArray, nuI: FloatArray, P: FloatArray, f: FloatArray
                   ) -> FloatArray:
        """Ω̇_I = ḟ φ2 + f φ̇2 given P = φ2(q_I) and f = f(q_I)."""
        return np.asarray(self.f_dot(qI, nuI) @ P + f @ self.phi2_dot(qI, nuI))

    def maps(self, qI: FloatArray, nuI: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """z, u, Ω_I, Ω̇_I at (q_I, ν_I) in one pass (φ2 and f evaluated once; a controller's
        step): the same numbers as :meth:`z`, :meth:`u`, :meth:`omega`, :meth:`omega_dot`.
        q_I (n_base,), ν_I (2,): a ShapeError otherwise."""
        qI, nuI = self._q(qI), _nu("nu_I", nuI)
        P, f = self.phi2(qI), self.f(qI)
        return (self.z(qI), solve2(P, nuI), np.asarray(f @ P),
                self._omega_dot(qI, nuI, P, f))

    def reference(self, qI: FloatArray, nuI: FloatArray, nuI_dot: FloatArray
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """z*, u*, u̇* of a feasible base reference (q_I*, ν_I*, ν̇_I*).

        u = φ2⁻¹ ν  ⇒  u̇ = φ2⁻¹ (ν̇ − φ̇2 u). q_I (n_base,), ν_I, ν̇_I (2,): a ShapeError
        otherwise.
        """
        qI, nuI, nuI_dot = self._q(qI), _nu("nu_I", nuI), _nu("nu_I_dot", nuI_dot)
        P = self.phi2(qI)
        u = solve2(P, nuI)
        ud = solve2(P, nuI_dot - self.phi2_dot(qI, nuI) @ u)
        return self.z(qI), u, ud


@dataclass(frozen=True)
class ThetaChain(ChainedForm):
    """z1 = θ, with (z2, z3) the position relative to ``origin`` [m] in the heading frame:
    z3 along the heading, −z2 across it (z2 = Δx sθ − Δy cθ, z3 = Δx cθ + Δy sθ).

    ``min_rate``: |u1*| = |ω*| below which the reference is refused.

    ``origin`` is a design choice of the controller, not of the world frame: a heading error e1
    moves the Cartesian position by about |Δp| e1, so the chain converges best about a point
    the reference stays close to. For a circle, its centre gives z2* = ±R, z3* = 0 (constant);
    a point on the circle makes |Δp| swing between 0 and 2R.
    """

    min_rate: float = 1e-3
    origin: tuple[float, float] = (0.0, 0.0)
    name = "theta"

    def __post_init__(self) -> None:
        as_nonnegative("ThetaChain.min_rate", self.min_rate)
        object.__setattr__(self, "origin", tuple(as_array("ThetaChain.origin", self.origin,
                                                          (2,)).tolist()))

    def z(self, qI: FloatArray) -> FloatArray:
        z = np.empty(3)
        theta_z(*self.origin, self._q(qI), z)
        return z

    def pose(self, z: FloatArray) -> FloatArray:
        th = z[0]
        c, s = math.cos(th), math.sin(th)
        return np.array([self.origin[0] + z[1] * s + z[2] * c,
                         self.origin[1] - z[1] * c + z[2] * s, th])

    def phi2(self, qI: FloatArray) -> FloatArray:
        z2 = self.z(qI)[1]
        return np.array([[z2, 1.0], [1.0, 0.0]])

    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        z = self.z(qI)
        z2dot = z[2] * nuI[1]  # ż2 = z3 u1, u1 = ω
        return np.array([[z2dot, 0.0], [0.0, 0.0]])

    # closed forms of the generic maps, compiled (:mod:`.dongxu_kernels`, shared with the
    # controller's step; tests check them against ChainedForm's): φ2 = [[z2, 1], [1, 0]],
    # φ2⁻¹ = [[0, 1], [1, −z2]], f = S_b (unicycle)
    def maps(self, qI: FloatArray, nuI: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """u = [ω, v − z2 ω], Ω_I = [[c z2, c], [s z2, s], [1, 0]],
        Ω̇_I = ω [[z3 c − z2 s, −s], [z3 s + z2 c, c], [0, 0]]  (c, s = cos θ, sin θ)."""
        z, u, Om, Omd = np.empty(3), np.empty(2), np.empty((3, 2)), np.empty((3, 2))
        theta_maps(*self.origin, self._q(qI), _nu("nu_I", nuI), z, u, Om, Omd)
        return z, u, Om, Omd

    def reference(self, qI: FloatArray, nuI: FloatArray, nuI_dot: FloatArray
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """u* = [ω*, v* − z2* ω*], u̇* = φ2⁻¹ (ν̇* − φ̇2 u*) = [ω̇*, v̇* − z3* ω*² − z2* ω̇*]."""
        z, u, ud = np.empty(3), np.empty(2), np.empty(2)
        theta_reference(*self.origin, self._q(qI), _nu("nu_I", nuI), _nu("nu_I_dot", nuI_dot),
                        z, u, ud, np.empty((3, 2)))
        return z, u, ud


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
        qI = self._q(qI)
        return np.array([qI[0], qI[1], math.tan(qI[2])])

    def pose(self, z: FloatArray) -> FloatArray:
        return np.array([z[0], z[1], math.atan(z[2])])  # θ ∈ (−π/2, π/2)

    def phi2(self, qI: FloatArray) -> FloatArray:
        c = math.cos(qI[2])
        return np.array([[1.0 / c, 0.0], [0.0, c * c]])

    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        c, s = math.cos(qI[2]), math.sin(qI[2])
        w = nuI[1]
        return np.array([[s * w / (c * c), 0.0], [0.0, -2.0 * c * s * w]])


@dataclass(frozen=True)
class CarLikeChain(ChainedForm):
    """The car-like base's chain of length s1 = 4 (ERRATA, Dong–Xu general chains), on a
    :class:`mmrbd.CarLike` ``base``: q_I = [x, y, θ, φ] (rear-axle midpoint, steering angle φ),
    ν_I = [v, φ̇], q̇_I = S_b ν_I (ẋ = v cθ, ẏ = v sθ, θ̇ = v tan φ / L; f = the base's S_b):

        z = [x, y, tan θ, tan φ / (L cos³θ)],  ż1 = u1, ż2 = z3 u1, ż3 = z4 u1, ż4 = u2,
        u1 = v cos θ,  u2 = φ̇ / (L cos²φ cos³θ) + 3 tan²φ sin θ v / (L² cos⁴θ).

    Singular at θ = ±π/2 and φ = ±π/2 (``min_cos`` on both cosines). ``min_rate``: |u1*| =
    |v* cos θ*| below which :class:`~mmrbd.controllers.DongXuRobust` refuses the reference
    (the chain needs u1* bounded away from 0). Its error layer is
    :class:`~mmrbd.controllers.chain_tracking.ChainTracking` with s = 4 (gains k_1, k_2).
    """

    base: CarLike
    min_cos: float = 0.05
    min_rate: float = 1e-3
    name = "car-x"
    n_base = 4

    def __post_init__(self) -> None:
        if not isinstance(self.base, CarLike):
            raise ModelError(f"CarLikeChain needs a CarLike base, got {self.base!r}")
        as_nonnegative("CarLikeChain.min_rate", self.min_rate)

    @property
    def wheelbase(self) -> float:
        """L [m], the base's."""
        return self.base.wheelbase

    def check(self, qI: FloatArray, t: float | None = None) -> None:
        for what, ang in (("θ", qI[2]), ("φ", qI[3])):
            if abs(math.cos(ang)) < self.min_cos:
                raise ControllerError(
                    f"car-like chained form is singular: |cos {what}| = {abs(math.cos(ang)):.3g}"
                    f" < {self.min_cos} ({what} = {ang:.4g} rad, near ±π/2)")

    def z(self, qI: FloatArray) -> FloatArray:
        qI = self._q(qI)
        c = math.cos(qI[2])
        return np.array([qI[0], qI[1], math.tan(qI[2]),
                         math.tan(qI[3]) / (self.wheelbase * c**3)])

    def pose(self, z: FloatArray) -> FloatArray:
        th = math.atan(z[2])
        return np.array([z[0], z[1], th,
                         math.atan(z[3] * self.wheelbase * math.cos(th) ** 3)])

    def f(self, qI: FloatArray) -> FloatArray:
        return self.base.null_space(qI)

    def f_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        return self.base.null_space_dot(qI, nuI)

    def phi2(self, qI: FloatArray) -> FloatArray:
        c, s = math.cos(qI[2]), math.sin(qI[2])
        sp, cp = math.sin(qI[3]), math.cos(qI[3])
        L = self.wheelbase
        return np.array([[1.0 / c, 0.0],
                         [-3.0 * sp * sp * s / (L * c * c), L * cp * cp * c**3]])

    def phi2_dot(self, qI: FloatArray, nuI: FloatArray) -> FloatArray:
        c, s = math.cos(qI[2]), math.sin(qI[2])
        sp, cp = math.sin(qI[3]), math.cos(qI[3])
        L = self.wheelbase
        thd = nuI[0] * math.tan(qI[3]) / L
        phd = nuI[1]
        s2p = 2.0 * sp * cp
        return np.array([
            [s * thd / (c * c), 0.0],
            [-3.0 / L * (s2p * phd * s / (c * c) + sp * sp * thd * (1.0 / c + 2.0 * s * s / c**3)),
             -L * (s2p * phd * c**3 + 3.0 * cp * cp * c * c * s * thd)],
        ])
