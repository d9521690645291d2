"""Dong and Xu's robust tracking controller for a mobile manipulator, on the S(q) projection in
chained coordinates (Dong–Xu Sec. 3, reconstructed in ERRATA.md), for any arm URDF mounted on a
differential-drive base (the s = 3 chain, written out below) or a car-like base (s = 4).

Coordinates: z = φ1(q_I) (chain, :mod:`chained`), u = [u_I, q̇_II] with q̇ = Ω(q) u,
Ω = diag(f φ2, I). Errors e1..e3 = z − z* (Ψ = I for s = 3), e_II = q_II − q_II*. For any
chain length s ≥ 3 (the Ψ recursion, gains k_1 … k_{s−2}) the chain's part, η_I, ṗ, Λ_I
and V_I, is :mod:`chain_tracking`'s; for s = 3 it is exactly the following.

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

The pieces: the robust terms are objects (:mod:`controllers.robust_terms`: a parameter family,
one group over all of a in the paper's form or one per body in the split form, and a
disturbance family, the paper's χ1-term or one χ-term per axis), composed by
:class:`~controllers.robust_terms.RobustTerms` with one shared δ (paper) or a δ per term
(split); the sampling guard is a strategy (:mod:`controllers.sampling_guard`). ``form=``
builds the terms; ``terms=`` takes them as they are.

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

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from mmrbd._checks import (
    FloatArray,
    as_choice,
    as_gains,
    as_instance,
    as_nonnegative,
    as_positive,
    as_vector,
    call_checked,
)
from mmrbd.bases import (
    CarLike,
    DifferentialDrive,
    DifferentialDriveCasters,
    DifferentialDriveWheels,
)
from mmrbd.contact import ContactDrive
from mmrbd.errors import ConfigurationError, ControllerError, ModelError, UnknownNameError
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
from .dongxu_kernels import (
    KIND_GIVEN,
    KIND_THETA,
    NON_FINITE,
    SMALL_RATE,
    all_finite,
    finish_certainty,
    out_layout,
    par_layout,
    prepare_step,
    project_regressor,
    project_torque,
    solve_step,
    work_layout,
)
from .references import RefSample
from .robust_terms import (
    AxisDisturbanceTerms,
    NormDisturbanceTerm,
    ParameterGroup,
    ParameterTerms,
    RobustTerms,
)
from .sampling_guard import make_guard

_F64 = np.dtype(np.float64)  # the one dtype the compiled step is compiled for

__all__ = ["DongXuConfig", "DongXuGains", "DongXuRobust", "RobustnessBound",
           "certainty_equivalence_law", "chained_dynamics"]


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
    replacing k1 (None: (k1,); giving both is refused), stored as a tuple of floats."""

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
            if self.k1 != 1.0:
                raise ConfigurationError(f"DongXuGains takes k (k_1, …, k_{{s−2}}) or k1, not "
                                         f"both: got k={self.k!r} and k1={self.k1!r}")
            try:  # ChainGains checks k as given (not tuple(k): a str would pass as digits)
                ks = ChainGains(cast("tuple[float, ...]", self.k), self.mu1, self.mu2,
                                self.mu3).k
            except ConfigurationError as exc:
                raise ConfigurationError(f"DongXuGains.k: {exc}") from None
            object.__setattr__(self, "k", ks)
        for name in ("K_II", "Kp"):  # shapes are checked against the robot by DongXuRobust
            as_gains(f"DongXuGains.{name}", getattr(self, name), max(1, np.size(getattr(
                self, name))))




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



@dataclass(frozen=True)
class DongXuConfig:
    """The options of :class:`DongXuRobust` (each also accepted as a keyword of it).

    Attributes:
        chain: on a differential drive :class:`ThetaChain` (default, about the world origin) or
            :class:`XChain`; on a car-like base :class:`CarLikeChain` of that base (default).
        form: "paper" (default): one ρ-term and one χ1-term sharing δ, exactly the paper's law;
            "split": one ρ-term per uncertain body and one χ-term per axis, each with its own δ
            (module docstring). The paper's form is the split form with a single group.
        rho: ("paper") bound on ‖a − a0‖ over all Slotine–Li parameters (0: no ρ-term).
        rho_bodies: ("split") ``{link name: ρ_k}`` with ‖a_k − a0_k‖ ≤ ρ_k for the body that
            carries the link; bodies not listed are taken as exact.
        c1, c2: ("paper") scalars with ‖F + D‖ ≤ c1 + c2 ‖q̇‖; ("split") per coordinate,
            (nv,) or broadcast, with |F_j + D_j| ≤ c1_j + c2_j |q̇_j| [N | N m, N s/m | N m s].
            0: no such term.
        terms: the robust terms themselves (:class:`~controllers.robust_terms.RobustTerms`),
            instead of ``form``, ``rho``, ``rho_bodies``, ``c1``, ``c2``.
        delta: δ(t) (:class:`RobustnessBound`).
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
        guard: "generalized" (default, :class:`~controllers.sampling_guard.GeneralizedGuard`)
            or "errata" (:class:`~controllers.sampling_guard.ErrataGuard`).
        guard_period: [s] hold the guard's δ (per term) between evaluations for up to this
            long (0: every step), re-evaluated early on the 5 % triggers of
            :mod:`controllers.sampling_guard`. What the hold costs is that the held-loop
            number, set to 1/margin at the evaluation, drifts with the state until the next
            one — inside the margin's 25 % reserve at 10 ms on the scenarios (README).
        step_guard: in the continuous mode too, keep δ above the guard with T = ``dt`` (pass
            the integration step): an explicit integrator cannot follow a gain ≫ 1/h any more
            than a sampled one can (RK4: |λ h| < 2.8). Default True; False gives the paper's
            unguarded δ(t), which then needs h small enough by itself.
    """

    chain: ChainedForm | None = None
    rho: float = 0.0
    c1: float | Sequence[float] = 0.0
    c2: float | Sequence[float] = 0.0
    delta: RobustnessBound | None = None
    gains: DongXuGains | None = None
    sampling_margin: float = 1.25
    guard: str = "generalized"
    form: str = "paper"
    rho_bodies: Mapping[str, float] | None = None
    step_guard: bool = True
    guard_period: float = 0.01
    terms: RobustTerms | None = None


_OPTIONS = tuple(f.name for f in dataclasses.fields(DongXuConfig))
#: DongXuRobust's views of its scratch (rebuilt, not copied, by copy and pickle)
_VIEWS = ("_Om", "_Omd", "_given", "_us", "_qd", "_xi", "_xid", "_ut", "_rhs")


def _check_model(model: Robot) -> None:
    """The controller's nominal model: a Robot on a differential-drive or car-like base with
    rolling (locked) wheels, and a fully actuated arm."""
    as_instance("model", model, Robot, "an mmrbd.Robot (from mmrbd.load_robot)")
    base = model.base_model
    moving = {DifferentialDriveWheels: "wheels='coordinates'", ContactDrive: "wheels='contact'",
              DifferentialDriveCasters: "casters='kinematic'"}
    for kind, mode in moving.items():
        if isinstance(base, kind):
            raise ModelError(
                f"DongXuRobust's model is the rolling one with wheels and casters locked (q = "
                f"[x, y, θ, arm…]); got a {type(base).__name__} base ({mode}): load the "
                f"controller's model with wheels='locked', casters='locked' (the plant may "
                f"keep {mode})")
    if not isinstance(base, (DifferentialDrive, CarLike)):
        raise ModelError(f"DongXuRobust needs a differential-drive or car-like base, got "
                         f"{base!r}")
    if model.passive:
        raise ModelError(f"DongXuRobust needs a fully actuated arm; passive joints: "
                         f"{list(model.passive)}")


def _chain_and_gains(model: Robot, cfg: DongXuConfig
                     ) -> tuple[ChainedForm, DongXuGains, ChainTracking]:
    """The chain (default: ThetaChain, or CarLikeChain on a car-like base) checked against the
    robot's base, the gains, and the chain layer (η_I, η̇_I, ṗ, Λ_I, V_I) with k_1 … k_{s−2}."""
    base = model.base_model
    car = isinstance(base, CarLike)
    chain = cfg.chain
    if chain is None:
        chain = CarLikeChain(base) if isinstance(base, CarLike) else ThetaChain()
    if chain.n_base != base.nq or (car and not (isinstance(chain, CarLikeChain)
                                                and chain.base == base)):
        raise ModelError(f"DongXuRobust takes, on this {type(base).__name__} base, "
                         + ("CarLikeChain(robot.base_model) (s = 4)" if car else
                            "the differential drive's s = 3 chain (ThetaChain, XChain)")
                         + f"; got {type(chain).__name__} with {chain.n_base} base "
                         f"coordinates")
    g = cfg.gains or DongXuGains()
    nb = chain.n_base
    ks = (g.k1,) if g.k is None else tuple(g.k)
    if len(ks) != nb - 2:
        raise ModelError(f"the {chain.name} chain has length s = {nb} and needs s − 2 "
                         f"= {nb - 2} gains k_1 … k_{nb - 2} (DongXuGains.k), got {len(ks)}")
    return chain, g, ChainTracking(ChainGains(ks, g.mu1, g.mu2, g.mu3))


class DongXuRobust:
    """The robust law on a nominal ``model``: any arm on a differential drive (chain s = 3) or
    a car-like base (s = 4; chains of any length s ≥ 3 through :mod:`.chain_tracking`).

    Args:
        model: the controller's nominal robot (its inertial parameters are a0).
        reference: ``ref(t) -> RefSample`` (q*, ν*, ν̇*), feasible and C².
        dt: control period [s] in the digital mode (p advanced by Euler); in the continuous
            mode, the integration step (see ``step_guard``).
        config: a :class:`DongXuConfig`; keywords (its field names) override its fields.

    Attributes: ``terms`` (the robust terms), ``guard`` (the sampling guard), ``rho`` (Σ ρ_k),
    ``c1``, ``c2`` (as configured), ``a0`` (the nominal parameters), ``Kp``, ``K_II``. a0,
    Kp and K_II are read-only arrays (also after a copy or unpickling); assigning them raises
    ConfigurationError: build a new controller (``DongXuConfig(gains=...)``) to change them.
    """

    def __init__(self, model: Robot, reference: Callable[[float], RefSample], dt: float,
                 config: DongXuConfig | None = None, **options: Any) -> None:
        as_instance("config", config, (DongXuConfig, type(None)), "a DongXuConfig or None")
        unknown = sorted(set(options) - set(_OPTIONS))
        if unknown:
            raise ConfigurationError(f"DongXuRobust got unknown option(s) {unknown}; valid "
                                     f"options are {list(_OPTIONS)}")
        cfg = dataclasses.replace(config or DongXuConfig(), **options)
        self.config = cfg
        _check_model(model)
        dt = as_positive("dt", dt)
        self._check_options(model, cfg)
        call_checked("reference", reference, (0.0,), RefSample.shapes(model.nq, model.n_reduced))
        self.model, self.reference = model, reference
        self.chain, self.g, self._tracking = _chain_and_gains(model, cfg)
        self.n_base = nb = self.chain.n_base  # base coordinates: 3, or 4 with the steering
        self.form = cfg.form
        self.delta = cfg.delta or RobustnessBound()
        self.step_guard = bool(cfg.step_guard)
        self.n2, self.m = model.nv - nb, model.n_reduced
        self._K_II = np.broadcast_to(np.asarray(self.g.K_II, float), (self.n2,)).copy()
        self._Kp = np.broadcast_to(np.asarray(self.g.Kp, float), (self.m,)).copy()
        self.bodies = inertial_bodies(model)
        self._a0 = parameter_vector(model, self.bodies)
        self._freeze()
        self.terms = (self._check_terms(cfg.terms) if cfg.terms is not None
                      else self._build_terms(cfg))
        self.rho = self.terms.rho
        self.c1, self.c2 = self.terms.disturbance.c1, self.terms.disturbance.c2
        self.guard = make_guard(cfg.guard, float(dt), float(cfg.sampling_margin),
                                cfg.guard_period, self.Kp)
        self._ws = model.workspace()
        self._regressor = SlotineLiRegressor(model, self.bodies, self._ws)
        self._B = model.input_matrix(model.neutral())
        if self._B.shape != (model.nv, self.m):
            raise ModelError(f"DongXuRobust needs as many inputs as reduced velocities (B2 = Ωᵀ B "
                             f"square): B is {self._B.shape}, m = {self.m}")
        self._no_columns = np.zeros((self.m, 0))
        self._no_deltas = np.zeros(0)
        self._step_arrays()
        self.reset()

    def _step_arrays(self) -> None:
        """The compiled step's packed arrays (:mod:`.dongxu_kernels`): dims, the constants
        par (a snapshot of the chain's origin and min_rate, the gains, Ψ, K_II, Kp, a0, which
        are read-only attributes), the scratch w with its views (Ω, Ω̇, the chain's buffers,
        q̇, ξ, ξ̇, ũ, rhs) and the offsets of a step's results."""
        model, chain, tr = self.model, self.chain, self._tracking
        s, nb, nv, m, p = tr.s, self.n_base, model.nv, self.m, self.a0.size
        theta = type(chain) is ThetaChain  # its maps are compiled; any other chain's: Python
        self._dims = np.array([KIND_THETA if theta else KIND_GIVEN, s, nb, nv, m, p],
                              dtype=np.int64)
        P = par_layout(s, nv - nb, m, p)
        par = np.zeros(P.size)
        if isinstance(chain, ThetaChain):
            par[P.origin:P.origin + 2] = chain.origin
        par[P.min_rate] = self._min_rate = float(getattr(chain, "min_rate", 0.0))
        par[P.g:P.g + s + 1] = tr.params
        par[P.psi:P.psi + s * s] = tr.psi.ravel()
        par[P.K_II:P.K_II + nv - nb] = self.K_II
        par[P.Kp:P.Kp + m] = self.Kp
        par[P.a0:P.a0 + p] = self.a0
        self._par = par
        self._w = np.zeros(work_layout(s, nb, nv, m).size)
        self._views()
        ChainedBasis(chain, nv).fill(model.neutral(), np.zeros(m), self._Om, self._Omd)
        self._M2 = np.empty((m, m))
        O = out_layout(s, nv, m)
        self._n_out = O.size
        self._cuts = tuple(slice(a, a + n) for a, n in (
            (O.e, s), (O.eta, m), (O.eta_dot, m), (O.ut, m), (O.qdot, nv), (O.qdot_ref, nv),
            (O.tau, m), (O.pdot, 1)))
        self._scalars = (O.p, O.V)

    def _views(self) -> None:
        """The views of the scratch w that Python passes on (Ω, Ω̇, the given chain's
        buffers, u*, q̇, ξ, ξ̇, ũ, rhs); rebuilt after a copy or unpickling (a copied view is
        no longer a view of the copied w)."""
        s, nb, nv, m = (int(v) for v in self._dims[1:5])
        W, w = work_layout(s, nb, nv, m), self._w
        self._Om = w[W.Om:W.Om + nv * m].reshape(nv, m)
        self._Omd = w[W.Omd:W.Omd + nv * m].reshape(nv, m)
        self._given = None if self._dims[0] == KIND_THETA else (
            w[W.z:W.z + s], w[W.uI:W.uI + 2], w[W.zs:W.zs + s], w[W.us:W.us + 2],
            w[W.uds:W.uds + 2], w[W.OmR:W.OmR + 2 * nb].reshape(nb, 2))
        self._us = w[W.us:W.us + 2]
        self._qd, self._xi, self._xid = (w[o:o + nv] for o in (W.qd, W.xi, W.xid))
        self._ut, self._rhs = w[W.ut:W.ut + m], w[W.rhs:W.rhs + m]

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in _VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._freeze()  # a copied or unpickled array is writable again
        self._views()

    def _freeze(self) -> None:
        """K_II, Kp, a0 read-only: the step reads its snapshot in par (and the guard its
        copy of Kp), so an in-place edit would be silently ignored."""
        for a in (self._K_II, self._Kp, self._a0):
            a.flags.writeable = False

    @property
    def K_II(self) -> FloatArray:
        """(nv − n_base,) the arm's gains, read-only (build a new controller to change)."""
        return self._K_II

    @K_II.setter
    def K_II(self, value: Any) -> None:
        _frozen("K_II")

    @property
    def Kp(self) -> FloatArray:
        """(m,) the gains on ũ, read-only (build a new controller to change)."""
        return self._Kp

    @Kp.setter
    def Kp(self, value: Any) -> None:
        _frozen("Kp")

    @property
    def a0(self) -> FloatArray:
        """(10·n_bodies,) the nominal parameters, read-only (build a new controller with
        another model to change)."""
        return self._a0

    @a0.setter
    def a0(self, value: Any) -> None:
        _frozen("a0")

    @property
    def dt(self) -> float:
        """[s] the control period (digital) or integration step (continuous), the guard's T."""
        return self.guard.dt

    @dt.setter
    def dt(self, value: float) -> None:
        self.guard.dt = as_positive("dt", value)
        self.guard.reset()  # a held guard result is for the old T

    @property
    def sampling_margin(self) -> float:
        """The guard's margin (see :class:`DongXuConfig`)."""
        return self.guard.margin

    @property
    def guard_period(self) -> float:
        """[s] the sampling guard's hold (see :class:`DongXuConfig`)."""
        return self.guard.period

    @guard_period.setter
    def guard_period(self, value: float) -> None:
        if not (value >= 0 and math.isfinite(value)):
            raise ModelError(f"guard_period must be ≥ 0 s, got {value}")
        self.guard.period = float(value)

    @staticmethod
    def _check_options(model: Robot, cfg: DongXuConfig) -> None:
        """The options' types and ranges against ``model`` (before anything is built)."""
        as_instance("chain", cfg.chain, (ChainedForm, type(None)),
                    "a ChainedForm (ThetaChain(), XChain()) or None")
        as_nonnegative("rho", cfg.rho)
        as_gains("c1", cfg.c1, model.nv), as_gains("c2", cfg.c2, model.nv)
        as_instance("delta", cfg.delta, (RobustnessBound, type(None)),
                    "a RobustnessBound or None")
        as_instance("gains", cfg.gains, (DongXuGains, type(None)), "a DongXuGains or None")
        if cfg.gains is not None:
            as_gains("gains.K_II", cfg.gains.K_II, model.nv - model.base_model.nq)
            as_gains("gains.Kp", cfg.gains.Kp, model.n_reduced)
        as_nonnegative("sampling_margin", cfg.sampling_margin)
        as_instance("rho_bodies", cfg.rho_bodies, (Mapping, type(None)),
                    "a dict {link name: ρ_k ≥ 0} or None")
        for link, r in (cfg.rho_bodies or {}).items():
            as_nonnegative(f"rho_bodies[{link!r}]", r)
        as_instance("step_guard", cfg.step_guard, (bool, np.bool_), "True or False")
        as_instance("terms", cfg.terms, (RobustTerms, type(None)), "a RobustTerms or None")
        if cfg.form not in ("paper", "split"):
            raise ModelError(f"form must be 'paper' or 'split', got {cfg.form!r}")
        if cfg.guard not in ("generalized", "errata"):
            raise ModelError(f"guard must be 'generalized' or 'errata', got {cfg.guard!r}")
        if not (cfg.guard_period >= 0 and math.isfinite(cfg.guard_period)):
            raise ModelError(f"guard_period must be ≥ 0 s, got {cfg.guard_period}")
        if cfg.terms is not None and (cfg.rho or cfg.rho_bodies is not None or np.any(
                np.asarray(cfg.c1)) or np.any(np.asarray(cfg.c2)) or cfg.form != "paper"):
            raise ModelError("give either terms= or form/rho/rho_bodies/c1/c2, not both")

    def _check_terms(self, terms: RobustTerms) -> RobustTerms:
        """Given ``terms=``: built for this model (m, p columns, nv bounds, n_base), or a
        ModelError naming what differs."""
        D, nv, p = terms.disturbance, self.model.nv, self.a0.size
        found = [("m (axes of u)", terms.m, self.m),
                 ("parameter columns p", terms.parameters.n_columns, p)]
        if isinstance(D, AxisDisturbanceTerms):
            found += [("disturbance axes m", D.m, self.m),
                      ("c1, c2 entries (nv)", np.size(D.c1), nv)]  # equal sizes
        else:
            found.append(("n_base of the χ1-term", D.n_base, self.n_base))
        bad = [f"{what}: {got} (this model: {want})" for what, got, want in found if got != want]
        if bad:
            raise ModelError("terms= were built for another model: " + "; ".join(bad))
        return terms

    def _build_terms(self, cfg: DongXuConfig) -> RobustTerms:
        """The robust terms of ``form``: "paper", one parameter group over all of a and the
        χ1-term, sharing δ; "split", one group per uncertain body and one χ-term per axis."""
        p, nv, m = self.a0.size, self.model.nv, self.m
        if cfg.form == "paper":
            if cfg.rho_bodies is not None:
                raise ModelError("rho_bodies needs form='split' (the paper's form has one ρ)")
            if np.ndim(cfg.c1) or np.ndim(cfg.c2):
                raise ModelError("per-coordinate c1, c2 need form='split' (the paper's χ1 "
                                 "bounds ‖F + D‖ with two scalars)")
            groups = [ParameterGroup("all", 0, p, float(cfg.rho))] if cfg.rho > 0 else []
            return RobustTerms(ParameterTerms(groups, p),
                               NormDisturbanceTerm(float(np.asarray(cfg.c1)),
                                                   float(np.asarray(cfg.c2)), self.n_base),
                               m, shared_delta=True)
        c1 = np.broadcast_to(np.asarray(cfg.c1, float), (nv,)).copy()
        c2 = np.broadcast_to(np.asarray(cfg.c2, float), (nv,)).copy()
        return RobustTerms(ParameterTerms(self._body_groups(cfg.rho, cfg.rho_bodies), p),
                           AxisDisturbanceTerms(c1, c2, m), m, shared_delta=False)

    def _body_groups(self, rho: float, rho_bodies: Mapping[str, float] | None
                     ) -> list[ParameterGroup]:
        """One :class:`ParameterGroup` per body from ``{link name: ρ_k}`` (split form)."""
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
            j = carried[name]
            if j not in self.bodies:
                raise ModelError(f"link {name!r} carries no mass (its body has no inertial "
                                 f"parameters to be uncertain about)")
            # links merged into one body: ‖Δa_body‖ ≤ Σ ‖Δa_link‖
            per_joint[j] = per_joint.get(j, 0.0) + float(r)
        names = {j: n for n, j in reversed(list(carried.items()))}
        return [ParameterGroup(names[j], 10 * k, 10 * k + 10, per_joint[j])
                for k, j in enumerate(self.bodies) if per_joint.get(j, 0.0) > 0]

    def parameter_bound_ratio(self, a: FloatArray) -> float:
        """How far the true parameters ``a`` (10·n_bodies,) are inside the robust bound: the
        paper's ‖a − a0‖/ρ, or max_k ‖a_k − a0_k‖/ρ_k in the split form (∞ if a body without a
        ρ_k differs from a0). ≤ 1: the hypothesis of the proof holds."""
        da = np.asarray(a, float) - self.a0
        return self.terms.parameters.bound_ratio(da, float(np.abs(self.a0).max()))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.p = 0.0
        self.guard.reset()
        self._last: tuple[FloatArray, FloatArray, float, float, float] | None = None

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
        The hot path: q, ν must be float arrays of shapes (nq,), (m,) (not checked here
        beyond finiteness; ``__call__`` checks q and ν); xc (1,) is checked (a ShapeError; a
        list or another dtype is made float64, so the kernel keeps one signature). Two
        compiled kernels (:mod:`.dongxu_kernels`) around the Pinocchio calls (two RNEA or two
        RNEA regressors, the mass matrix) and, with robust terms, the terms and the guard.
        """
        if type(xc) is not np.ndarray or xc.shape != (1,) or xc.dtype is not _F64:
            xc = as_vector("xc", xc, 1)  # a ShapeError, or a list / float32 made float64
        rq, rnu, rnud = self.reference(t)
        if self._given is not None:  # a chain without compiled maps: its maps in Python
            self._given_chain(q, nu, xc, rq, rnu, rnud)
        out = np.empty(self._n_out)
        status = prepare_step(self._dims, self._par, self._w, q, nu, xc, rq, rnu, rnud, out)
        if status:
            self._refuse(status)
        model, terms = self.model, self.terms
        model.base_model.fill_input_matrix(q, self._B)  # the arm block is constant
        M = model.mass_matrix(q, self._ws)
        delta = self.delta(t)
        if terms.empty:  # certainty equivalence: Y a0 = M2 η̇ + C2 η + G2 from two RNEA
            tn = self._regressor.torque_unchecked(q, self._qd, self._xi, self._xid)
            status = finish_certainty(self._dims, self._par, self._w, tn, M, self._B, out)
            deltas, delta_c = self._no_deltas, 0.0
        else:
            deltas, delta_c = self._robust_terms(t, q, M, delta, sampled, out)
            status = solve_step(self._dims, self._par, self._w, self._M2, out)
        if status:
            self._refuse(status)
        self._last = (out, rq, float(deltas.max()) if deltas.size else delta, delta_c,
                      terms.disturbance.chi_norm())
        cuts = self._cuts
        return out[cuts[6]], out[cuts[7]]

    def _robust_terms(self, t: float, q: FloatArray, M: FloatArray, delta: float,
                      sampled: bool, out: FloatArray) -> tuple[FloatArray, float]:
        """Y2 (or no columns), rhs = Y2 a0 − the robust terms, M2 (``self._M2``), ũ, and the
        guard's (δ per term, δ_c)."""
        terms, m = self.terms, self.m
        self._M2 = M2 = np.empty((m, m))  # this step's own (the terms and guard may keep it)
        if terms.needs_regressor:  # Dong–Xu: Y2 = Ωᵀ Y(q, q̇, Ωη, Ω̇η + Ωη̇)
            Y2 = np.empty((m, self.a0.size))
            Y = self._regressor.regressor_unchecked(q, self._qd, self._xi, self._xid)
            project_regressor(self._dims, self._par, self._w, Y, M, self._B, Y2, M2, out)
        else:  # no ρ-term: only Y2 a0 = M2 η̇ + C2 η + G2 is needed (two RNEA, no regressor)
            Y2 = self._no_columns
            tn = self._regressor.torque_unchecked(q, self._qd, self._xi, self._xid)
            project_torque(self._dims, self._par, self._w, tn, M, self._B, M2, out)
        terms.bind(Y2, self._Om, out[self._cuts[4]])
        deltas, delta_c = self.guard.deltas(terms, M2, delta, sampled or self.step_guard,
                                            t if self.guard.period > 0 else None)
        terms.subtract_from(self._rhs, self._ut, deltas)  # Y2 a0 − the robust terms
        return deltas, delta_c

    def _given_chain(self, q: FloatArray, nu: FloatArray, xc: FloatArray, rq: FloatArray,
                     rnu: FloatArray, rnud: FloatArray) -> None:
        """The maps of a chain without a compiled form into the step's scratch: z, u_I, Ω_I,
        Ω̇_I at (q_I, ν_I), z*, u*, u̇*, Ω_I(q_I*) of the reference (after the finiteness
        check and the chain's own singularity check)."""
        if not all_finite(q, nu, xc):
            self._refuse(NON_FINITE)
        chain, nb = self.chain, self.n_base
        assert self._given is not None
        z, uI, zs, us, uds, OmR = self._given
        chain.check(q[:nb])
        chain.check(rq[:nb])
        z[:], uI[:], self._Om[:nb, :2], self._Omd[:nb, :2] = chain.maps(q[:nb], nu[:2])
        zs[:], us[:], uds[:] = chain.reference(rq[:nb], rnu[:2], rnud[:2])
        OmR[:] = chain.omega(rq[:nb])

    def _refuse(self, status: int) -> None:
        """The ControllerError of a kernel's status."""
        if status == NON_FINITE:
            raise ControllerError("non-finite state given to the controller (the integration "
                                  "diverged: step too large for the gains?)")
        if status == SMALL_RATE:
            us1, rate = float(self._us[0]), self._min_rate
            raise ControllerError(
                f"reference u1* = {us1:.3g} is too small (|u1*| < {rate}): the z1 = "
                f"{self.chain.name} chain needs u1* bounded away from zero (ω* ≠ 0 for z1 = θ, "
                f"ẋ* ≠ 0 for z1 = x)")
        raise ControllerError(f"B2 = Ωᵀ B is singular (chain {self.chain.name})")

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Digital mode: τ at the sample, then p ← p + T ṗ. q (nq,) and ν (m,) are checked
        here (a clear ShapeError/ConfigurationError); :meth:`evaluate` is the unchecked hot
        path."""
        q, nu = self.model.check_q(q), self.model.check_nu(nu)
        tau, pdot = self.evaluate(t, q, nu, np.array([self.p]), sampled=True)
        self.p += self.dt * float(pdot[0])
        return tau

    def log(self) -> dict[str, Any]:
        """This step's V, p, e_chain, u_tilde, η, η̇, δ, δ_c, χ1, q*, q̇, q̇* (the arrays are the
        step's own, views of one fresh array; {} before the first step)."""
        if self._last is None:
            return {}
        out, q_ref, delta, delta_c, chi = self._last
        e, eta, etad, ut, qd, qdr = self._cuts[:6]
        ip, iv = self._scalars
        return {"V": float(out[iv]), "p": float(out[ip]), "e_chain": out[e], "u_tilde": out[ut],
                "eta": out[eta], "eta_dot": out[etad], "delta": delta, "delta_c": delta_c,
                "chi1": chi, "q_ref": q_ref, "qdot": out[qd], "qdot_ref": out[qdr]}


def _frozen(name: str) -> None:
    """The ConfigurationError of assigning one of DongXuRobust's snapshotted attributes."""
    raise ConfigurationError(
        f"DongXuRobust.{name} is read-only: the compiled step and the sampling guard hold "
        f"snapshots of it; build a new controller (DongXuConfig(gains=DongXuGains(...)), or "
        f"another model for a0) to change it")


def certainty_equivalence_law(inner: Any, who: str) -> DongXuRobust:
    """``inner`` checked to be a :class:`DongXuRobust` without robust terms (ρ = 0,
    c1 = c2 = 0): the certainty-equivalence law that the ``who`` baseline wraps."""
    if not isinstance(inner, DongXuRobust):
        raise ConfigurationError(f"inner must be a DongXuRobust, got {type(inner).__name__}")
    if inner.rho > 0 or np.any(np.asarray(inner.c1) > 0) or np.any(np.asarray(inner.c2) > 0):
        raise ConfigurationError(f"the {who} law wraps the certainty-equivalence law: build "
                                 f"inner with rho = 0, c1 = c2 = 0")
    return inner
