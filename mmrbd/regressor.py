"""The Slotine–Li regressor: M(q) ξ̇ + C(q, q̇) ξ + G(q) = Y(q, q̇, ξ, ξ̇) a, for any URDF.

Pinocchio has only the RNEA regressor Y_rnea(q, v, a) with RNEA(q, v, a) = Y_rnea a
= M a + Γ(v, v) + G. Since Pinocchio's C is the Christoffel one, C(q, q̇) ξ = Γ(q̇, ξ) for the
symmetric bilinear form Γ with Γ(v, v) = C(q, v) v, and polarisation, Γ(q̇, ξ) =
¼ [Γ(q̇+ξ, q̇+ξ) − Γ(q̇−ξ, q̇−ξ)], gives Y from two RNEA regressors (Γ is quadratic, so
2 Γ(k (q̇+ξ)) with k = 1/(2√2) is ¼ Γ(q̇+ξ), and the gravity columns enter as 2 G − G = G):

    Y(q, q̇, ξ, ξ̇) = 2 Y_rnea(q, (q̇ + ξ)/(2√2), ξ̇/2) − Y_rnea(q, (q̇ − ξ)/2, 0)

and, with the robot's own parameters, Y a from two RNEA calls the same way. Parameters per
body, in Pinocchio's order ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``
(inertia about the joint frame); only bodies that carry mass or inertia are kept (the massless
planar-base links are dropped). Springs and dampers are not inertial parameters and are not
part of Y a.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ._checks import FloatArray, as_array, as_vector
from ._jit import jit

if TYPE_CHECKING:
    from .robot import Robot, Workspace

__all__ = ["PARAMETER_NAMES", "SlotineLiRegressor", "inertial_bodies", "link_bodies",
           "parameter_vector", "slotine_li_regressor"]

PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def inertial_bodies(robot: Robot) -> tuple[int, ...]:
    """Joint indices (1-based, Pinocchio) whose body carries mass or rotational inertia."""
    out = []
    for j in range(1, robot.model.njoints):
        if np.any(np.abs(robot.model.inertias[j].toDynamicParameters()) > 0):
            out.append(j)
    return tuple(out)


def link_bodies(robot: Robot) -> dict[str, int]:
    """{URDF link name: joint index (1-based, Pinocchio) of the body that carries it}; links
    on fixed joints share their parent's body, in URDF order."""
    return {str(f.name): int(f.parentJoint) for f in robot.model.frames
            if f.type == pin.FrameType.BODY}


def parameter_vector(robot: Robot, bodies: tuple[int, ...] | None = None) -> FloatArray:
    """a (10·n_bodies,): the inertial parameters of ``bodies`` (default: those with mass).

    Pass the nominal robot's bodies when building the perturbed plant's vector, so that the
    two vectors line up: ``a - a0`` is then the parameter error bounded by ρ.
    """
    bodies = inertial_bodies(robot) if bodies is None else bodies
    return np.concatenate([np.asarray(robot.model.inertias[j].toDynamicParameters())
                           for j in bodies])


def _columns(bodies: tuple[int, ...]) -> NDArray[np.intp]:
    return np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in bodies])


class SlotineLiRegressor:
    """Y(q, q̇, ξ, ξ̇) of one robot and body set, with its own ``pin.Data``: the hot path of a
    controller that evaluates the regressor every step (two RNEA regressors, the columns of
    ``bodies`` only). ``__call__`` and :meth:`torque` check the shapes of their arguments
    (q (nq,), v, ξ, ξ̇ (nv,): a ShapeError, or a ConfigurationError for non-numbers; values
    are not checked for finiteness); :meth:`regressor_unchecked` and
    :meth:`torque_unchecked` are the same arithmetic without the checks, for a controller
    that already passes C-contiguous float64 arrays of those shapes (a wrong size there would
    write past the compiled kernel's scratch). The arithmetic around the two Pinocchio calls
    is compiled (:func:`_polarisation_arguments`, :func:`_polarise`,
    :func:`_polarise_columns`). Not shared across threads (one per controller: the RNEA
    arguments are its scratch)."""

    def __init__(self, robot: Robot, bodies: tuple[int, ...] | None = None,
                 ws: Workspace | None = None) -> None:
        self.model = robot.model
        self.data = (robot.workspace() if ws is None else ws).data
        self.cols = _columns(inertial_bodies(robot) if bodies is None else bodies)
        self._zero = np.zeros(robot.nv)
        # the RNEA arguments K (q̇ + ξ), ½ ξ̇, ½ (q̇ − ξ): three arrays of their own (no views,
        # which a copy of the regressor would detach)
        self._args = (np.zeros(robot.nv), np.zeros(robot.nv), np.zeros(robot.nv))

    def __call__(self, q: Any, v: Any, xi: Any, xi_dot: Any) -> FloatArray:
        """Y (nv, 10·n_bodies); see the module docstring (polarisation). Shapes checked."""
        return self.regressor_unchecked(*self._checked(q, v, xi, xi_dot))

    def torque(self, q: Any, v: Any, xi: Any, xi_dot: Any) -> FloatArray:
        """Y a for the robot's own parameters a, (nv,): M ξ̇ + C(q, q̇) ξ + G from two RNEA
        (the same polarisation; no regressor needed when only the nominal torque is).
        Shapes checked."""
        return self.torque_unchecked(*self._checked(q, v, xi, xi_dot))

    def _checked(self, q: Any, v: Any, xi: Any, xi_dot: Any
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The four arguments as C-contiguous float64 arrays of shapes (nq,), (nv,) ×3, or a
        ShapeError / ConfigurationError naming the argument (a tuple compare for arrays that
        already are)."""
        nq, nv = self.model.nq, self.model.nv
        return (as_vector("q", q, nq), as_vector("v", v, nv), as_vector("xi", xi, nv),
                as_vector("xi_dot", xi_dot, nv))

    def regressor_unchecked(self, q: FloatArray, v: FloatArray, xi: FloatArray,
                            xi_dot: FloatArray) -> FloatArray:
        """``__call__`` without the checks: q (nq,), v, ξ, ξ̇ (nv,) C-contiguous float64."""
        m, d, (va, aa, vb) = self.model, self.data, self._args
        _polarisation_arguments(v, xi, xi_dot, va, aa, vb)
        Ya = pin.computeJointTorqueRegressor(m, d, q, va, aa)
        Yb = pin.computeJointTorqueRegressor(m, d, q, vb, self._zero)
        Y = np.empty((Ya.shape[0], self.cols.size))
        _polarise_columns(Ya, Yb, self.cols, Y)
        return Y

    def torque_unchecked(self, q: FloatArray, v: FloatArray, xi: FloatArray,
                         xi_dot: FloatArray) -> FloatArray:
        """:meth:`torque` without the checks: q (nq,), v, ξ, ξ̇ (nv,) C-contiguous float64."""
        m, d, (va, aa, vb) = self.model, self.data, self._args
        _polarisation_arguments(v, xi, xi_dot, va, aa, vb)
        out = pin.rnea(m, d, q, va, aa)
        _polarise(out, pin.rnea(m, d, q, vb, self._zero))
        return np.asarray(out)


#: k = 1/(2√2): Γ(k x, k x) = Γ(x, x)/8, so 2 Γ(k (q̇+ξ)) = ¼ Γ(q̇+ξ)
_K = 1.0 / (2.0 * math.sqrt(2.0))


@jit
def _polarisation_arguments(v: FloatArray, xi: FloatArray, xi_dot: FloatArray,
                            va: FloatArray, aa: FloatArray, vb: FloatArray) -> None:
    """The RNEA arguments of the polarisation (nv,) each: va = K (q̇ + ξ), aa = ½ ξ̇ (the
    first call's velocity and acceleration) and vb = ½ (q̇ − ξ) (the second's velocity;
    acceleration 0)."""
    for i in range(v.shape[0]):
        va[i] = _K * (v[i] + xi[i])
        aa[i] = 0.5 * xi_dot[i]
        vb[i] = 0.5 * (v[i] - xi[i])


@jit
def _polarise(a: FloatArray, b: FloatArray) -> None:
    """a ← 2 a − b (nv,): the two RNEA torques combined, Y a = M ξ̇ + C ξ + G."""
    for i in range(a.shape[0]):
        a[i] = 2.0 * a[i] - b[i]


@jit
def _polarise_columns(Ya: FloatArray, Yb: FloatArray, cols: NDArray[np.intp],
                     out: FloatArray) -> None:
    """out[:, k] = 2 Ya[:, cols[k]] − Yb[:, cols[k]] (the two RNEA regressors combined)."""
    for i in range(Ya.shape[0]):
        for k in range(cols.shape[0]):
            c = cols[k]
            out[i, k] = 2.0 * Ya[i, c] - Yb[i, c]


def slotine_li_regressor(robot: Robot, q: Any, v: Any, xi: Any, xi_dot: Any,
                         ws: Workspace | None = None,
                         bodies: tuple[int, ...] | None = None) -> FloatArray:
    """Y (nv, 10·n_bodies) with M(q) ξ̇ + C(q, q̇) ξ + G(q) = Y a; all vectors (nv,)."""
    q, v = robot.check_q(q), robot.check_v(v)
    xi = as_array("xi", xi, (robot.nv,))
    xi_dot = as_array("xi_dot", xi_dot, (robot.nv,))
    return SlotineLiRegressor(robot, bodies, ws)(q, v, xi, xi_dot)
