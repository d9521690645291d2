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
i.e. for δ > δ_c. δ is raised to where that number is 1/``sampling_margin`` (T is the
control period, or the integration step in the continuous mode), in closed form
(x = 1/λmax(A, L·M2 − Kp)) and held for ``guard_period`` (10 ms) between evaluations.
Measured on the ``dongxu`` scenario, the paper's form chatters just below δ_c (at 0.7 δ_c)
and not at δ_c, at 0.5–5 kHz; ERRATA's cruder bound (ρ λmax(Y2 Y2ᵀ) + χ1²) T/(2 λmin(M2))
is 3.8 × δ_c there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dsyevd as _dsyevd
from scipy.linalg.lapack import dsygvd as _dsygvd
from scipy.linalg.lapack import dtrtri as _dtrtri

from mmrbd._checks import (
    FloatArray,
    as_choice,
    as_gains,
    as_instance,
    as_nonnegative,
    as_positive,
    call_checked,
)
from mmrbd.bases import CarLike, DifferentialDrive
from mmrbd.errors import ControllerError, ModelError, UnknownNameError
from mmrbd.reduced import ProjectedDynamics
from mmrbd.regressor import (
    SlotineLiRegressor,
    inertial_bodies,
    link_bodies,
    parameter_vector,
)
from mmrbd.robot import Robot

from .chain_tracking import ChainGains, ChainTracking
from .chained import CarLikeChain, ChainedForm, ThetaChain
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
    """μ1, μ2, μ3 > 0, k1 > 0 (the s = 3 chain), K_II (n2,) and Kp (m,) per axis; ``k``:
    (k_1, …, k_{s−2}) > 0 for a chain of any length s (the car-like s = 4: (k_1, k_2)),
    replacing k1 (None: (k1,))."""

    mu1: float = 1.0
    mu2: float = 2.0
    mu3: float = 2.0
    k1: float = 1.0
    K_II: float | Sequence[float] = 2.0
    Kp: float | Sequence[float] = 5.0
    k: Sequence[float] | None = None

    def __post_init__(self) -> None:
        for name in ("mu1", "mu2", "mu3", "k1"):
            as_positive(f"DongXuGains.{name}", getattr(self, name))
        if self.k is not None:
            ChainGains(tuple(self.k), self.mu1, self.mu2, self.mu3)  # checks each k_i > 0
        for name in ("K_II", "Kp"):  # shapes are checked against the robot by DongXuRobust
            as_gains(f"DongXuGains.{name}", getattr(self, name), max(1, np.size(getattr(
                self, name))))


def _inv(x: float) -> float:
    """1/x with 1/0 = ∞ and 1/∞ = 0."""
    return math.inf if x == 0 else 1.0 / x


def _generalized_eig(G: FloatArray, M2: FloatArray, vectors: bool = False
                     ) -> tuple[FloatArray, FloatArray]:
    """Eigenvalues (ascending) and, with ``vectors``, M2-orthonormal eigenvectors of
    G v = λ M2 v: LAPACK dsygvd exactly as ``scipy.linalg.eigh(G, M2)`` calls it (same numbers),
    without its per-call validation (the controller's arrays are finite by construction)."""
    w, V, info = _dsygvd(G, M2, jobz="V" if vectors else "N")
    if info != 0:
        raise ControllerError(f"M2 = Ωᵀ M Ω is not positive definite (LAPACK dsygvd info {info})")
    return w, V


def _norm2(Om: FloatArray) -> float:
    """‖Ω‖₂ of Ω = diag(Ω_I, I) with Ω_I (3, 2): max(1, √λmax(Ω_Iᵀ Ω_I)) (the 2 × 2
    eigenvalue in closed form)."""
    OmI = Om[:3, :2]
    (a, b), (_, d) = (OmI.T @ OmI).tolist()
    return max(1.0, math.sqrt(0.5 * (a + d) + math.hypot(0.5 * (a - d), b)))


def _block_omega(chain: ChainedForm, q: FloatArray, nu: FloatArray, n2: int
                 ) -> tuple[FloatArray, FloatArray]:
    m, nb = 2 + n2, chain.n_base
    Om = np.zeros((nb + n2, m))
    Omd = np.zeros((nb + n2, m))
    Om[:nb, :2] = chain.omega(q[:nb])
    Omd[:nb, :2] = chain.omega_dot(q[:nb], nu[:2])
    Om[nb:, 2:] = np.eye(n2)
    return Om, Omd


class ChainedBasis:
    """Ω(q) = blkdiag(Ω_I(q_I), I) of a chained form as a :class:`mmrbd.reduced.Basis`
    (q̇ = Ω u, u = [φ2⁻¹ ν_I, q̇_arm]), for :class:`mmrbd.reduced.ProjectedDynamics`."""

    def __init__(self, chain: ChainedForm, nv: int) -> None:
        self.chain, self.columns = chain, nv - chain.n_base + 2

    def fill(self, q: FloatArray, nu: FloatArray, T: FloatArray, Td: FloatArray) -> None:
        nb = self.chain.n_base
        T[:nb, :2] = self.chain.omega(q[:nb])
        Td[:nb, :2] = self.chain.omega_dot(q[:nb], nu[:2])
        np.fill_diagonal(T[nb:, 2:], 1.0)

    def coordinates(self, q: FloatArray, nu: FloatArray) -> FloatArray:
        nb = self.chain.n_base
        return np.concatenate((self.chain.u(q[:nb], nu[:2]), nu[2:]))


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
        guard_period: [s] hold the guard's δ (per term) between evaluations for up to this
            long (0: every step). The guard is mmrbd's sampled-data addition, not part of the
            proof: V̇ ≤ … + Σ ρ_k δ_k holds for any δ_k > 0, held or not; what the hold costs
            is that the held-loop number T λmax(Kp + Σ G/δ, M2)/2, set to 1/margin at the
            evaluation, drifts with the state until the next one — inside the margin's 25 %
            reserve at 10 ms on the scenarios (README). It is re-evaluated early when the
            robust gain's trace, trace(Σ G), grows or min diag(M2) falls by more than 5 %
            since the last evaluation, or when the set of live terms changes.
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
                 rho_bodies: Mapping[str, float] | None = None, step_guard: bool = True,
                 guard_period: float = 0.01) -> None:
        as_instance("model", model, Robot, "an mmrbd.Robot (from mmrbd.load_robot)")
        if not isinstance(model.base_model, (DifferentialDrive, CarLike)):
            raise ModelError(f"DongXuRobust needs a differential-drive or car-like base, got "
                             f"{model.base_model!r}")
        nb = model.base_model.nq  # base coordinates: 3, or 4 with the steering angle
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
            as_gains("gains.K_II", gains.K_II, model.nv - nb)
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
        base = model.base_model
        car = isinstance(base, CarLike)
        if chain is None:
            chain = CarLikeChain(base) if isinstance(base, CarLike) else ThetaChain()
        self.chain = chain
        if chain.n_base != nb or (car and not (isinstance(chain, CarLikeChain)
                                               and chain.base == base)):
            raise ModelError(f"DongXuRobust takes, on this {type(model.base_model).__name__} "
                             f"base, " + ("CarLikeChain(robot.base_model) (s = 4)" if car else
                                          "the differential drive's s = 3 chain (ThetaChain, "
                                          "XChain)") + f"; got {type(self.chain).__name__} "
                             f"with {self.chain.n_base} base coordinates")
        if car and form == "paper" and (np.any(np.asarray(c1)) or np.any(np.asarray(c2))):
            raise ModelError("the paper form's χ1 is written for the differential drive's "
                             "q_I (3,); on a car-like base give c1, c2 with form='split'")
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
        if not (guard_period >= 0 and math.isfinite(guard_period)):
            raise ModelError(f"guard_period must be ≥ 0 s, got {guard_period}")
        self.guard_period = float(guard_period)
        self.n2 = model.nv - nb
        g = self.g  # Dong–Xu's chain layer: η_I, η̇_I, ṗ, Λ_I, V_I (chain_tracking)
        ks = (g.k1,) if g.k is None else tuple(g.k)
        if len(ks) != nb - 2:
            raise ModelError(f"the {self.chain.name} chain has length s = {nb} and needs s − 2 "
                             f"= {nb - 2} gains k_1 … k_{nb - 2} (DongXuGains.k), got {len(ks)}")
        self._tracking = ChainTracking(ChainGains(ks, g.mu1, g.mu2, g.mu3))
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
        self._regressor = SlotineLiRegressor(model, self.bodies, self._ws)
        self._Kp_matrix = np.diag(self.Kp)
        self._eye = np.eye(self.m)
        self._B = model.input_matrix(model.neutral())
        self._Sb, self._Sbd = np.zeros((nb, 2)), np.zeros((nb, 2))
        self._min_rate = float(getattr(self.chain, "min_rate", 0.0))
        self._no_columns = np.zeros((self.m, 0))
        self._Om, self._Omd = _block_omega(self.chain, model.neutral(), np.zeros(self.m), self.n2)
        # the split form's groups as arrays: body position (among self.bodies) and ρ_k
        self._group_body = np.array([cols[0] // 10 for cols, _ in self._groups], dtype=np.intp)
        self._group_rho = np.array([r for _, r in self._groups], dtype=float)
        self._groups_are_bodies = bool(np.array_equal(self._group_body,
                                                      np.arange(len(self.bodies))))
        self._deltas = np.zeros(0)  # the split form's δ per term at the last evaluation
        self._has_chi = bool(np.any(np.asarray(self.c1) > 0) or np.any(np.asarray(self.c2) > 0))
        self._zero_m, self._no_axes = np.zeros(self.m), np.zeros(0, dtype=np.intp)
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
        # the held guard: (time of its evaluation, δ per term, δ_c, trace(Σ G), min diag M2)
        self._held: tuple[float, FloatArray, float, float, float] | None = None
        self._t_now: float | None = None  # set by evaluate(): may the held guard be used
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
        chain, model = self.chain, self.model
        if not math.isfinite(q.dot(q) + nu.dot(nu) + xc.dot(xc)) and not (
                np.all(np.isfinite(q)) and np.all(np.isfinite(nu)) and np.all(np.isfinite(xc))):
            raise ControllerError("non-finite state given to the controller (the integration "
                                  "diverged: step too large for the gains?)")
        p = float(xc[0])
        nb = chain.n_base
        qI, nuI = q[:nb], nu[:2]
        chain.check(qI)
        ref = self.reference(t)
        rq, rnu, rnud = ref.q, ref.nu, ref.nudot
        chain.check(rq[:nb])
        z, uI, OmI, OmdI = chain.maps(qI, nuI)
        zs, us, uds = chain.reference(rq[:nb], rnu[:2], rnud[:2])
        us1 = float(us[0])
        if abs(us1) < self._min_rate:
            raise ControllerError(
                f"reference u1* = {us1:.3g} is too small (|u1*| < {self._min_rate}): the z1 = "
                f"{chain.name} chain needs u1* bounded away from zero (e.g. ω* ≠ 0)"
            )
        ce = self._tracking.evaluate(z, uI, zs, us, uds, p)  # η_I, η̇_I, ṗ, Λ_I, V_I
        e, pdot = ce.e, ce.pdot
        eII = q[nb:] - rq[nb:]
        m = self.m
        eta, eta_dot, Lam, u = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
        eta[:2], eta_dot[:2], Lam[:2], u[:2] = ce.eta, ce.eta_dot, ce.Lam, uI
        np.subtract(rnu[2:], self.K_II * eII, out=eta[2:])
        np.subtract(rnud[2:], self.K_II * (nu[2:] - rnu[2:]), out=eta_dot[2:])
        Lam[2:], u[2:] = eII, nu[2:]
        Om, Omd = self._Om, self._Omd  # Ω = diag(Ω_I, I): only the base blocks change
        Om[:nb, :2] = OmI
        Omd[:nb, :2] = OmdI
        qdot = Om @ u
        xi, xi_dot = Om @ eta, Omd @ eta + Om @ eta_dot
        if self.rho > 0:  # Dong–Xu: Y2 = Ωᵀ Y(q, q̇, Ωη, Ω̇η + Ωη̇)
            Y2 = Om.T @ self._regressor(q, qdot, xi, xi_dot)
            nominal = Y2 @ self.a0
        else:  # no ρ-term: only Y2 a0 = M2 η̇ + C2 η + G2 is needed (two RNEA, no regressor)
            Y2 = self._no_columns
            nominal = Om.T @ self._regressor.torque(q, qdot, xi, xi_dot)
        model.base_model.fill_input_matrix(qI, self._B)  # arm block constant
        B2 = Om.T @ self._B
        ut = u - eta
        M2 = Om.T @ model.mass_matrix(q, self._ws) @ Om
        delta = self.delta(t)
        guarded = sampled or self.step_guard
        terms = self._paper_terms if self.form == "paper" else self._split_terms
        self._t_now = t if self.guard_period > 0 else None
        try:
            rhs, delta, delta_c, chi1 = terms(Y2, ut, Om, qdot, M2, delta, guarded, nominal)
        finally:
            self._t_now = None
        rhs -= self.Kp * ut
        rhs -= Lam
        _, _, tau, info = _dgesv(B2, rhs)
        if info != 0:
            raise ControllerError(f"B2 = Ωᵀ B is singular (chain {chain.name})")
        V = ce.V + 0.5 * (eII @ eII) + 0.5 * (ut @ M2 @ ut)  # = ½ (… + e_IIᵀ e_II + ũᵀ M2 ũ)
        # e, ũ, η, η̇ and q̇ are this step's own arrays: logged without copies
        self._log = {"V": V, "p": p, "e_chain": e, "u_tilde": ut, "eta": eta,
                     "eta_dot": eta_dot,
                     "delta": delta, "delta_c": delta_c, "chi1": chi1, "q_ref": ref.q.copy(),
                     "qdot": qdot,
                     "qdot_ref": np.concatenate((self._qdot_base(rq, rnu), rnu[2:]))}
        return np.asarray(tau), np.array([pdot])

    def _qdot_base(self, q: FloatArray, nu: FloatArray) -> FloatArray:
        """q̇_I = f(q_I) ν_I = S_b ν_I (n_base,), S_b filled by the base model into scratch."""
        self.model.base_model.fill_null_space(q[:self.chain.n_base], nu[:2], self._Sb,
                                              self._Sbd)
        return np.asarray(self._Sb.dot(nu[:2]))

    def _lam(self, G: FloatArray, M2: FloatArray) -> float:
        """λ of the held loop: λmax(G, M2) (generalised) or λmax(G)/λmin(M2) (ERRATA)."""
        if self.guard == "errata":
            return float(np.linalg.eigvalsh(G)[-1]) / float(np.linalg.eigvalsh(M2)[0])
        return float(_generalized_eig(G, M2)[0][-1])

    def _held_guard(self, n_terms: int, gain_trace: float, M2: FloatArray
                    ) -> tuple[FloatArray, float] | None:
        """The held guard (δ per term, δ_c) if evaluate() allows it at this time and nothing
        moved past the 5 % triggers since its evaluation (see ``guard_period``), else None."""
        t, held = self._t_now, self._held
        if t is None or held is None:
            return None
        t0, g, dc, tr0, m0 = held
        if (0.0 <= t - t0 < self.guard_period and g.size == n_terms
                and gain_trace <= 1.05 * tr0 and float(np.diag(M2).min()) >= 0.95 * m0):
            return g, dc
        return None

    def _hold_guard(self, g: FloatArray, delta_c: float, gain_trace: float,
                    M2: FloatArray) -> None:
        if self._t_now is not None:
            self._held = (self._t_now, g, delta_c, gain_trace, float(np.diag(M2).min()))

    def _gain_scales(self, A: FloatArray, M2: FloatArray, guarded: bool
                     ) -> tuple[float, float | None]:
        """(x_c, x_g), x ≥ 0 with λmax(Kp + x A, M2) = 2/T (x_c: the held loop's stability
        limit) and = 2/(T·margin) (x_g: the guard; None unless ``guarded`` and margin > 0).
        A ⪰ 0 is the robust terms' held gain per unit 1/δ.

        In closed form, one generalised eigenproblem per limit L: λmax(Kp + x A, M2) ≤ L ⟺
        Kp + x A ⪯ L M2 ⟺ x A ⪯ N = L M2 − Kp, and for N ≻ 0 that holds iff
        x λmax(A, N) ≤ 1, so x = 1/λmax(A, N) puts λmax(Kp + x A, M2) at L exactly (∞ when
        A = 0). N not positive definite means λmax(Kp, M2) ≥ L: Kp alone reaches the limit,
        x = 0; for the guard that is a ``ControllerError``."""
        x_c = self._gain_scale(A, M2, 2.0 / self.dt)
        if not (guarded and self.sampling_margin > 0):
            return x_c, None
        x_g = self._gain_scale(A, M2, 2.0 / (self.dt * self.sampling_margin))
        if x_g == 0.0:
            lam_kp = float(_generalized_eig(self._Kp_matrix, M2)[0][-1])
            raise ControllerError(
                f"Kp is too stiff for the period T = {self.dt:g} s: T λmax(Kp, M2)/2 = "
                f"{self.dt * lam_kp / 2:.3g} ≥ 1/sampling_margin = {1 / self.sampling_margin:.3g}"
                f" at this configuration (M2 diagonal {np.round(np.diag(M2), 4).tolist()}); "
                f"lower Kp on the light axes, raise the control rate, or lower sampling_margin")
        return x_c, x_g

    def _gain_scale(self, A: FloatArray, M2: FloatArray, limit: float) -> float:
        """x = 1/λmax(A, limit·M2 − Kp), or 0 if limit·M2 − Kp is not positive definite."""
        w, _, info = _dsygvd(A, limit * M2 - self._Kp_matrix, jobz="N")
        if info > self.m:  # dsygvd: the metric's Cholesky factorisation failed
            return 0.0
        if info != 0:
            raise ControllerError(f"the sampling guard's eigenproblem failed (dsygvd info {info})")
        lam = float(w[-1])
        return math.inf if lam <= 0 else 1.0 / lam

    def _paper_terms(self, Y2: FloatArray, ut: FloatArray, Om: FloatArray, qdot: FloatArray,
                     M2: FloatArray, delta: float, sampled: bool,
                     nominal: FloatArray | None = None
                     ) -> tuple[FloatArray, float, float, float]:
        """Y2 a0 − ρ Y2 w/(‖w‖ + δ) − χ1² ũ/(χ1 ‖ũ‖ + δ), w = Y2ᵀ ũ: one ρ, one δ (the paper)."""
        chi1 = (_norm2(Om) * (self.c1 + self.c2 * (math.sqrt(qdot[:3].dot(qdot[:3]))
                                                   + math.sqrt(qdot[3:].dot(qdot[3:]))))
                if self.c1 or self.c2 else 0.0)
        # ERRATA: held over T, the robust terms act near ũ = 0 as the gain
        # (ρ Y2 Y2ᵀ + χ1² I)/δ on ũ through M2⁻¹, on top of Kp; the sampled loop is stable
        # only while T λmax(Kp + G/δ, M2)/2 < 1, i.e. for δ > δ_c (generalised eigenvalues;
        # ERRATA's form, ``guard="errata"``, bounds λ by λmax(G)/λmin(M2) and leaves Kp out).
        # The guard keeps T λmax(Kp + G/δ, M2)/2 at 1/sampling_margin.
        G = self.rho * (Y2 @ Y2.T) + chi1**2 * self._eye
        gain_trace = float(np.trace(G))
        held = self._held_guard(1, gain_trace, M2) if sampled else None
        if held is not None:
            delta_c = held[1]
            delta = max(delta, float(held[0][0]))
        elif self.guard == "errata":
            delta_c = self._lam(G, M2) * self.dt / 2.0
            if sampled:
                delta = max(delta, self.sampling_margin * delta_c)
                self._hold_guard(np.array([self.sampling_margin * delta_c]), delta_c,
                                 gain_trace, M2)
        elif self.rho > 0 or chi1 > 0:
            x_c, x_g = self._gain_scales(G, M2, sampled)
            delta_c = _inv(x_c)
            if x_g is not None:
                delta = max(delta, _inv(x_g))
                self._hold_guard(np.array([_inv(x_g)]), delta_c, gain_trace, M2)
        else:
            delta_c = 0.0
        rhs = Y2 @ self.a0 if nominal is None else nominal.copy()  # Y2 a0
        if self.rho > 0:
            w = Y2.T @ ut
            rhs = rhs - self.rho * (Y2 @ w) / (np.linalg.norm(w) + delta)
        if chi1 > 0:
            rhs = rhs - chi1**2 * ut / (chi1 * np.linalg.norm(ut) + delta)
        return rhs, delta, delta_c, float(chi1)

    def _split_terms(self, Y2: FloatArray, ut: FloatArray, Om: FloatArray, qdot: FloatArray,
                     M2: FloatArray, delta: float, sampled: bool,
                     nominal: FloatArray | None = None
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
        m, gr = self.m, self._group_rho
        ng = gr.size
        if self._has_chi:
            chi = np.abs(Om).T @ (self.c1 + self.c2 * np.abs(qdot))
            axes = np.flatnonzero(chi > 0)
        else:
            chi, axes = self._zero_m, self._no_axes
        # Y2k (ng, m, 10): the columns of each uncertain body; H_k = Y2k Y2kᵀ, G_k = ρ_k H_k
        if not ng:
            Yg = np.zeros((0, m, 10))
        elif self._groups_are_bodies:  # every body uncertain, in order: a view
            Yg = Y2.reshape(m, ng, 10).transpose(1, 0, 2)
        else:
            Yg = Y2.reshape(m, -1, 10)[:, self._group_body, :].transpose(1, 0, 2)
        # trace(Σ G) = Σ ρ_k ‖Y2k‖_F² + Σ χ_i²: the held guard's trigger
        gain_trace = float(gr @ (Yg * Yg).sum(axis=(1, 2)) + chi @ chi)
        held = self._held_guard(ng + axes.size, gain_trace, M2) if sampled else None
        if held is not None:
            deltas = np.maximum(delta, held[0])
            return self._split_rhs(Y2, ut, Yg, chi, axes, deltas, nominal), float(
                deltas.max()) if deltas.size else delta, held[1], float(np.linalg.norm(chi))
        H = Yg @ Yg.transpose(0, 2, 1)
        lam_h, inv_diag = self._term_eigs(H, M2)
        # rank one: λmax(χ_i² e_i e_iᵀ, M2) = χ_i² (M2⁻¹)_ii; ERRATA: χ_i² / λmin(M2)
        lam_k = np.concatenate((gr * lam_h, chi[axes] ** 2 * inv_diag[axes]))
        deltas = np.full(lam_k.size, delta)
        delta_c = 0.0
        live = lam_k > 0
        if live.any():
            # λA = λmax(Σ G_k/λ_k, M2) ∈ [1, number of terms]; δ_k = λ_k λA / budget;
            # G_k/λ_k = H_k/λmax(H_k, M2), and χ_i² e_i e_iᵀ/λ_i = e_i e_iᵀ/(M2⁻¹)_ii
            wh = np.divide(1.0, lam_h, out=np.zeros(ng), where=live[:ng])
            A = (wh @ H.reshape(ng, m * m)).reshape(m, m) if ng else np.zeros((m, m))
            A[axes, axes] += 1.0 / inv_diag[axes]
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
                self._hold_guard(scale * lam_k, delta_c, gain_trace, M2)
        return self._split_rhs(Y2, ut, Yg, chi, axes, deltas, nominal), float(
            deltas.max()) if deltas.size else delta, delta_c, float(np.linalg.norm(chi))

    def _split_rhs(self, Y2: FloatArray, ut: FloatArray, Yg: FloatArray, chi: FloatArray,
                   axes: NDArray[np.intp], deltas: FloatArray, nominal: FloatArray | None
                   ) -> FloatArray:
        """Y2 a0 minus the split form's robust terms for the δ per term ``deltas``."""
        gr = self._group_rho
        ng = gr.size
        rhs = Y2 @ self.a0 if nominal is None else nominal.copy()  # Y2 a0
        if ng:
            W = ut @ Yg  # (ng, 10): w_k = Y2kᵀ ũ
            coef = gr / (np.sqrt((W * W).sum(axis=1)) + deltas[:ng])
            rhs -= coef @ (Yg @ W[:, :, None])[:, :, 0]
        if axes.size:
            c, ua = chi[axes], ut[axes]
            rhs[axes] -= c * c * ua / (c * np.abs(ua) + deltas[ng:])
        self._deltas = deltas
        return rhs

    def _term_eigs(self, H: FloatArray, M2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(λmax(H_k, M2) for each H_k of the stack H (ng, m, m), diag(M2⁻¹) (m,)) from one
        Cholesky factor M2 = L Lᵀ: λ(H, M2) = λ(L⁻¹ H L⁻ᵀ) and M2⁻¹ = L⁻ᵀ L⁻¹. ERRATA's guard:
        λmax(H_k)/λmin(M2) and 1/λmin(M2)."""
        if self.guard == "errata":
            lmin = float(np.linalg.eigvalsh(M2)[0])
            top = np.linalg.eigvalsh(H)[:, -1] / lmin if H.shape[0] else np.zeros(0)
            return np.asarray(top, dtype=float), np.full(self.m, 1.0 / lmin)
        L, info = _dpotrf(M2, lower=1, clean=1)
        if info == 0:
            Li, info = _dtrtri(L, lower=1)
        if info != 0:
            raise ControllerError(f"M2 = Ωᵀ M Ω is not positive definite (LAPACK info {info})")
        # one LAPACK dsyevd per term: a batched np.linalg.eigvalsh costs more on a few 5 × 5
        lam = np.array([_dsyevd(Hk, compute_v=0, lower=1)[0][-1] for Hk in Li @ H @ Li.T],
                       dtype=float)
        return lam, np.asarray((Li * Li).sum(axis=0), dtype=float)

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Digital mode: τ at the sample, then p ← p + T ṗ."""
        tau, pdot = self.evaluate(t, q, nu, np.array([self.p]), sampled=True)
        self.p += self.dt * float(pdot[0])
        return tau

    def log(self) -> dict[str, Any]:
        return dict(self._log)
