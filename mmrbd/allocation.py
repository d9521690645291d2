"""Input allocation under actuator limits: the inputs τ that best produce a wanted generalized
force in reduced coordinates, by a bounded least-squares QP (solved through qpsolvers).

    min_τ  ‖B̄ τ − w‖² + ε ‖τ‖²   s.t.  −τ_max ≤ τ ≤ τ_max

with B̄ = Sᵀ B (m, n_inputs) the reduced input matrix, w (m,) the reduced generalized force a
controller wants (e.g. M̄ ν̇_d + C̄ ν + Ḡ), τ_max the effort limits (``robot.input_limits``, from
the URDF's ``<limit effort>``; ∞ where none is given). As a QP for qpsolvers:
P = 2 (B̄ᵀB̄ + ε I), q = −2 B̄ᵀ w, lb = −τ_max, ub = τ_max. Without active bounds the solution is
the regularised pseudo-inverse τ = (B̄ᵀB̄ + ε I)⁻¹ B̄ᵀ w.

General linear limits (e.g. a polygon inside each wheel's friction circle, mmrbd.vehicle) are
added as G τ ≤ h (G (k, n), h (k,), in the inputs' units); qpsolvers receives them as its G, h.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._checks import FloatArray, as_array, as_matrix, as_nonnegative
from .errors import ConfigurationError, MmrbdError, UnknownNameError
from .robot import Robot

__all__ = ["Allocation", "AllocationError", "InputAllocator", "allocate"]


class AllocationError(MmrbdError, RuntimeError):
    """The QP solver failed or is not installed."""


@dataclass(frozen=True)
class Allocation:
    """Result of one allocation.

    Attributes:
        tau: the inputs (n_inputs,).
        residual: B̄ τ − w (m,): what the limits (and ε) leave unproduced.
        saturated: which inputs sit at a bound (n_inputs,) bool.
        active: which rows of G τ ≤ h hold with equality (k,) bool (empty without G).
    """

    tau: FloatArray
    residual: FloatArray
    saturated: np.ndarray
    active: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def any_saturated(self) -> bool:
        return bool(np.any(self.saturated) or np.any(self.active))


def allocate(Bbar: Any, w: Any, limits: Any, eps: float = 1e-6, solver: str = "daqp",
             G: Any = None, h: Any = None) -> Allocation:
    """Solve the bounded allocation QP once (see the module docstring).

    Args:
        Bbar: (m, n) reduced input matrix.  w: (m,) wanted reduced force.
        limits: (n,) symmetric bounds τ_max > 0 (np.inf for unbounded).
        eps: regularisation ε ≥ 0 (makes the QP strictly convex).
        solver: a qpsolvers back end (``daqp`` is installed with mmrbd).
        G, h: optional linear limits G τ ≤ h, G (k, n), h (k,) with h ≥ 0 (τ = 0 feasible).

    Raises:
        ShapeError: Bbar not a matrix, or w, limits, G, h of the wrong shape.
        ConfigurationError: non-finite Bbar, w, G or h, limits ≤ 0 or NaN, h < 0 (τ = 0 must be
            feasible), G without h, eps < 0 or not a number.
        AllocationError: the solver is not installed or finds no solution.
    """
    B = as_matrix("Bbar", Bbar)
    m, n = B.shape
    w = as_array("w", w, (m,))
    lim = _limits(as_array("limits", limits, (n,), finite=False))
    eps = as_nonnegative("eps", eps)
    Gm, hv = _polytope(G, h, n)
    k = len(hv)
    qpsolvers = _qpsolvers(solver)
    H = B.T @ B + eps * np.eye(n)
    g = B.T @ w
    if not np.all(np.isfinite(lim)) or k:
        tau_free = np.linalg.solve(H, g) if eps > 0 else np.linalg.lstsq(B, w, rcond=None)[0]
        if np.all(np.abs(tau_free) <= lim) and np.all(Gm @ tau_free <= hv):
            return Allocation(tau_free, B @ tau_free - w, np.zeros(n, dtype=bool),
                              np.zeros(k, dtype=bool))
    big = 1e12  # daqp wants finite bounds; "unbounded" entries get a bound nothing reaches
    lb, ub = np.maximum(-lim, -big), np.minimum(lim, big)
    tau = qpsolvers.solve_qp(2.0 * H, -2.0 * g, G=Gm if k else None, h=hv if k else None,
                             lb=lb, ub=ub, solver=solver)
    if tau is None or not np.all(np.isfinite(tau)):
        raise AllocationError(f"the {solver} QP solver found no solution (w = {w.tolist()})")
    tau = np.clip(tau, lb, ub)  # remove the solver's tolerance-sized overshoot
    sat = np.isfinite(lim) & (np.abs(tau) >= lim * (1.0 - 1e-9))
    tol = 1e-7 * (np.abs(hv) + np.linalg.norm(Gm, axis=1) * np.linalg.norm(tau) + 1e-12)
    active = (Gm @ tau - hv) >= -tol
    return Allocation(tau, B @ tau - w, sat, active)


def _polytope(G: Any, h: Any, n: int) -> tuple[FloatArray, FloatArray]:
    """G (k, n) and h (k,) checked (h ≥ 0, so that τ = 0 is feasible); k = 0 without them."""
    if G is None and h is None:
        return np.zeros((0, n)), np.zeros(0)
    if G is None or h is None:
        raise ConfigurationError("G and h go together (the limits G τ ≤ h); got only one")
    Gm = as_matrix("G", G, cols=n)
    hv = as_array("h", h, (Gm.shape[0],))
    if np.any(hv < 0):
        raise ConfigurationError(f"h must be ≥ 0 (τ = 0 feasible), got min(h) = {hv.min()}")
    return Gm, hv


def _qpsolvers(solver: str) -> Any:
    """The qpsolvers module, once ``solver`` is known to be one of its installed back ends."""
    try:
        import qpsolvers
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise AllocationError("qpsolvers is not installed: pip install 'qpsolvers[daqp]'") from exc
    if not isinstance(solver, str) or solver not in qpsolvers.available_solvers:
        raise AllocationError(
            f"QP solver {solver!r} is not installed; available: {qpsolvers.available_solvers} "
            f"(pip install 'qpsolvers[{solver}]')"
        )
    return qpsolvers


def _solver(solver: str) -> str:
    _qpsolvers(solver)
    return solver


def _limits(lim: FloatArray) -> FloatArray:
    if np.any(np.isnan(lim)) or np.any(lim <= 0):
        raise ConfigurationError(f"limits must be > 0 (inf for none), got {lim.tolist()}")
    return lim


class InputAllocator:
    """Allocation for one robot: ``allocator(q, w) -> Allocation``.

    Args:
        robot: supplies B̄(q) = Sᵀ B and the default limits ``robot.input_limits``.
        limits: override (n_inputs,) [N m | N]; a dict {input name: limit} updates the defaults.
        eps: regularisation ε.
    """

    def __init__(self, robot: Robot, limits: Sequence[float] | dict[str, float] | None = None,
                 eps: float = 1e-6, solver: str = "daqp") -> None:
        if not isinstance(robot, Robot):
            raise ConfigurationError(f"robot must be an mmrbd.Robot, received {robot!r:.80}")
        self.robot = robot
        lim = robot.input_limits.copy()
        if isinstance(limits, dict):
            for name, val in limits.items():
                if name not in robot.input_names:
                    raise UnknownNameError("input", name, robot.input_names)
                lim[robot.input_names.index(name)] = as_array(f"limits[{name!r}]", val, (),
                                                              finite=False)
        elif limits is not None:
            lim = as_array("limits", limits, (robot.n_inputs,), finite=False)
        self.limits = _limits(lim)
        self.eps = as_nonnegative("eps", eps)
        self.solver = _solver(solver)

    def __call__(self, q: Any, w: Any) -> Allocation:
        Bbar = self.robot.null_space(q).T @ self.robot.input_matrix(q)
        return allocate(Bbar, w, self.limits, self.eps, self.solver)
