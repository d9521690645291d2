"""Reduced (constraint-projected) dynamics of a nonholonomic mobile manipulator.

With q̇ = S(q) ν and q̈ = S ν̇ + Ṡ ν, pre-multiplying the constrained equations of motion by Sᵀ
eliminates the constraint force (Sᵀ Jᵀ = 0)  (Dong–Xu (6)-(7); Morales et al. (17)):

    M̄(q) ν̇ + C̄(q, ν) ν + Ḡ(q) = B̄(q) τ + Sᵀ (f − D q̇)

    M̄ = Sᵀ M S                (m, m)     symmetric positive definite
    C̄ = Sᵀ M Ṡ + Sᵀ C S       (m, m)     M̄̇ − 2 C̄ is skew-symmetric (C Christoffel)
    Ḡ = Sᵀ (G + K (q − q_rest))   (m,)   gravity and springs
    B̄ = Sᵀ B                  (m, n_inputs)

The multiplier follows from the full equations:

    Jᵀ λ = M q̈ + C q̇ + G + K (q − q_rest) + D q̇ − B τ − f.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ._checks import FloatArray, as_array

if TYPE_CHECKING:
    from .robot import Robot, Workspace

__all__ = [
    "ReducedDynamics",
    "constraint_force",
    "reduced_acceleration",
    "reduced_dynamics",
    "reduced_inverse_dynamics",
]


@dataclass(frozen=True)
class ReducedDynamics:
    """The reduced terms at one (q, ν). ``C @ nu`` is the reduced velocity-dependent force.

    Attributes:
        M: Sᵀ M S, (m, m).
        C: Sᵀ M Ṡ + Sᵀ C S, (m, m).
        G: Sᵀ (G + K (q − q_rest)), (m,).
        B: Sᵀ B, (m, n_inputs), columns in ``robot.input_names`` order.
        S: S(q), (nv, m).
        Sdot: Ṡ(q, ν), (nv, m).
    """

    M: FloatArray
    C: FloatArray
    G: FloatArray
    B: FloatArray
    S: FloatArray
    Sdot: FloatArray

    def acceleration(self, nu: Any, tau: Any, f_reduced: Any = None) -> FloatArray:
        """ν̇ = M̄⁻¹ (B̄ τ + f̄ − C̄ ν − Ḡ), (m,); ``f_reduced`` is an extra Sᵀ f (m,)."""
        rhs = self.B @ np.asarray(tau, float) - self.C @ np.asarray(nu, float) - self.G
        if f_reduced is not None:
            rhs = rhs + np.asarray(f_reduced, float)
        return np.asarray(np.linalg.solve(self.M, rhs))


def reduced_dynamics(robot: Robot, q: Any, nu: Any, ws: Workspace | None = None) -> ReducedDynamics:
    """M̄, C̄, Ḡ, B̄ of ``robot`` at (q, ν); see the module docstring."""
    q, nu = robot.check_q(q), robot.check_nu(nu)
    S = robot.null_space(q)
    Sd = robot.null_space_dot(q, nu)
    v = S @ nu
    M = robot.mass_matrix(q, ws)
    C = robot.coriolis_matrix(q, v, ws)
    G = robot.potential_forces(q, ws)
    return ReducedDynamics(
        M=S.T @ M @ S,
        C=S.T @ M @ Sd + S.T @ C @ S,
        G=S.T @ G,
        B=S.T @ robot.input_matrix(q),
        S=S,
        Sdot=Sd,
    )


def reduced_acceleration(
    robot: Robot, q: Any, nu: Any, tau: Any, f: Any = None, ws: Workspace | None = None
) -> FloatArray:
    """ν̇ (m,) for inputs τ (n_inputs,) and an extra generalized force f (nv,) [N, N m].

    One CRBA and one RNEA: Sᵀ RNEA(q, Sν, Ṡν) = Sᵀ M Ṡ ν + Sᵀ C S ν + Sᵀ G.
    """
    q, nu, tau = robot.check_q(q), robot.check_nu(nu), robot.check_tau(tau)
    gen = _applied_force(robot, q, tau, f)
    w = robot._ws(ws)
    return _acceleration(robot, w.data, q, nu, gen)


def reduced_inverse_dynamics(
    robot: Robot, q: Any, nu: Any, nudot: Any, ws: Workspace | None = None
) -> FloatArray:
    """M̄ ν̇ + C̄ ν + Ḡ + Sᵀ D q̇, (m,): the reduced generalized force that produces ν̇ at (q, ν).

    One RNEA: Sᵀ [RNEA(q, Sν, Sν̇ + Ṡν) + K (q − q_rest) + D S ν]. Solve B̄ τ = (this) for τ.
    """
    q, nu = robot.check_q(q), robot.check_nu(nu)
    nudot = as_array("nudot", nudot, (robot.n_reduced,))
    S, Sd = robot.null_space(q), robot.null_space_dot(q, nu)
    v = S @ nu
    w = robot._ws(ws)
    full = pin.rnea(robot.model, w.data, q, v, S @ nudot + Sd @ nu)
    return np.asarray(S.T @ (full + robot._K * (q - robot._rest) + robot._D * v))


def _applied_force(robot: Robot, q: FloatArray, tau: FloatArray, f: Any) -> FloatArray:
    """B(q) τ + f (nv,): the inputs' and any extra generalized force."""
    gen = robot.input_matrix(q) @ tau
    return gen if f is None else gen + as_array("f", f, (robot.nv,))


def _acceleration(robot: Robot, data: pin.Data, q: FloatArray, nu: FloatArray,
                  gen: FloatArray) -> FloatArray:
    """Unchecked ν̇ for a generalized applied force ``gen`` = B τ + f (nv,)."""
    S = robot.null_space(q)
    Sd = robot.null_space_dot(q, nu)
    v = S @ nu
    h = pin.rnea(robot.model, data, q, v, Sd @ nu)
    M = pin.crba(robot.model, data, q)
    rhs = S.T @ (gen - h - robot._K * (q - robot._rest) - robot._D * v)
    return np.asarray(np.linalg.solve(S.T @ M @ S, rhs))


def constraint_force(
    robot: Robot, q: Any, nu: Any, tau: Any, f: Any = None, ws: Workspace | None = None
) -> FloatArray:
    """The constraint force λ (k,) [N] with which the ground enforces J q̇ = 0.

    Solves Jᵀ λ = M q̈ + C q̇ + G + K(q − q_rest) + D q̇ − B τ − f with q̈ = S ν̇ + Ṡ ν; the
    right-hand side lies in the range of Jᵀ by construction of ν̇ (least squares is exact).
    For a differential drive λ is the lateral force at the axle along (sin θ, −cos θ).
    """
    q, nu, tau = robot.check_q(q), robot.check_nu(nu), robot.check_tau(tau)
    w = robot._ws(ws)
    gen = _applied_force(robot, q, tau, f)
    nud = _acceleration(robot, w.data, q, nu, gen)
    S, Sd = robot.null_space(q), robot.null_space_dot(q, nu)
    v = S @ nu
    qdd = S @ nud + Sd @ nu
    rhs = pin.rnea(robot.model, w.data, q, v, qdd) + robot._K * (q - robot._rest) \
        + robot._D * v - gen
    J = robot.constraint_jacobian(q)
    if J.shape[0] == 0:
        return np.zeros(0)
    lam, *_ = np.linalg.lstsq(J.T, rhs, rcond=None)
    return np.asarray(lam)
