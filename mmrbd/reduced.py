"""Reduced (projected) dynamics of a nonholonomic mobile manipulator: ONE evaluator for any basis.

With q̇ = T(q) w for a velocity basis T (nv, m) and q̈ = T ẇ + Ṫ w, pre-multiplying the
constrained equations of motion by Tᵀ eliminates the constraint force (Tᵀ Jᵀ = 0 whenever the
columns of T span the null space of J)  (Dong–Xu (6)-(7), (12); Morales et al. (17)):

    Tᵀ (M T ẇ + (M Ṫ + C T) w + G + K (q − q_rest) + D q̇) = Tᵀ (B τ + f)

    M̄ = Tᵀ M T                (m, m)     symmetric positive definite
    C̄ = Tᵀ M Ṫ + Tᵀ C T       (m, m)     M̄̇ − 2 C̄ is skew-symmetric (C Christoffel)
    Ḡ = Tᵀ (G + K (q − q_rest))   (m,)   gravity and springs
    B̄ = Tᵀ B                  (m, n_inputs)

T = S(q), the constraint's null-space basis (w = ν), is the default; a chained form's
Ω(q) = blkdiag(f φ2, I) (``controllers/chained.py``, w = u) is another. Every reduced quantity
of mmrbd (the simulator's right-hand side, :func:`reduced_dynamics`, :func:`reduced_acceleration`,
:func:`reduced_inverse_dynamics`, :func:`constraint_force`, the Dong–Xu chained dynamics) comes
from :class:`ProjectedDynamics`. The multiplier follows from the full equations:

    Jᵀ λ = M q̈ + C q̇ + G + K (q − q_rest) + D q̇ − B τ − f.

This module does not import :mod:`mmrbd.robot` (``robot.py`` imports it): it uses only the
robot's public methods, typed by :class:`Mechanism`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ._checks import FloatArray, as_array, as_matrix
from ._jit import jit
from .errors import ShapeError, SimulationError

__all__ = [
    "Basis",
    "Mechanism",
    "ProjectedDynamics",
    "ReducedDynamics",
    "constraint_force",
    "reduced_acceleration",
    "reduced_dynamics",
    "reduced_inverse_dynamics",
]

_EMPTY = np.zeros(0)
_NO_MASS = np.zeros((0, 0))  # no extra term in TᵀMT


class Mechanism(Protocol):
    """What the evaluator needs of a robot (:class:`mmrbd.Robot` provides it)."""

    @property
    def model(self) -> pin.Model: ...
    @property
    def base_model(self) -> Any: ...
    @property
    def passive(self) -> Any: ...
    @property
    def nv(self) -> int: ...
    @property
    def n_base(self) -> int: ...
    @property
    def n_reduced(self) -> int: ...
    @property
    def n_inputs(self) -> int: ...
    def neutral(self) -> FloatArray: ...
    def null_space(self, q: Any) -> FloatArray: ...
    def input_matrix(self, q: Any) -> FloatArray: ...
    def constraint_jacobian(self, q: Any) -> FloatArray: ...
    def passive_forces(self, q: Any, v: Any, *, add_to: FloatArray | None = None
                       ) -> FloatArray: ...
    def check_q(self, q: Any, name: str = "q") -> FloatArray: ...
    def check_nu(self, nu: Any, name: str = "nu") -> FloatArray: ...
    def check_tau(self, tau: Any, name: str = "tau") -> FloatArray: ...
    def reduced(self, q: Any, nu: Any, ws: Any = None) -> ReducedDynamics: ...


class Basis(Protocol):
    """A velocity basis T(q) other than S (e.g. a chained form's Ω), given on the robot's state.

    ``columns`` is m_T. :meth:`fill` writes T(q) (nv, m_T) and Ṫ(q, ν) (its time derivative
    along q̇ = S(q) ν) into zeroed arrays, every entry that can be non-zero; :meth:`coordinates`
    gives w with T(q) w = S(q) ν.
    """

    columns: int

    def fill(self, q: FloatArray, nu: FloatArray, T: FloatArray, Td: FloatArray) -> None: ...
    def coordinates(self, q: FloatArray, nu: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class ReducedDynamics:
    """The reduced terms at one (q, ν). ``C @ w`` is the reduced velocity-dependent force.

    Attributes:
        M: Tᵀ M T, (m, m).
        C: Tᵀ M Ṫ + Tᵀ C T, (m, m).
        G: Tᵀ (G + K (q − q_rest)), (m,).
        B: Tᵀ B, (m, n_inputs), columns in ``robot.input_names`` order.
        S: T(q), (nv, m) (S(q) for the constraint basis).
        Sdot: Ṫ(q, ν), (nv, m).
    """

    M: FloatArray
    C: FloatArray
    G: FloatArray
    B: FloatArray
    S: FloatArray
    Sdot: FloatArray

    def acceleration(self, nu: Any, tau: Any, f_reduced: Any = None) -> FloatArray:
        """ẇ = M̄⁻¹ (B̄ τ + f̄ − C̄ w − Ḡ), (m,); ``f_reduced`` is an extra Tᵀ f (m,).

        The damper force Tᵀ D q̇ is not in these terms: pass it in ``f_reduced``."""
        rhs = self.B @ np.asarray(tau, float) - self.C @ np.asarray(nu, float) - self.G
        if f_reduced is not None:
            rhs = rhs + np.asarray(f_reduced, float)
        return np.asarray(np.linalg.solve(self.M, rhs))


@jit
def _motion(S: FloatArray, Td: FloatArray, B: FloatArray, nu: FloatArray, w: FloatArray,
            tau: FloatArray, v: FloatArray, a0: FloatArray, gen: FloatArray) -> None:
    """v = S ν (q̇), a0 = Ṫ w (q̈ at ẇ = 0), gen = B τ, all (nv,), into the given arrays."""
    nv = S.shape[0]
    for i in range(nv):
        s = 0.0
        for j in range(S.shape[1]):
            s += S[i, j] * nu[j]
        v[i] = s
        s = 0.0
        for j in range(Td.shape[1]):
            s += Td[i, j] * w[j]
        a0[i] = s
        s = 0.0
        for j in range(B.shape[1]):
            s += B[i, j] * tau[j]
        gen[i] = s


@jit
def _project_solve(M: FloatArray, T: FloatArray, h: FloatArray, gen: FloatArray,
                   extra: FloatArray, head: FloatArray, out: FloatArray) -> int:
    """Solve (TᵀMT + E) ẇ = Tᵀ(gen − h) by Cholesky (E = ``extra`` (k, k) added to the leading
    block, k ≥ 0); write ``out[:n] = head`` (n = head.size: 0, or nv for q̇) and
    ``out[n:n + m] = ẇ``. Returns 0, or j + 1 when the leading (j + 1)-minor is not positive
    (LAPACK's info; a NaN passes through to ẇ, as in OpenBLAS's dposv).

    T (nv, m) is mostly zeros (S = blkdiag(S_b, I)): the products skip its zero entries (the
    same sums, as adding 0·x leaves a finite sum unchanged); the Cholesky factor A = L Lᵀ is
    computed in place in A's lower triangle by rows (contiguous dot products)."""
    nv, m = T.shape
    nz = np.empty((m, nv), np.int64)  # the rows of T's non-zero entries, per column
    cnt = np.zeros(m, np.int64)
    for j in range(m):
        for r in range(nv):
            if T[r, j] != 0.0:
                nz[j, cnt[j]] = r
                cnt[j] += 1
    MT = np.empty((nv, m))
    for i in range(nv):
        for j in range(m):
            s = 0.0
            for c in range(cnt[j]):
                r = nz[j, c]
                s += M[i, r] * T[r, j]
            MT[i, j] = s
    A = np.empty((m, m))  # TᵀMT + E, lower triangle
    b = np.empty(m)  # Tᵀ(gen − h)
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for c in range(cnt[i]):
                r = nz[i, c]
                s += T[r, i] * MT[r, j]
            A[i, j] = s
        s = 0.0
        for c in range(cnt[i]):
            r = nz[i, c]
            s += T[r, i] * (gen[r] - h[r])
        b[i] = s
    for i in range(min(extra.shape[0], m)):  # the callers check k ≤ m: never write past A
        for j in range(min(i + 1, extra.shape[1])):
            A[i, j] += extra[i, j]
    for j in range(m):  # A = L Lᵀ, L lower triangular, in place (rows: contiguous dot products)
        for i in range(j, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            if i > j:
                A[i, j] = s / A[j, j]
            elif s > 0.0 or s != s:  # a NaN passes through
                A[j, j] = math.sqrt(s)
            else:
                return j + 1
    for j in range(m):  # L y = b
        s = b[j]
        for k in range(j):
            s -= A[j, k] * b[k]
        b[j] = s / A[j, j]
    for j in range(m - 1, -1, -1):  # Lᵀ ẇ = y
        s = b[j]
        for k in range(j + 1, m):
            s -= A[k, j] * b[k]
        b[j] = s / A[j, j]
    n0 = head.shape[0]
    for i in range(n0):
        out[i] = head[i]
    for j in range(m):
        out[n0 + j] = b[j]
    return 0


@jit
def _inverse_point(S: FloatArray, T: FloatArray, Td: FloatArray, nu: FloatArray,
                   w: FloatArray, wdot: FloatArray, v: FloatArray, acc: FloatArray) -> None:
    """v = S ν (q̇) and acc = Ṫ w + T ẇ (q̈), both (nv,), into the given arrays."""
    for i in range(S.shape[0]):
        s = 0.0
        for j in range(S.shape[1]):
            s += S[i, j] * nu[j]
        v[i] = s
        s, s2 = 0.0, 0.0
        for j in range(T.shape[1]):
            s += Td[i, j] * w[j]
            s2 += T[i, j] * wdot[j]
        acc[i] = s + s2


@jit
def _project(T: FloatArray, h: FloatArray, p: FloatArray, out: FloatArray) -> None:
    """out = Tᵀ (h − p), (m,), for T (nv, m) and h, p (nv,)."""
    for j in range(T.shape[1]):
        s = 0.0
        for r in range(T.shape[0]):
            s += T[r, j] * (h[r] - p[r])
        out[j] = s


class ProjectedDynamics:
    """Preallocated evaluator of Tᵀ(M T ẇ + (M Ṫ + C T) w + G + K(q − q_rest) + D q̇) for one
    robot and one basis (``basis=None``: T = S, w = ν). Holds its own ``pin.Data`` and scratch
    arrays: use one per thread. Inputs are not checked (the public functions check them).

    Hot path (the simulator): ``v, gen = motion(q, nu, tau)`` (q̇ = S ν, a new array, and the
    generalized force B τ − K(q − q_rest) − D q̇ in scratch, into which the caller may add its
    hooks), then ``solve(q, v, gen, t, extra, out)`` → ẇ written into ``out`` after q̇ (one
    RNEA, one CRBA, and one compiled kernel for TᵀMT and its Cholesky solve).
    :meth:`applied` and :meth:`acceleration` are the same path with new arrays.
    """

    def __init__(self, robot: Mechanism, basis: Basis | None = None) -> None:
        q0 = robot.neutral()
        self.robot, self.model, self.data = robot, robot.model, robot.model.createData()
        self.base, self.nb, self.mb = robot.base_model, robot.n_base, robot.base_model.nu
        self.S = robot.null_space(q0)  # arm block (identity) constant; base block refilled
        self.Sd = np.zeros_like(self.S)
        self.B = robot.input_matrix(q0)  # arm block constant; base block refilled
        self.basis = basis
        if basis is None:
            self.T, self.Td = self.S, self.Sd
        else:
            self.T = np.zeros((robot.nv, basis.columns))
            self.Td = np.zeros_like(self.T)
        self.passive = bool(robot.passive)
        self.nv = robot.nv
        self.w = np.zeros(self.T.shape[1])
        self._a0 = np.zeros(robot.nv)  # Ṫ w of the last motion(): RNEA's acceleration
        self._gen = np.zeros(robot.nv)  # the generalized force of the last motion()
        # inverse()'s own scratch (a call between motion() and solve() leaves theirs alone);
        # _zero is never written
        self._v, self._acc, self._p, self._zero = (np.zeros(robot.nv) for _ in range(4))

    def _fill(self, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Refresh S, Ṡ, B (and T, Ṫ) at (q, ν); returns w. The base fills read only the
        leading (base) entries of q and ν, so the full vectors are passed."""
        self.base.fill_null_space(q, nu, self.S, self.Sd)
        self.base.fill_input_matrix(q, self.B)
        if self.basis is None:
            return nu
        self.basis.fill(q, nu, self.T, self.Td)
        return self.basis.coordinates(q, nu)

    def motion(self, q: FloatArray, nu: FloatArray, tau: FloatArray
               ) -> tuple[FloatArray, FloatArray]:
        """(q̇ (nv,) a new array, B τ − K(q − q_rest) − D q̇ (nv,) in scratch that the next call
        overwrites); refreshes the blocks. τ: float64 (n_inputs,)."""
        if self.basis is None:  # the simulator's case, inlined
            self.base.fill_null_space(q, nu, self.S, self.Sd)
            self.base.fill_input_matrix(q, self.B)
            w = self.w = nu
        else:
            w = self.w = self._fill(q, nu)
        v, gen = np.empty(self.nv), self._gen
        _motion(self.S, self.Td, self.B, nu, w, tau, v, self._a0, gen)
        if self.passive:
            self.robot.passive_forces(q, v, add_to=gen)
        return v, gen

    def applied(self, q: FloatArray, nu: FloatArray, tau: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        """(q̇, B τ − K(q − q_rest) − D q̇), both (nv,) and new arrays; refreshes the blocks."""
        v, gen = self.motion(q, nu, np.ascontiguousarray(tau, dtype=float))
        return v, gen.copy()

    def solve(self, q: FloatArray, v: FloatArray, gen: FloatArray, t: float | None,
              extra_mass: FloatArray, out: FloatArray, head: FloatArray) -> None:
        """Write ``head`` (v, or an empty array) and after it ẇ (m,) into ``out``, for the
        applied force ``gen`` at the (q, ν) of the last :meth:`motion` (q̇ = v);
        ``extra_mass`` (k, k), k ≥ 0, is added to the leading block of TᵀMT (the linearly
        implicit contact term of :mod:`mmrbd.contact`). ``t`` only labels a SimulationError."""
        model, data = self.model, self.data
        h = pin.rnea(model, data, q, v, self._a0)
        info = _project_solve(pin.crba(model, data, q), self.T, h, gen, extra_mass, head, out)
        if info != 0:
            raise SimulationError(
                f"reduced mass matrix TᵀMT is not positive definite (its leading minor of "
                f"order {info} is ≤ 0)", t, "M")

    def acceleration(self, q: FloatArray, v: FloatArray, gen: FloatArray,
                     t: float | None = None, extra_mass: FloatArray | None = None
                     ) -> FloatArray:
        """ẇ (m,), a new array, for the applied force ``gen`` from :meth:`applied` (plus any
        hooks), at the (q, ν) of the last :meth:`applied` (see :meth:`solve`).

        Raises:
            ShapeError: ``extra_mass`` is not a square (k, k) matrix with k ≤ m.
        """
        out = np.empty(self.T.shape[1])
        extra = _NO_MASS if extra_mass is None else self.check_extra_mass(extra_mass)
        self.solve(q, v, np.ascontiguousarray(gen, float), t, extra, out, _EMPTY)
        return out

    def check_extra_mass(self, extra_mass: Any, name: str = "extra_mass") -> FloatArray:
        """``extra_mass`` as a C-contiguous float64 (k, k) matrix, k ≤ m (the leading block of
        TᵀMT it is added to), or a ShapeError naming it with the expected and received
        shapes. :meth:`solve` trusts its argument: check once where it enters."""
        m = self.T.shape[1]
        extra = np.ascontiguousarray(as_matrix(name, extra_mass))
        if extra.shape[0] != extra.shape[1] or extra.shape[0] > m:
            raise ShapeError(f"{name} (added to the leading (k, k) block of TᵀMT, k ≤ m = {m})",
                             (m, m), extra.shape)
        return extra

    def terms(self, q: FloatArray, nu: FloatArray) -> ReducedDynamics:
        """M̄, C̄, Ḡ, B̄, T, Ṫ at (q, ν) (new arrays)."""
        self._fill(q, nu)
        T, Td = self.T, self.Td
        model, data = self.model, self.data
        v = self.S.dot(nu)
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        G = pin.computeGeneralizedGravity(model, data, q)
        if self.passive:
            G -= self.robot.passive_forces(q, np.zeros_like(v), add_to=np.zeros_like(v))
        Tt = T.T
        TtM = Tt.dot(M)
        return ReducedDynamics(M=TtM.dot(T), C=TtM.dot(Td) + Tt.dot(C).dot(T),
                               G=Tt.dot(G), B=Tt.dot(self.B), S=T.copy(), Sdot=Td.copy())

    def mass_bias(self, q: FloatArray, nu: FloatArray
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(M̄ (m, m), C̄ w + Ḡ (m,), B̄ (m, n_inputs)) at (q, ν), new arrays: one CRBA and one
        RNEA, without forming C̄ (a law that needs only the velocity product, e.g. a computed
        torque on some rows). With RNEA(q, q̇, q̈) = M q̈ + C q̇ + G and T w = S ν = q̇:

            C̄ w + Ḡ = Tᵀ [RNEA(q, q̇, Ṫ w) + K (q − q_rest)]   (no damper, as in :meth:`terms`)
        """
        w = self._fill(q, nu)
        v = self.S.dot(nu)
        h = pin.rnea(self.model, self.data, q, v, self.Td.dot(w))
        if self.passive:
            zero = np.zeros_like(v)
            h -= self.robot.passive_forces(q, zero, add_to=zero.copy())
        T = self.T
        Tt = T.T
        return Tt.dot(pin.crba(self.model, self.data, q)).dot(T), Tt.dot(h), Tt.dot(self.B)

    def inverse(self, q: FloatArray, nu: FloatArray, wdot: FloatArray) -> FloatArray:
        """Tᵀ [RNEA(q, q̇, T ẇ + Ṫ w) + K(q − q_rest) + D q̇], (m,), a new array: one RNEA
        between two compiled kernels (:func:`_inverse_point`, :func:`_project`).
        ``wdot``: float64 (m,). Refreshes S, Ṡ (and T, Ṫ), not B."""
        if self.basis is None:
            self.base.fill_null_space(q, nu, self.S, self.Sd)
            w = nu
        else:
            w = self._fill(q, nu)
        v, acc = self._v, self._acc
        _inverse_point(self.S, self.T, self.Td, nu, w, wdot, v, acc)
        full = pin.rnea(self.model, self.data, q, v, acc)
        out = np.empty(self.T.shape[1])
        if self.passive:  # Tᵀ(full − p), p = −K(q − q_rest) − D q̇
            p = self._p
            p.fill(0.0)
            _project(self.T, full, self.robot.passive_forces(q, v, add_to=p), out)
        else:
            _project(self.T, full, self._zero, out)
        return out

    def multiplier(self, q: FloatArray, nu: FloatArray, tau: FloatArray,
                   f: FloatArray | None) -> FloatArray:
        """λ (k,) with Jᵀ λ = M q̈ + C q̇ + G + K(q − q_rest) + D q̇ − B τ − f (T must be S)."""
        v, gen = self.applied(q, nu, tau)
        if f is not None:
            gen += f
        ext = gen.copy()  # B τ + f − K(q − q_rest) − D q̇
        nud = self.acceleration(q, v, gen)
        qdd = self.S.dot(nud) + self.Sd.dot(nu)
        J = self.robot.constraint_jacobian(q)
        if J.shape[0] == 0:
            return np.zeros(0)
        lam, *_ = np.linalg.lstsq(J.T, pin.rnea(self.model, self.data, q, v, qdd) - ext,
                                  rcond=None)
        return np.asarray(lam)


def reduced_dynamics(robot: Mechanism, q: Any, nu: Any, ws: Any = None) -> ReducedDynamics:
    """M̄, C̄, Ḡ, B̄ of ``robot`` at (q, ν) in the basis S; see the module docstring.
    (Same as ``robot.reduced(q, nu)``; ``ws`` is accepted for compatibility and unused.)"""
    return robot.reduced(q, nu, ws)


def reduced_acceleration(
    robot: Mechanism, q: Any, nu: Any, tau: Any, f: Any = None, ws: Any = None
) -> FloatArray:
    """ν̇ (m,) for inputs τ (n_inputs,) and an extra generalized force f (nv,) [N, N m].

    One CRBA and one RNEA: Sᵀ RNEA(q, Sν, Ṡν) = Sᵀ M Ṡ ν + Sᵀ C S ν + Sᵀ G; damper and springs
    included. ``ws`` is accepted for compatibility and unused.

    A ``wheels="contact"`` robot is treated as frictionless here: its ground friction is
    applied only by :func:`mmrbd.simulate` (include it by passing its generalised force as f).
    """
    q, nu, tau = robot.check_q(q), robot.check_nu(nu), robot.check_tau(tau)
    f = None if f is None else as_array("f", f, (robot.nv,))
    ev = _evaluator(robot)
    v, gen = ev.applied(q, nu, tau)
    if f is not None:
        gen += f
    return ev.acceleration(q, v, gen)


def reduced_inverse_dynamics(
    robot: Mechanism, q: Any, nu: Any, nudot: Any, ws: Any = None
) -> FloatArray:
    """M̄ ν̇ + C̄ ν + Ḡ + Sᵀ D q̇, (m,): the reduced generalized force that produces ν̇ at (q, ν).

    One RNEA: Sᵀ [RNEA(q, Sν, Sν̇ + Ṡν) + K (q − q_rest) + D S ν]. Solve B̄ τ = (this) for τ.
    """
    q, nu = robot.check_q(q), robot.check_nu(nu)
    nudot = as_array("nudot", nudot, (robot.n_reduced,))
    return _evaluator(robot).inverse(q, nu, nudot)


def constraint_force(
    robot: Mechanism, q: Any, nu: Any, tau: Any, f: Any = None, ws: Any = None
) -> FloatArray:
    """The constraint force λ (k,) [N] with which the ground enforces J q̇ = 0.

    Solves Jᵀ λ = M q̈ + C q̇ + G + K(q − q_rest) + D q̇ − B τ − f with q̈ = S ν̇ + Ṡ ν; the
    right-hand side lies in the range of Jᵀ by construction of ν̇ (least squares is exact).
    For a differential drive λ is the lateral force at the axle along (sin θ, −cos θ).
    """
    q, nu, tau = robot.check_q(q), robot.check_nu(nu), robot.check_tau(tau)
    f = None if f is None else as_array("f", f, (robot.nv,))
    return _evaluator(robot).multiplier(q, nu, tau, f)


def _evaluator(robot: Mechanism) -> ProjectedDynamics:
    """The robot's per-thread evaluator when it offers one (mmrbd.Robot does), else a new one."""
    get = getattr(robot, "projected_dynamics", None)
    return get() if get is not None else ProjectedDynamics(robot)
