"""Rigatos et al.: flatness-based control of the four-wheel mobile manipulator with the
derivative-free Kalman filter (DKF) as disturbance observer. Equations as corrected in ERRATA.md.

The controller's model is the paper's block-diagonal one (22)-(29), in Brunovsky form with flat
outputs y = [X, Y, ψ, θ1, θ2] (θ1 from the upward vertical, θ2 relative):

    ÿ_i = F̃_i(x) + (G(x) u)_i + d_i,  u = [F_X, F_Y, T_Z, T1, T2]
    g11 = g22 = 1/(M + m1 + m2),  F̃1 = F̃2 = 0
    g33 = 1/J(θ2), J = Iz + I1 + I2 + m1 lc1² + m2 (l1 + lc2 c2)²,
        F̃3 = 2 m2 lc2 s2 (l1 + lc2 c2) θ̇2 ψ̇ / J          ((24) with the term its Lagrangian implies)
    [g44 g45; g54 g55] = D⁻¹,  [F̃4; F̃5] = −D⁻¹ (h + g)     ((25)-(29) corrected)

Control (36)-(39) with compensation (51)-(54): per channel, the virtual input
    v_i = ÿ*_i − k1 (ẏ̂_i − ẏ*_i) − k2 (ŷ_i − y*_i) − d̂_i,   u = G⁻¹ (v − F̃)
so that on the nominal model each error obeys ë + k1 ė + k2 e = 0 (poles chosen below).

DKF (43)-(50): the 20-state extended model (per channel y_i, ẏ_i, d_i, ḋ_i; d̈_i = f_di white),
ordered as the paper's z (z1..z10 = y, ẏ pairs; z11..z20 = d, ḋ pairs), exact ZOH discretisation
(A is nilpotent), the Kalman recursion fed with the measured flat outputs and the virtual inputs v
actually applied (ERRATA: ṽ holds v, not u).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from mmrbd._checks import FloatArray, as_array, as_instance, as_positive, as_scalar, call_checked
from mmrbd.errors import ConfigurationError

from .kalman import LinearKalmanFilter, discretize, discretize_noise
from .polynomials import coefficients_from_roots

__all__ = [
    "FlatSample",
    "RigatosFlatController",
    "RigatosModel",
    "extended_model",
    "recover_vehicle_inputs",
]


class FlatSample(NamedTuple):
    """Reference for the five flat outputs: y*, ẏ*, ÿ*, each (5,)."""

    y: FloatArray
    yd: FloatArray
    ydd: FloatArray


class _Constants(NamedTuple):
    """The parameter products of (22)-(29) that do not depend on the state, each computed as
    the leading operations of its term (so the terms round exactly as written out)."""

    m2: float
    l1: float
    lc2: float
    I1: float
    I2: float
    m1lc1_2: float  # m1 lc1²
    l1_2_lc2_2: float  # l1² + lc2²
    two_l1lc2: float  # 2 l1 lc2
    lc2_2: float  # lc2²
    l1lc2: float  # l1 lc2
    d22: float  # m2 lc2² + I2
    neg_m2l1lc2: float  # −m2 l1 lc2
    m2l1lc2: float  # m2 l1 lc2
    m2lc2: float  # m2 lc2
    m1lc1: float  # m1 lc1
    neg_g: float  # −g
    J0: float  # Iz + I1 + I2 + m1 lc1²
    two_m2lc2: float  # 2 m2 lc2
    mt: float  # M + m1 + m2

    @classmethod
    def of(cls, p: Mapping[str, float]) -> _Constants:
        m1, m2, l1, lc1, lc2, I1, I2 = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1",
                                                       "I2"))
        return cls(m2, l1, lc2, I1, I2, m1 * lc1**2, l1**2 + lc2**2, 2 * l1 * lc2, lc2**2,
                   l1 * lc2, m2 * lc2**2 + I2, -m2 * l1 * lc2, m2 * l1 * lc2, m2 * lc2,
                   m1 * lc1, -p["g"], p["Iz"] + I1 + I2 + m1 * lc1**2, 2 * m2 * lc2,
                   p["M"] + m1 + m2)


class RigatosModel:
    """The paper's (corrected) model in Brunovsky form; ``p`` uses the paper's symbols
    (M, Iz, m1, l1, lc1, I1, m2, l2, lc2, I2, g)."""

    #: the paper's symbols the model needs
    SYMBOLS = ("M", "Iz", "m1", "l1", "lc1", "I1", "m2", "l2", "lc2", "I2", "g")

    def __init__(self, p: Mapping[str, float]) -> None:
        as_instance("params", p, Mapping, f"a dict of the paper's symbols {self.SYMBOLS}")
        missing = [k for k in self.SYMBOLS if k not in p]
        if missing:
            raise ConfigurationError(f"params lacks {missing}; the Rigatos model needs "
                                     f"{list(self.SYMBOLS)}")
        for k in self.SYMBOLS:
            as_scalar(f"params[{k!r}]", p[k])
        self._p = dict(p)
        self._c = _Constants.of(self._p)

    @property
    def p(self) -> Mapping[str, float]:
        """The parameters (read-only: the model's constants are derived from them once)."""
        return MappingProxyType(self._p)

    def arm_terms(self, th: FloatArray, thd: FloatArray, psid: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """D (2×2), h (2,), g (2,) of (25)-(27), corrected."""
        d11, d12, d22, h0, h1, g0, g1 = self._arm(float(th[0]), float(th[1]), float(thd[0]),
                                                  float(thd[1]), float(psid))
        return np.array([[d11, d12], [d12, d22]]), np.array([h0, h1]), np.array([g0, g1])

    def _arm(self, th1: float, th2: float, t1d: float, t2d: float, psid: float
             ) -> tuple[float, float, float, float, float, float, float]:
        """D11, D12, D22, h1, h2, g1, g2 of (25)-(27) (corrected), in floats."""
        c = self._c  # the parameter products, each the leading operations of its term
        m2, l1, lc2 = c.m2, c.l1, c.lc2
        s1, s2, c2 = math.sin(th1), math.sin(th2), math.cos(th2)
        s12 = math.sin(th1 + th2)
        # D11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 c2) + I1 + I2
        d11 = c.m1lc1_2 + m2 * (c.l1_2_lc2_2 + c.two_l1lc2 * c2) + c.I1 + c.I2
        d12 = m2 * (c.lc2_2 + c.l1lc2 * c2) + c.I2  # m2 (lc2² + l1 lc2 c2) + I2
        # h1 = −m2 l1 lc2 s2 (2 θ̇1 θ̇2 + θ̇2²), h2 = m2 l1 lc2 s2 θ̇1² + m2 lc2 s2 (l1 + lc2 c2) ψ̇²
        h0 = c.neg_m2l1lc2 * s2 * (2 * t1d * t2d + t2d**2)
        h1 = c.m2l1lc2 * s2 * t1d**2 + c.m2lc2 * s2 * (l1 + lc2 * c2) * psid**2
        # g = −g [m1 lc1 s1 + m2 (l1 s1 + lc2 s12), m2 lc2 s12]
        return (d11, d12, c.d22, h0, h1, c.neg_g * (c.m1lc1 * s1 + m2 * (l1 * s1 + lc2 * s12)),
                c.neg_g * (c.m2lc2 * s12))

    def yaw_inertia(self, th2: float) -> float:
        """J(θ2) of (24): the paper's yaw inertia (it ignores θ1)."""
        c = self._c  # Iz + I1 + I2 + m1 lc1² + m2 (l1 + lc2 cos θ2)²
        return float(c.J0 + c.m2 * (c.l1 + c.lc2 * math.cos(th2)) ** 2)

    def _terms(self, y: FloatArray, yd: FloatArray
               ) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
        """J(θ2), D's entries (D11, D12, D22) and F̃'s nonzero entries (F̃3, F̃4, F̃5) at (y, ẏ),
        in floats: [F̃4; F̃5] = −D⁻¹ (h + g) with the 2 × 2 inverse written out."""
        c = self._c
        _, _, psid, t1d, t2d = yd.tolist()
        th2 = float(y[4])
        J = self.yaw_inertia(th2)
        d11, d12, d22, h0, h1, g0, g1 = self._arm(float(y[3]), th2, t1d, t2d, psid)
        det = d11 * d22 - d12 * d12
        s2, c2 = math.sin(th2), math.cos(th2)
        f2 = c.two_m2lc2 * s2 * (c.l1 + c.lc2 * c2) * t2d * psid / J  # 2 m2 lc2 s2 (…) θ̇2 ψ̇ / J
        b0, b1 = h0 + g0, h1 + g1
        return J, (d11, d12, d22), (f2, -(d22 * b0 - d12 * b1) / det,
                                    -(d11 * b1 - d12 * b0) / det)

    def drift_and_gain(self, y: FloatArray, yd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """F̃ (5,) and G (5×5) at flat outputs y and rates ẏ."""
        mt = self._c.mt
        J, (d11, d12, d22), f = self._terms(y, yd)
        det = d11 * d22 - d12 * d12
        G = np.zeros((5, 5))
        G[0, 0] = G[1, 1] = 1.0 / mt
        G[2, 2] = 1.0 / J
        G[3:, 3:] = [[d22 / det, -d12 / det], [-d12 / det, d11 / det]]  # D⁻¹
        return np.array([0.0, 0.0, *f]), G

    def inputs(self, y: FloatArray, yd: FloatArray, v: FloatArray) -> FloatArray:
        """u = G⁻¹ (v − F̃) (5,) (Rigatos (36)-(39)) with the block structure of G:
        G⁻¹ = diag(M + m1 + m2, M + m1 + m2, J(θ2), D), no 5 × 5 solve (in floats)."""
        mt = self._c.mt
        J, (d11, d12, d22), (f2, f3, f4) = self._terms(y, yd)
        v0, v1, v2, v3, v4 = v.tolist()
        r3, r4 = v3 - f3, v4 - f4
        return np.array([mt * v0, mt * v1, J * (v2 - f2), d11 * r3 + d12 * r4,
                         d12 * r3 + d22 * r4])


def extended_model() -> tuple[FloatArray, FloatArray, FloatArray]:
    """A (20×20), B (20×10), C (5×20) of (44), in the paper's state order (ERRATA.md).

    z = [y1, ẏ1, …, y5, ẏ5, d1, ḋ1, …, d5, ḋ5]; inputs ṽ = [v1..v5, f_d1..f_d5]; z_m = y.
    """
    A = np.zeros((20, 20))
    B = np.zeros((20, 10))
    C = np.zeros((5, 20))
    for i in range(5):
        A[2 * i, 2 * i + 1] = 1.0            # ẏ_i
        A[2 * i + 1, 10 + 2 * i] = 1.0       # ÿ_i = v_i + d_i
        A[10 + 2 * i, 10 + 2 * i + 1] = 1.0  # ḋ_i
        B[2 * i + 1, i] = 1.0
        B[10 + 2 * i + 1, 5 + i] = 1.0       # d̈_i = f_di
        C[i, 2 * i] = 1.0
    return A, B, C


def recover_vehicle_inputs(FX: float, FY: float, TZ: float, psi: float, L_bar: float,
                           sin_min: float = 0.05) -> dict[str, float]:
    """Vehicle inputs (propulsion F, steering θ, brake F_b) from (F_X, F_Y, T_Z).

    Printed (55): F_X = F cos(ψ−θ) − F_b cos ψ, F_Y = F sin(ψ−θ) − F_b sin ψ,
    T_Z = F sin(ψ−θ) L̄. Inverted: F sin(ψ−θ) = T_Z/L̄, F_b = (T_Z/L̄ − F_Y)/sin ψ (singular at
    sin ψ = 0), F cos(ψ−θ) = F_X + F_b cos ψ. Feasible when |sin ψ| ≥ sin_min and F_b ≥ 0.

    Rotation-invariant form (ERRATA): in the body frame f = R(ψ)ᵀ [F_X, F_Y], propulsion at
    steering angle θ and the brake give f_x = F cos θ − F_b, f_y = −F sin θ, T_Z = −F L̄ sin θ
    = L̄ f_y: a rank-2 map, so only commands with T_Z = L̄ f_y are realisable; ``residual`` is
    |T_Z − L̄ f_y| [N m].
    """
    s, c = math.sin(psi), math.cos(psi)
    out: dict[str, float] = {}
    singular = abs(s) < sin_min
    if singular:
        out.update(F=math.nan, steer=math.nan, brake=math.nan)
    else:
        brake = (TZ / L_bar - FY) / s
        a, b = FX + brake * c, TZ / L_bar
        out.update(F=math.hypot(a, b), steer=psi - math.atan2(b, a), brake=brake)
    out["singular"] = float(singular)
    out["feasible"] = float((not singular) and out["brake"] >= 0.0)
    fy_body = -s * FX + c * FY
    out["residual"] = abs(TZ - L_bar * fy_body)
    return out


class RigatosFlatController:
    """Flatness-based controller (36)-(39) + DKF disturbance observer (43)-(54).

    Args:
        params: the paper's symbols (the nominal model), e.g. ``robot.params``.
        reference: ``ref(t) -> FlatSample``.
        dt: control period T [s] (the filter is discretised for it).
        poles: the two roots of each channel's error polynomial s² + k1 s + k2 (default −3, −4
            rad/s: errors settle in about 2 s, well inside the 5 s transient allowed, while the
            noise-driven input jitter stays moderate; the filter's disturbance channels are
            several times faster).
        compensate: subtract d̂ ((51)-(54)); False gives the uncompensated controller (36)-(39).
        meas_std: standard deviation of the measured outputs (5,) [m, m, rad, rad, rad] (R).
        dist_intensity: intensity of the white f_d = d̈ per channel (5,) (Q of the disturbance
            states) [(m/s⁴)² s or (rad/s⁴)² s]. Default [10, 10, 10, 3e3, 1e4]: the base's
            effective disturbances are small (≈ 0.3 m/s²), the arm's large (≈ 3 and 15 rad/s²,
            mostly the couplings the paper's model neglects), so the arm channels get the
            faster estimators.
        accel_intensity: small intensity on the ẏ states (model error in the chains) (5,).
    """

    def __init__(self, params: Mapping[str, float], reference: Callable[[float], FlatSample],
                 dt: float, poles: tuple[float, float] = (-3.0, -4.0), compensate: bool = True,
                 meas_std: FloatArray | None = None, dist_intensity: FloatArray | None = None,
                 accel_intensity: FloatArray | None = None) -> None:
        dt = as_positive("dt", dt)
        as_array("poles", poles, (2,))
        as_instance("compensate", compensate, (bool, np.bool_), "True or False")
        for name, val in (("meas_std", meas_std), ("dist_intensity", dist_intensity),
                          ("accel_intensity", accel_intensity)):
            if val is not None and np.any(as_array(name, val, (5,)) < 0):
                raise ConfigurationError(f"{name} must be ≥ 0, got {val!r}")
        if meas_std is not None and not np.all(np.asarray(meas_std, float) > 0):
            raise ConfigurationError(f"meas_std must be > 0 (R must be invertible), got "
                                     f"{meas_std!r}")
        call_checked("reference", reference, (0.0,), {"y": (5,), "yd": (5,), "ydd": (5,)})
        self.model = RigatosModel(params)
        self.reference = reference
        self.dt = float(dt)
        c = coefficients_from_roots(list(poles))
        self.k1, self.k2 = float(c[0]), float(c[1])
        self.compensate = bool(compensate)
        self.meas_std = (np.array([5e-4, 5e-4, 5e-4, 5e-4, 5e-4]) if meas_std is None
                         else np.asarray(meas_std, float))
        self.dist_intensity = (np.array([10.0, 10.0, 10.0, 3e3, 1e4]) if dist_intensity is None
                               else np.asarray(dist_intensity, float))
        self.accel_intensity = (np.full(5, 1e-2) if accel_intensity is None
                                else np.asarray(accel_intensity, float))
        A, B, C = extended_model()
        self.A_c, self.B_c, self.C_c = A, B, C
        Ad, Bd = discretize(A, B[:, :5], self.dt)
        Qc = np.zeros((20, 20))
        for i in range(5):
            Qc[2 * i + 1, 2 * i + 1] = self.accel_intensity[i]
            Qc[11 + 2 * i, 11 + 2 * i] = self.dist_intensity[i]
        Qd = discretize_noise(A, Qc, self.dt)
        R = np.diag(self.meas_std**2)
        self.kf = LinearKalmanFilter(Ad, Bd, C, Qd, R)
        self.reset()

    @property
    def channel_poles(self) -> FloatArray:
        """Roots of s² + k1 s + k2 (each channel's closed loop on the nominal model)."""
        return np.asarray(np.roots([1.0, self.k1, self.k2]).real, dtype=float)

    def reset(self) -> None:
        self._started = False
        self._log: dict[str, FloatArray] = {}

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        z = np.asarray(q[:5], dtype=float)  # measured flat outputs (no velocities)
        if not self._started:
            x0 = np.zeros(20)
            x0[0:10:2] = z
            P0 = np.diag(np.r_[np.tile([self.meas_std.max() ** 2, 1.0], 5), np.full(10, 10.0)])
            self.kf.x, self.kf.P = x0, P0
            self._started = True
        xh = self.kf.correct(z)  # a new array each step, never written to: the log keeps views
        y_hat, yd_hat, d_hat = xh[0:10:2], xh[1:10:2], xh[10:20:2]
        ref = self.reference(t)
        k1, k2, x = self.k1, self.k2, xh.tolist()
        dh = x[10:20:2] if self.compensate else [0.0] * 5  # v − 0 = v exactly
        # per channel in floats: ÿ* − k1 (ẏ̂ − ẏ*) − k2 (ŷ − y*) − d̂
        v = np.array([a - k1 * (b - c) - k2 * (e - f) - g for a, b, c, e, f, g in zip(
            ref.ydd.tolist(), x[1:10:2], ref.yd.tolist(), x[0:10:2], ref.y.tolist(), dh)])
        u = self.model.inputs(y_hat, yd_hat, v)
        self.kf.predict(v)
        self._log = {"d_hat": d_hat, "v": v, "y_hat": y_hat, "yd_hat": yd_hat}
        return np.asarray(u)

    def input_applied(self, u_applied: FloatArray) -> None:
        """Tell the filter the inputs the plant actually received (e.g. what a vehicle's wheels
        could realise of u, :class:`mmrbd.vehicle.WheelAllocation`), after ``__call__``.

        ERRATA (44): ṽ holds the virtual input actually applied. With u_a ≠ u the applied one is
        v_a = v + G(ŷ) (u_a − u) (G of (22)-(29) at the estimate used by the call), and since the
        prediction is linear in ṽ the last one is corrected by x̂⁻ += B_d (v_a − v): the filter
        then estimates the true disturbance instead of the allocation deficit (no wind-up)."""
        if not self._log:
            raise ConfigurationError("input_applied() follows a call of the controller")
        ua = as_array("u_applied", u_applied, (5,))
        y_hat, yd_hat, v = self._log["y_hat"], self._log["yd_hat"], self._log["v"]
        _, G = self.model.drift_and_gain(y_hat, yd_hat)
        dv = G @ (ua - self.model.inputs(y_hat, yd_hat, v))
        self.kf.x = self.kf.x + self.kf.B @ dv
        self._log["v_applied"] = v + dv

    def log(self) -> dict[str, FloatArray]:
        return dict(self._log)
