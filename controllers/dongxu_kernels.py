"""The compiled step of Dong and Xu's law (:mod:`.dongxu`), and the chain pieces it shares with
:mod:`.chained` (the z1 = θ chain's closed forms) and :mod:`.chain_tracking` (the error layer of
a chain of any length s ≥ 3). Kernels compiled by :func:`mmrbd._jit.jit`: float64 arrays and
floats in, results written into the arrays passed, nothing checked (the Python methods that
call them validate at the boundary).

One step of :class:`~.dongxu.DongXuRobust` is two kernels around the Pinocchio calls:

* :func:`prepare_step` (before them): the finiteness of the state, the chain maps
  z, u_I, Ω_I, Ω̇_I and the chain reference z*, u*, u̇*, Ω_I(q_I*) (z1 = θ chain; other chains
  are filled in by Python first), the refusal of a small |u1*|, the chain errors e, η_I, η̇_I,
  ṗ, Λ_I, V_I (:func:`chain_errors`), the arm rows η_II = q̇_II* − K_II e_II,
  η̇_II = q̈_II* − K_II (q̇_II − q̇_II*), Λ_II = e_II, and q̇ = Ω u, ξ = Ω η, ξ̇ = Ω̇ η + Ω η̇,
  q̇* = [Ω_I(q_I*) u*, q̇_II*];
* after them: :func:`finish_certainty` (ρ = χ = 0): rhs = Ωᵀ (M ξ̇ + C ξ + G), then
  :func:`solve_step`; or, with robust terms, :func:`project_regressor` (Y2 = Ωᵀ Y,
  rhs = Y2 a0), the terms in Python, then :func:`solve_step`. Both project
  B2 = Ωᵀ B, M2 = Ωᵀ M Ω, ũ = u − η; :func:`solve_step` forms rhs − Kp ũ − Λ, solves
  B2 τ = rhs (Gaussian elimination with partial pivoting) and V = ½ (2 V_I + e_IIᵀ e_II +
  ũᵀ M2 ũ).

Packed arguments (a numba call costs ≈ 0.3 µs plus ≈ 0.05 µs per argument): ``dims`` (int64)
= [kind, s, n_base, nv, m, p]; ``par`` the constants, ``w`` the controller's scratch and
``out`` the step's own results, each laid out by :func:`par_layout`, :func:`work_layout`,
:func:`out_layout` (named offsets; the Python side takes its views from the same functions).

Why one module: numba's on-disk cache is invalidated when a kernel's own source file changes,
not when a kernel it calls from another file does, so kernels that call each other live here;
:mod:`.chained` and :mod:`.chain_tracking` call them for their public methods.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mmrbd._checks import FloatArray
from mmrbd._jit import jit

__all__ = ["KIND_GIVEN", "KIND_THETA", "NON_FINITE", "SINGULAR_B2", "SMALL_RATE", "OutLayout",
           "ParLayout", "WorkLayout", "all_finite", "chain_errors", "finish_certainty",
           "lu_solve", "out_layout", "par_layout", "prepare_step", "project_regressor",
           "project_torque", "solve_step",
           "theta_maps", "theta_reference", "theta_z", "work_layout"]

IntArray = NDArray[np.int64]

#: dims[0]: the chain maps are the z1 = θ chain's, computed here; or given (filled by Python)
KIND_THETA, KIND_GIVEN = 0, 1
#: status codes of the kernels (0: done)
NON_FINITE, SMALL_RATE, SINGULAR_B2 = 1, 2, 3


# ---------------------------------------------------------------------------- z1 = θ chain
@jit
def _theta_trig(ox: float, oy: float, qI: FloatArray) -> tuple[float, float, float, float,
                                                               float]:
    """(θ, cos θ, sin θ, z2, z3) of the z1 = θ chain about the origin (ox, oy)."""
    x, y, th = qI[0] - ox, qI[1] - oy, qI[2]
    c, s = math.cos(th), math.sin(th)
    return th, c, s, x * s - y * c, x * c + y * s


@jit
def _theta_z_u_omega(ox: float, oy: float, qI: FloatArray, nuI: FloatArray, z: FloatArray,
                     u: FloatArray, Om: FloatArray) -> tuple[float, float, float, float, float]:
    """z, u = [ω, v − z2 ω] and Ω_I = [[c z2, c], [s z2, s], [1, 0]] into z (3,), u (2,) and
    the top-left (3, 2) block of Om; returns (c, s, z2, z3, ω)."""
    th, c, s, z2, z3 = _theta_trig(ox, oy, qI)
    v, w = nuI[0], nuI[1]
    z[0], z[1], z[2] = th, z2, z3
    u[0], u[1] = w, v - z2 * w
    Om[0, 0], Om[0, 1] = c * z2, c
    Om[1, 0], Om[1, 1] = s * z2, s
    Om[2, 0], Om[2, 1] = 1.0, 0.0
    return c, s, z2, z3, w


@jit
def theta_z(ox: float, oy: float, qI: FloatArray, z: FloatArray) -> None:
    """z = [θ, Δx sθ − Δy cθ, Δx cθ + Δy sθ] (3,), (Δx, Δy) = (x − ox, y − oy)."""
    th, _, _, z2, z3 = _theta_trig(ox, oy, qI)
    z[0], z[1], z[2] = th, z2, z3


@jit
def theta_maps(ox: float, oy: float, qI: FloatArray, nuI: FloatArray, z: FloatArray,
               u: FloatArray, Om: FloatArray, Omd: FloatArray) -> None:
    """z (3,), u (2,), and Ω_I, Ω̇_I into the top-left (3, 2) blocks of Om, Omd (other entries
    untouched), at (q_I, ν_I = [v, ω]): Ω̇_I = ω [[z3 c − z2 s, −s], [z3 s + z2 c, c], [0, 0]]."""
    c, s, z2, z3, w = _theta_z_u_omega(ox, oy, qI, nuI, z, u, Om)
    Omd[0, 0], Omd[0, 1] = w * (z3 * c - z2 * s), -s * w
    Omd[1, 0], Omd[1, 1] = w * (z3 * s + z2 * c), c * w
    Omd[2, 0], Omd[2, 1] = 0.0, 0.0


@jit
def theta_reference(ox: float, oy: float, qI: FloatArray, nuI: FloatArray, nudI: FloatArray,
                    z: FloatArray, u: FloatArray, ud: FloatArray, Om: FloatArray) -> None:
    """z*, u* = [ω*, v* − z2* ω*], u̇* = [ω̇*, v̇* − z3* ω*² − z2* ω̇*] into z (3,), u (2,),
    ud (2,), and Ω_I(q_I*) into the top-left (3, 2) block of Om."""
    _, _, z2, z3, w = _theta_z_u_omega(ox, oy, qI, nuI, z, u, Om)
    vd, wd = nudI[0], nudI[1]
    ud[0], ud[1] = wd, vd - z3 * w * w - z2 * wd


# ---------------------------------------------------------------------------- chain errors
@jit
def chain_errors(g: FloatArray, psi: FloatArray, z: FloatArray, u: FloatArray, zs: FloatArray,
                 us: FloatArray, uds: FloatArray, p: float, e: FloatArray
                 ) -> tuple[float, float, float, float, float, float, float, float]:
    """The error layer of :mod:`.chain_tracking` for a chain of length s = z.size: e = Ψ x
    into e (s,), and (η1, η2, η̇1, η̇2, ṗ, Λ1, Λ2, V_I). g = [μ1, μ2, μ3, k_1, …, k_{s−2}],
    psi = Ψ (s, s). Only Ψ's non-zero entries below the diagonal are summed, in increasing
    column order (s = 3: none, and the operations are the differential drive's)."""
    s = z.shape[0]
    mu1, mu2, mu3, k_last = g[0], g[1], g[2], g[s]
    u1, u2, us1, us2, uds1, uds2 = u[0], u[1], us[0], us[1], uds[0], uds[1]
    x, xd, ed, prods = np.empty(s), np.empty(s), np.empty(s), np.empty(s)
    for i in range(s):
        x[i] = z[i] - zs[i]
    xd[0] = u1 - us1  # ẋ along (10)
    for i in range(2, s):
        xd[i - 1] = z[i] * u1 - zs[i] * us1
    xd[s - 1] = u2 - us2
    for j in range(s):  # e = Ψ x, ė = Ψ ẋ
        a, b = x[j], xd[j]
        for i in range(j):
            c = psi[j, i]
            if c != 0.0:
                a += c * x[i]
                b += c * xd[i]
        e[j], ed[j] = a, b
    prods[0] = 1.0  # P_j = k_0 k_1 ⋯ k_{j−2} (0-based j ≥ 1), c_j = 1/P_j
    acc = 1.0
    for j in range(1, s):
        if j >= 2:
            acc *= g[1 + j]
        prods[j] = acc
    es, es1 = e[s - 1], e[s - 2]
    eta2 = us2 - mu3 * es - k_last * us1 * es1
    eta2d = uds2 - mu3 * ed[s - 1] - k_last * (uds1 * es1 + us1 * ed[s - 2])
    T = Td = 0.0  # T = Σ ψ_{s,i} x_{i+1}, Ṫ (s ≥ 4)
    tail = False
    for i in range(1, s - 1):
        c = psi[s - 1, i]
        if c != 0.0:
            tail = True
            T += c * x[i + 1]
            Td += c * xd[i + 1]
    if tail:
        eta2 = eta2 - us1 * T
        eta2d = eta2d - (uds1 * T + us1 * Td)
    S = 0.0  # Σ c_j e_j W_j, W_j = Σ ψ_ji z_{i+1} (s = 3: e2 z3)
    for j in range(1, s):
        W = 0.0
        some = False
        for i in range(1, min(j, s - 2) + 1):
            c = psi[j, i]
            if c != 0.0:
                some = True
                W += c * z[i + 1]
        if some:
            S += e[j] * W / prods[j]
    e1 = e[0]
    pdot = -mu2 * p - mu1 * e1 - S
    V = p * p + mu1 * e1 ** 2  # then + Σ c_j e_j², left to right
    for j in range(1, s):
        V += e[j] ** 2 / prods[j]
    return (us1 + p, eta2, uds1 + pdot, eta2d, pdot, mu1 * e1 + S, es / prods[s - 1], 0.5 * V)


# ---------------------------------------------------------------------------- layouts
class ParLayout(NamedTuple):
    """Offsets in ``par``: origin (2: the θ chain's), min_rate (1), g = [μ1, μ2, μ3, k…]
    (s + 1), psi (s·s), K_II (nv − n_base), Kp (m), a0 (p); size."""

    origin: int
    min_rate: int
    g: int
    psi: int
    K_II: int
    Kp: int
    a0: int
    size: int


class WorkLayout(NamedTuple):
    """Offsets in ``w`` (the controller's scratch): Om, Omd (nv·m, row-major (nv, m)); z, uI,
    zs, us, uds (the chain's and its reference's; s, 2, s, 2, 2); OmR (n_base·2: Ω_I(q_I*));
    qd, xi, xid (nv: q̇, ξ, ξ̇); lam, u, ut, rhs (m); B2, M2 (m·m); MOm (m·nv: Ωᵀ M); v2 (1:
    2 V_I + e_IIᵀ e_II); size."""

    Om: int
    Omd: int
    z: int
    uI: int
    zs: int
    us: int
    uds: int
    OmR: int
    qd: int
    xi: int
    xid: int
    lam: int
    u: int
    ut: int
    rhs: int
    B2: int
    M2: int
    MOm: int
    v2: int
    size: int


class OutLayout(NamedTuple):
    """Offsets in ``out`` (one step's results, a fresh array per step): e (s), eta, eta_dot,
    ut (m), qdot, qdot_ref (nv), tau (m), pdot, p, V (1 each); size."""

    e: int
    eta: int
    eta_dot: int
    ut: int
    qdot: int
    qdot_ref: int
    tau: int
    pdot: int
    p: int
    V: int
    size: int


@jit
def par_layout(s: int, n2: int, m: int, p: int) -> ParLayout:
    """The offsets of ``par`` for chain length s, n2 arm axes, m inputs, p parameters."""
    origin = 0
    min_rate = origin + 2
    g = min_rate + 1
    psi = g + s + 1
    K_II = psi + s * s
    Kp = K_II + n2
    a0 = Kp + m
    return ParLayout(origin, min_rate, g, psi, K_II, Kp, a0, a0 + p)


@jit
def work_layout(s: int, nb: int, nv: int, m: int) -> WorkLayout:
    """The offsets of ``w`` for chain length s, n_base, nv, m."""
    Om = 0
    Omd = Om + nv * m
    z = Omd + nv * m
    uI = z + s
    zs = uI + 2
    us = zs + s
    uds = us + 2
    OmR = uds + 2
    qd = OmR + 2 * nb
    xi = qd + nv
    xid = xi + nv
    lam = xid + nv
    u = lam + m
    ut = u + m
    rhs = ut + m
    B2 = rhs + m
    M2 = B2 + m * m
    MOm = M2 + m * m
    v2 = MOm + m * nv
    return WorkLayout(Om, Omd, z, uI, zs, us, uds, OmR, qd, xi, xid, lam, u, ut, rhs, B2, M2,
                      MOm, v2, v2 + 1)


@jit
def out_layout(s: int, nv: int, m: int) -> OutLayout:
    """The offsets of ``out`` for chain length s, nv, m."""
    e = 0
    eta = e + s
    eta_dot = eta + m
    ut = eta_dot + m
    qdot = ut + m
    qdot_ref = qdot + nv
    tau = qdot_ref + nv
    pdot = tau + m
    p = pdot + 1
    V = p + 1
    return OutLayout(e, eta, eta_dot, ut, qdot, qdot_ref, tau, pdot, p, V, V + 1)


# ---------------------------------------------------------------------------- the step
@jit
def _finite(a: FloatArray) -> bool:
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@jit
def all_finite(q: FloatArray, nu: FloatArray, xc: FloatArray) -> bool:
    """Every entry of q, ν and x_c (1-D arrays) is finite."""
    return _finite(q) and _finite(nu) and _finite(xc)


@jit
def prepare_step(dims: IntArray, par: FloatArray, w: FloatArray, q: FloatArray,
                 nu: FloatArray, xc: FloatArray, rq: FloatArray, rnu: FloatArray,
                 rnud: FloatArray, out: FloatArray) -> int:
    """Everything before the Pinocchio calls (module docstring), at state (q, ν, x_c = [p])
    and reference sample (q*, ν*, ν̇*). Returns 0, :data:`NON_FINITE` or :data:`SMALL_RATE`
    (|u1*| < min_rate; u* is in w's ``us``)."""
    kind, s, nb, nv, m = dims[0], dims[1], dims[2], dims[3], dims[4]
    if not all_finite(q, nu, xc):
        return NON_FINITE
    P, W, O = par_layout(s, nv - nb, m, dims[5]), work_layout(s, nb, nv, m), out_layout(s, nv, m)
    Om = w[W.Om:W.Om + nv * m].reshape((nv, m))
    Omd = w[W.Omd:W.Omd + nv * m].reshape((nv, m))
    z, uI, zs = w[W.z:W.z + s], w[W.uI:W.uI + 2], w[W.zs:W.zs + s]
    us, uds = w[W.us:W.us + 2], w[W.uds:W.uds + 2]
    OmR = w[W.OmR:W.OmR + 2 * nb].reshape((nb, 2))
    if kind == KIND_THETA:
        ox, oy = par[P.origin], par[P.origin + 1]
        theta_maps(ox, oy, q, nu, z, uI, Om, Omd)
        theta_reference(ox, oy, rq, rnu, rnud, zs, us, uds, OmR)
    if abs(us[0]) < par[P.min_rate]:
        return SMALL_RATE
    p = xc[0]
    psi = par[P.psi:P.psi + s * s].reshape((s, s))
    eta1, eta2, etad1, etad2, pdot, lam1, lam2, VI = chain_errors(
        par[P.g:P.g + s + 1], psi, z, uI, zs, us, uds, p, out[O.e:O.e + s])
    K = par[P.K_II:P.K_II + nv - nb]
    eta, etad = out[O.eta:O.eta + m], out[O.eta_dot:O.eta_dot + m]
    lam, u = w[W.lam:W.lam + m], w[W.u:W.u + m]
    eta[0], eta[1], etad[0], etad[1] = eta1, eta2, etad1, etad2
    lam[0], lam[1], u[0], u[1] = lam1, lam2, uI[0], uI[1]
    ee = 0.0
    for i in range(nv - nb):  # the arm rows: e_II = q_II − q_II*
        x, r = q[nb + i] - rq[nb + i], rnu[2 + i]
        eta[2 + i] = r - K[i] * x
        etad[2 + i] = rnud[2 + i] - K[i] * (nu[2 + i] - r)
        lam[2 + i] = x
        u[2 + i] = nu[2 + i]
        ee += x * x
    out[O.pdot], out[O.p] = pdot, p
    w[W.v2] = 2.0 * VI + ee
    qd, xi, xid = w[W.qd:W.qd + nv], w[W.xi:W.xi + nv], w[W.xid:W.xid + nv]
    for i in range(nv):  # q̇ = Ω u, ξ = Ω η, ξ̇ = Ω̇ η + Ω η̇
        a = b = c = d = 0.0
        for j in range(m):
            a += Om[i, j] * u[j]
            b += Om[i, j] * eta[j]
            c += Omd[i, j] * eta[j]
            d += Om[i, j] * etad[j]
        qd[i], out[O.qdot + i], xi[i], xid[i] = a, a, b, c + d
    for i in range(nb):  # q̇* = [Ω_I(q_I*) u*, q̇_II*]
        out[O.qdot_ref + i] = OmR[i, 0] * us[0] + OmR[i, 1] * us[1]
    for i in range(nv - nb):
        out[O.qdot_ref + nb + i] = rnu[2 + i]
    return 0


@jit
def _project(dims: IntArray, w: FloatArray, M: FloatArray, B: FloatArray, M2: FloatArray,
             out: FloatArray) -> None:
    """B2 = Ωᵀ B (into w), M2 = (Ωᵀ M) Ω (into M2), ũ = u − η (into w and out)."""
    s, nb, nv, m = dims[1], dims[2], dims[3], dims[4]
    W, O = work_layout(s, nb, nv, m), out_layout(s, nv, m)
    Om = w[W.Om:W.Om + nv * m].reshape((nv, m))
    B2 = w[W.B2:W.B2 + m * m].reshape((m, m))
    MOm = w[W.MOm:W.MOm + m * nv].reshape((m, nv))
    for a in range(m):
        for b in range(B.shape[1]):
            acc = 0.0
            for i in range(nv):
                acc += Om[i, a] * B[i, b]
            B2[a, b] = acc
        for j in range(nv):
            acc = 0.0
            for i in range(nv):
                acc += Om[i, a] * M[i, j]
            MOm[a, j] = acc
    for a in range(m):
        for b in range(m):
            acc = 0.0
            for j in range(nv):
                acc += MOm[a, j] * Om[j, b]
            M2[a, b] = acc
    for a in range(m):
        d = w[W.u + a] - out[O.eta + a]
        w[W.ut + a], out[O.ut + a] = d, d


@jit
def project_regressor(dims: IntArray, par: FloatArray, w: FloatArray, Y: FloatArray,
                      M: FloatArray, B: FloatArray, Y2: FloatArray, M2: FloatArray,
                      out: FloatArray) -> None:
    """Y2 = Ωᵀ Y (m, p) and rhs = Y2 a0 (w), then B2, M2 (into M2), ũ (Y (nv, p) the
    Slotine–Li regressor, M (nv, nv), B (nv, m))."""
    s, nb, nv, m, p = dims[1], dims[2], dims[3], dims[4], dims[5]
    P, W = par_layout(s, nv - nb, m, p), work_layout(s, nb, nv, m)
    Om = w[W.Om:W.Om + nv * m].reshape((nv, m))
    for a in range(m):
        r = 0.0
        for k in range(p):
            acc = 0.0
            for i in range(nv):
                acc += Om[i, a] * Y[i, k]
            Y2[a, k] = acc
            r += acc * par[P.a0 + k]
        w[W.rhs + a] = r
    _project(dims, w, M, B, M2, out)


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


@jit
def solve_step(dims: IntArray, par: FloatArray, w: FloatArray, M2: FloatArray,
               out: FloatArray) -> int:
    """rhs ← rhs − Kp ũ − Λ, τ = B2⁻¹ rhs (into out; B2 and rhs are overwritten) and
    V = ½ (v2 + ũᵀ M2 ũ). Returns 0 or :data:`SINGULAR_B2` (an exactly zero pivot)."""
    s, nb, nv, m = dims[1], dims[2], dims[3], dims[4]
    P, W, O = par_layout(s, nv - nb, m, dims[5]), work_layout(s, nb, nv, m), out_layout(s, nv, m)
    A = w[W.B2:W.B2 + m * m].reshape((m, m))
    ut, x = w[W.ut:W.ut + m], out[O.tau:O.tau + m]
    for a in range(m):
        r = w[W.rhs + a] - par[P.Kp + a] * ut[a]
        x[a] = r - w[W.lam + a]
    if lu_solve(A, x, x) != 0:  # B2 τ = rhs, in place (b and out may be one array)
        return SINGULAR_B2
    quad = 0.0  # ũᵀ M2 ũ as (ũᵀ M2) ũ
    for b in range(m):
        acc = 0.0
        for a in range(m):
            acc += ut[a] * M2[a, b]
        quad += acc * ut[b]
    out[O.V] = 0.5 * (w[W.v2] + quad)
    return 0


@jit
def project_torque(dims: IntArray, par: FloatArray, w: FloatArray, tn: FloatArray,
                   M: FloatArray, B: FloatArray, M2: FloatArray, out: FloatArray) -> None:
    """rhs = Ωᵀ tn (w; tn = M ξ̇ + C ξ + G (nv,), the nominal torque from two RNEA), then
    B2, M2 (into M2), ũ."""
    s, nb, nv, m = dims[1], dims[2], dims[3], dims[4]
    W = work_layout(s, nb, nv, m)
    Om = w[W.Om:W.Om + nv * m].reshape((nv, m))
    for a in range(m):
        acc = 0.0
        for i in range(nv):
            acc += Om[i, a] * tn[i]
        w[W.rhs + a] = acc
    _project(dims, w, M, B, M2, out)


@jit
def finish_certainty(dims: IntArray, par: FloatArray, w: FloatArray, tn: FloatArray,
                     M: FloatArray, B: FloatArray, out: FloatArray) -> int:
    """The step after the Pinocchio calls without robust terms: :func:`project_torque` (M2
    into w), then :func:`solve_step`."""
    s, nb, nv, m = dims[1], dims[2], dims[3], dims[4]
    W = work_layout(s, nb, nv, m)
    M2 = w[W.M2:W.M2 + m * m].reshape((m, m))
    project_torque(dims, par, w, tn, M, B, M2, out)
    return solve_step(dims, par, w, M2, out)
