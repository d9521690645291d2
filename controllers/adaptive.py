"""Slotine–Li adaptive control (Slotine and Li 1987) on Dong–Xu's chained reduced model: the
second baseline of the Dong–Xu comparison (issue #15).

The certainty-equivalence law of :class:`~controllers.dongxu.DongXuRobust` with ρ = χ = 0
(computed torque on the chained model, ``inner``) with the nominal parameters a0 replaced by
an estimate â that adapts:

    B2 τ = Y2 â − Kp ũ − Λ = (B2 τ_CE) + Y2 (â − a0)                        # Slotine–Li (CE)
    â̇ = −Γ Y2ᵀ ũ                                                          # Slotine–Li (adaptation)

with Y2 = Ωᵀ Y(q, q̇, Ωη, Ω̇η + Ωη̇) (:class:`mmrbd.regressor.SlotineLiRegressor`; Y2 a =
M2 η̇ + C2 η + G2), ũ = u − η, and η, Λ, Kp, τ_CE the inner law's (logged by it). With the
true parameters a and no friction, M2 ũ̇ + C2 ũ = Y2 ã − Kp ũ − Λ (ã = â − a), and

    V_a = V + ½ ãᵀ Γ⁻¹ ã,   V̇_a ≤ −μ2 p² − (μ3/k1) e3² − e_IIᵀ K_II e_II − ũᵀ Kp ũ ≤ 0

(V the Dong–Xu function with the plant's M2; Ṁ2 − 2 C2 skew), so ‖ã‖_Γ⁻¹² ≤ 2 V_a(0): the
estimate stays bounded and the errors converge (Barbalat); â need not converge to a.

Γ = γ diag(‖a0_k‖² I₁₀) per body k (γ [1/(J s)] the one adaptation gain; each body's block
scaled by its own nominal size, so a light wrist and a heavy chassis adapt at the same
relative rate). Projection (optional, ``ball``): in the sampled mode, after each Euler step
each body's â_k is projected onto ‖â_k − a0_k‖ ≤ r_k (the a-priori ball, e.g.
:func:`~controllers.gains.rho_bodies`); with Γ scalar on each body's block the projection
does not increase ‖ã‖_Γ⁻¹ when the truth lies in the ball. Without it (the default), friction
and disturbances can make â drift (no σ-modification here).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from mmrbd._checks import FloatArray
from mmrbd.errors import ConfigurationError, ControllerError, UnknownNameError
from mmrbd.regressor import SlotineLiRegressor, link_bodies

from .dongxu import ChainedBasis, DongXuRobust, certainty_equivalence_law

__all__ = ["SlotineLiAdaptive", "adaptation_gain", "adaptive_scenario"]


def adaptation_gain(a0: FloatArray, gamma: float) -> FloatArray:
    """diag(Γ) (10·n_bodies,): γ ‖a0_k‖² on body k's ten parameters (γ > 0)."""
    if not (np.isfinite(gamma) and gamma > 0):
        raise ConfigurationError(f"adaptation gain gamma must be finite and > 0, got {gamma!r}")
    blocks = np.asarray(a0, float).reshape(-1, 10)
    return np.repeat(gamma * np.sum(blocks ** 2, axis=1), 10)


class SlotineLiAdaptive:
    """Slotine–Li adaptive law around ``inner`` (a :class:`DongXuRobust` with no robust
    terms: ρ = 0, c1 = c2 = 0), see the module docstring.

    Args:
        inner: the certainty-equivalence law (its model gives a0, chain, gains, period).
        gamma: γ of Γ = γ diag(‖a0_k‖² I₁₀) [1/(J s)].
        ball: ``{link name: r_l}`` radii of the projection ball around a0 (links of one body
            add up), or None (no projection).
        a_init: â(0) (10·n_bodies,), default a0.
    """

    def __init__(self, inner: DongXuRobust, gamma: float,
                 ball: Mapping[str, float] | None = None, a_init: Any = None) -> None:
        certainty_equivalence_law(inner, "adaptive")
        self.inner, self.model = inner, inner.model
        self.a0 = inner.a0.copy()
        self.Gamma = adaptation_gain(self.a0, float(gamma))
        self.gamma = float(gamma)
        self.a_init = self.a0.copy() if a_init is None else np.array(a_init, dtype=float)
        if self.a_init.shape != self.a0.shape or not np.all(np.isfinite(self.a_init)):
            raise ConfigurationError(f"a_init must be {self.a0.shape[0]} finite numbers")
        self._radius = None if ball is None else self._ball(ball)
        self._ws = self.model.workspace()
        self._regressor = SlotineLiRegressor(self.model, inner.bodies, self._ws)
        self._basis = ChainedBasis(inner.chain, self.model.nv)
        m = self.model.n_reduced
        self._Om, self._Omd = np.zeros((self.model.nv, m)), np.zeros((self.model.nv, m))
        self.reset()

    def _ball(self, ball: Mapping[str, float]) -> FloatArray:
        """Radius per body (n_bodies,) from {link: r}; ∞ for bodies not named."""
        carried = link_bodies(self.model)
        r = {j: 0.0 for j in self.inner.bodies}
        named = set()
        for name, v in ball.items():
            if name not in carried:
                raise UnknownNameError("link", name, list(carried))
            if carried[name] in r:
                r[carried[name]] += float(v)
                named.add(carried[name])
        return np.array([r[j] if j in named else np.inf for j in self.inner.bodies])

    def reset(self) -> None:
        self.inner.reset()
        self.a_hat = self.a_init.copy()
        self.p = 0.0
        self._log: dict[str, Any] = {}

    def initial_state(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """[p, â] for the continuous mode."""
        self.reset()
        return np.concatenate(([0.0], self.a_hat))

    def evaluate(self, t: float, q: FloatArray, nu: FloatArray, xc: FloatArray,
                 sampled: bool = False) -> tuple[FloatArray, FloatArray]:
        """τ (n_inputs,) and [ṗ, â̇] at (t, q, ν) with the state xc = [p, â]."""
        a_hat = xc[1:]
        tau_ce, pdot = self.inner.evaluate(t, q, nu, xc[:1], sampled=sampled)
        lg = self.inner.log()
        Om, Omd = self._Om, self._Omd
        self._basis.fill(q, nu, Om, Omd)
        eta, eta_dot, ut = lg["eta"], lg["eta_dot"], lg["u_tilde"]
        Y2 = Om.T @ self._regressor(q, lg["qdot"], Om @ eta, Omd @ eta + Om @ eta_dot)
        B2 = Om.T @ self.model.input_matrix(q)
        try:
            tau = tau_ce + np.linalg.solve(B2, Y2 @ (a_hat - self.a0))   # Slotine–Li (CE)
        except np.linalg.LinAlgError:
            raise ControllerError("B2 = Ωᵀ B is singular") from None
        a_dot = -self.Gamma * (Y2.T @ ut)                                  # Slotine–Li (adapt)
        self._log = {**lg, "a_hat": a_hat.copy(),
                     "adaptation_rate": float(np.linalg.norm(a_dot))}
        return tau, np.concatenate((pdot, a_dot))

    def _project(self) -> None:
        if self._radius is None:
            return
        d = (self.a_hat - self.a0).reshape(-1, 10)
        n = np.linalg.norm(d, axis=1)
        scale = np.where(n > self._radius, self._radius / np.maximum(n, 1e-300), 1.0)
        self.a_hat = self.a0 + (d * scale[:, None]).ravel()

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        """Sampled mode: τ at the sample, then [p, â] advanced by Euler over the period."""
        xc = np.concatenate(([self.p], self.a_hat))
        tau, xcd = self.evaluate(t, q, nu, xc, sampled=True)
        self.p += self.inner.dt * float(xcd[0])
        self.a_hat = self.a_hat + self.inner.dt * xcd[1:]
        self._project()
        return tau

    def log(self) -> dict[str, Any]:
        return dict(self._log)


def adaptive_scenario(ct_scenario: str, gamma: float, *, saturate: bool = False,
                      ball: Mapping[str, float] | None = None, **options: Any) -> Any:
    """Run a Dong–Xu computed-torque scenario (``dongxu-ct``, ``dongxu-friction-ct``) with its
    law made adaptive (γ), under the same ``saturate`` and scenario ``options``; the result's
    ``meta["gamma"]`` records γ. Returns the :class:`~mmrbd.SimulationResult`."""
    from mmrbd.scenarios.runner import build_setup, run_scenario

    from .saturation import install_law

    setup = build_setup(ct_scenario, saturate=False, **options)
    law: Any = SlotineLiAdaptive(setup.controller, gamma, ball=ball)
    install_law(setup, law, saturate)
    setup.meta = {**setup.meta, "gamma": float(gamma), "controller": "slotine-li-adaptive",
                  "saturate": bool(saturate)}
    return run_scenario(setup, progress=False)
