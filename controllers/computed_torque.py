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
from scipy.linalg.lapack import dgesv as _dgesv

from mmrbd._checks import (
    FloatArray,
    as_gains,
    as_instance,
    as_positive,
    as_sample,
    call_checked,
)
from mmrbd.bases import DifferentialDrive, Holonomic
from mmrbd.errors import ModelError
from mmrbd.reduced import ProjectedDynamics
from mmrbd.robot import Robot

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
        # the controller's own evaluator (its pin.Data): M̄ ν̇ + C̄ ν + Ḡ in one RNEA, and S, B
        # at the same q; B̄ = SᵀB square (every reduced coordinate actuated once) → LU solve
        self._ev = ProjectedDynamics(model)
        self._square = Bbar.shape[0] == Bbar.shape[1]
        self._kp_base, self._kd_base = self.kp[:2].tolist(), self.kd[:2].tolist()
        # the arm's kp, every channel's kd (the base's entries of a are overwritten), and where
        # the arm sits in q and in q* (their last n_arm entries)
        n_arm = model.n_reduced - 2
        self._arm = (self.kp[2:].copy(), self.kd.copy(), slice(model.nq - n_arm, None),
                     slice(nq_ref - n_arm, None))
        self._last: dict[str, FloatArray] = {}

    def reset(self) -> None:
        self._last = {}

    def _lookahead(self, q: FloatArray, nu: FloatArray, nudot: FloatArray | None = None
                   ) -> tuple[float, float, float, float, float, float, float, float]:
        """p_L, ṗ_L = T ν_I and T ν̇_I + Ṫ ν_I (Ṫ ν_I alone without ``nudot``), as floats
        (px, py, ṗx, ṗy, ax, ay), plus cos θ, sin θ; Ṫ = ω [[−sθ, −L cθ], [cθ, −L sθ]]."""
        L = self.L
        c, s = math.cos(q[2]), math.sin(q[2])
        v, w = float(nu[0]), float(nu[1])
        ax, ay = w * (-s * v - L * c * w), w * (c * v - L * s * w)
        if nudot is not None:
            vd, wd = float(nudot[0]), float(nudot[1])
            ax, ay = ax + c * vd - L * s * wd, ay + s * vd + L * c * wd
        return (float(q[0]) + L * c, float(q[1]) + L * s, c * v - L * s * w, s * v + L * c * w,
                ax, ay, c, s)

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        q, nu = self.model.check_q(q), self.model.check_nu(nu)
        ref = self.reference(t)
        if self._dd:
            a = self._desired_dd(q, nu, ref)
        else:  # holonomic: ν = q̇
            a = ref.nudot + self.kd * (ref.nu - nu) + self.kp * (ref.q - q)
        ev = self._ev
        w = ev.inverse(q, nu, a)
        Bbar = ev.S.T.dot(ev.B)  # S, B filled at q by inverse()
        tau = _dgesv(Bbar, w)[2] if self._square else np.linalg.lstsq(Bbar, w, rcond=None)[0]
        self._last = {"nudot_des": a, "q_ref": ref.q}
        return np.asarray(tau)

    def _desired_dd(self, q: FloatArray, nu: FloatArray, ref: RefSample) -> FloatArray:
        """ν̇_d (m,) on a differential drive: the look-ahead point's law through T⁻¹, the arm's
        joint by joint."""
        px, py, pdx, pdy, tnx, tny, c, s = self._lookahead(q, nu)
        psx, psy, pdsx, pdsy, pddx, pddy, _, _ = self._lookahead(ref.q, ref.nu, ref.nudot)
        (kpx, kpy), (kdx, kdy) = self._kp_base, self._kd_base
        # p̈_L,d − Ṫ ν_I, then [v̇, ω̇]_d = T⁻¹ (·) with T⁻¹ = [[cθ, sθ], [−sθ/L, cθ/L]]
        r0 = pddx + kdx * (pdsx - pdx) + kpx * (psx - px) - tnx
        r1 = pddy + kdy * (pdsy - pdy) + kpy * (psy - py) - tny
        # arm joints: ν[2:] = q̇[n_base:] (after the wheel angles with wheels="coordinates");
        # the reference's arm is its last entries (q* = [x, y, θ, arm] or the robot's layout)
        kp, kd, q_arm, ref_arm = self._arm
        a = ref.nudot + kd * (ref.nu - nu)  # the arm's entries; the base's two overwritten
        a[2:] += kp * (ref.q[ref_arm] - q[q_arm])
        a[0], a[1] = c * r0 + s * r1, (c * r1 - s * r0) / self.L
        return a

    def log(self) -> dict[str, FloatArray]:
        return dict(self._last)
