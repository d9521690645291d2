"""Boundary-layer sliding-mode control (Slotine and Li, *Applied Nonlinear Control*, 1991,
ch. 7: 7.1 sliding surfaces, 7.2 the boundary layer, 7.4 multi-input systems) on Dong–Xu's
chained reduced model: the third baseline of the Dong–Xu comparison (issue #15).

Built from the pieces of the certainty-equivalence law ``inner`` (a
:class:`~controllers.dongxu.DongXuRobust` with ρ = 0, c1 = c2 = 0, as for
:class:`~controllers.adaptive.SlotineLiAdaptive`): its reference velocity η (m,), its coupling
term Λ (m,), its gain Kp (m,) and its nominal M2 η̇ + C2 η + G2. The sliding variable is

    s = ũ = u − η                                                      (m,) [units of u]

On the arm η_II = q̇_II* − K_II e_II, so s_II = ė_II + K_II e_II: Slotine–Li's s = ė + Λ e
(their Λ is K_II here). On the nonholonomic base η_I is Dong–Xu's backstepping reference (the
same construction the adaptive law uses); Λ couples s back into the kinematic loop.

The law (B2 = Ωᵀ B, M2 = Ωᵀ M Ω, C2 = Ωᵀ (M Ω̇ + C Ω), G2 = Ωᵀ G on the NOMINAL model):

    B2 τ = M̂2 η̇ + Ĉ2 η + Ĝ2 − Kp s − Λ − k ∘ sat(s/φ)           # Slotine–Li ch. 7.2
         = B2 τ_CE − k ∘ sat(s/φ),        sat(x) = min(1, max(−1, x)) per axis

Switching gain, set a priori from the stated bounds (never from the plant's truth), per axis:
with ‖a_k − a0_k‖ ≤ ρ_k per body k and |F_j + D_j| ≤ c1_j + c2_j |q̇_j| per coordinate j,

    k_i = Σ_k ρ_k ‖(Y2k)_i‖ + Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|)           [N m]   (≥ |d_i|)

(Cauchy–Schwarz per row; the same ρ_k and χ_i = Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|) the split
robust law uses), where d = Ωᵀ (F + D) − Y2 (a − a0) is the model error in the s-dynamics

    M2 ṡ + C2 s = −Kp s − Λ − k ∘ sat(s/φ) + d                        (plant's M2, C2)

With the exact model and no disturbance, d = 0: M2 ṡ = −(Kp + C2) s − Λ − k ∘ sat(s/φ).

Lyapunov: with V = V_kin + ½ sᵀ M2 s the Dong–Xu function (Ṁ2 − 2 C2 skew, Λ cancels the
kinematic cross terms),

    V̇ ≤ −μ2 p² − (μ3/k1) e3² − e_IIᵀ K_II e_II − sᵀ Kp s + Σ_i (s_i d_i − k_i s_i sat(s_i/φ_i))

and each term of the sum is ≤ 0 outside the layer (|s_i| ≥ φ_i, k_i ≥ |d_i|) and ≤ k_i φ_i/4
inside: V̇ ≤ … + Σ_i k_i φ_i / 4. The errors are ultimately bounded (s ends within O(φ) of 0),
the price of trading the discontinuous sign(s) for a continuous layer (no chattering).

Boundary layer and sampling: k ∘ sat(s/φ) is Lipschitz in s with constant max_i k_i/φ_i
(:func:`boundary_layer`); near s = 0 it acts as the gain diag(k/φ) on top of Kp. Held over a
period T the loop M2 ṡ = −(Kp + diag(k/φ)) s is forward Euler, stable only while
T λmax(Kp + diag(k/φ), M2)/2 < 1. With ``sampling_margin`` > 0 the layer is thickened where
needed,

    φ_i = max(phi_i, x k_i / M2_ii),   x = λmax(diag(M2), L M2 − Kp),   L = 2/(T · margin)

so that every axis' layer gain is at most k_i/φ_i = M2_ii / x (one layer bandwidth 1/x [1/s]
for all axes, Slotine–Li's λ of ch. 7.2), diag(k/φ) ⪯ diag(M2)/x ⪯ L M2 − Kp, and
T λmax(Kp + diag(k/φ), M2)/2 ≤ 1/margin (equal when the guard sets every axis). Slotine–Li
set φ from the bandwidth the unmodelled dynamics allow; here the sampling is what limits it,
and like their time-varying layer it follows the state-dependent k(q, q̇).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg

from mmrbd._checks import FloatArray, as_array, as_gains, as_nonnegative
from mmrbd.errors import ConfigurationError, ControllerError, UnknownNameError
from mmrbd.regressor import SlotineLiRegressor, link_bodies

from .dongxu import ChainedBasis, DongXuRobust, certainty_equivalence_law

__all__ = ["SlidingMode", "boundary_layer", "sliding_mode_scenario"]


def boundary_layer(s: Any, k: Any, phi: Any) -> FloatArray:
    """k ∘ sat(s/φ) (m,) [N m]: sat(x) = min(1, max(−1, x)) per axis, φ > 0 [units of s].

    Lipschitz in s with constant max_i k_i/φ_i; equal to ±k_i outside the layer |s_i| ≥ φ_i.
    """
    if isinstance(s, (str, bytes)) or np.ndim(s) != 1:
        raise ConfigurationError(f"boundary layer s must be a vector (m,) of numbers, "
                                 f"received {s!r:.80}")
    s = as_array("boundary layer s", s, (len(s),))
    k = as_gains("boundary layer k", k, len(s))
    phi = as_gains("boundary layer phi", phi, len(s))
    if np.any(phi <= 0):
        raise ConfigurationError(f"boundary layer phi must be finite and > 0, got {phi.tolist()}")
    return np.asarray(k * np.clip(s / phi, -1.0, 1.0))


class SlidingMode:
    """The boundary-layer sliding-mode law around ``inner`` (see the module docstring).

    Args:
        inner: the certainty-equivalence law (a :class:`DongXuRobust` with ρ = 0,
            c1 = c2 = 0); its model, chain, gains and period are used.
        rho_bodies: ``{link name: ρ_l}`` stated bounds ‖a_l − a0_l‖ ≤ ρ_l (links of one body
            add up; bodies not named are taken as exact), or None (no parameter term).
        c1, c2: (nv,) or broadcast: |F_j + D_j| ≤ c1_j + c2_j |q̇_j| [N | N m, N s/m | N m s].
        phi: boundary-layer thickness φ (m,) or broadcast [units of u], > 0 (the thinnest
            layer; the sampling guard may thicken it).
        sampling_margin: keep T λmax(Kp + diag(k/φ), M2)/2 ≤ 1/margin (0: no guard).
    """

    def __init__(self, inner: DongXuRobust, rho_bodies: Mapping[str, float] | None = None,
                 c1: float | Sequence[float] = 0.0, c2: float | Sequence[float] = 0.0,
                 phi: float | Sequence[float] = 0.01, sampling_margin: float = 1.25) -> None:
        certainty_equivalence_law(inner, "sliding-mode")
        self.inner, self.model = inner, inner.model
        nv, m = self.model.nv, self.model.n_reduced
        self.c1 = as_gains("c1", c1, nv).copy()
        self.c2 = as_gains("c2", c2, nv).copy()
        self.phi = as_gains("phi", phi, m).copy()
        if np.any(self.phi <= 0):
            raise ConfigurationError(f"phi must be > 0 on every axis, got {self.phi.tolist()}")
        self.sampling_margin = as_nonnegative("sampling_margin", sampling_margin)
        self.rho = self._radii(rho_bodies or {})
        self._ws = self.model.workspace()
        self._regressor = SlotineLiRegressor(self.model, inner.bodies, self._ws)
        self._basis = ChainedBasis(inner.chain, nv)
        self._Om, self._Omd = np.zeros((nv, m)), np.zeros((nv, m))
        self.reset()

    def _radii(self, rho_bodies: Mapping[str, float]) -> FloatArray:
        """ρ per body (n_bodies,) from {link: ρ_l}, 0 for bodies not named."""
        carried = link_bodies(self.model)
        r = dict.fromkeys(self.inner.bodies, 0.0)
        for name, v in rho_bodies.items():
            if name not in carried:
                raise UnknownNameError("link", name, list(carried))
            as_nonnegative(f"rho_bodies[{name!r}]", v)
            if carried[name] not in r:
                raise ConfigurationError(f"link {name!r} carries no mass (its body has no "
                                         "inertial parameters to be uncertain about)")
            r[carried[name]] += float(v)
        return np.array([r[j] for j in self.inner.bodies])

    def reset(self) -> None:
        self.inner.reset()
        self.p = 0.0
        self._log: dict[str, Any] = {}

    def initial_state(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """[p] for the continuous mode."""
        self.reset()
        return np.zeros(1)

    def switching_gain(self, Y2: FloatArray, Om: FloatArray, qdot: FloatArray) -> FloatArray:
        """k (m,) [N m]: Σ_k ρ_k ‖(Y2k)_i‖ + Σ_j |Ω_ji| (c1_j + c2_j |q̇_j|) (module docstring)
        from Y2 (m, 10·n_bodies), Ω (nv, m) and q̇ (nv,)."""
        m = Y2.shape[0]
        rows = np.linalg.norm(Y2.reshape(m, -1, 10), axis=2)       # ‖(Y2k)_i‖ (m, n_bodies)
        return np.asarray(rows @ self.rho + np.abs(Om).T @ (self.c1 + self.c2 * np.abs(qdot)))

    def layer(self, k: FloatArray, M2: FloatArray, guarded: bool) -> FloatArray:
        """φ (m,): ``phi``, thickened so that T λmax(Kp + diag(k/φ), M2)/2 ≤ 1/margin
        (module docstring)."""
        if not (guarded and self.sampling_margin > 0) or not np.any(k > 0):
            return self.phi
        L = 2.0 / (self.inner.dt * self.sampling_margin)
        N = L * M2 - np.diag(self.inner.Kp)
        w = np.diag(M2).copy()
        try:
            x = float(scipy.linalg.eigh(np.diag(w), N, eigvals_only=True)[-1])
        except np.linalg.LinAlgError:
            raise ControllerError(
                f"Kp is too stiff for the period T = {self.inner.dt:g} s: "
                f"T λmax(Kp, M2)/2 ≥ 1/sampling_margin = {1 / self.sampling_margin:.3g}; "
                "lower Kp or the margin") from None
        return np.asarray(np.maximum(self.phi, x * k / w))

    def evaluate(self, t: float, q: FloatArray, nu: FloatArray, xc: FloatArray,
                 sampled: bool = False) -> tuple[FloatArray, FloatArray]:
        """τ (n_inputs,) and ṗ (1,) at (t, q, ν) with the state xc = [p]."""
        tau_ce, pdot = self.inner.evaluate(t, q, nu, xc, sampled=sampled)
        lg = self.inner.log()
        Om, Omd = self._Om, self._Omd
        self._basis.fill(q, nu, Om, Omd)
        eta, eta_dot, s, qdot = lg["eta"], lg["eta_dot"], lg["u_tilde"], lg["qdot"]
        Y2 = Om.T @ self._regressor(q, qdot, Om @ eta, Omd @ eta + Om @ eta_dot)
        k = self.switching_gain(Y2, Om, qdot)
        M2 = Om.T @ self.model.mass_matrix(q, self._ws) @ Om
        phi = self.layer(k, M2, sampled or self.inner.step_guard)
        sw = boundary_layer(s, k, phi)
        B2 = Om.T @ self.model.input_matrix(q)
        try:
            tau = tau_ce - np.linalg.solve(B2, sw)                 # Slotine–Li boundary layer
        except np.linalg.LinAlgError:
            raise ControllerError("B2 = Ωᵀ B is singular") from None
        self._log = {**lg, "s": s.copy(), "k_switch": k, "phi": phi, "switching": sw}
        return tau, pdot

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Sampled mode: τ at the sample, then p advanced by Euler over the period."""
        tau, pdot = self.evaluate(t, q, nu, np.array([self.p]), sampled=True)
        self.p += self.inner.dt * float(pdot[0])
        return tau

    def log(self) -> dict[str, Any]:
        return dict(self._log)


def sliding_mode_scenario(scenario: str, *, phi: float = 0.01, rho_fraction: float = 0.2,
                          saturate: bool = False, sampling_margin: float = 1.25,
                          **options: Any) -> Any:
    """Run Dong–Xu's ``scenario`` (``dongxu``, ``dongxu-friction``) with the sliding-mode law
    around its computed-torque law (``<scenario>-ct``), under the same ``saturate`` and scenario
    ``options`` (e.g. ``kp_scale``, ``duration``, ``plant_masses``). The switching gain uses the
    robust law's a-priori bounds: ρ_l = ``rho_fraction`` × ‖a0_l‖ per link of the nominal model
    and the scenario's stated friction c1, c2 (those of ``bounds="a-priori"``). The result's
    ``meta`` records ``phi``, ``rho_fraction``, ``c1``, ``c2``. Returns the
    :class:`~mmrbd.SimulationResult`."""
    from mmrbd.scenarios.runner import build_setup, run_scenario

    from .gains import rho_bodies
    from .saturation import install_law

    stated = build_setup(scenario, bounds="a-priori", rho_fraction=rho_fraction, **options).meta
    setup = build_setup(f"{scenario}-ct", saturate=False, **options)
    inner = setup.controller
    law: Any = SlidingMode(inner, rho_bodies(inner.model, rho_fraction), stated["c1"],
                           stated["c2"], phi=phi, sampling_margin=sampling_margin)
    install_law(setup, law, saturate)
    setup.meta = {**setup.meta, "controller": "sliding-mode", "phi": float(phi),
                  "rho_fraction": float(rho_fraction), "c1": stated["c1"], "c2": stated["c2"],
                  "saturate": bool(saturate)}
    return run_scenario(setup, progress=False)
