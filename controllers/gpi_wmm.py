"""GPI-observer flat-output controller for the underactuated wheeled mobile manipulator of
Morales, Sira-Ramírez and Somolinos: differential drive + counterbalanced 2-link arm, joint 2
passive with a torsion spring k2. Equations as decoded in ERRATA.md.

Flat outputs  y = [x, y, F],  F = θ + θ1 + θ2  (x, y of the axle midpoint O).
Virtual inputs  [τa, τb, τc] = [v̇, θ̈, θ̈1]  ((31)-(32)); τa is dynamically extended (44): the
controller integrates τ̇a as a state. Simplified model (46):

    [x⁽³⁾, y⁽³⁾, F⁽⁴⁾]ᵀ = Δ(θ, v) [τ̇a, τb, τc]ᵀ + [φx, φy, φF]ᵀ,
    Δ = [[cos θ, −v sin θ, 0], [sin θ, v cos θ, 0], [0, k2/a4, k2/a4]],   det Δ = v k2/a4

with φ lumping everything else, estimated by GPI observers of order 8, 8, 9 ((62)-(64), with τ̇a
in the input terms; ERRATA: (s + 15)⁸, (s + 15)⁹). Control (59)-(60):

    [τ̇a, τb, τc]ᵀ = Δ⁻¹ [ϑx, ϑy, ϑF]ᵀ,  ϑ = y*⁽ⁿ⁾ − s_f(t) [Σ k_j (ŷ⁽ʲ⁾ − y*⁽ʲ⁾) + φ̂]

with tracking poles at −0.5 ((s + 0.5)³, (s + 0.5)³, (s + 0.5)⁴, (71)) and the clutch s_f of (61)
(ε = 3 s, sin⁸) fading in the observer-based part. The wheel and joint torques follow from the
first three rows of the (nominal) reduced model (17), i.e. (43) without the spurious −1:

    B̄[:3] τ = M̄[:3] ν̇_d + (C̄ν)[:3] + Ḡ[:3],   ν̇_d = [τa, τb, τc, θ̈2],
    θ̈2 from the passive row  M̄[3] ν̇_d + (C̄ν)[3] + Ḡ[3] = 0

(evaluated as one RNEA at θ̈2 = 0 plus joint 2's CRBA column; B̄[:3] is constant for a
differential drive, checked once). The per-step arithmetic runs in compiled kernels
(:mod:`mmrbd._jit`): the observer bank's step, (60) with Δ⁻¹, and the torque rows.

Departures from the print, all documented: by default (``feedback="state"``) Δ uses the
measured heading θ and speed v (odometry) rather than (59)'s θ, v rebuilt from the observers'
derivative estimates, which ``feedback="output"`` uses; the clutch multiplies the whole
observer-based correction (the print's "smoothed observer variables"); observers start at the
first measurement (outputs and their first derivatives from the measured velocity). The scheme
is singular at v = 0: below ``v_min`` the controller stops with a ControllerError naming the
speed and the time. Output feedback assumes forward motion (v̂ = √(ẋ̂² + ẏ̂²) ≥ 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mmrbd._checks import (
    FloatArray,
    as_choice,
    as_instance,
    as_positive,
    as_positive_int,
    as_sample,
    call_checked,
)
from mmrbd._jit import jit
from mmrbd.bases import DifferentialDrive
from mmrbd.errors import ControllerError, ModelError
from mmrbd.reduced import ProjectedDynamics, reduced_dynamics
from mmrbd.robot import Robot

from ._linsolve import lu_solve
from .clutch import Clutch
from .gpi_observer import GPIObserver, GPIObserverBank
from .tracking import ChainTracker

__all__ = ["FEEDBACK", "FlatReference", "GPIFlatController", "circle_and_sinusoid"]


class FlatReference(NamedTuple):
    """Derivatives of the flat-output reference: x*, y* up to order 3, F* up to order 4."""

    x: FloatArray  # (4,)
    y: FloatArray  # (4,)
    F: FloatArray  # (5,)


def circle_and_sinusoid(radius: float = 15.0, w1: float = 0.1, amplitude: float = math.pi / 2,
                        w2: float = 0.06) -> Callable[[float], FlatReference]:
    """(69): x* = R1 cos(ω1 t), y* = R1 sin(ω1 t), F* = A cos(ω2 t) (ERRATA: ω2 = 0.06 rad/s)."""

    radius, w1, amplitude, w2 = float(radius), float(w1), float(amplitude), float(w2)

    def ref(t: float) -> FlatReference:
        a = np.empty(13)  # one array, three views
        _circle_and_sinusoid(float(t), radius, w1, amplitude, w2, a)
        return FlatReference(a[0:4], a[4:8], a[8:13])

    return ref


_F64 = np.dtype(float)
_REF_KEY = ((4,), (4,), (5,), _F64, _F64, _F64)  # a FlatReference's shapes and dtypes

@jit
def _circle_and_sinusoid(t: float, radius: float, w1: float, amplitude: float, w2: float,
                         a: FloatArray) -> None:
    """(69) and its derivatives into ``a`` (13,): [x*, ẋ*, ẍ*, x⃛*, y*, …, y⃛*, F*, …, F*⁽⁴⁾]."""
    c, s = math.cos(w1 * t), math.sin(w1 * t)
    c2, s2 = math.cos(w2 * t), math.sin(w2 * t)
    a[0], a[1], a[2], a[3] = (radius * c, radius * (-w1 * s), radius * (-w1**2 * c),
                              radius * (w1**3 * s))
    a[4], a[5], a[6], a[7] = (radius * s, radius * (w1 * c), radius * (-w1**2 * s),
                              radius * (-w1**3 * c))
    a[8], a[9], a[10] = amplitude * c2, amplitude * (-w2 * s2), amplitude * (-w2**2 * c2)
    a[11], a[12] = amplitude * (w2**3 * s2), amplitude * (w2**4 * c2)


#: the values of ``GPIFlatController(feedback=...)``
FEEDBACK = ("state", "output")


class GPIFlatController:
    """The controller (59)-(64) on mmrbd's robot model (used as the nominal model).

    Args:
        model: nominal robot: differential drive, arm joints [θ1 actuated, θ2 passive spring].
        reference: ``ref(t) -> FlatReference``.
        dt: the control period [s] (the observers are discretised for it).
        observer_rate: observer roots at −observer_rate [1/s] (15 in the paper).
        tracking_rate: tracking roots at −tracking_rate [1/s] (0.5 in the paper).
        clutch: the fade-in s_f(t).
        v_min: smallest |v| [m/s] at which Δ is inverted.
        disturbance_order: p, the Taylor-polynomial states per observer (5 in the paper).
        feedback: where Δ(θ, v) of (59) and the observers' input terms take θ and v from:
            ``"state"`` (default): the measured heading q[2] and speed ν[0] (odometry);
            ``"output"``: rebuilt from the observers' flat-output derivative estimates as in
            (59) / (33), θ̂ = atan2(ŷ̇, x̂̇), v̂ = √(x̂̇² + ŷ̇²) (so v̂ ≥ 0: forward motion).
            In both, the torque map (43) reads the measured (q, ν), and the observers start
            from the first measurement (outputs, and ẋ, ẏ, Ḟ from the measured velocity).
    """

    def __init__(self, model: Robot, reference: Callable[[float], FlatReference], dt: float,
                 observer_rate: float = 15.0, tracking_rate: float = 0.5,
                 clutch: Clutch | None = None, v_min: float = 0.05,
                 disturbance_order: int = 5, *, feedback: str = "state") -> None:
        as_instance("model", model, Robot, "an mmrbd.Robot (from mmrbd.load_robot)")
        dt = as_positive("dt", dt)
        as_positive("observer_rate", observer_rate), as_positive("tracking_rate", tracking_rate)
        as_instance("clutch", clutch, (Clutch, type(None)), "a Clutch or None")
        as_positive("v_min", v_min)
        as_positive_int("disturbance_order", disturbance_order, minimum=0)
        self.feedback = as_choice("feedback", feedback, FEEDBACK)
        call_checked("reference", reference, (0.0,), {"x": (4,), "y": (4,), "F": (5,)})
        if not isinstance(model.base_model, DifferentialDrive) or model.nv != 5:
            raise ModelError("GPIFlatController needs a differential drive with a 2-joint arm "
                             f"(nv = 5); got {model.base_model!r}, nv = {model.nv}")
        passive = model.velocity_names[4]
        if passive not in model.passive or model.stiffness[4] <= 0:
            raise ModelError(f"joint {passive!r} must be passive with a spring (k2 > 0)")
        self.model = model
        self.reference = reference
        self.dt = float(dt)
        red = reduced_dynamics(model, model.neutral(), np.zeros(4))
        self.a4 = float(red.M[3, 3])
        self._B3, self._A3 = _input_rows(model, red.B), np.empty((3, 3))  # B̄[:3], scratch
        self.k2 = float(model.stiffness[4])
        p = disturbance_order
        self.obs = [GPIObserver(3, p, dt, rate=observer_rate),
                    GPIObserver(3, p, dt, rate=observer_rate),
                    GPIObserver(4, p, dt, rate=observer_rate)]
        self.bank = GPIObserverBank(self.obs)  # the three advanced as one block
        self.track = [ChainTracker(3, rate=tracking_rate), ChainTracker(3, rate=tracking_rate),
                      ChainTracker(4, rate=tracking_rate)]
        # (60) per channel: the tracking gains k_j of ŷ⁽ʲ⁾ − y*⁽ʲ⁾ (the kernel _flat_law)
        kx, ky, kF = (np.ascontiguousarray(tr.k, dtype=float) for tr in self.track)
        self._k = (kx, ky, kF)
        self._z0 = (0, self.obs[0].N, self.obs[0].N + self.obs[1].N)  # channels in bank.z
        self.clutch = clutch or Clutch(3.0, 8)
        self.v_min = float(v_min)
        self._ev = ProjectedDynamics(model)  # the controller's own evaluator (its pin.Data)
        self.reset()

    def reset(self) -> None:
        self._t0: float | None = None
        self.tau_a = 0.0
        self._bu = np.zeros(3)  # the observers' input terms Δ [τ̇a, τb, τc] of the last step
        self._meas = np.zeros(3)  # the flat outputs x, y, F measured now
        self._law = np.zeros(4)  # [τa, τb, τc, 0] (ν̇ at θ̈2 = 0), then τ̇a: see _flat_law
        # what log() reports of the last step besides the observers' states (log() copies
        # those): the scalars; the dict is built only when asked
        self._logged: tuple[float, ...] | None = None

    def heading_speed(self, q: FloatArray, nu: FloatArray) -> tuple[float, float]:
        """(θ [rad], v [m/s]) that Δ (59) uses now: measured, or rebuilt from the observers'
        ẋ̂, ẏ̂ (``feedback="output"``; the observers must have been started)."""
        if self.feedback == "state":
            return float(q[2]), float(nu[0])
        xd, yd = float(self.obs[0].z[1]), float(self.obs[1].z[1])
        return math.atan2(yd, xd), math.hypot(xd, yd)  # (33): θ = arctan(ẏ/ẋ), v = √(ẋ² + ẏ²)

    def _observe(self, t: float, q: FloatArray, nu: FloatArray) -> None:
        """Feed the measured flat outputs x, y, F = θ + θ1 + θ2 to the observers (62)-(64);
        at the first call start them there, with ẋ, ẏ, Ḟ from the measured velocity."""
        meas = self._meas
        meas[0], meas[1], meas[2] = q[0], q[1], q[2] + q[3] + q[4]
        if self._t0 is None:
            self._t0 = t
            th, v = float(q[2]), float(nu[0])
            c, s = math.cos(th), math.sin(th)
            rates = (v * c, v * s, float(nu[1] + nu[2] + nu[3]))
            self.bank.reset(meas, [[d0] for d0 in rates])
        else:
            self.bank.update(meas, self._bu)

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        q, nu = self.model.check_q(q), self.model.check_nu(nu)
        self._observe(t, q, nu)
        th, v = self.heading_speed(q, nu)
        if abs(v) < self.v_min:
            raise ControllerError(
                f"GPI flat parameterisation singular: |v| = {abs(v):.3g} m/s < v_min = "
                f"{self.v_min} m/s (det Δ = v k2/a4; v from {self.feedback} feedback)"
            )
        sf = self.clutch(t - (self._t0 or 0.0))
        r = self._sample(t)
        g = self.k2 / self.a4
        law = self._law
        law[0] = self.tau_a
        kx, ky, kF = self._k
        _flat_law(self.bank.z, self._z0, kx, ky, kF, r.x, r.y, r.F, sf, th, v, g, law, self._bu)
        tau_b, tau_c, tau_a_dot = law[1:].tolist()
        law[3] = 0.0  # ν̇ = [τa, τb, τc, θ̈2 = 0] for the torque map
        tau = self._torques(t, q, nu, law)
        self._logged = (sf, self.tau_a, tau_a_dot, tau_b, tau_c, th, v)
        self.tau_a += self.dt * tau_a_dot
        return tau

    def _sample(self, t: float) -> FlatReference:
        """reference(t) with float64 fields of the shapes checked at construction (the
        kernel reads them unchecked); a sample of other types is converted or refused."""
        r = self.reference(t)
        try:
            key = (r.x.shape, r.y.shape, r.F.shape, r.x.dtype, r.y.dtype, r.F.dtype)
        except AttributeError:
            key = None
        if key != _REF_KEY:
            as_sample(f"reference({t:g})", r, {"x": (4,), "y": (4,), "F": (5,)})
            r = FlatReference(*(np.asarray(f, dtype=float) for f in (r.x, r.y, r.F)))
        return r

    def _torques(self, t: float, q: FloatArray, nu: FloatArray, nudot0: FloatArray
                 ) -> FloatArray:
        """τ from the nominal reduced model (43), rows 1-3, the passive row closing ν̇:

            f(ν̇) = M̄ ν̇ + C̄ ν + Ḡ (+ Sᵀ D q̇) = B̄ τ,   ν̇ = [τa, τb, τc, θ̈2],  f₃ = 0.

        f is affine in θ̈2 with slope M̄[:, 3] = Sᵀ M[:, 4] (joint 2's column), so one RNEA
        (f at θ̈2 = 0, ``nudot0``) and one CRBA column give θ̈2 (:func:`_torque_rows`)."""
        ev = self._ev  # q, ν: the simulator's checked arrays
        f0 = ev.inverse(q, nu, nudot0)
        tau = np.empty(3)
        M = pin.crba(ev.model, ev.data, q)  # its column 4, with S at q (inverse filled it)
        A = self._A3
        _torque_rows(f0, M, ev.S, self._B3, A)
        if lu_solve(A, f0, tau) != 0:  # pragma: no cover (B̄[:3] checked for rank)
            raise ControllerError(f"the input rows B̄[:3] are singular at t = {t:g} s")
        return tau

    def log(self) -> dict[str, FloatArray]:
        """The last step: observer estimates, φ̂, clutch, τa, τ̇a, the virtual inputs and the
        θ [rad], v [m/s] that Δ used (``theta_used``, ``v_used``)."""
        if self._logged is None:
            return {}
        sf, tau_a, tau_a_dot, tau_b, tau_c, th, v = self._logged
        zs = [o.z for o in self.obs]  # views of the bank's state: copied below
        ns = [o.n for o in self.obs]  # z = [ŷ (n), disturbance states]
        return {
            "x_hat": zs[0][: ns[0]].copy(), "y_hat": zs[1][: ns[1]].copy(),
            "F_hat": zs[2][: ns[2]].copy(),
            "phi_hat": np.array([z[n] for z, n in zip(zs, ns)]),
            "clutch": np.array(sf), "tau_a": np.array(tau_a),
            "tau_a_dot": np.array(tau_a_dot), "virtual": np.array([tau_a, tau_b, tau_c]),
            "theta_used": np.array(th), "v_used": np.array(v),
        }


def _input_rows(model: Robot, B_neutral: FloatArray) -> FloatArray:
    """B̄[:3] (wheel and joint-1 rows of Sᵀ B), constant for a differential drive (Sᵀ E_A has
    no θ in it): checked at a second configuration, and for rank."""
    q = model.neutral()
    q[2:5] = (1.1, 0.7, -0.4)
    B = reduced_dynamics(model, q, np.zeros(4)).B[:3]
    if not np.allclose(B, B_neutral[:3], rtol=0.0, atol=1e-12 * np.abs(B).max()):
        raise ModelError(f"the input rows B̄[:3] depend on q:\n{B_neutral[:3]}\nvs\n{B}")
    if B_neutral.shape[1] != 3 or np.linalg.matrix_rank(B_neutral[:3]) < 3:
        raise ModelError(f"the input rows B̄[:3] are singular:\n{B_neutral[:3]}")
    return np.ascontiguousarray(B_neutral[:3], dtype=float)


@jit
def _tracking(z: FloatArray, z0: int, k: FloatArray, r: FloatArray, sf: float) -> float:
    """One channel of (60): ϑ = y*⁽ⁿ⁾ − s_f [Σ_j k_j (ŷ⁽ʲ⁾ − y*⁽ʲ⁾) + φ̂], n = k.size, with
    the channel's observer state z[z0:] = [ŷ, ŷ', …, ŷ⁽ⁿ⁻¹⁾, φ̂, …] and r = [y*, …, y*⁽ⁿ⁾]."""
    n = k.shape[0]
    e = 0.0
    for j in range(n):
        e += k[j] * (z[z0 + j] - r[j])
    return float(r[n] - sf * (e + z[z0 + n]))


@jit
def _flat_law(z: FloatArray, z0: tuple[int, int, int], kx: FloatArray, ky: FloatArray,
              kF: FloatArray, rx: FloatArray, ry: FloatArray, rF: FloatArray, sf: float,
              th: float, v: float, g: float, law: FloatArray, bu: FloatArray) -> None:
    """(60) for the three channels (observer states at z0 = the offsets in the bank's z),
    then Δ⁻¹ (46) written out (g = k2/a4):
    [τ̇a, τb] = [[cθ, sθ], [−sθ/v, cθ/v]] [ϑx, ϑy], τc = ϑF/g − τb, into law[1:4] =
    [τb, τc, τ̇a] (law[0] = τa is left); the observers' input terms Δ(θ, v) [τ̇a, τb, τc]
    ((62)-(64)) into bu (3,)."""
    tx = _tracking(z, z0[0], kx, rx, sf)
    ty = _tracking(z, z0[1], ky, ry, sf)
    tF = _tracking(z, z0[2], kF, rF, sf)
    c, s = math.cos(th), math.sin(th)
    tau_a_dot, tau_b = c * tx + s * ty, (c * ty - s * tx) / v
    tau_c = tF / g - tau_b
    law[1], law[2], law[3] = tau_b, tau_c, tau_a_dot
    bu[0], bu[1], bu[2] = c * tau_a_dot - v * s * tau_b, s * tau_a_dot + v * c * tau_b, \
        g * tau_b + g * tau_c


@jit
def _torque_rows(f0: FloatArray, M: FloatArray, S: FloatArray, B3: FloatArray,
                A: FloatArray) -> None:
    """The system B̄[:3] τ = f0[:3] + θ̈2 m[:3] of (43), with m = Sᵀ M[:, 4] (M̄'s column of
    θ̈2), f0 = f at θ̈2 = 0 and θ̈2 = −f0₃ / m₃ from the passive row: the right-hand side
    into f0[:3], B̄[:3] (``B3``) into ``A`` (3, 3), for :func:`lu_solve`."""
    m = np.empty(S.shape[1])
    for j in range(S.shape[1]):
        s = 0.0
        for r in range(S.shape[0]):
            s += M[r, 4] * S[r, j]
        m[j] = s
    a = f0[3] / m[3]  # −θ̈2
    for i in range(3):
        f0[i] = f0[i] - a * m[i]
        for j in range(3):
            A[i, j] = B3[i, j]
