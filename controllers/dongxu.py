"""Dong and Xu's robust tracking controller for a mobile manipulator, on the S(q) projection in
chained coordinates (Dong–Xu Sec. 3, reconstructed in ERRATA.md), for any arm URDF mounted on a
differential-drive base.

Coordinates: z = φ1(q_I) (chain, :mod:`chained`), u = [u_I, q̇_II] with q̇ = Ω(q) u,
Ω = diag(f φ2, I). Errors e1..e3 = z − z* (Ψ = I for s = 3), e_II = q_II − q_II*.

    η1 = u1* + p,   η2 = u2* − μ3 e3 − k1 u1* e2,   η_II = q̇_II* − K_II e_II
    ṗ = −μ2 p − μ1 e1 − e2 z3                                   (actual z3)
    Λ = [μ1 e1 + e2 z3, e3 / k1, e_II]
    ũ = u − η,  Y2 = Ωᵀ Y(q, q̇, Ωη, Ω̇η + Ωη̇)  (Slotine–Li regressor: Y2 a = M2 η̇ + C2 η + G2)
    τ = B2⁻¹ [Y2 (a0 − ρ Y2ᵀũ / (‖Y2ᵀũ‖ + δ)) − χ1² ũ / (χ1 ‖ũ‖ + δ) − Kp ũ − Λ]
    χ1 = ‖Ω‖ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)],  B2 = Ωᵀ B,  M2 = Ωᵀ M Ω,  C2 = Ωᵀ (M Ω̇ + C Ω)

Lyapunov function (logged as ``V``):
    V = ½ (p² + μ1 e1² + e2² + e3²/k1 + e_IIᵀ e_II + ũᵀ M2 ũ)
    V̇ ≤ −μ2 p² − (μ3/k1) e3² − e_IIᵀ K_II e_II − ũᵀ Kp ũ + (ρ + 1) δ(t).

With ``rho = 0`` and ``c1 = c2 = 0`` the law is the certainty-equivalence computed torque
τ = B2⁻¹ [M2 η̇ + C2 η + G2 − Kp ũ − Λ] on the nominal model (the baseline of the scenarios).

Two ways to run it: digital (``__call__``: sampled, the internal state p advanced by Euler over
the control period) and continuous (``initial_state`` / ``evaluate``, integrated with the plant by
``mmrbd.simulate(..., continuous=True)``, as the paper's analysis assumes).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import eigh

from mmrbd._checks import FloatArray
from mmrbd.bases import DifferentialDrive
from mmrbd.errors import ControllerError, ModelError
from mmrbd.regressor import inertial_bodies, parameter_vector, slotine_li_regressor
from mmrbd.robot import Robot

from .chained import ChainedForm, ThetaChain
from .references import RefSample

__all__ = ["DongXuGains", "DongXuRobust", "RobustnessBound", "chained_dynamics"]


@dataclass(frozen=True)
class RobustnessBound:
    """δ(t) > 0 with ∫δ < ∞ (the paper), plus an optional floor (sampled control needs one).

    ``kind`` "exp": δ = δ0 e^{−α t};  "power": δ = δ0 / (1 + t)^α  (α > 1);  then max(δ, floor).
    """

    delta0: float = 1.0
    alpha: float = 0.5
    kind: str = "exp"
    floor: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("exp", "power"):
            raise ModelError(f"RobustnessBound.kind must be 'exp' or 'power', got {self.kind!r}")
        if not self.delta0 > 0 or not self.alpha > 0 or self.floor < 0:
            raise ModelError(f"need delta0 > 0, alpha > 0, floor ≥ 0; got {self}")
        if self.kind == "power" and self.alpha <= 1:
            raise ModelError("the power form needs alpha > 1 for ∫δ < ∞")

    def __call__(self, t: float) -> float:
        d = (self.delta0 * math.exp(-self.alpha * t) if self.kind == "exp"
             else self.delta0 / (1.0 + t) ** self.alpha)
        return max(d, self.floor)


@dataclass(frozen=True)
class DongXuGains:
    """μ1, μ2, μ3 > 0, k1 > 0 (the s = 3 chain), K_II (n2,) and Kp (m,) per axis."""

    mu1: float = 1.0
    mu2: float = 2.0
    mu3: float = 2.0
    k1: float = 1.0
    K_II: float | Sequence[float] = 2.0
    Kp: float | Sequence[float] = 5.0


def _block_omega(chain: ChainedForm, q: FloatArray, nu: FloatArray, n2: int
                 ) -> tuple[FloatArray, FloatArray]:
    m = 2 + n2
    Om = np.zeros((3 + n2, m))
    Omd = np.zeros((3 + n2, m))
    Om[:3, :2] = chain.omega(q[:3])
    Omd[:3, :2] = chain.omega_dot(q[:3], nu[:2])
    Om[3:, 2:] = np.eye(n2)
    return Om, Omd


def chained_dynamics(model: Robot, chain: ChainedForm, q: FloatArray, nu: FloatArray
                     ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """M2, C2, G2, B2 of (12) at (q, ν): Ωᵀ M Ω, Ωᵀ (M Ω̇ + C Ω) (Christoffel C), Ωᵀ G, Ωᵀ B."""
    n2 = model.nv - 3
    Om, Omd = _block_omega(chain, q, nu, n2)
    v = model.velocity(q, nu)
    M = model.mass_matrix(q)
    C = model.coriolis_matrix(q, v)
    return (Om.T @ M @ Om, Om.T @ (M @ Omd + C @ Om), Om.T @ model.potential_forces(q),
            Om.T @ model.input_matrix(q))


class DongXuRobust:
    """The robust law on a nominal ``model`` (any arm on a differential drive).

    Args:
        model: the controller's nominal robot (its inertial parameters are a0).
        reference: ``ref(t) -> RefSample`` (q*, ν*, ν̇*), feasible and C².
        dt: control period [s] for the digital mode (p advanced by Euler).
        chain: :class:`ThetaChain` (default) or :class:`XChain`.
        rho: bound on ‖a − a0‖ (0: no parameter-robust term).
        c1, c2: ‖F + D‖ ≤ c1 + c2 ‖q̇‖ (friction/disturbance bound; 0: no such term).
        delta: δ(t).
        gains: :class:`DongXuGains`.
        sampling_margin: in the digital mode, δ is kept above ``sampling_margin`` × δ_c,
            evaluated at the current state (ERRATA: below δ_c the held robust terms chatter at
            the sample rate). The paper's δ(t) → 0 is a continuous-time result; 0 disables it.
            Measured on the ``dongxu`` scenario at 1 kHz: chattering at 1.5, none at 2 (the
            default) with the generalised δ_c; the ERRATA bound is ≈ 4.4 × larger there.
        guard: how δ_c is computed: "generalized" (default), T λmax(ρ Y2 Y2ᵀ + χ1² I, M2)/2,
            the generalised eigenvalue of the held loop; or "errata",
            (ρ λmax(Y2 Y2ᵀ) + χ1²) T / (2 λmin(M2)), ERRATA's (more conservative) bound.
    """

    def __init__(self, model: Robot, reference: Callable[[float], RefSample], dt: float,
                 chain: ChainedForm | None = None, rho: float = 0.0, c1: float = 0.0,
                 c2: float = 0.0, delta: RobustnessBound | None = None,
                 gains: DongXuGains | None = None, sampling_margin: float = 2.0,
                 guard: str = "generalized") -> None:
        if not isinstance(model.base_model, DifferentialDrive):
            raise ModelError(f"DongXuRobust needs a differential-drive base, got "
                             f"{model.base_model!r}")
        if model.passive:
            raise ModelError(f"DongXuRobust needs a fully actuated arm; passive joints: "
                             f"{list(model.passive)}")
        self.model = model
        self.reference = reference
        self.dt = float(dt)
        self.chain = chain or ThetaChain()
        self.rho, self.c1, self.c2 = float(rho), float(c1), float(c2)
        self.delta = delta or RobustnessBound()
        self.g = gains or DongXuGains()
        self.sampling_margin = float(sampling_margin)
        if guard not in ("generalized", "errata"):
            raise ModelError(f"guard must be 'generalized' or 'errata', got {guard!r}")
        self.guard = guard
        self.n2 = model.nv - 3
        self.m = model.n_reduced
        self.K_II = np.broadcast_to(np.asarray(self.g.K_II, float), (self.n2,)).copy()
        self.Kp = np.broadcast_to(np.asarray(self.g.Kp, float), (self.m,)).copy()
        self.bodies = inertial_bodies(model)
        self.a0 = parameter_vector(model, self.bodies)
        self._ws = model.workspace()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.p = 0.0
        self._log: dict[str, Any] = {}

    def initial_state(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Initial internal state [p] for the continuous mode."""
        self.reset()
        return np.zeros(1)

    # ------------------------------------------------------------------ the law
    def evaluate(self, t: float, q: FloatArray, nu: FloatArray, xc: FloatArray,
                 sampled: bool = False) -> tuple[FloatArray, FloatArray]:
        """τ (n_inputs,) and ṗ (1,) at (t, q, ν) with internal state xc = [p].

        ``sampled``: the result will be held over the control period (digital mode), so δ is
        kept above ``sampling_margin`` × δ_c.
        """
        g, chain, model = self.g, self.chain, self.model
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(nu)) and np.all(np.isfinite(xc))):
            raise ControllerError("non-finite state given to the controller (the integration "
                                  "diverged: step too large for the gains?)")
        p = float(xc[0])
        qI, nuI = q[:3], nu[:2]
        chain.check(qI)
        ref = self.reference(t)
        chain.check(ref.q[:3])
        z = chain.z(qI)
        uI = chain.u(qI, nuI)
        zs, us, uds = chain.reference(ref.q[:3], ref.nu[:2], ref.nudot[:2])
        min_rate = getattr(chain, "min_rate", 0.0)
        if abs(us[0]) < min_rate:
            raise ControllerError(
                f"reference u1* = {us[0]:.3g} is too small (|u1*| < {min_rate}): the z1 = "
                f"{chain.name} chain needs u1* bounded away from zero (e.g. ω* ≠ 0)"
            )
        e = z - zs
        eII = q[3:] - ref.q[3:]
        eII_dot = nu[2:] - ref.nu[2:]
        eta = np.empty(self.m)
        eta[0] = us[0] + p
        eta[1] = us[1] - g.mu3 * e[2] - g.k1 * us[0] * e[1]
        eta[2:] = ref.nu[2:] - self.K_II * eII
        pdot = -g.mu2 * p - g.mu1 * e[0] - e[1] * z[2]
        e2d = z[2] * uI[0] - zs[2] * us[0]
        e3d = uI[1] - us[1]
        eta_dot = np.empty(self.m)
        eta_dot[0] = uds[0] + pdot
        eta_dot[1] = uds[1] - g.mu3 * e3d - g.k1 * (uds[0] * e[1] + us[0] * e2d)
        eta_dot[2:] = ref.nudot[2:] - self.K_II * eII_dot
        Lam = np.concatenate(([g.mu1 * e[0] + e[1] * z[2], e[2] / g.k1], eII))
        u = np.concatenate((uI, nu[2:]))
        Om, Omd = _block_omega(chain, q, nu, self.n2)
        qdot = Om @ u
        Y = slotine_li_regressor(model, q, qdot, Om @ eta, Omd @ eta + Om @ eta_dot, self._ws,
                                 self.bodies)
        Y2 = Om.T @ Y
        B2 = Om.T @ model.input_matrix(q)
        ut = u - eta
        chi1 = np.linalg.norm(Om, 2) * (self.c1 + self.c2 * (np.linalg.norm(qdot[:3])
                                                            + np.linalg.norm(qdot[3:])))
        M2 = Om.T @ model.mass_matrix(q, self._ws) @ Om
        # ERRATA: held over T, the robust terms act near ũ = 0 as the gain
        # (ρ Y2 Y2ᵀ + χ1² I)/δ on ũ through M2⁻¹; the sampled loop is stable only for δ > δ_c,
        # δ_c = T λmax(ρ Y2 Y2ᵀ + χ1² I, M2) / 2 (generalised eigenvalue). ERRATA's
        # (ρ λmax(Y2 Y2ᵀ) + χ1²) T / (2 λmin(M2)) bounds it from above (``guard="errata"``).
        G = self.rho * (Y2 @ Y2.T) + chi1**2 * np.eye(self.m)
        if self.guard == "errata":
            lam = (float(np.linalg.eigvalsh(G)[-1]) / float(np.linalg.eigvalsh(M2)[0]))
        else:
            lam = float(eigh(G, M2, eigvals_only=True)[-1])
        delta_c = lam * self.dt / 2.0
        delta = self.delta(t)
        if sampled:
            delta = max(delta, self.sampling_margin * delta_c)
        rhs = Y2 @ self.a0
        if self.rho > 0:
            w = Y2.T @ ut
            rhs = rhs - self.rho * (Y2 @ w) / (np.linalg.norm(w) + delta)
        if chi1 > 0:
            rhs = rhs - chi1**2 * ut / (chi1 * np.linalg.norm(ut) + delta)
        rhs = rhs - self.Kp * ut - Lam
        try:
            tau = np.linalg.solve(B2, rhs)
        except np.linalg.LinAlgError:
            raise ControllerError(f"B2 = Ωᵀ B is singular (chain {chain.name})") from None
        V = 0.5 * (p * p + g.mu1 * e[0] ** 2 + e[1] ** 2 + e[2] ** 2 / g.k1 + eII @ eII
                   + ut @ M2 @ ut)
        self._log = {"V": V, "p": p, "e_chain": e.copy(), "u_tilde": ut.copy(), "eta": eta.copy(),
                     "eta_dot": eta_dot.copy(),
                     "delta": delta, "delta_c": delta_c, "chi1": chi1, "q_ref": ref.q.copy()}
        return np.asarray(tau), np.array([pdot])

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Digital mode: τ at the sample, then p ← p + T ṗ."""
        tau, pdot = self.evaluate(t, q, nu, np.array([self.p]), sampled=True)
        self.p += self.dt * float(pdot[0])
        return tau

    def log(self) -> dict[str, Any]:
        return dict(self._log)
