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

The split form (``form="split"``, a departure from the print that keeps its proof): the
uncertainty is described per body and per axis, ‖a_k − a0_k‖ ≤ ρ_k and
|F_j + D_j| ≤ c1_j + c2_j |q̇_j|, and the two robust terms become sums of terms of the same shape,

    − Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k) − Σ_i χ_i² ũ_i/(χ_i |ũ_i| + δ_i) e_i,   w_k = Y2kᵀ ũ,

with V̇ ≤ … + Σ_k ρ_k δ_k + Σ_i δ_i. With one body group it is the paper's ρ-term. It matters
under sampling: each δ gets its own guard, so the light wrist (whose held loop limits the
paper's single δ) no longer throttles the base and shoulder terms.

With ``rho = 0`` and ``c1 = c2 = 0`` the law is the certainty-equivalence computed torque
τ = B2⁻¹ [M2 η̇ + C2 η + G2 − Kp ũ − Λ] on the nominal model (the baseline of the scenarios).

Two ways to run it: digital (``__call__``: sampled, the internal state p advanced by Euler over
the control period) and continuous (``initial_state`` / ``evaluate``, integrated with the plant by
``mmrbd.simulate(..., continuous=True)``, as the paper's analysis assumes).

Sampling guard (mmrbd's addition; ERRATA's "sampling matters"): near ũ = 0 the robust terms act
as the gain G/δ (G = ρ Y2 Y2ᵀ + χ1² I in the paper's form), on top of Kp. Held over a period T
the loop M2 ũ̇ = −(Kp + G/δ) ũ is forward Euler, stable only while T λmax(Kp + G/δ, M2)/2 < 1,
i.e. for δ > δ_c. Each step δ is raised to where that number is 1/``sampling_margin`` (T is the
control period, or the integration step in the continuous mode). Measured on the ``dongxu``
scenario, the paper's form chatters just below δ_c (at 0.7 δ_c) and not at δ_c, at
0.5–5 kHz; ERRATA's cruder bound (ρ λmax(Y2 Y2ᵀ) + χ1²) T/(2 λmin(M2)) is 3.8 × δ_c there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import eigh

from mmrbd._checks import (
    FloatArray,
    as_choice,
    as_gains,
    as_instance,
    as_nonnegative,
    as_positive,
    call_checked,
)
from mmrbd.bases import DifferentialDrive
from mmrbd.errors import ControllerError, ModelError, UnknownNameError
from mmrbd.reduced import ProjectedDynamics
from mmrbd.regressor import (
    inertial_bodies,
    link_bodies,
    parameter_vector,
    slotine_li_regressor,
)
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
        as_choice("RobustnessBound.kind", self.kind, ("exp", "power"))
        for name in ("delta0", "alpha", "floor"):
            as_nonnegative(f"RobustnessBound.{name}", getattr(self, name))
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

    def __post_init__(self) -> None:
        for name in ("mu1", "mu2", "mu3", "k1"):
            as_positive(f"DongXuGains.{name}", getattr(self, name))
        for name in ("K_II", "Kp"):  # shapes are checked against the robot by DongXuRobust
            as_gains(f"DongXuGains.{name}", getattr(self, name), max(1, np.size(getattr(
                self, name))))


def _inv(x: float) -> float:
    """1/x with 1/0 = ∞ and 1/∞ = 0."""
    return math.inf if x == 0 else 1.0 / x


def _block_omega(chain: ChainedForm, q: FloatArray, nu: FloatArray, n2: int
                 ) -> tuple[FloatArray, FloatArray]:
    m = 2 + n2
    Om = np.zeros((3 + n2, m))
    Omd = np.zeros((3 + n2, m))
    Om[:3, :2] = chain.omega(q[:3])
    Omd[:3, :2] = chain.omega_dot(q[:3], nu[:2])
    Om[3:, 2:] = np.eye(n2)
    return Om, Omd


class ChainedBasis:
    """Ω(q) = blkdiag(Ω_I(q_I), I) of a chained form as a :class:`mmrbd.reduced.Basis`
    (q̇ = Ω u, u = [φ2⁻¹ ν_I, q̇_arm]), for :class:`mmrbd.reduced.ProjectedDynamics`."""

    def __init__(self, chain: ChainedForm, nv: int) -> None:
        self.chain, self.columns = chain, nv - 1

    def fill(self, q: FloatArray, nu: FloatArray, T: FloatArray, Td: FloatArray) -> None:
        T[:3, :2] = self.chain.omega(q[:3])
        Td[:3, :2] = self.chain.omega_dot(q[:3], nu[:2])
        np.fill_diagonal(T[3:, 2:], 1.0)

    def coordinates(self, q: FloatArray, nu: FloatArray) -> FloatArray:
        return np.concatenate((self.chain.u(q[:3], nu[:2]), nu[2:]))


def chained_dynamics(model: Robot, chain: ChainedForm, q: FloatArray, nu: FloatArray
                     ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """M2, C2, G2, B2 of (12) at (q, ν): Ωᵀ M Ω, Ωᵀ (M Ω̇ + C Ω) (Christoffel C), Ωᵀ G, Ωᵀ B,
    from the one evaluator of the projected dynamics with T = Ω."""
    q, nu = model.check_q(q), model.check_nu(nu)
    red = ProjectedDynamics(model, ChainedBasis(chain, model.nv)).terms(q, nu)
    return red.M, red.C, red.G, red.B


class DongXuRobust:
    """The robust law on a nominal ``model`` (any arm on a differential drive).

    Args:
        model: the controller's nominal robot (its inertial parameters are a0).
        reference: ``ref(t) -> RefSample`` (q*, ν*, ν̇*), feasible and C².
        dt: control period [s] in the digital mode (p advanced by Euler); in the continuous
            mode, the integration step (see ``step_guard``).
        chain: :class:`ThetaChain` (default, about the world origin) or :class:`XChain`.
        form: "paper" (default): one ρ-term and one χ1-term sharing δ, exactly the paper's law;
            "split": one ρ-term per uncertain body and one χ-term per axis, each with its own δ
            (see :meth:`_split_terms`). The paper's form is the split form with a single group.
        rho: ("paper") bound on ‖a − a0‖ over all Slotine–Li parameters (0: no ρ-term).
        rho_bodies: ("split") ``{link name: ρ_k}`` with ‖a_k − a0_k‖ ≤ ρ_k for the body that
            carries the link; bodies not listed are taken as exact.
        c1, c2: ("paper") scalars with ‖F + D‖ ≤ c1 + c2 ‖q̇‖; ("split") per coordinate,
            (nv,) or broadcast, with |F_j + D_j| ≤ c1_j + c2_j |q̇_j| [N | N m, N s/m | N m s].
            0: no such term.
        delta: δ(t).
        gains: :class:`DongXuGains`.
        sampling_margin: the guard keeps the held loop's gain, Kp plus the robust terms'
            linearisation G/δ, at T λmax(Kp + G/δ, M2)/2 ≤ 1/``sampling_margin``, evaluated at
            the current state (ERRATA: past the limit the held robust terms chatter at the
            sample rate). The paper's δ(t) → 0 is a continuous-time result; 0 disables the
            guard. If Kp alone takes the whole margin, the controller stops with a
            ``ControllerError`` naming the configuration. Measured on ``dongxu`` (δ(t) → 0, so
            the guard sets δ): the paper's form chatters (5–8 N m per sample) at margin 0.7
            and not at 1.0, at 0.5, 1, 2 and 5 kHz alike; the split form first chatters at
            0.5. The default 1.25 keeps a 25 % reserve.
        guard: "generalized" (default): the above, with generalised eigenvalues; "errata":
            δ ≥ margin × (ρ λmax(Y2 Y2ᵀ) + χ1²) T / (2 λmin(M2)), ERRATA's bound, without Kp.
        step_guard: in the continuous mode too, keep δ above the guard with T = ``dt`` (pass
            the integration step): an explicit integrator cannot follow a gain ≫ 1/h any more
            than a sampled one can (RK4: |λ h| < 2.8). Default True; False gives the paper's
            unguarded δ(t), which then needs h small enough by itself.
    """

    def __init__(self, model: Robot, reference: Callable[[float], RefSample], dt: float,
                 chain: ChainedForm | None = None, rho: float = 0.0,
                 c1: float | Sequence[float] = 0.0,
                 c2: float | Sequence[float] = 0.0, delta: RobustnessBound | None = None,
                 gains: DongXuGains | None = None, sampling_margin: float = 1.25,
                 guard: str = "generalized", form: str = "paper",
                 rho_bodies: Mapping[str, float] | None = None, step_guard: bool = True
                 ) -> None:
        as_instance("model", model, Robot, "an mmrbd.Robot (from mmrbd.load_robot)")
        if not isinstance(model.base_model, DifferentialDrive):
            raise ModelError(f"DongXuRobust needs a differential-drive base, got "
                             f"{model.base_model!r}")
        if model.passive:
            raise ModelError(f"DongXuRobust needs a fully actuated arm; passive joints: "
                             f"{list(model.passive)}")
        dt = as_positive("dt", dt)
        as_instance("chain", chain, (ChainedForm, type(None)),
                    "a ChainedForm (ThetaChain(), XChain()) or None")
        as_nonnegative("rho", rho)
        as_gains("c1", c1, model.nv), as_gains("c2", c2, model.nv)
        as_instance("delta", delta, (RobustnessBound, type(None)), "a RobustnessBound or None")
        as_instance("gains", gains, (DongXuGains, type(None)), "a DongXuGains or None")
        if gains is not None:
            as_gains("gains.K_II", gains.K_II, model.nv - 3)
            as_gains("gains.Kp", gains.Kp, model.n_reduced)
        as_nonnegative("sampling_margin", sampling_margin)
        as_instance("rho_bodies", rho_bodies, (Mapping, type(None)),
                    "a dict {link name: ρ_k ≥ 0} or None")
        for link, r in (rho_bodies or {}).items():
            as_nonnegative(f"rho_bodies[{link!r}]", r)
        as_instance("step_guard", step_guard, (bool, np.bool_), "True or False")
        call_checked("reference", reference, (0.0,), RefSample.shapes(model.nq, model.n_reduced))
        self.model = model
        self.reference = reference
        self.dt = float(dt)
        self.chain = chain or ThetaChain()
        if self.chain.n_base != 3:
            raise ModelError(f"DongXuRobust is built for the differential drive's s = 3 chain "
                             f"(ThetaChain, XChain); got {type(self.chain).__name__} with "
                             f"{self.chain.n_base} base coordinates")
        if form not in ("paper", "split"):
            raise ModelError(f"form must be 'paper' or 'split', got {form!r}")
        self.form = form
        self.delta = delta or RobustnessBound()
        self.g = gains or DongXuGains()
        self.sampling_margin = float(sampling_margin)
        if guard not in ("generalized", "errata"):
            raise ModelError(f"guard must be 'generalized' or 'errata', got {guard!r}")
        self.guard = guard
        self.step_guard = bool(step_guard)
        self.n2 = model.nv - 3
        self.m = model.n_reduced
        self.K_II = np.broadcast_to(np.asarray(self.g.K_II, float), (self.n2,)).copy()
        self.Kp = np.broadcast_to(np.asarray(self.g.Kp, float), (self.m,)).copy()
        self.bodies = inertial_bodies(model)
        self.a0 = parameter_vector(model, self.bodies)
        nv = model.nv
        if form == "paper":
            if rho_bodies is not None:
                raise ModelError("rho_bodies needs form='split' (the paper's form has one ρ)")
            if np.ndim(c1) or np.ndim(c2):
                raise ModelError("per-coordinate c1, c2 need form='split' (the paper's χ1 "
                                 "bounds ‖F + D‖ with two scalars)")
            self.rho = float(rho)
            self.c1, self.c2 = float(np.asarray(c1)), float(np.asarray(c2))
            self._groups: list[tuple[NDArray[np.intp], float]] = (
                [(np.arange(self.a0.size), self.rho)] if self.rho > 0 else [])
        else:
            self._groups = self._body_groups(rho, rho_bodies)
            self.rho = float(sum(r for _, r in self._groups))
            self.c1 = np.broadcast_to(np.asarray(c1, float), (nv,)).copy()
            self.c2 = np.broadcast_to(np.asarray(c2, float), (nv,)).copy()
        if self.rho < 0 or np.any(np.asarray(self.c1) < 0) or np.any(np.asarray(self.c2) < 0):
            raise ModelError(f"need ρ, c1, c2 ≥ 0; got rho={rho}, c1={c1}, c2={c2}")
        self._ws = model.workspace()
        self._deltas = np.zeros(0)  # the split form's δ per term at the last evaluation
        self.reset()

    def _body_groups(self, rho: float, rho_bodies: Mapping[str, float] | None
                     ) -> list[tuple[NDArray[np.intp], float]]:
        """[(columns of Y for one body, ρ_k)] from ``{link name: ρ_k}`` (split form)."""
        if rho > 0:
            raise ModelError("form='split' takes its bounds per body: pass rho_bodies="
                             "{link name: ρ_k} (ρ_k ≥ ‖a_k − a0_k‖), not rho")
        if rho_bodies is None:
            return []
        carried = link_bodies(self.model)
        per_joint: dict[int, float] = {}
        for name, r in rho_bodies.items():
            if name not in carried:
                raise UnknownNameError("link", name, list(carried))
            if not r >= 0:
                raise ModelError(f"rho_bodies[{name!r}] must be ≥ 0, got {r}")
            j = carried[name]
            if j not in self.bodies:
                raise ModelError(f"link {name!r} carries no mass (its body has no inertial "
                                 f"parameters to be uncertain about)")
            # links merged into one body: ‖Δa_body‖ ≤ Σ ‖Δa_link‖
            per_joint[j] = per_joint.get(j, 0.0) + float(r)
        return [(np.arange(10 * k, 10 * k + 10), per_joint[j])
                for k, j in enumerate(self.bodies) if per_joint.get(j, 0.0) > 0]

    def parameter_bound_ratio(self, a: FloatArray) -> float:
        """How far the true parameters ``a`` (10·n_bodies,) are inside the robust bound: the
        paper's ‖a − a0‖/ρ, or max_k ‖a_k − a0_k‖/ρ_k in the split form (∞ if a body without a
        ρ_k differs from a0). ≤ 1: the hypothesis of the proof holds."""
        da = np.asarray(a, float) - self.a0
        covered = np.zeros(da.size, bool)
        worst = 0.0
        for cols, r in self._groups:
            covered[cols] = True
            worst = max(worst, float(np.linalg.norm(da[cols])) / r)
        if np.any(np.abs(da[~covered]) > 1e-12 * max(1.0, float(np.abs(self.a0).max()))):
            return math.inf
        return worst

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

        ``sampled``: the result will be held over the control period (digital mode). δ is
        kept above ``sampling_margin`` × δ_c when sampled, or always with ``step_guard``.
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
        M2 = Om.T @ model.mass_matrix(q, self._ws) @ Om
        delta = self.delta(t)
        guarded = sampled or self.step_guard
        if self.form == "paper":
            rhs, delta, delta_c, chi1 = self._paper_terms(Y2, ut, Om, qdot, M2, delta, guarded)
        else:
            rhs, delta, delta_c, chi1 = self._split_terms(Y2, ut, Om, qdot, M2, delta, guarded)
        rhs = rhs - self.Kp * ut - Lam
        try:
            tau = np.linalg.solve(B2, rhs)
        except np.linalg.LinAlgError:
            raise ControllerError(f"B2 = Ωᵀ B is singular (chain {chain.name})") from None
        V = 0.5 * (p * p + g.mu1 * e[0] ** 2 + e[1] ** 2 + e[2] ** 2 / g.k1 + eII @ eII
                   + ut @ M2 @ ut)
        self._log = {"V": V, "p": p, "e_chain": e.copy(), "u_tilde": ut.copy(), "eta": eta.copy(),
                     "eta_dot": eta_dot.copy(),
                     "delta": delta, "delta_c": delta_c, "chi1": chi1, "q_ref": ref.q.copy(),
                     "qdot": qdot.copy(),
                     "qdot_ref": np.concatenate((chain.f(ref.q[:3]) @ ref.nu[:2], ref.nu[2:]))}
        return np.asarray(tau), np.array([pdot])

    def _lam(self, G: FloatArray, M2: FloatArray) -> float:
        """λ of the held loop: λmax(G, M2) (generalised) or λmax(G)/λmin(M2) (ERRATA)."""
        if self.guard == "errata":
            return float(np.linalg.eigvalsh(G)[-1]) / float(np.linalg.eigvalsh(M2)[0])
        return float(eigh(G, M2, eigvals_only=True)[-1])

    def _gain_scales(self, A: FloatArray, M2: FloatArray, guarded: bool
                     ) -> tuple[float, float | None]:
        """(x_c, x_g), x ≥ 0 with λmax(Kp + x A, M2) = 2/T (x_c: the held loop's stability
        limit) and = 2/(T·margin) (x_g: the guard; None unless ``guarded`` and margin > 0).
        A ⪰ 0 is the robust terms' held gain per unit 1/δ. λmax is convex and increasing in x,
        so Newton's method started right of the root (x0 = limit/λmax(A, M2)) decreases
        monotonically onto it. x = 0 when Kp alone reaches the limit; for the guard that is a
        ``ControllerError``."""
        Kp = np.diag(self.Kp)
        lam_kp = float(eigh(Kp, M2, eigvals_only=True)[-1])
        lam_a = float(eigh(A, M2, eigvals_only=True)[-1])

        def solve(limit: float) -> float:
            if lam_kp >= limit:
                return 0.0
            if lam_a <= 0:
                return math.inf
            x = limit / lam_a
            for _ in range(30):
                w, V = eigh(Kp + x * A, M2)
                f, v = float(w[-1]), V[:, -1]
                if f - limit <= 1e-6 * limit:
                    break
                x -= (f - limit) / float(v @ A @ v)
            return x

        x_c = solve(2.0 / self.dt)
        if not (guarded and self.sampling_margin > 0):
            return x_c, None
        x_g = solve(2.0 / (self.dt * self.sampling_margin))
        if x_g == 0.0:
            raise ControllerError(
                f"Kp is too stiff for the period T = {self.dt:g} s: T λmax(Kp, M2)/2 = "
                f"{self.dt * lam_kp / 2:.3g} ≥ 1/sampling_margin = {1 / self.sampling_margin:.3g}"
                f" at this configuration (M2 diagonal {np.round(np.diag(M2), 4).tolist()}); "
                f"lower Kp on the light axes, raise the control rate, or lower sampling_margin")
        return x_c, x_g

    def _paper_terms(self, Y2: FloatArray, ut: FloatArray, Om: FloatArray, qdot: FloatArray,
                     M2: FloatArray, delta: float, sampled: bool
                     ) -> tuple[FloatArray, float, float, float]:
        """Y2 a0 − ρ Y2 w/(‖w‖ + δ) − χ1² ũ/(χ1 ‖ũ‖ + δ), w = Y2ᵀ ũ: one ρ, one δ (the paper)."""
        chi1 = np.linalg.norm(Om, 2) * (self.c1 + self.c2 * (np.linalg.norm(qdot[:3])
                                                            + np.linalg.norm(qdot[3:])))
        # ERRATA: held over T, the robust terms act near ũ = 0 as the gain
        # (ρ Y2 Y2ᵀ + χ1² I)/δ on ũ through M2⁻¹, on top of Kp; the sampled loop is stable
        # only while T λmax(Kp + G/δ, M2)/2 < 1, i.e. for δ > δ_c (generalised eigenvalues;
        # ERRATA's form, ``guard="errata"``, bounds λ by λmax(G)/λmin(M2) and leaves Kp out).
        # The guard keeps T λmax(Kp + G/δ, M2)/2 at 1/sampling_margin.
        G = self.rho * (Y2 @ Y2.T) + chi1**2 * np.eye(self.m)
        if self.guard == "errata":
            delta_c = self._lam(G, M2) * self.dt / 2.0
            if sampled:
                delta = max(delta, self.sampling_margin * delta_c)
        elif self.rho > 0 or chi1 > 0:
            x_c, x_g = self._gain_scales(G, M2, sampled)
            delta_c = _inv(x_c)
            if x_g is not None:
                delta = max(delta, _inv(x_g))
        else:
            delta_c = 0.0
        rhs = Y2 @ self.a0
        if self.rho > 0:
            w = Y2.T @ ut
            rhs = rhs - self.rho * (Y2 @ w) / (np.linalg.norm(w) + delta)
        if chi1 > 0:
            rhs = rhs - chi1**2 * ut / (chi1 * np.linalg.norm(ut) + delta)
        return rhs, delta, delta_c, float(chi1)

    def _split_terms(self, Y2: FloatArray, ut: FloatArray, Om: FloatArray, qdot: FloatArray,
                     M2: FloatArray, delta: float, sampled: bool
                     ) -> tuple[FloatArray, float, float, float]:
        """The split form: one ρ-term per uncertain body k and one χ-term per axis i,

            − Σ_k ρ_k Y2k w_k/(‖w_k‖ + δ_k),  w_k = Y2kᵀ ũ     (‖a_k − a0_k‖ ≤ ρ_k)
            − Σ_i χ_i² ũ_i/(χ_i |ũ_i| + δ_i) e_i,  χ_i = Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|)

        (|[Ωᵀ(F + D)]_i| ≤ χ_i when |F_j + D_j| ≤ c1_j + c2_j |q̇_j|). Each term adds at most
        ρ_k δ_k (resp. δ_i) to V̇, as the paper's single term adds ρ δ, so V̇ ≤ … + Σ ρ_k δ_k
        + Σ δ_i. Each δ is max(δ(t), its own sampling guard): with λ = λmax(G, M2) per term
        (G_k = ρ_k Y2k Y2kᵀ, G_i = χ_i² e_i e_iᵀ), δ = s λ with one s chosen so that the
        held loop, Kp plus all terms, sits at T λmax(Kp + Σ G/δ, M2)/2 = 1/``sampling_margin``.
        A light wrist then no longer throttles the heavy base and shoulder directions.
        """
        chi = np.abs(Om).T @ (self.c1 + self.c2 * np.abs(qdot))
        Gs: list[FloatArray] = []
        vecs: list[tuple[str, Any, float]] = []
        lams: list[float] = []
        for cols, r in self._groups:
            Yk = Y2[:, cols]
            Gs.append(r * (Yk @ Yk.T))
            vecs.append(("rho", Yk, r))
            lams.append(self._lam(Gs[-1], M2))
        live_axes = np.flatnonzero(chi > 0)
        if live_axes.size:
            # rank one: λmax(χ_i² e_i e_iᵀ, M2) = χ_i² (M2⁻¹)_ii; ERRATA: χ_i² / λmin(M2)
            inv_diag = (np.full(self.m, 1.0 / float(np.linalg.eigvalsh(M2)[0]))
                        if self.guard == "errata" else np.diag(np.linalg.inv(M2)))
        for i in live_axes:
            G = np.zeros((self.m, self.m))
            G[i, i] = chi[i] ** 2
            Gs.append(G)
            vecs.append(("chi", i, float(chi[i])))
            lams.append(float(chi[i] ** 2 * inv_diag[i]))
        lam_k = np.array(lams)
        deltas = np.full(len(Gs), delta)
        delta_c = 0.0
        live = lam_k > 0
        if live.any():
            # λA = λmax(Σ G_k/λ_k, M2) ∈ [1, number of terms]; δ_k = λ_k λA / budget
            A = np.asarray(sum(G / lk for G, lk, ok in zip(Gs, lam_k, live, strict=True)
                               if ok))
            if self.guard == "errata":
                scale_c = self._lam(A, M2) * self.dt / 2.0
                scale = self.sampling_margin * scale_c
            else:
                x_c, x_g = self._gain_scales(A, M2, sampled)
                scale_c = _inv(x_c)
                scale = 0.0 if x_g is None else _inv(x_g)
            delta_c = float(scale_c * lam_k.max())
            if sampled:
                deltas = np.maximum(delta, scale * lam_k)
        rhs = Y2 @ self.a0
        for (kind, what, r), d in zip(vecs, deltas, strict=True):
            if kind == "rho":
                w = what.T @ ut
                rhs = rhs - r * (what @ w) / (np.linalg.norm(w) + d)
            else:
                rhs[what] -= r * r * ut[what] / (r * abs(ut[what]) + d)
        self._deltas = deltas
        return rhs, float(deltas.max()) if deltas.size else delta, delta_c, float(
            np.linalg.norm(chi))

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Digital mode: τ at the sample, then p ← p + T ṗ."""
        tau, pdot = self.evaluate(t, q, nu, np.array([self.p]), sampled=True)
        self.p += self.dt * float(pdot[0])
        return tau

    def log(self) -> dict[str, Any]:
        return dict(self._log)
