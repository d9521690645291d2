"""Computed torque on the reduced model (the baseline controller).

τ = B̄⁺ (M̄ ν̇_d + C̄ ν + Ḡ), with M̄, C̄, Ḡ, B̄ of the controller's own (nominal) robot model
(:mod:`mmrbd.reduced`) and the desired reduced acceleration ν̇_d:

* arm joints:  q̈_d = q̈* + K_d (q̇* − q̇) + K_p (q* − q)
* holonomic base: the same on (x, y, θ)
* differential drive: a look-ahead point p_L = (x, y) + L (cos θ, sin θ), which is
  fully actuated (ṗ_L = T(θ) [v, ω], T = [[cθ, −L sθ], [sθ, L cθ]], det T = L):
  p̈_L,d = p̈_L* + K_d (ṗ_L* − ṗ_L) + K_p (p_L* − p_L),  [v̇, ω̇]_d = T⁻¹ (p̈_L,d − Ṫ [v, ω]).
  The heading is not fed back: on a path travelled forwards it converges with the look-ahead
  point (internal dynamics), so q → q* for the reference's own look-ahead point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from mmrbd._checks import (
    FloatArray,
    as_gains,
    as_instance,
    as_positive,
    as_sample,
    call_checked,
)
from mmrbd._jit import jit
from mmrbd.bases import DifferentialDrive, Holonomic
from mmrbd.errors import ControllerError, ModelError
from mmrbd.reduced import ProjectedDynamics
from mmrbd.robot import Robot

from ._linsolve import lu_solve
from .references import RefSample

__all__ = ["ComputedTorque"]


class ComputedTorque:
    """Computed-torque tracking on the reduced dynamics of a nominal model.

    Args:
        model: the controller's robot model (may differ from the simulated plant).
        reference: ``ref(t) -> RefSample`` (q*, ν*, ν̇*), feasible for the base.
        kp, kd: proportional [1/s²] and derivative [1/s] gains: for the base's look-ahead point
            (2 values, differential drive) or (x, y, θ) (holonomic), then one per arm joint.
            Each error channel gets the poles of s² + kd s + kp.
        lookahead: L [m], the differential drive's look-ahead distance (> 0).
    """

    def __init__(
        self,
        model: Robot,
        reference: Callable[[float], RefSample],
        kp: float | Sequence[float] = 4.0,
        kd: float | Sequence[float] = 4.0,
        lookahead: float = 0.2,
    ) -> None:
        as_instance("model", model, Robot, "an mmrbd.Robot (from mmrbd.load_robot)")
        base = model.base_model
        if not isinstance(base, (DifferentialDrive, Holonomic)):
            raise ModelError(
                f"ComputedTorque supports DifferentialDrive and Holonomic bases, got {base!r}"
            )
        nb_err = 2 if isinstance(base, DifferentialDrive) else 3
        n_err = nb_err + len(model.arm_joint_names)
        self.kp = as_gains("kp", kp, n_err).copy()
        self.kd = as_gains("kd", kd, n_err).copy()
        self.L = as_positive("lookahead", lookahead)
        # q* in the robot's layout (nq,) or, with wheel angles in q, the pose layout
        # [x, y, θ, arm…] without them (the law reads the arm from q*'s last entries)
        n_pose = 3 + len(model.arm_joint_names)
        sample = call_checked("reference", reference, (0.0,), {})
        nq_ref = n_pose if np.size(getattr(sample, "q", ())) == n_pose else model.nq
        as_sample("reference(0.0)", sample, RefSample.shapes(nq_ref, model.n_reduced))
        self.model = model
        self.reference = reference
        self._dd = isinstance(base, DifferentialDrive)
        self._nb_err = nb_err
        Bbar = model.reduced(model.neutral(), np.zeros(model.n_reduced)).B
        if np.linalg.matrix_rank(Bbar) < model.n_reduced:
            passive = list(model.passive)
            raise ModelError(
                "computed torque needs every reduced coordinate actuated (rank SᵀB = m); "
                f"rank is {np.linalg.matrix_rank(Bbar)} < m = {model.n_reduced}"
                + (f" (passive joints: {passive})" if passive else "")
            )
        # the controller's own evaluator (its pin.Data): M̄ ν̇ + C̄ ν + Ḡ in one RNEA, and S at
        # the same q; B̄ = SᵀB square (every reduced coordinate actuated once) → LU solve
        self._ev = ProjectedDynamics(model)
        self._square = Bbar.shape[0] == Bbar.shape[1]
        self._A = np.empty((Bbar.shape[0], Bbar.shape[0]))  # scratch of the solve
        self._kp, self._kd = self.kp.copy(), self.kd.copy()  # the kernels' (checked) copies
        self._B = model.input_matrix(model.neutral())  # arm block constant; base block refilled
        self._ref_shapes = RefSample.shapes(nq_ref, model.n_reduced)
        f64 = np.dtype(float)
        self._ref_key = ((nq_ref,), (model.n_reduced,), (model.n_reduced,), f64, f64, f64)
        self._last: dict[str, FloatArray] = {}

    def reset(self) -> None:
        self._last = {}

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        q, nu = self.model.check_q(q), self.model.check_nu(nu)
        ref = self._sample(t)
        a = np.empty(self.model.n_reduced)
        if self._dd:
            _desired_dd(q, nu, ref.q, ref.nu, ref.nudot, self._kp, self._kd, self.L, a)
        else:  # holonomic: ν = q̇
            _desired_joints(q, nu, ref.q, ref.nu, ref.nudot, self._kp, self._kd, a)
        ev, B = self._ev, self._B
        w = ev.inverse(q, nu, a)  # also fills S at q
        self.model.base_model.fill_input_matrix(q, B)
        if self._square:
            tau, A = np.empty(w.size), self._A
            _input_matrix(ev.S, B, A)
            if lu_solve(A, w, tau) != 0:  # (a kernel of its own file: numba's cache rule)
                raise ControllerError(f"the reduced input matrix SᵀB is singular at t = {t:g} s")
        else:
            tau = np.linalg.lstsq(ev.S.T.dot(B), w, rcond=None)[0]
        self._last = {"nudot_des": a, "q_ref": ref.q}
        return tau

    def _sample(self, t: float) -> RefSample:
        """reference(t), its fields float64 arrays of the shapes checked at construction (the
        kernels read them unchecked); a sample of other types is converted or refused."""
        ref = self.reference(t)
        try:
            key = (ref.q.shape, ref.nu.shape, ref.nudot.shape,
                   ref.q.dtype, ref.nu.dtype, ref.nudot.dtype)
        except AttributeError:
            key = None
        if key != self._ref_key:
            as_sample(f"reference({t:g})", ref, self._ref_shapes)
            ref = RefSample(*(np.asarray(x, dtype=float) for x in (ref.q, ref.nu, ref.nudot)))
        return ref

    def log(self) -> dict[str, FloatArray]:
        return dict(self._last)


@jit
def _desired_dd(q: FloatArray, nu: FloatArray, rq: FloatArray, rnu: FloatArray,
                rnudot: FloatArray, kp: FloatArray, kd: FloatArray, L: float,
                a: FloatArray) -> None:
    """ν̇_d (m,) into ``a`` on a differential drive: the look-ahead point's law through T⁻¹,
    the arm's joint by joint (ν[2:] = q̇'s last m − 2 entries, the arm of q* its last ones).

    p_L = (x, y) + L (cθ, sθ), ṗ_L = T ν_I, p̈_L = T ν̇_I + Ṫ ν_I with
    T = [[cθ, −L sθ], [sθ, L cθ]], Ṫ ν_I = ω (−sθ v − L cθ ω, cθ v − L sθ ω);
    [v̇, ω̇]_d = T⁻¹ (p̈_L,d − Ṫ ν_I), T⁻¹ = [[cθ, sθ], [−sθ/L, cθ/L]]."""
    c, s, v, w = math.cos(q[2]), math.sin(q[2]), nu[0], nu[1]
    px, py = q[0] + L * c, q[1] + L * s
    pdx, pdy = c * v - L * s * w, s * v + L * c * w
    tnx, tny = w * (-s * v - L * c * w), w * (c * v - L * s * w)  # Ṫ ν_I
    cr, sr, vr, wr = math.cos(rq[2]), math.sin(rq[2]), rnu[0], rnu[1]
    psx, psy = rq[0] + L * cr, rq[1] + L * sr
    pdsx, pdsy = cr * vr - L * sr * wr, sr * vr + L * cr * wr
    pddx = wr * (-sr * vr - L * cr * wr) + cr * rnudot[0] - L * sr * rnudot[1]
    pddy = wr * (cr * vr - L * sr * wr) + sr * rnudot[0] + L * cr * rnudot[1]
    r0 = pddx + kd[0] * (pdsx - pdx) + kp[0] * (psx - px) - tnx  # p̈_L,d − Ṫ ν_I
    r1 = pddy + kd[1] * (pdsy - pdy) + kp[1] * (psy - py) - tny
    m = a.shape[0]  # arm joint i at q[dq + i], q*[dr + i]
    _joint_rows(q, nu, rq, rnu, rnudot, kp, kd, a, 2, q.shape[0] - m, rq.shape[0] - m)
    a[0], a[1] = c * r0 + s * r1, (c * r1 - s * r0) / L


@jit
def _desired_joints(q: FloatArray, nu: FloatArray, rq: FloatArray, rnu: FloatArray,
                    rnudot: FloatArray, kp: FloatArray, kd: FloatArray, a: FloatArray) -> None:
    """ν̇_d = ν̇* + K_d (ν* − ν) + K_p (q* − q) into ``a`` (a holonomic base: ν = q̇)."""
    _joint_rows(q, nu, rq, rnu, rnudot, kp, kd, a, 0, 0, 0)


@jit
def _joint_rows(q: FloatArray, nu: FloatArray, rq: FloatArray, rnu: FloatArray,
                rnudot: FloatArray, kp: FloatArray, kd: FloatArray, a: FloatArray,
                start: int, dq: int, dr: int) -> None:
    """a[i] = ν̇*_i + K_d,i (ν*_i − ν_i) + K_p,i (q*[dr + i] − q[dq + i]) for i ≥ ``start``:
    the joint-space PD law, row by row (joint i of ν at q[dq + i] and q*[dr + i])."""
    for i in range(start, a.shape[0]):
        a[i] = rnudot[i] + kd[i] * (rnu[i] - nu[i]) + kp[i] * (rq[dr + i] - q[dq + i])


@jit
def _input_matrix(S: FloatArray, B: FloatArray, A: FloatArray) -> None:
    """A = Sᵀ B (m, m) into ``A``, S (nv, m) and B (nv, m)."""
    m = A.shape[0]
    for i in range(m):
        for j in range(m):
            s = 0.0
            for r in range(S.shape[0]):
                s += S[r, i] * B[r, j]
            A[i, j] = s
